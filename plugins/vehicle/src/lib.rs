//! Quadrotor vehicle model: parameters, the cf2x mixer, the 12-state nonlinear dynamics, an RK4
//! step for any `dt`, analytic Jacobians and hover trim.
//!
//! Pure maths: no ECS, no physics engine. The controller, the safety filter and the tests all use
//! the same model, so it lives in one place.
//!
//! # Conventions
//! State `x = [p (3), v (3), phi, theta, psi, p, q, r]`: position and velocity in the world frame
//! (z up) [m, m/s], ZYX Euler angles (`R = Rz(psi) Ry(theta) Rx(phi)`) \[rad\] and body rates
//! [rad/s]. Input `u = [f1, f2, f3, f4]`, the four motor thrusts \[N\] along body +z.
//!
//! ```
//! use safeflight_vehicle::{QuadrotorModel, VehicleParams, State};
//! let model = QuadrotorModel::new(VehicleParams::crazyflie2());
//! let x = State::zeros();
//! let next = model.rk4_step(&x, &model.hover_input(), 0.02);
//! assert!(next.norm() < 1e-12);
//! ```
#![warn(missing_docs)]

mod dynamics;
mod mixer;
mod params;
mod state;

pub use dynamics::QuadrotorModel;
pub use mixer::Mixer;
pub use params::{ParamError, VehicleParams};
pub use state::{Input, N_INPUTS, N_STATES, State, StateExt, StateIndex, wrap_angle};
