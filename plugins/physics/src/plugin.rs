//! Wiring of the plant into the step schedule.

use crate::systems::{actuate_plant, create_bodies, sense_states};
use crate::{DisturbanceSettings, DroneId, Plant, PlantSettings};
use bevy_app::{App, Plugin};
use bevy_ecs::prelude::*;
use safeflight_core::{SimStep, SimSystems};

/// The plant of the run, as a resource.
#[derive(Resource)]
pub struct PlantResource {
    /// The rapier world.
    pub plant: Plant,
    /// Disturbance applied to every drone.
    pub disturbance: DisturbanceSettings,
    /// Seed of the disturbance streams.
    pub seed: u64,
    /// Whether the room's walls have been created.
    pub room_built: bool,
}

/// Links a drone entity to its body in the plant.
#[derive(Component, Clone, Copy, Debug)]
pub struct PlantBody {
    /// Index in the plant.
    pub id: DroneId,
    /// Whether the plant has frozen the body (a stopped drone).
    pub frozen: bool,
}

/// Adds the rapier plant: bodies for new drones and obstacles, sensing in
/// [`SimSystems::Sense`], actuation and contact detection in [`SimSystems::Actuate`].
pub struct PhysicsPlugin {
    /// Plant settings (gravity, substeps).
    pub settings: PlantSettings,
    /// Disturbance applied to every drone.
    pub disturbance: DisturbanceSettings,
    /// Seed of the disturbance streams.
    pub seed: u64,
}

impl Plugin for PhysicsPlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(PlantResource {
            plant: Plant::new(self.settings.clone()),
            disturbance: self.disturbance.clone(),
            seed: self.seed,
            room_built: false,
        })
        .add_systems(SimStep, (create_bodies, sense_states).chain().in_set(SimSystems::Sense))
        .add_systems(SimStep, actuate_plant.in_set(SimSystems::Actuate));
    }
}
