//! Wiring.

use crate::systems::{follow_trajectories, replan_paths};
use crate::yielding::resolve_deadlocks;
use crate::{ReplanSettings, YieldSettings};
use bevy_app::{App, Plugin};
use bevy_ecs::prelude::*;
use safeflight_core::{SimStep, SimSystems};

/// Adds [`resolve_deadlocks`] then [`replan_paths`] to [`SimSystems::Plan`] and
/// [`follow_trajectories`] to [`SimSystems::Reference`] for every drone with a
/// [`crate::PlannedFlight`]. Inserts the default [`YieldSettings`] unless the app already has
/// them.
pub struct ReplanPlugin {
    /// Settings.
    pub settings: ReplanSettings,
}

impl Plugin for ReplanPlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(self.settings.clone())
            .init_resource::<YieldSettings>()
            .add_systems(SimStep, (resolve_deadlocks, replan_paths).chain().in_set(SimSystems::Plan))
            .add_systems(SimStep, follow_trajectories.in_set(SimSystems::Reference));
    }
}
