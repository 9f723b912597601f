//! Discrete LQR by Riccati iteration (no SDP, no external solver).
//!
//! Solves the discrete algebraic Riccati equation
//! `P = Q + A'PA - A'PB (R + B'PB)^-1 B'PA` by fixed-point iteration from `P = Q` and returns
//! `K = (R + B'PB)^-1 B'PA`, so that `u = u_hover - K (x - x_ref)` is the optimal law for
//! `sum x'Qx + u'Ru` on the linear model `x+ = A x + B u`.

use nalgebra::{SMatrix, SVector};
use safeflight_vehicle::{N_INPUTS, N_STATES};

/// State feedback gain (4 x 12), inputs in newtons.
pub type Gain = SMatrix<f64, N_INPUTS, N_STATES>;
type StateMatrix = SMatrix<f64, N_STATES, N_STATES>;
type InputMatrix = SMatrix<f64, N_STATES, N_INPUTS>;

/// The Riccati iteration failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LqrError {
    /// No convergence within the iteration budget.
    #[error("Riccati iteration did not converge in {iterations} iterations (last relative change {change})")]
    NotConverged {
        /// Iterations run.
        iterations: usize,
        /// Last relative change of P.
        change: f64,
    },
    /// `R + B'PB` became singular or a value became non-finite.
    #[error("Riccati iteration broke down (singular R + B'PB or non-finite P)")]
    Breakdown,
}

/// Discrete LQR gain for `x+ = A x + B u` with weights `Q = diag(q)`, `R = r I`.
pub fn discrete_lqr_gain(
    a: &StateMatrix,
    b: &InputMatrix,
    q: &[f64; N_STATES],
    r: f64,
) -> Result<Gain, LqrError> {
    let qm = StateMatrix::from_diagonal(&SVector::from(*q));
    let rm = SMatrix::<f64, N_INPUTS, N_INPUTS>::identity() * r;
    let mut p = qm;
    let max_iter = 200_000;
    let mut change = f64::INFINITY;
    for it in 0..max_iter {
        let bt_p = b.transpose() * p;
        let s = rm + bt_p * b;
        let s_inv = s.try_inverse().ok_or(LqrError::Breakdown)?;
        let k = s_inv * (bt_p * a);
        let next = qm + a.transpose() * p * (a - b * k);
        let next = (next + next.transpose()) * 0.5;
        if !next.iter().all(|v| v.is_finite()) {
            return Err(LqrError::Breakdown);
        }
        change = (next - p).norm() / next.norm().max(1e-300);
        p = next;
        if change < 1e-13 {
            let bt_p = b.transpose() * p;
            let s_inv = (rm + bt_p * b).try_inverse().ok_or(LqrError::Breakdown)?;
            let _ = it;
            return Ok(s_inv * (bt_p * a));
        }
    }
    Err(LqrError::NotConverged { iterations: max_iter, change })
}

/// Spectral radius of `A - B K` (largest eigenvalue modulus).
pub fn closed_loop_spectral_radius(a: &StateMatrix, b: &InputMatrix, k: &Gain) -> f64 {
    let acl = a - b * k;
    acl.complex_eigenvalues().iter().map(|e| e.norm()).fold(0.0, f64::max)
}

#[cfg(test)]
mod test {
    use super::*;
    use safeflight_vehicle::{QuadrotorModel, VehicleParams};

    #[test]
    fn gain_stabilises_hover_and_satisfies_riccati_optimality() {
        let model = QuadrotorModel::new(VehicleParams::crazyflie2());
        let (a, b) = model.hover_discrete_jacobians(0.02);
        let q = [5.0, 5.0, 5.0, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1];
        let k = discrete_lqr_gain(&a, &b, &q, 0.1).unwrap();
        let rho = closed_loop_spectral_radius(&a, &b, &k);
        assert!(rho < 1.0, "spectral radius {rho}");
        // Perturbing the optimal gain must not lower the infinite-horizon cost from a state.
        let cost = |k: &Gain| {
            let mut x = SVector::<f64, 12>::from_fn(|i, _| if i < 3 { 0.1 } else { 0.0 });
            let mut c = 0.0;
            for _ in 0..5000 {
                let u = -k * x;
                c += (0..12).map(|i| q[i] * x[i] * x[i]).sum::<f64>() + 0.1 * u.norm_squared();
                x = a * x + b * u;
            }
            c
        };
        let c0 = cost(&k);
        for (i, j) in [(0, 0), (1, 7), (3, 11)] {
            let mut kp = k;
            kp[(i, j)] *= 1.01;
            assert!(cost(&kp) >= c0 * (1.0 - 1e-9), "perturbation ({i},{j}) lowered the cost");
        }
    }
}
