//! The filter's prediction of the attitude the rapier plant reports: one control step of the
//! real plant against the RK4 model, with and without the plant's integration lead
//! (`safeflight_filter::IntegratorLead`), from random states near the paper's bounds and random
//! motor commands, half of them at an end of the motor box (the plans a filter makes on a
//! bound switch motors between their limits); the plant's body rates against the model's; and
//! the filter in the loop on a coarse plant.

mod common;

use safeflight::plant_gap::{StepGap, one_step_gaps};

/// The largest error of one 20 ms step over 400 draws: angles of the model alone and of the
/// model with the lead \[rad\], body rates \[rad/s\].
fn worst_errors(substeps: u32) -> (f64, f64, f64) {
    let gaps = one_step_gaps(substeps, 400, 4.0, 987654321);
    let worst = |f: fn(&StepGap) -> f64| gaps.iter().map(f).fold(0.0, f64::max);
    (worst(|g| g.angle_rad), worst(|g| g.angle_with_lead_rad), worst(|g| g.rate_radps))
}

#[test]
fn the_lead_predicts_the_plants_attitude_within_a_tenth_of_the_gap() {
    // Measured 2026-12-18: 2.4e-3 rad without the lead, 8.5e-5 rad with it.
    let (raw, led, _) = worst_errors(10);
    assert!(raw > 1.5e-3, "the model alone should miss by more than the 1e-3 rad margin: {raw:e}");
    assert!(led < 2e-4, "with the lead: {led:e} rad (model alone {raw:e})");
}

#[test]
fn the_plants_body_rates_follow_the_model() {
    // The body-fixed torque is applied at each substep's mid-point attitude: 8e-3 rad/s at most
    // (measured; 1.4e-2 with the attitude at the substep's start).
    let (_, _, rate) = worst_errors(10);
    assert!(rate < 1e-2, "body-rate error of one step: {rate:e} rad/s");
}

#[test]
fn the_lead_follows_the_plants_substeps() {
    // Five times finer substeps, a fifth of the lead (measured 4.8e-4 and 2.9e-5 rad): the step
    // must come from the settings.
    let (raw, led, _) = worst_errors(50);
    assert!(raw > 3e-4 && raw < 8e-4, "model alone: {raw:e}");
    assert!(led < 6e-5, "with the lead: {led:e}");
}

/// The filter in the loop on a coarse plant: one physics substep per control step (a 5 ms
/// integration step, ten times the default's lead). Without the lead the filtered run left a
/// bound on 13 steps by up to 4.8e-3 rad (measured 2026-12-18); with it, on none.
#[test]
fn the_filter_holds_the_bounds_on_a_coarse_plant() {
    let text = include_str!("../scenarios/step_tracking.ron").replacen(
        "filter: (",
        "physics_substeps: 1,\n    filter: (",
        1,
    );
    let summary = common::run(common::from_text(&text), &safeflight::RunOptions::default());
    let d = &summary.drones[0];
    assert_eq!(d.violation_steps, 0, "{}", summary.to_text());
    let f = d.filter.as_ref().expect("filter ran");
    assert_eq!(f.uncertified_steps, 0);
    assert!(f.interventions > 100, "the steps need the filter");
}
