//! How far one control step of the rapier plant departs from the filter's prediction (one RK4
//! step of the control period with the input held), with and without the plant's integration
//! lead ([`IntegratorLead`]), on random states near the paper's bounds and random motor
//! commands: uniform in the motor box, or (half of them) at one of its ends, as the plans a
//! filter makes on a bound switch motors between their limits. `examples/plant_model_gap.rs`
//! prints the distribution, `tests/plant_lead.rs` asserts its worst case.

use nalgebra::Vector3;
use safeflight_filter::IntegratorLead;
use safeflight_physics::{Plant, PlantSettings};
use safeflight_vehicle::{Input, QuadrotorModel, State, VehicleParams};
use std::sync::Arc;

/// The control period of the draws \[s\].
const DT_S: f64 = 0.02;

/// One draw's largest errors after one control step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepGap {
    /// Largest angle error of the RK4 model alone \[rad\].
    pub angle_rad: f64,
    /// Largest angle error of the RK4 model with the plant's integration lead \[rad\].
    pub angle_with_lead_rad: f64,
    /// Largest body-rate error [rad/s].
    pub rate_radps: f64,
}

/// `draws` one-step gaps of a Crazyflie 2.0 on a plant of `substeps` physics steps per control
/// step, from a fixed stream of numbers (`seed`), with the body rates uniform in
/// `±rate_span / 2` [rad/s].
pub fn one_step_gaps(substeps: u32, draws: usize, rate_span: f64, seed: u64) -> Vec<StepGap> {
    let model = Arc::new(QuadrotorModel::new(VehicleParams::crazyflie2()));
    let (lo, hi) = (model.params.motor_thrust_min_n, model.params.motor_thrust_max_n);
    let settings = PlantSettings { substeps, ..Default::default() };
    let h = settings.attitude_integration_step_s(DT_S);
    // A linear congruential stream: the same numbers on every run.
    let mut state = seed;
    let mut uniform = move || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..draws)
        .map(|_| {
            let mut x = State::zeros();
            x[2] = 1.0;
            for c in 3..6 {
                x[c] = uniform() - 0.5;
            }
            x[6] = (uniform() - 0.5) * 0.4;
            x[7] = (uniform() - 0.5) * 0.1;
            x[8] = (uniform() - 0.5) * 0.4;
            for c in 9..12 {
                x[c] = (uniform() - 0.5) * rate_span;
            }
            let u = Input::from_fn(|_, _| match uniform() {
                r if r < 0.5 => lo + (hi - lo) * uniform(),
                r if r < 0.75 => lo,
                _ => hi,
            });
            let mut plant = Plant::new(settings.clone());
            plant.add_room(Vector3::new(-3.0, -3.0, -0.1), Vector3::new(3.0, 3.0, 3.0));
            let id = plant.add_drone("cf1", model.clone(), &x, None);
            plant.set_command(id, &u);
            plant.step(DT_S);
            let plant_x = plant.state(id);
            let model_x = model.rk4_step(&x, &u, DT_S);
            let led = IntegratorLead::new(h, &x).plant_state(&model_x);
            let worst = |other: &State, r: std::ops::Range<usize>| {
                r.map(|c| (plant_x[c] - other[c]).abs()).fold(0.0, f64::max)
            };
            StepGap {
                angle_rad: worst(&model_x, 6..9),
                angle_with_lead_rad: worst(&led, 6..9),
                rate_radps: worst(&model_x, 9..12),
            }
        })
        .collect()
}
