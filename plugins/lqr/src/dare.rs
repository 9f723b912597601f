//! The discrete algebraic Riccati equation
//! `P = A' P A - A' P B (R + B' P B)^-1 B' P A + Q`.

use nalgebra::{SMatrix, SVector};

/// A solution of the DARE and how well it satisfies the equation.
#[derive(Clone, Debug)]
pub struct DareSolution<const N: usize> {
    /// The stabilising solution `P` (symmetric positive semi-definite).
    pub p: SMatrix<f64, N, N>,
    /// Doubling iterations used.
    pub iterations: usize,
    /// Relative residual `||DARE(P) - P||_F / ||P||_F`.
    pub residual: f64,
}

/// Why the DARE could not be solved.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DareError {
    /// A matrix that must be invertible was singular.
    #[error("singular matrix in the doubling iteration (is (A, B) stabilisable, R > 0?)")]
    Singular,
    /// The iteration did not reach the tolerance.
    #[error("no convergence after {iterations} iterations (residual {residual:e})")]
    NoConvergence {
        /// Iterations done.
        iterations: usize,
        /// Residual reached.
        residual: f64,
    },
}

/// Relative residual the workspace's DAREs are solved to.
pub(crate) const DARE_TOLERANCE: f64 = 1e-10;

/// The doubling iteration has converged to rounding when an iteration changes `H_k` by less
/// than this (relative, Frobenius).
const STAGNANT_CHANGE: f64 = 1e-15;

/// The largest relative residual accepted from an iteration converged to rounding.
const ROUNDING_RESIDUAL: f64 = 1e-7;

/// Right-hand side of the DARE at `p`.
fn riccati_map<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    q: &SMatrix<f64, N, N>,
    r: &SMatrix<f64, M, M>,
    p: &SMatrix<f64, N, N>,
) -> Option<SMatrix<f64, N, N>> {
    let bt_p = b.transpose() * p;
    let s = r + bt_p * b;
    let k = s.try_inverse()? * bt_p * a;
    Some(a.transpose() * p * a - a.transpose() * p * b * k + q)
}

/// Solves the DARE for `(A, B, Q, R)` by the structure-preserving doubling algorithm
/// (Chu, Fan, Lin 2005): `A_{k+1} = A_k (I + G_k H_k)^-1 A_k`,
/// `G_{k+1} = G_k + A_k (I + G_k H_k)^-1 G_k A_k'`, `H_{k+1} = H_k + A_k' H_k (I + G_k H_k)^-1 A_k`,
/// from `A_0 = A`, `G_0 = B R^-1 B'`, `H_0 = Q`; `H_k -> P` quadratically.
///
/// Stops when the relative residual is below `tolerance` (e.g. `1e-9`), or when the iteration
/// has converged to rounding (`H_k` no longer changes) with a residual that `tolerance` cannot
/// reach in f64 (an ill-conditioned `P`, a slow control rate): then the solution is returned if
/// its residual is below 1e-7, and refused otherwise.
pub fn solve_dare<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    q: &SMatrix<f64, N, N>,
    r: &SMatrix<f64, M, M>,
    tolerance: f64,
) -> Result<DareSolution<N>, DareError> {
    let eye = SMatrix::<f64, N, N>::identity();
    let r_inv = r.try_inverse().ok_or(DareError::Singular)?;
    let mut ak = *a;
    let mut gk = b * r_inv * b.transpose();
    let mut hk = *q;
    let mut residual = f64::INFINITY;
    for iterations in 1..=100 {
        let w = (eye + gk * hk).try_inverse().ok_or(DareError::Singular)?;
        let a_next = ak * w * ak;
        let g_next = gk + ak * w * gk * ak.transpose();
        let h_next = hk + ak.transpose() * hk * w * ak;
        ak = a_next;
        gk = (g_next + g_next.transpose()) * 0.5;
        let h_sym = (h_next + h_next.transpose()) * 0.5;
        let change = (h_sym - hk).norm() / h_sym.norm().max(f64::MIN_POSITIVE);
        hk = h_sym;
        let map = riccati_map(a, b, q, r, &hk).ok_or(DareError::Singular)?;
        residual = (map - hk).norm() / hk.norm().max(f64::MIN_POSITIVE);
        if residual < tolerance {
            return Ok(DareSolution { p: hk, iterations, residual });
        }
        if change <= STAGNANT_CHANGE {
            return if residual <= ROUNDING_RESIDUAL {
                Ok(DareSolution { p: hk, iterations, residual })
            } else {
                Err(DareError::NoConvergence { iterations, residual })
            };
        }
    }
    Err(DareError::NoConvergence { iterations: 100, residual })
}

/// `Q` as a diagonal matrix.
pub(crate) fn diagonal<const N: usize>(d: SVector<f64, N>) -> SMatrix<f64, N, N> {
    SMatrix::from_diagonal(&d)
}

#[cfg(test)]
mod test {
    use super::*;
    use nalgebra::{Matrix1, Matrix2, Vector2};

    #[test]
    fn scalar_dare_matches_closed_form() {
        // p = a^2 p - a^2 b^2 p^2 / (r + b^2 p) + q with a = 1.2, b = 1, q = 1, r = 1.
        let (a, b, q, r) = (1.2, 1.0, 1.0, 1.0);
        let sol = solve_dare(&Matrix1::new(a), &Matrix1::new(b), &Matrix1::new(q), &Matrix1::new(r), 1e-12)
            .unwrap();
        // Closed form of b^2 p^2 + (r (1 - a^2) - q b^2) p - q r = 0.
        let (c1, c0) = (r * (1.0 - a * a) - q * b * b, -q * r);
        let p = (-c1 + (c1 * c1 - 4.0 * b * b * c0).sqrt()) / (2.0 * b * b);
        assert!((sol.p[(0, 0)] - p).abs() < 1e-10, "{} vs {p}", sol.p[(0, 0)]);
    }

    #[test]
    fn an_unreachable_tolerance_ends_at_the_rounding_floor_not_in_an_error() {
        let dt = 0.1;
        let a = Matrix2::new(1.0, dt, 0.0, 1.0);
        let b = nalgebra::Matrix2x1::new(dt * dt / 2.0, dt);
        let (q, r) = (diagonal(Vector2::new(1.0, 0.1)), Matrix1::new(0.01));
        let sol = solve_dare(&a, &b, &q, &r, 0.0).unwrap();
        assert!(sol.iterations < 100 && sol.residual < 1e-12, "{sol:?}");
        let reached = solve_dare(&a, &b, &q, &r, 1e-9).unwrap();
        assert!((sol.p - reached.p).norm() < 1e-8 * sol.p.norm());
    }

    #[test]
    fn double_integrator_residual_is_tiny() {
        let dt = 0.1;
        let a = Matrix2::new(1.0, dt, 0.0, 1.0);
        let b = nalgebra::Matrix2x1::new(dt * dt / 2.0, dt);
        let sol = solve_dare(&a, &b, &diagonal(Vector2::new(1.0, 0.1)), &Matrix1::new(0.01), 1e-9).unwrap();
        assert!(sol.residual < 1e-9);
        assert!(sol.p.symmetric_eigenvalues().min() > 0.0);
    }
}
