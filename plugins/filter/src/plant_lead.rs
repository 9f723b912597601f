//! The plant's integrator lead: what the certificate reserves of each angle bound for a plant
//! that integrates the attitude with a first-order method.
//!
//! A plant that steps the rigid body with semi-implicit Euler at step `h` (rapier: the control
//! step over its substeps and its solver's internal substeps) advances the attitude with the
//! body rates at the *end* of each of its steps. Over a control step in which the Euler-angle
//! rates change by `d` (at a constant acceleration), its angles therefore lead the exact motion
//! (the filter's RK4 model) by `h d / 2`. The lead is systematic, in the direction of the
//! change, and the ancillary feedback removes it only slowly, so along a plan it adds up:
//!
//! ```text
//! lead(0) = 0,   lead(i) = lead(i-1) + (h / 2) |yaw'(x(i)) - yaw'(x(i-1))|
//! ```
//!
//! with `yaw' = (sin(roll) q + cos(roll) r) / cos(pitch)` the yaw rate of the plan's state. A
//! plan is kept only if its yaw stays that far inside the bound (the tube's, the margin given
//! back): `|yaw(i)| <= bound - tube(i) - lead(i)`. A constant margin cannot hold this: measured
//! on `grid_16` seed 19, one-step errors of 2.7e-4 rad per rad/s of yaw-rate change (`h` =
//! 0.5 ms) added up to 1.3e-3 rad over five steps of hard yaw braking, past the 1e-3 rad margin.
//!
//! Only yaw: roll and pitch lead the same way, but the ancillary feedback takes the lead out
//! within a step or two (thrust differences act on them; yaw has only the rotors' drag torque),
//! and no run has left a roll or pitch bound with the 1e-3 rad margin. Counting them too
//! rejected so many plans that `swap_8` seeds 1-5 fell back 6438 times instead of 364 (2 of 40
//! goals missed); yaw alone, 341 times, all goals.

use safeflight_vehicle::{State, StateIndex};

/// The yaw rate `yaw'` of `x` \[rad/s\] (ZYX Euler angles, from the body rates).
fn yaw_rate(x: &State) -> f64 {
    let (sf, cf) = x[StateIndex::ROLL].sin_cos();
    let ct = x[StateIndex::PITCH].cos();
    let (q, r) = (x[StateIndex::RATES + 1], x[StateIndex::RATES + 2]);
    (sf * q + cf * r) / ct
}

/// Whether the yaw of `states` (the plan `x(0..=N)`) keeps the plant's lead inside its bound:
/// `lo[i] - margin + lead(i) <= yaw(i) <= hi[i] + margin - lead(i)` for `i >= 1`, where
/// `lo`/`hi` are the QP's state bounds (tightened by the tube and `margins`) and `half_step_s`
/// is `h / 2` \[s\] (0: no lead, always true for a plan that passed the widened check).
pub(crate) fn keeps_plant_lead(
    states: &[State],
    lo: &[State],
    hi: &[State],
    margins: &State,
    half_step_s: f64,
) -> bool {
    if half_step_s <= 0.0 || states.is_empty() {
        return true;
    }
    let c = StateIndex::YAW;
    let mut lead = 0.0;
    let mut last = yaw_rate(&states[0]);
    for (i, x) in states.iter().enumerate().skip(1) {
        let rate = yaw_rate(x);
        lead += half_step_s * (rate - last).abs();
        let w = margins[c] - lead;
        if x[c] > hi[i][c] + w || x[c] < lo[i][c] - w {
            return false;
        }
        last = rate;
    }
    true
}

#[cfg(test)]
mod test {
    use super::*;

    fn yawing(rates: &[f64]) -> Vec<State> {
        let mut yaw = 0.0;
        rates
            .iter()
            .map(|&r| {
                let mut x = State::zeros();
                yaw += r * 0.02;
                x[StateIndex::YAW] = yaw;
                x[StateIndex::RATES + 2] = r;
                x
            })
            .collect()
    }

    #[test]
    fn the_lead_adds_up_the_rate_changes() {
        let states = yawing(&[0.0, 1.0, 1.0, 0.0]);
        let (lo, hi) = (vec![State::repeat(-1.0); 4], vec![State::repeat(1.0); 4]);
        let margins = State::zeros();
        assert!(keeps_plant_lead(&states, &lo, &hi, &margins, 0.0));
        assert!(keeps_plant_lead(&states, &lo, &hi, &margins, 2.5e-4));
        // The yaw of the last step is 0.04 rad; its lead 2 x 2.5e-4 x 1 rad/s = 5e-4 rad.
        let mut tight = hi.clone();
        tight[3][StateIndex::YAW] = 0.04 + 4.9e-4;
        assert!(!keeps_plant_lead(&states, &lo, &tight, &margins, 2.5e-4));
        tight[3][StateIndex::YAW] = 0.04 + 5.1e-4;
        assert!(keeps_plant_lead(&states, &lo, &tight, &margins, 2.5e-4));
        // The margin given back covers part of it.
        let mut m = State::zeros();
        m[StateIndex::YAW] = 2e-4;
        tight[3][StateIndex::YAW] = 0.04 + 3.1e-4;
        assert!(keeps_plant_lead(&states, &lo, &tight, &m, 2.5e-4));
    }
}
