//! The LQR gain of diagonal weights on the 12-state model.

use crate::dare::{DARE_TOLERANCE, DareError, solve_dare};
use nalgebra::{SMatrix, SVector};
use safeflight_vehicle::{N_INPUTS, N_STATES};

/// State feedback gain (4 x 12), inputs in newtons.
pub type Gain = SMatrix<f64, N_INPUTS, N_STATES>;
type StateMatrix = SMatrix<f64, N_STATES, N_STATES>;
type InputMatrix = SMatrix<f64, N_STATES, N_INPUTS>;

/// The discrete LQR gain for `x+ = A x + B u` with weights `Q = diag(q)`, `R = r I`, so that
/// `u = u_hover - K (x - x_ref)` minimises `sum x'Qx + u'Ru` on the linear model.
pub fn discrete_lqr_gain(
    a: &StateMatrix,
    b: &InputMatrix,
    q: &[f64; N_STATES],
    r: f64,
) -> Result<Gain, DareError> {
    let qm = StateMatrix::from_diagonal(&SVector::from(*q));
    let rm = SMatrix::<f64, N_INPUTS, N_INPUTS>::identity() * r;
    let p = solve_dare(a, b, &qm, &rm, DARE_TOLERANCE)?.p;
    let bt_p = b.transpose() * p;
    Ok((rm + bt_p * b).try_inverse().ok_or(DareError::Singular)? * (bt_p * a))
}

/// Spectral radius of `A - B K` (the largest eigenvalue modulus; below one: stable).
pub fn closed_loop_spectral_radius(a: &StateMatrix, b: &InputMatrix, k: &Gain) -> f64 {
    (a - b * k).complex_eigenvalues().iter().map(|e| e.norm()).fold(0.0, f64::max)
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
