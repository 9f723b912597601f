//! The LQR tracking law and its design on the hover linearisation.

use crate::dare::{DARE_TOLERANCE, DareError, diagonal, solve_dare};
use nalgebra::{SMatrix, SVector};
use safeflight_vehicle::{Input, N_INPUTS, N_STATES, QuadrotorModel, State, wrap_angle};
use serde::{Deserialize, Serialize};

/// Diagonal LQR weights, per state block (x, y, z order within each block).
///
/// Defaults are the published ones (MODEL.md: position 5, velocity 0.1, angles 0.1, rates 0.1,
/// inputs 0.1 per N^2) except the vertical velocity, weighted 1.0 instead of 0.1. Why: the
/// vertical loop saturates asymmetrically. Braking a climb can use at most
/// `g - 4 f_min / m = 5.6 m/s^2` (motors at their minimum thrust), while the published weights
/// give a switching slope `K_z / K_vz = 6.5 1/s`, which from a 1 m step asks for more braking
/// than exists: 51 % overshoot on the plant. With `q_vz = 1.0` the slope is 2.2 1/s, the step
/// overshoots by under 10 %, and the horizontal loops (the ones the angle bounds constrain) are
/// unchanged. `tests/control.rs` checks all three axes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LqrWeights {
    /// Weight of the position error [1/m^2].
    pub position: [f64; 3],
    /// Weight of the velocity error [s^2/m^2].
    pub velocity: [f64; 3],
    /// Weight of roll, pitch and yaw errors [1/rad^2].
    pub angles: [f64; 3],
    /// Weight of the body-rate errors [s^2/rad^2].
    pub rates: [f64; 3],
    /// Weight of each motor's thrust deviation from hover [1/N^2].
    pub motor: f64,
}

impl Default for LqrWeights {
    fn default() -> Self {
        Self { position: [5.0; 3], velocity: [0.1, 0.1, 1.0], angles: [0.1; 3], rates: [0.1; 3], motor: 0.1 }
    }
}

impl LqrWeights {
    /// Checks that every weight is finite, state weights >= 0 and the input weight > 0.
    /// Returns the offending field's name.
    pub fn validate(&self) -> Result<(), &'static str> {
        let blocks = [
            ("position", self.position),
            ("velocity", self.velocity),
            ("angles", self.angles),
            ("rates", self.rates),
        ];
        for (name, block) in blocks {
            if block.iter().any(|w| !(w.is_finite() && *w >= 0.0)) {
                return Err(name);
            }
        }
        if !(self.motor.is_finite() && self.motor > 0.0) {
            return Err("motor");
        }
        Ok(())
    }

    fn q_diagonal(&self) -> SVector<f64, N_STATES> {
        let mut d = SVector::zeros();
        for i in 0..3 {
            d[i] = self.position[i];
            d[3 + i] = self.velocity[i];
            d[6 + i] = self.angles[i];
            d[9 + i] = self.rates[i];
        }
        d
    }
}

/// A designed LQR: `u = u_hover - K (x - x_ref)`.
#[derive(Clone, Debug)]
pub struct Lqr {
    /// The gain `K` (4 x 12), inputs in N.
    pub k: SMatrix<f64, N_INPUTS, N_STATES>,
    /// Hover thrusts \[N\].
    pub u_hover: Input,
    /// Riccati solution (cost-to-go), useful for terminal costs.
    pub p: SMatrix<f64, N_STATES, N_STATES>,
    /// Relative residual of the DARE solution.
    pub dare_residual: f64,
    /// Largest modulus of the closed-loop eigenvalues of `A - B K` (< 1: stable).
    pub spectral_radius: f64,
}

