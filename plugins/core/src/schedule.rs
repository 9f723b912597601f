//! The step schedule and its ordered sets.

use bevy_ecs::schedule::{ScheduleLabel, SystemSet};

/// The schedule that runs once per control step.
#[derive(ScheduleLabel, Clone, Debug, PartialEq, Eq, Hash)]
pub struct SimStep;

/// The ordered phases of one control step (configured as a chain by [`crate::SimCorePlugin`]).
#[derive(SystemSet, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SimSystems {
    /// Read the plant into [`crate::MeasuredState`].
    Sense,
    /// Path planning (fires every T steps).
    Plan,
    /// Fill [`crate::Reference`] from the mission or the plan.
    Reference,
    /// Compute [`crate::DesiredControl`] (u_des).
    Control,
    /// Rewrite the command into [`crate::AppliedControl`] (u_safe).
    Filter,
    /// Hold [`crate::AppliedControl`] over the physics substeps.
    Actuate,
    /// Check the outcome of the step: collisions, bounds, goals.
    Monitor,
    /// Write the log.
    Log,
}
