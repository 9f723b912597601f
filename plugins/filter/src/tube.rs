//! Constraint tightening for a bounded disturbance (a tube), and the terminal-set certificate.
//!
//! # Tube
//! Let the plant be `x+ = f_d(x, u) + E w`, `|w| <= w_max` elementwise, with
//! `w = [F (world, N), tau (body, N m)]` held over a step, and let the applied input follow the
//! plan with the ancillary feedback `u = u_plan - K (x - x_plan)`. On the hover linearisation the
//! error `e = x - x_plan` obeys `e(i+1) = Phi e(i) + E w(i)` with `Phi = A - B K`, `e(0) = 0`, so
//! elementwise, for any disturbance sequence,
//!
//! ```text
//! |e(i)| <= s(i) = sum_{j<i} |Phi^j E| w_max,        |K e(i)| <= |K| s(i).
//! ```
//! The QP imposes the nominal constraints tightened by `s(i)` on the states and by `|K| s(i)` on
//! the inputs. `E = int_0^dt e^{A_c t} dt G` by the RK4 series of the hover continuous Jacobian
//! `A_c` (exact for that linear model), `G = [0; I/m; 0; J^-1]`.
//! No SDP and no offline solver: `T` matrix products at construction.
//!
//! # Terminal set
//! `S_T` is a box around the hover manifold: `|v_i| <= v_T`, `|roll|, |pitch| <= a_T`,
//! `|omega_i| <= w_T`, yaw and position free within shrunk bounds. The terminal law holds the
//! terminal position and yaw: `kappa_f(x) = u_hover - K (x - x_hold)`. For the linear model the
//! excursion of component `c` from anywhere in the box is exactly
//! `max_k sum_j |Phi^k_cj| h_j` (the support function of a box), computed here until `Phi^k`
//! has decayed. The filter checks that these excursions fit inside C and U
//! (otherwise [`crate::SettingsError::TerminalSetNotAdmissible`]) and shrinks the terminal
//! position and yaw bounds by them, so that the backup (plan, then `kappa_f`) stays inside C.
//! What this relies on: (i) every hover state (any position and yaw, zero velocity, tilt and
//! rates) is an equilibrium of the nominal model under `u_hover` (tested); (ii) the hover
//! linearisation describes `kappa_f` near that manifold (tested on the nonlinear model).

use crate::lqr::Gain;
use nalgebra::{SMatrix, SVector};
use safeflight_vehicle::{N_INPUTS, N_STATES, QuadrotorModel, State};

type StateMatrix = SMatrix<f64, N_STATES, N_STATES>;
/// Disturbance input matrix (12 x 6): force \[N\] world, torque [N m] body.
pub type DisturbanceMatrix = SMatrix<f64, N_STATES, 6>;

/// Continuous-time disturbance input `G`: forces act on the velocity, torques on the rates.
pub fn disturbance_input(model: &QuadrotorModel) -> DisturbanceMatrix {
    let mut g = DisturbanceMatrix::zeros();
    for i in 0..3 {
        g[(3 + i, i)] = 1.0 / model.params.mass_kg;
        g[(9 + i, 3 + i)] = 1.0 / model.params.inertia_kg_m2[i];
    }
    g
}

/// Discrete disturbance matrix `E` of one step of `dt_s` \[s\] on the hover linearisation.
pub fn discrete_disturbance(model: &QuadrotorModel, dt_s: f64) -> DisturbanceMatrix {
    let (ac, _) = model.jacobians(&State::zeros(), &model.hover_input());
    let g = disturbance_input(model);
    let mut term = g * dt_s;
    let mut e = term;
    for k in 2..=4 {
        term = ac * term * (dt_s / k as f64);
        e += term;
    }
    e
}

/// State and input tightening along the horizon.
#[derive(Clone, Debug)]
pub struct Tube {
    /// `s(i)`, i = 0..=T: state tightening (elementwise, state units).
    pub state: Vec<State>,
    /// `|K| s(i)`, i = 0..=T: input tightening \[N\].
    pub input: Vec<SVector<f64, N_INPUTS>>,
}

