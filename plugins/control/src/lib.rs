//! LQR tracking: a discrete LQR on the hover linearisation of the 12-state model.
//!
//! `u_des = u_hover - K (x - x_ref)`, with the yaw error wrapped to `(-pi, pi]`. The gain comes
//! from the discrete algebraic Riccati equation (DARE), solved by the structure-preserving
//! doubling algorithm (quadratic convergence) and checked by its residual.
#![warn(missing_docs)]

mod dare;
mod lqr;
mod plugin;

pub use dare::{DareError, DareSolution, solve_dare};
pub use lqr::{Lqr, LqrWeights};
pub use plugin::{LqrControlPlugin, LqrController, track_references};
