//! Predictive safety filter for quadrotors (the paper's eq. 7) as a sparse convex QP in
//! Clarabel, with certified fallback. Pure: no ECS, usable and benchmarkable on its own (the
//! bevy_ecs plugin is `safeflight_safety`).
//!
//! # The method
//! Every control step the filter receives the measured state `x(k)` and the controller's input
//! `u_des(k)` and returns `u_safe(k)`: the first input of a plan that keeps the predicted state
//! inside the constraint set C (attitude bounds, optional rate and velocity bounds, the robot
//! sphere in the free space) and the inputs inside the motor bounds U for `T` steps,
//! and ends in motion from which a braking law reaches a terminal set S_T around hover within C
//! and U (the braking tail, see `filter`), minimising `||u_des - u(0)||^2`
//! (see [`filter`] for the QP and the step, [`tube`] for robustness and the terminal set; the
//! position constraint follows the way through the free space with a safe corridor per step,
//! see `safeflight_free_space`). When nothing can be certified, the last
//! certified plan's next input (with LQR feedback) is applied, then (after one step of hover
//! thrust about the plan's end) an LQR hover hold; `u_des`
//! is never applied uncertified.
//!
//! ```
//! use std::sync::Arc;
//! use safeflight_filter::{BoxObstacle, FilterRequest, FilterSettings, FreeSpace, PredictiveFilter, Room};
//! use safeflight_vehicle::{QuadrotorModel, State, VehicleParams};
//! let model = Arc::new(QuadrotorModel::new(VehicleParams::crazyflie2()));
//! let mut filter = PredictiveFilter::new(model.clone(), FilterSettings::default()).unwrap();
//! let mut x = State::zeros();
//! x[2] = 1.0;
//! let room = Room { min: [-1.0, -1.0, 0.0], max: [1.0, 1.0, 2.0] };
//! let space = FreeSpace::new(room, vec![BoxObstacle::new("pillar", [0.6, 0.0, 1.0], [0.1, 0.1, 1.0])]).unwrap();
//! // Motors 1 and 4 up, 2 and 3 down: a pitch the 0.05 rad bound cannot absorb.
//! let u_des = model.hover_input() + nalgebra::Vector4::new(0.05, -0.03, -0.03, 0.05);
//! let out = filter.step(&FilterRequest::new(&x, &u_des, &x, &space));
//! assert!(out.status.is_certified() && out.intervened);
//! ```
//!
//! # Units
//! Inputs are motor thrusts \[N\]; the QP works internally with inputs scaled by half the motor
//! range `σ = (f_max - f_min)/2` (the cost `||u_des - u(0)||^2` has the same minimiser in both),
//! but every public number is in newtons.
//!
//! # Solving
//! At `T = 20` with the default braking tail (50 steps) the QP has 320 variables, 240 equality
//! and 1252 inequality rows (732 of them the tail's, 12 entries each). Each step tries,
//! in order: `u_des` itself (a rollout check, no QP); the Goldfarb-Idnani dual active-set method
//! on the condensed QP, warm-started from the previous active set shifted by one step, with an
//! updated Cholesky factor; Clarabel (sparse interior point, pattern and symbolic factorisation
//! built once, numbers updated in place) when that method gives up. The active-set answer is
//! the QP's exact optimum (stationary by construction, multipliers non-negative, every row
//! satisfied to 1e-10; tested against Clarabel to 1e-8 N); every accepted plan is then rolled out
//! on the prediction model and checked.
//!
//! # In an app
//! The ECS side (the `SafetyFilter` and `FilterStats` components, the `filter_controls` system and
//! `SafetyFilterPlugin`) lives in the `safeflight_safety` crate.
#![warn(missing_docs)]
// Index loops over matrix rows and columns read like the maths they implement.
#![allow(clippy::needless_range_loop)]

mod active_set;
mod backup;
pub mod filter;
mod integrator_lead;
mod outcome;
mod position;
mod predictor;
mod qp_layout;
mod settings;
pub mod tube;

pub use filter::{FilterError, FilterRequest, PredictiveFilter};
pub use integrator_lead::IntegratorLead;
pub use safeflight_lqr::{DareError as LqrError, Gain, discrete_lqr_gain};

/// The LQR maths the filter uses (re-exported from `safeflight_lqr`, the workspace's one DARE).
pub mod lqr {
    pub use safeflight_lqr::{DareError as LqrError, Gain, closed_loop_spectral_radius, discrete_lqr_gain};
}
pub use outcome::{FallbackKind, FilterOutcome, FilterStatus};
pub use position::{MovingObstacles, REGION_MARGIN_M};
pub use safeflight_free_space::{Aabb, BoxObstacle, CorridorSettings, FreeSpace, Room, StepCorridor};
pub use settings::{
    CostKind, DisturbanceBounds, FilterSettings, Linearisation, SettingsError, StateBounds,
    TerminalSetSettings,
};

/// Everything an app usually needs.
pub mod prelude {
    pub use crate::{
        CostKind, DisturbanceBounds, FilterSettings, FreeSpace, Linearisation, PredictiveFilter, StateBounds,
    };
}
