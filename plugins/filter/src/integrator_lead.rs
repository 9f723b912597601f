//! The attitude that a plant integrating with semi-implicit Euler will report, predicted from
//! the filter's exact (RK4) model.
//!
//! A plant that moves the attitude over each of its integration steps `h` with the body rates
//! at the end of that step (rapier: every solver substep) turns by `h ω(t + h)` where the exact
//! flow turns by `h (ω(t) + ω(t + h)) / 2` (for a rate that changes linearly over the step, as
//! it does with the motor command held). It leads the exact attitude by `h/2 (ω(t + h) - ω(t))`
//! per step, a sum that telescopes: measured from a state `x(0)` that the plant itself
//! reported, the lead at `x(t)` is `h/2 (ω_w(t) - ω_w(0))` with the rates in the world frame,
//! a small rotation on the left of `R(t)`. In Euler angles that is
//! `h/2 W(x(t)) (ω(t) - R(t)ᵀ R(0) ω(0))` (`W`: body rates to Euler-angle rates). It does not
//! grow along a plan, but it is as large as `h/2` times the change of rate: up to 2.4e-3 rad
//! in one 20 ms step at full differential thrust for rapier's 0.5 ms steps, more than the
//! filter's angle margin. With it the one-step gap falls to at most 1e-4 rad (the rest is the
//! plant's body-rate error, its first-order integration of the gyroscopic coupling; measured by
//! `tests/plant_lead.rs`).

use nalgebra::{Rotation3, Vector3};
use safeflight_vehicle::{State, StateIndex};

/// The lead of a plant's attitude over the exact model's, from one measured state on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IntegratorLead {
    /// Half the plant's integration step \[s\].
    half_step_s: f64,
    /// The measured state's body rates in the world frame, `R(0) ω(0)` \[rad/s\].
    initial_rate_world: Vector3<f64>,
}

impl IntegratorLead {
    /// The lead of a plant integrating with steps of `step_s` \[s\], measured from `x0`.
    pub fn new(step_s: f64, x0: &State) -> Self {
        Self { half_step_s: 0.5 * step_s, initial_rate_world: rotation(x0) * body_rates(x0) }
    }

    /// How far the plant's roll, pitch and yaw lead the model's at the model state `x` \[rad\].
    pub fn angles(&self, x: &State) -> Vector3<f64> {
        let (sf, cf) = x[StateIndex::ROLL].sin_cos();
        let (st, ct) = x[StateIndex::PITCH].sin_cos();
        let (sp, cp) = x[StateIndex::YAW].sin_cos();
        // R(x)ᵀ w0 with R = Rz(yaw) Ry(pitch) Rx(roll), one factor at a time.
        let w = self.initial_rate_world;
        let (a, b) = (cp * w.x + sp * w.y, -sp * w.x + cp * w.y);
        let (c, z) = (ct * a - st * w.z, st * a + ct * w.z);
        let body = Vector3::new(c, cf * b + sf * z, -sf * b + cf * z);
        let (p, q, r) = (
            x[StateIndex::RATES] - body.x,
            x[StateIndex::RATES + 1] - body.y,
            x[StateIndex::RATES + 2] - body.z,
        );
        let tt = st / ct;
        let k = self.half_step_s;
        Vector3::new(k * (p + sf * tt * q + cf * tt * r), k * (cf * q - sf * r), k * (sf * q + cf * r) / ct)
    }

    /// An upper bound on every component of [`Self::angles`] at `x`, without trigonometry: a
    /// check whose angles are farther than this from their bounds needs no lead.
    pub fn reach(&self, x: &State) -> f64 {
        let pitch = x[StateIndex::PITCH];
        // cos θ >= 1 - θ²/2; each row of W has a 1-norm of at most 1 + √2 / |cos θ|.
        let cos_lower = (1.0 - 0.5 * pitch * pitch).max(1e-3);
        let rate = (0..3).map(|a| x[StateIndex::RATES + a].abs()).fold(0.0, f64::max);
        let w = &self.initial_rate_world;
        let initial = (w.x * w.x + w.y * w.y + w.z * w.z).sqrt();
        self.half_step_s * (1.0 + std::f64::consts::SQRT_2 / cos_lower) * (rate + initial)
    }

    /// The state the plant will report where the model predicts `x`: `x` with the lead added
    /// to its angles.
    pub fn plant_state(&self, x: &State) -> State {
        let lead = self.angles(x);
        let mut out = *x;
        for a in 0..3 {
            out[StateIndex::ROLL + a] += lead[a];
        }
        out
    }
}

fn body_rates(x: &State) -> Vector3<f64> {
    Vector3::new(x[StateIndex::RATES], x[StateIndex::RATES + 1], x[StateIndex::RATES + 2])
}

/// Body to world, `Rz(yaw) Ry(pitch) Rx(roll)`.
fn rotation(x: &State) -> Rotation3<f64> {
    Rotation3::from_euler_angles(x[StateIndex::ROLL], x[StateIndex::PITCH], x[StateIndex::YAW])
}