impl Lqr {
    /// Designs the LQR on the hover linearisation discretised with one RK4 step of `dt_s` \[s\].
    pub fn design(model: &QuadrotorModel, weights: &LqrWeights, dt_s: f64) -> Result<Self, DareError> {
        let (a, b) = model.hover_discrete_jacobians(dt_s);
        let q = diagonal(weights.q_diagonal());
        let r = SMatrix::<f64, N_INPUTS, N_INPUTS>::identity() * weights.motor;
        let sol = solve_dare(&a, &b, &q, &r, DARE_TOLERANCE)?;
        let p = sol.p;
        let bt_p = b.transpose() * p;
        let k = (r + bt_p * b).try_inverse().ok_or(DareError::Singular)? * bt_p * a;
        let spectral_radius = (a - b * k).complex_eigenvalues().iter().map(|l| l.norm()).fold(0.0, f64::max);
        Ok(Self { k, u_hover: model.hover_input(), p, dare_residual: sol.residual, spectral_radius })
    }

    /// The tracking error `x - x_ref` with the yaw error wrapped to `(-pi, pi]`.
    pub fn error(x: &State, x_ref: &State) -> State {
        let mut e = x - x_ref;
        e[8] = wrap_angle(e[8]);
        e
    }

    /// The command `u_hover - K (x - x_ref)` \[N\] (not clamped: the plant clamps).
    pub fn control(&self, x: &State, x_ref: &State) -> Input {
        self.u_hover - self.k * Self::error(x, x_ref)
    }
}

#[cfg(test)]
mod test {
    use super::*;
    use safeflight_vehicle::VehicleParams;

    fn design() -> (QuadrotorModel, Lqr) {
        let m = QuadrotorModel::new(VehicleParams::crazyflie2());
        let lqr = Lqr::design(&m, &LqrWeights::default(), 0.02).unwrap();
        (m, lqr)
    }

    #[test]
    fn dare_residual_and_closed_loop_stability() {
        let (m, lqr) = design();
        assert!(lqr.dare_residual < 1e-9, "residual {}", lqr.dare_residual);
        assert!(lqr.spectral_radius < 1.0, "spectral radius {}", lqr.spectral_radius);
        // Recompute the residual independently.
        let (a, b) = m.hover_discrete_jacobians(0.02);
        let q = diagonal(LqrWeights::default().q_diagonal());
        let r = SMatrix::<f64, 4, 4>::identity() * 0.1;
        let p = lqr.p;
        let rhs = a.transpose() * p * a - a.transpose() * p * b * lqr.k + q;
        assert!((rhs - p).norm() / p.norm() < 1e-9);
        let _ = r;
    }

    #[test]
    fn the_lqr_is_designed_and_stabilises_across_the_scenarios_control_rates() {
        // 1-10000 Hz (a scenario's `control_rate_hz`): at the slow end P is so ill-conditioned
        // that the doubling iteration settles at a rounding floor above 1e-10.
        let m = QuadrotorModel::new(VehicleParams::crazyflie2());
        for rate in [1.0, 2.0, 3.0, 5.0, 50.0, 1000.0, 10_000.0] {
            let lqr = Lqr::design(&m, &LqrWeights::default(), 1.0 / rate).unwrap();
            assert!(lqr.dare_residual <= 1e-7, "{rate} Hz: residual {}", lqr.dare_residual);
            assert!(lqr.spectral_radius < 1.0, "{rate} Hz: spectral radius {}", lqr.spectral_radius);
        }
    }

    #[test]
    fn yaw_error_is_wrapped() {
        let (_, lqr) = design();
        let mut x = State::zeros();
        x[8] = 3.1;
        let mut x_ref = State::zeros();
        x_ref[8] = -3.1;
        let e = Lqr::error(&x, &x_ref);
        assert!((e[8] - (6.2 - 2.0 * std::f64::consts::PI)).abs() < 1e-12);
        let u = lqr.control(&x, &x_ref);
        let mut x2 = State::zeros();
        x2[8] = e[8];
        assert!((u - lqr.control(&x2, &State::zeros())).norm() < 1e-12);
    }

    #[test]
    fn weights_validation_names_the_block() {
        let w = LqrWeights { velocity: [0.1, -1.0, 0.1], ..Default::default() };
        assert_eq!(w.validate(), Err("velocity"));
        let w = LqrWeights { motor: 0.0, ..Default::default() };
        assert_eq!(w.validate(), Err("motor"));
    }
}
