//! Discrete LQR maths (pure Rust, no ECS): the discrete algebraic Riccati equation solved by the
//! structure-preserving doubling algorithm (quadratic convergence, checked by its residual), the
//! gain `K = (R + B'PB)^-1 B'PA`, and the tracking LQR on the hover linearisation of the
//! 12-state model. The one DARE of the workspace: the tracking controller (`safeflight_control`)
//! and the safety filter's ancillary feedback (`safeflight_filter`) both use it.
#![warn(missing_docs)]

mod dare;
mod gain;
mod lqr;

pub use dare::{DareError, DareSolution, solve_dare};
pub use gain::{Gain, closed_loop_spectral_radius, discrete_lqr_gain};
pub use lqr::{Lqr, LqrWeights};
