//! The filter plugin: one system in [`SimSystems::Filter`].

use crate::systems::filter_controls;
use bevy_app::{App, Plugin};
use safeflight_core::{SimStep, SimSystems};

/// Adds [`filter_controls`] to [`SimStep`] in [`SimSystems::Filter`]. Which drones are filtered
/// is decided by who carries a [`crate::SafetyFilter`] (plus [`crate::FilterStats`]).
pub struct SafetyFilterPlugin;

impl Plugin for SafetyFilterPlugin {
    fn build(&self, app: &mut App) {
        use bevy_ecs::schedule::IntoScheduleConfigs;
        app.init_resource::<crate::ForecastMisses>();
        app.add_systems(SimStep, filter_controls.in_set(SimSystems::Filter));
    }
}

#[cfg(test)]
mod test {
    use super::*;
    use crate::{FilterStats, SafetyFilter};
    use nalgebra::Vector3;
    use safeflight_core::{AppliedControl, DesiredControl, Drone, MeasuredState, Reference, SimCorePlugin};
    use safeflight_filter::{FilterSettings, PredictiveFilter};
    use safeflight_vehicle::{QuadrotorModel, State, VehicleParams};
    use std::sync::Arc;

    #[test]
    fn plugin_runs_the_filter_in_the_step_schedule() {
        let model = Arc::new(QuadrotorModel::new(VehicleParams::crazyflie2()));
        let mut app = App::new();
        app.add_plugins((SimCorePlugin { dt_s: 0.02 }, SafetyFilterPlugin));
        let mut x = State::zeros();
        x[2] = 1.0;
        let e = app
            .world_mut()
            .spawn((
                Drone { name: "a".into(), index: 0 },
                MeasuredState(x),
                DesiredControl(model.hover_input()),
                Reference::hover(Vector3::new(0.0, 0.0, 1.0), 0.0),
                AppliedControl::default(),
                SafetyFilter::new(PredictiveFilter::new(model.clone(), FilterSettings::default()).unwrap()),
                FilterStats::new(50.0),
            ))
            .id();
        app.finish();
        app.cleanup();
        for _ in 0..3 {
            app.world_mut().run_schedule(SimStep);
        }
        let w = app.world();
        assert_eq!(w.get::<FilterStats>(e).unwrap().steps, 3);
        assert_eq!(w.get::<AppliedControl>(e).unwrap().0, model.hover_input());
    }
}
