//! The tracking system.

use bevy_app::{App, Plugin};
use bevy_ecs::prelude::*;
use safeflight_core::{DesiredControl, MeasuredState, Reference, SimStep, SimSystems};
use safeflight_lqr::Lqr;
use std::sync::Arc;

/// A drone's LQR.
#[derive(Component, Clone, Debug)]
pub struct LqrController(pub Arc<Lqr>);

/// Adds [`track_references`] to [`SimSystems::Control`].
pub struct LqrControlPlugin;

impl Plugin for LqrControlPlugin {
    fn build(&self, app: &mut App) {
        app.add_systems(SimStep, track_references.in_set(SimSystems::Control));
    }
}

/// `u_des = u_hover - K (x - x_ref)` for every drone (the applied command is written in
/// [`SimSystems::Filter`], by the safety filter or the pass-through).
pub fn track_references(
    mut drones: Query<(&LqrController, &MeasuredState, &Reference, &mut DesiredControl)>,
) {
    for (lqr, x, reference, mut u_des) in &mut drones {
        u_des.0 = lqr.0.control(&x.0, &reference.to_state());
    }
}
