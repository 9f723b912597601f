//! The prediction model of the QP: one discrete step and its Jacobians.
//!
//! - [`Linearisation::Hover`]: `x+ = A_h x + B_h (u - u_hover)` with the RK4 Jacobians at hover
//!   (zero yaw). Position columns of `A_h` are the identity, so any hover position is valid.
//! - [`Linearisation::Trajectory`]: the nonlinear RK4 step itself; the QP uses its exact
//!   Jacobians along the nominal trajectory (`QuadrotorModel::rk4_step_with_jacobians`).

use crate::Linearisation;
use nalgebra::SMatrix;
use safeflight_vehicle::{Input, N_INPUTS, N_STATES, QuadrotorModel, State};
use std::sync::Arc;

/// 12 x 12 discrete state Jacobian.
pub type StateMatrix = SMatrix<f64, N_STATES, N_STATES>;
/// 12 x 4 discrete input Jacobian.
pub type InputMatrix = SMatrix<f64, N_STATES, N_INPUTS>;

/// One of the two prediction models.
#[derive(Clone, Debug)]
pub(crate) enum Predictor {
    Hover { a: Box<StateMatrix>, b: Box<InputMatrix>, u_hover: Input },
    Trajectory { model: Arc<QuadrotorModel>, dt_s: f64 },
}

impl Predictor {
    pub(crate) fn new(kind: Linearisation, model: Arc<QuadrotorModel>, dt_s: f64) -> Self {
        match kind {
            Linearisation::Hover => {
                let (a, b) = model.hover_discrete_jacobians(dt_s);
                Predictor::Hover { a: Box::new(a), b: Box::new(b), u_hover: model.hover_input() }
            }
            Linearisation::Trajectory => Predictor::Trajectory { model, dt_s },
        }
    }

    /// The predicted next state.
    pub(crate) fn step(&self, x: &State, u: &Input) -> State {
        match self {
            Predictor::Hover { a, b, u_hover } => **a * x + **b * (u - u_hover),
            Predictor::Trajectory { model, dt_s } => model.rk4_step(x, u, *dt_s),
        }
    }

    /// The predicted next state and the Jacobians of the step at `(x, u)`.
    pub(crate) fn step_with_jacobians(&self, x: &State, u: &Input) -> (State, StateMatrix, InputMatrix) {
        match self {
            Predictor::Hover { a, b, u_hover } => (**a * x + **b * (u - u_hover), **a, **b),
            Predictor::Trajectory { model, dt_s } => model.rk4_step_with_jacobians(x, u, *dt_s),
        }
    }
}
