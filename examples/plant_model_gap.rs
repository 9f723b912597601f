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
//! the lead the gap is at most 1e-4 rad (2026-12-18). The draws are `safeflight::plant_gap`'s.

use safeflight::plant_gap::{StepGap, one_step_gaps};

/// A row of the report: the quantity, its unit, what the plant is compared with, the field.
type Row = (&'static str, &'static str, &'static str, fn(&StepGap) -> f64);

fn main() {
    let rate_span: f64 = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(4.0);
    let gaps = one_step_gaps(10, 2000, rate_span, 12345);
    let rows: [Row; 3] = [
        ("angle", "rad", "the RK4 model", |g| g.angle_rad),
        ("angle", "rad", "the model with the plant's integration lead", |g| g.angle_with_lead_rad),
        ("body rate", "rad/s", "the RK4 model", |g| g.rate_radps),
    ];
    for (name, unit, against, field) in rows {
        let mut e: Vec<f64> = gaps.iter().map(field).collect();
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
