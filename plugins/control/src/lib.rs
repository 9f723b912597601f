//! LQR tracking in the ECS: a discrete LQR on the hover linearisation of the 12-state model
//! (the maths is `safeflight_lqr`, pure; this crate holds the component and the system).
//!
//! `u_des = u_hover - K (x - x_ref)`, with the yaw error wrapped to `(-pi, pi]`. The gain comes
//! from the discrete algebraic Riccati equation (DARE), solved by the structure-preserving
//! doubling algorithm (quadratic convergence) and checked by its residual.
#![warn(missing_docs)]

mod plugin;

pub use plugin::{LqrControlPlugin, LqrController, track_references};
pub use safeflight_lqr::{DareError, DareSolution, Lqr, LqrWeights, solve_dare};
