//! How far the rapier plant's one control step departs from the filter's prediction model
//! (one RK4 step of 0.02 s with the input held), on random states near the paper's bounds and
//! random motor commands (uniform in the motor box, or at one of its ends).
//!
//! `cargo run --release --example plant_model_gap [RATE_SPAN_RADPS]` prints the median, p99 and
//! max of the largest angle and body-rate error over 2000 draws (body rates uniform in
//! `±RATE_SPAN/2`, default 4), and the angle error left once the plant's integration lead is
//! added to the model's prediction (`safeflight_filter::IntegratorLead`, what the filter
//! checks). Compare with the scenarios' `angle_margin_rad` (1e-3 rad): the plant integrates the
//! attitude with each 0.5 ms substep's final body rates, so it leads the model by half a
//! substep times the step's change of rate, up to 2.4e-3 rad at full differential thrust; with
//! the lead the gap is at most 1e-4 rad (2026-12-18).

use nalgebra::Vector3;
use safeflight_filter::IntegratorLead;
use safeflight_physics::{Plant, PlantSettings};
use safeflight_vehicle::{Input, QuadrotorModel, State, VehicleParams};
use std::sync::Arc;

fn main() {
    let rate_span: f64 = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(4.0);
    let model = Arc::new(QuadrotorModel::new(VehicleParams::crazyflie2()));
    let (lo, hi) = (model.params.motor_thrust_min_n, model.params.motor_thrust_max_n);
    // A fixed linear congruential stream: the same numbers on every run.
    let mut seed: u64 = 12345;
    let mut uniform = move || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut angle_err = Vec::new();
    let mut led_err = Vec::new();
    let h = PlantSettings::default().attitude_integration_step_s(0.02);
    let mut rate_err = Vec::new();
    for _ in 0..2000 {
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
        let mut plant = Plant::new(PlantSettings::default());
        plant.add_room(Vector3::new(-3.0, -3.0, -0.1), Vector3::new(3.0, 3.0, 3.0));
        let id = plant.add_drone("cf1", model.clone(), &x, None);
        plant.set_command(id, &u);
        plant.step(0.02);
        let (xp, xm) = (plant.state(id), model.rk4_step(&x, &u, 0.02));
        let worst = |r: std::ops::Range<usize>| r.map(|c| (xp[c] - xm[c]).abs()).fold(0.0, f64::max);
        angle_err.push(worst(6..9));
        let predicted = IntegratorLead::new(h, &x).plant_state(&xm);
        led_err.push((6..9).map(|c| (xp[c] - predicted[c]).abs()).fold(0.0, f64::max));
        rate_err.push(worst(9..12));
    }
    let rows = [
        ("angle", "rad", "the RK4 model", angle_err),
        ("angle", "rad", "the model with the plant's integration lead", led_err),
        ("body rate", "rad/s", "the RK4 model", rate_err),
    ];
    for (name, unit, against, mut e) in rows {
        e.sort_by(f64::total_cmp);
        let n = e.len();
        println!(
            "{name} error of one 20 ms step, plant against {against}: median {:.2e}, p99 {:.2e}, max {:.2e} {unit}",
            e[n / 2],
            e[n * 99 / 100],
            e[n - 1]
        );
    }
}
