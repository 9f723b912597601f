//! The physics plant: rapier3d-f64 owns the truth.
//!
//! Each drone is a dynamic rigid body with the vehicle's mass and inertia and a sphere collider;
//! obstacles and the room's floor, ceiling and sides are static cuboids; moving obstacles are
//! kinematic cuboids that follow their scripts in simulation time. One control step holds
//! the commanded motor thrusts (clamped to the motor bounds) over `substeps` physics steps:
//! thrust along body +z and the mixer's torques, rotated into the world frame at each physics
//! step's mid-point attitude (predicted with the body's current rates), plus a bounded random
//! disturbance drawn once per control step from a seeded stream. rapier integrates with
//! semi-implicit Euler, so the attitude leads the exact flow by half its integration step times
//! the change of rate ([`PlantSettings::attitude_integration_step_s`]); the safety filter
//! predicts that lead.
//!
//! [`Plant`] is usable without the ECS; [`PhysicsPlugin`] wires it into the step schedule.
#![warn(missing_docs)]

mod convert;
mod disturbance;
mod plant;
mod plugin;
mod systems;

pub use disturbance::{DisturbanceSettings, DisturbanceStream};
pub use plant::{ContactStart, DroneId, Plant, PlantSettings};
pub use plugin::{PhysicsPlugin, PlantBody, PlantResource};
pub use systems::{actuate_plant, create_bodies, sense_states};