#[cfg(test)]
mod tests {
    use super::*;
    use safeflight_vehicle::{QuadrotorModel, VehicleParams};

    fn state(angles: [f64; 3], rates: [f64; 3]) -> State {
        let mut x = State::zeros();
        for a in 0..3 {
            x[StateIndex::ROLL + a] = angles[a];
            x[StateIndex::RATES + a] = rates[a];
        }
        x
    }

    #[test]
    fn no_lead_at_the_measured_state_nor_without_a_step() {
        let x0 = state([0.1, -0.04, 0.15], [1.0, -2.0, 0.5]);
        assert!(IntegratorLead::new(5e-4, &x0).angles(&x0).norm() < 1e-18);
        let x = state([0.12, -0.03, 0.1], [-3.0, 1.0, 0.0]);
        assert_eq!(IntegratorLead::new(0.0, &x0).angles(&x), Vector3::zeros());
        assert_eq!(IntegratorLead::new(0.0, &x0).plant_state(&x), x);
    }

    #[test]
    fn level_lead_is_half_a_step_times_the_change_of_rate() {
        let x0 = state([0.0; 3], [0.5, 0.0, 0.0]);
        let x = state([0.0; 3], [2.5, -1.0, 0.25]);
        let lead = IntegratorLead::new(1e-3, &x0).angles(&x);
        assert!((lead - Vector3::new(1.0e-3, -0.5e-3, 0.125e-3)).norm() < 1e-15);
    }

    /// The factored rotation is `W (ω - R(x)ᵀ R(0) ω(0))` (written out with nalgebra's matrices),
    /// and `reach` bounds it.
    #[test]
    fn angles_are_the_matrix_form_and_reach_bounds_them() {
        let x0 = state([0.15, -0.04, 0.1], [1.5, -0.5, 2.0]);
        let lead = IntegratorLead::new(5e-4, &x0);
        for (angles, rates) in [
            ([0.1, 0.05, -0.3], [-2.0, 3.0, 0.5]),
            ([-0.19, -0.6, 1.0], [0.0, 0.0, 0.0]),
            ([0.0, 1.3, -2.5], [4.0, -1.0, 7.0]),
        ] {
            let x = state(angles, rates);
            let (sf, cf) = angles[0].sin_cos();
            let (st, ct) = angles[1].sin_cos();
            let w =
                nalgebra::Matrix3::new(1.0, sf * st / ct, cf * st / ct, 0.0, cf, -sf, 0.0, sf / ct, cf / ct);
            let expected =
                w * (body_rates(&x) - rotation(&x).transpose() * rotation(&x0) * body_rates(&x0)) * 2.5e-4;
            assert!((lead.angles(&x) - expected).amax() < 1e-15, "{:?} vs {expected:?}", lead.angles(&x));
            assert!(
                lead.angles(&x).amax() <= lead.reach(&x),
                "{} > {}",
                lead.angles(&x).amax(),
                lead.reach(&x)
            );
        }
    }

    /// The lead is that of semi-implicit Euler on the model's own equations: integrating them
    /// that way (rates first, then the attitude as a rotation with the new world-frame rates)
    /// lands `angles` away from RK4's answer.
    #[test]
    fn matches_semi_implicit_euler_on_the_model() {
        let model = QuadrotorModel::new(VehicleParams::crazyflie2());
        let x0 = state([0.15, -0.04, 0.1], [1.5, -0.5, 2.0]);
        let u = model.hover_input() + nalgebra::Vector4::new(0.06, -0.06, 0.06, -0.06) * 0.8;
        let (h, steps) = (5e-4, 40);
        let mut rate = body_rates(&x0);
        let mut rot = rotation(&x0);
        for _ in 0..steps {
            let mut x = State::zeros();
            let (roll, pitch, yaw) = rot.euler_angles();
            x.fixed_rows_mut::<3>(StateIndex::ROLL).copy_from(&Vector3::new(roll, pitch, yaw));
            x.fixed_rows_mut::<3>(StateIndex::RATES).copy_from(&rate);
            let d = model.derivative(&x, &u);
            rate += h * Vector3::new(d[9], d[10], d[11]);
            rot = Rotation3::new(h * (rot * rate)) * rot;
        }
        let exact = model.rk4_step(&x0, &u, h * steps as f64);
        let (roll, pitch, yaw) = rot.euler_angles();
        let euler = Vector3::new(roll, pitch, yaw);
        let model_angles = exact.fixed_rows::<3>(StateIndex::ROLL).into_owned();
        let lead = IntegratorLead::new(h, &x0).angles(&exact);
        let raw = (euler - model_angles).amax();
        let left = (euler - model_angles - lead).amax();
        assert!(raw > 1e-3, "the case must have a lead to predict: {raw:e}");
        assert!(left < 0.05 * raw, "lead {lead:?} leaves {left:e} of {raw:e}");
    }
}