impl Tube {
    /// Tube of `horizon` steps for `Phi = A - B K`, disturbance matrix `E` and bound `w_max`.
    pub fn new(
        phi: &StateMatrix,
        k: &Gain,
        e: &DisturbanceMatrix,
        w_max: &SVector<f64, 6>,
        horizon: usize,
    ) -> Self {
        let mut state = vec![State::zeros()];
        let mut input = vec![SVector::<f64, N_INPUTS>::zeros()];
        let mut power = StateMatrix::identity();
        let mut s = State::zeros();
        for _ in 0..horizon {
            s += (power * e).abs() * w_max;
            power = phi * power;
            state.push(s);
            input.push(k.abs() * s);
        }
        Self { state, input }
    }
}

/// Largest excursion of each state and input component under `e+ = Phi e` from the box
/// `|e_j| <= h_j` (exact for the linear model), over `k = 0..` until `Phi^k` has decayed
/// (`max_iter` steps at most). Returns `(state excursion, input excursion |K e|)`.
pub fn box_excursion(
    phi: &StateMatrix,
    k: &Gain,
    h: &State,
    max_iter: usize,
) -> (State, SVector<f64, N_INPUTS>) {
    let mut power = StateMatrix::identity();
    let mut dx = State::zeros();
    let mut du = SVector::<f64, N_INPUTS>::zeros();
    for _ in 0..max_iter {
        let sx = power.abs() * h;
        let su = (k * power).abs() * h;
        dx = dx.sup(&sx);
        du = du.sup(&su);
        if sx.amax() < 1e-12 * h.amax().max(1e-300) {
            break;
        }
        power = phi * power;
    }
    (dx, du)
}

#[cfg(test)]
mod test {
    use super::*;
    use crate::lqr::discrete_lqr_gain;
    use safeflight_vehicle::VehicleParams;

    #[test]
    fn tube_bounds_sampled_disturbance_errors() {
        let model = QuadrotorModel::new(VehicleParams::crazyflie2());
        let (a, b) = model.hover_discrete_jacobians(0.02);
        let k = discrete_lqr_gain(&a, &b, &[1.0; 12], 100.0).unwrap();
        let phi = a - b * k;
        let e = discrete_disturbance(&model, 0.02);
        let w = SVector::<f64, 6>::from_column_slice(&[2e-3, 2e-3, 2e-3, 2e-6, 2e-6, 2e-6]);
        let tube = Tube::new(&phi, &k, &e, &w, 20);
        let mut seed = 7u64;
        let mut rnd = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let mut worst: f64 = 0.0;
        for _ in 0..200 {
            let mut err = State::zeros();
            for i in 0..20 {
                let wi = SVector::<f64, 6>::from_fn(|j, _| w[j] * rnd().signum());
                err = phi * err + e * wi;
                for c in 0..12 {
                    assert!(err[c].abs() <= tube.state[i + 1][c] + 1e-15);
                    if tube.state[i + 1][c] > 0.0 {
                        worst = worst.max(err[c].abs() / tube.state[i + 1][c]);
                    }
                }
            }
        }
        // The bound is attained by the worst-case sign pattern, so random signs get close.
        assert!(worst > 0.3, "tube looks far too loose: {worst}");
        // E matches a fine-grained integration of the nonlinear model's response to a force.
        let mut x = State::zeros();
        let f = 1e-4;
        let n = 2000;
        for _ in 0..n {
            let mut d = model.derivative(&x, &model.hover_input());
            d[3] += f / model.params.mass_kg;
            x += d * (0.02 / n as f64);
        }
        assert!((x[3] - e[(3, 0)] * f).abs() < 1e-3 * x[3].abs());
        assert!((x[0] - e[(0, 0)] * f).abs() < 1e-2 * x[0].abs());
    }
}
