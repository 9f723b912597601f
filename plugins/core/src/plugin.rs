//! The core plugin: clock, schedule, set order.

use crate::{
    AppliedControl, DesiredControl, FilteredCommand, Journal, RunState, SimClock, SimStep, SimSystems,
    Vehicle,
};
use bevy_app::{App, Plugin};
use bevy_ecs::prelude::*;

/// Creates the [`SimStep`] schedule with its chained [`SimSystems`], the [`SimClock`], the
/// [`Journal`] and the [`RunState`]; advances the clock after the log.
pub struct SimCorePlugin {
    /// Control period \[s\].
    pub dt_s: f64,
}

impl Plugin for SimCorePlugin {
    fn build(&self, app: &mut App) {
        app.init_schedule(SimStep)
            .insert_resource(SimClock::new(self.dt_s))
            .init_resource::<Journal>()
            .init_resource::<RunState>()
            .configure_sets(
                SimStep,
                (
                    SimSystems::Sense,
                    SimSystems::Plan,
                    SimSystems::Reference,
                    SimSystems::Control,
                    SimSystems::Filter,
                    SimSystems::Actuate,
                    SimSystems::Monitor,
                    SimSystems::Log,
                )
                    .chain(),
            )
            .add_systems(SimStep, pass_through_commands.in_set(SimSystems::Filter))
            .add_systems(SimStep, advance_clock.after(SimSystems::Log));
    }
}

/// The applied command of every drone without a safety filter: its u_des, clamped to the motor
/// bounds (what the plant applies, so that the log records it).
pub fn pass_through_commands(
    mut drones: Query<(&Vehicle, &DesiredControl, &mut AppliedControl), Without<FilteredCommand>>,
) {
    for (vehicle, desired, mut applied) in &mut drones {
        applied.0 = vehicle.0.clamp_input(&desired.0);
    }
}

/// Moves the clock to the next step.
pub fn advance_clock(mut clock: ResMut<SimClock>) {
    clock.step += 1;
}
