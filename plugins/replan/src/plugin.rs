//! Wiring.

use crate::ReplanSettings;
use crate::systems::{follow_trajectories, replan_paths};
use bevy_app::{App, Plugin};
use bevy_ecs::prelude::*;
use safeflight_core::{SimStep, SimSystems};

/// Adds [`replan_paths`] to [`SimSystems::Plan`] and [`follow_trajectories`] to
/// [`SimSystems::Reference`] for every drone with a [`crate::PlannedFlight`].
pub struct ReplanPlugin {
    /// Settings.
    pub settings: ReplanSettings,
}

impl Plugin for ReplanPlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(self.settings.clone())
            .add_systems(SimStep, replan_paths.in_set(SimSystems::Plan))
            .add_systems(SimStep, follow_trajectories.in_set(SimSystems::Reference));
    }
}
