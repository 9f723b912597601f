//! The 12-state nonlinear model, its RK4 discretisation and their Jacobians.
//!
//! ```text
//! p'     = v
//! v'     = R(phi, theta, psi) e3 T / m - g e3
//! eta'   = W(phi, theta) omega                 (ZYX Euler rates)
//! omega' = J^-1 (tau - omega x J omega)
//! ```
//! with `(T, tau)` the mixer's wrench of the motor thrusts.

use crate::{Input, Mixer, N_INPUTS, N_STATES, State, VehicleParams};
use blocks::{Columns, Sensitivity};
use nalgebra::{Matrix3, SMatrix, Vector3};

mod blocks;

/// Continuous or discrete state Jacobian (12 x 12).
pub type StateMatrix = SMatrix<f64, N_STATES, N_STATES>;
/// Continuous or discrete input Jacobian (12 x 4).
pub type InputMatrix = SMatrix<f64, N_STATES, N_INPUTS>;

/// The nominal model of one vehicle.
#[derive(Clone, Debug)]
pub struct QuadrotorModel {
    /// The vehicle's parameters.
    pub params: VehicleParams,
    /// Its mixer.
    pub mixer: Mixer,
    inertia: Vector3<f64>,
}

/// Sines and cosines of the Euler angles of a state, computed once per model evaluation.
#[derive(Clone, Copy)]
struct Trig {
    sf: f64,
    cf: f64,
    st: f64,
    ct: f64,
    sp: f64,
    cp: f64,
}

impl Trig {
    fn of(x: &State) -> Self {
        let (sf, cf) = x[6].sin_cos();
        let (st, ct) = x[7].sin_cos();
        let (sp, cp) = x[8].sin_cos();
        Self { sf, cf, st, ct, sp, cp }
    }

    /// Direction of the thrust `R e3`.
    fn thrust_direction(&self) -> Vector3<f64> {
        let Trig { sf, cf, st, ct, sp, cp } = *self;
        Vector3::new(cp * st * cf + sp * sf, sp * st * cf - cp * sf, ct * cf)
    }

    /// Partial derivatives of `R e3` by roll, pitch and yaw (columns).
    fn thrust_direction_jacobian(&self) -> Matrix3<f64> {
        let Trig { sf, cf, st, ct, sp, cp } = *self;
        let d_phi = Vector3::new(-cp * st * sf + sp * cf, -sp * st * sf - cp * cf, -ct * sf);
        let d_theta = Vector3::new(cp * ct * cf, sp * ct * cf, -st * cf);
        let d_psi = Vector3::new(-sp * st * cf + cp * sf, cp * st * cf + sp * sf, 0.0);
        Matrix3::from_columns(&[d_phi, d_theta, d_psi])
    }
}

impl QuadrotorModel {
    /// Builds the model of a vehicle (the parameters should have been validated).
    pub fn new(params: VehicleParams) -> Self {
        let mixer = Mixer::new(&params);
        let inertia = Vector3::from(params.inertia_kg_m2);
        Self { params, mixer, inertia }
    }

    /// Thrust of each motor at hover, `m g / 4` \[N\].
    pub fn hover_input(&self) -> Input {
        Input::repeat(self.params.hover_thrust_per_motor_n())
    }

    /// Clamps motor thrusts to the vehicle's bounds.
    pub fn clamp_input(&self, u: &Input) -> Input {
        u.map(|f| f.clamp(self.params.motor_thrust_min_n, self.params.motor_thrust_max_n))
    }

    /// Time derivative `x' = f(x, u)`.
    pub fn derivative(&self, x: &State, u: &Input) -> State {
        self.derivative_with(x, u, &Trig::of(x))
    }

    fn derivative_with(&self, x: &State, u: &Input, trig: &Trig) -> State {
        let m = self.params.mass_kg;
        let g = self.params.gravity_mps2;
        let omega = Vector3::new(x[9], x[10], x[11]);
        let (thrust, tau) = self.mixer.wrench(u);
        let acc = trig.thrust_direction() * (thrust / m) - Vector3::new(0.0, 0.0, g);
        let Trig { sf, cf, st, ct, .. } = *trig;
        let tt = st / ct;
        let (p, q, r) = (omega.x, omega.y, omega.z);
        let euler_rates =
            Vector3::new(p + sf * tt * q + cf * tt * r, cf * q - sf * r, (sf * q + cf * r) / ct);
        let j_omega = self.inertia.component_mul(&omega);
        let omega_dot = (tau - omega.cross(&j_omega)).component_div(&self.inertia);
        let mut dx = State::zeros();
        dx.fixed_rows_mut::<3>(0).copy_from(&x.fixed_rows::<3>(3));
        dx.fixed_rows_mut::<3>(3).copy_from(&acc);
        dx.fixed_rows_mut::<3>(6).copy_from(&euler_rates);
        dx.fixed_rows_mut::<3>(9).copy_from(&omega_dot);
        dx
    }

    /// Analytic Jacobians `(df/dx, df/du)` of [`Self::derivative`] at `(x, u)`.
    pub fn jacobians(&self, x: &State, u: &Input) -> (StateMatrix, InputMatrix) {
        let mut cols = [[0.0; N_STATES]; blocks::N_COLUMNS];
        self.jacobian_columns(x, u, &Trig::of(x), &mut cols);
        blocks::dense(&cols)
    }

    /// The nonzero columns `[A(E) A(W) B]` of [`Self::jacobians`] (see [`blocks`]), written into
    /// `cols` (whose structurally zero entries must be zero already).
    fn jacobian_columns(&self, x: &State, u: &Input, trig: &Trig, cols: &mut Columns) {
        let m = self.params.mass_kg;
        let (p, q, r) = (x[9], x[10], x[11]);
        let (thrust, _) = self.mixer.wrench(u);
        let (dir, d_dir) = (trig.thrust_direction(), trig.thrust_direction_jacobian());
        let Trig { sf, cf, st, ct, .. } = *trig;
        let tt = st / ct;
        let sec2 = 1.0 / (ct * ct);

        // Euler rates by angles (they do not depend on yaw).
        let mut ee = Matrix3::zeros();
        ee[(0, 0)] = cf * tt * q - sf * tt * r;
        ee[(0, 1)] = (sf * q + cf * r) * sec2;
        ee[(1, 0)] = -sf * q - cf * r;
        ee[(2, 0)] = (cf * q - sf * r) / ct;
        ee[(2, 1)] = (sf * q + cf * r) * st * sec2;
        // Euler rates by body rates: W(phi, theta).
        #[rustfmt::skip]
        let ew = Matrix3::new(
            1.0, sf * tt, cf * tt,
            0.0, cf, -sf,
            0.0, sf / ct, cf / ct,
        );
        // omega' = J^-1 (tau - omega x J omega): d/domega = -J^-1 ([omega]x J - [J omega]x).
        let omega = Vector3::new(p, q, r);
        let j = Matrix3::from_diagonal(&self.inertia);
        let j_inv = Matrix3::from_diagonal(&self.inertia.map(|i| 1.0 / i));
        let gyro = omega.cross_matrix() * j - (j * omega).cross_matrix();
        let torque_rows = self.mixer.forward.fixed_view::<3, 4>(1, 0);
        let dir_m = dir / m;
        // (first column, first row) of each block in `[A(E) A(W) B]`.
        let blocks = [(0, 3, d_dir * (thrust / m)), (0, 6, ee), (3, 6, ew), (3, 9, -j_inv * gyro)];
        for (c0, r0, block) in blocks {
            for c in 0..3 {
                cols[c0 + c][r0..r0 + 3].copy_from_slice(block.column(c).as_slice());
            }
        }
        let bw = j_inv * torque_rows;
        for (c, col) in cols[6..].iter_mut().enumerate() {
            col[3..6].copy_from_slice(dir_m.as_slice());
            col[9..12].copy_from_slice(bw.column(c).as_slice());
        }
    }

    /// One classical Runge-Kutta step of length `dt` \[s\] with `u` held constant.
    pub fn rk4_step(&self, x: &State, u: &Input, dt: f64) -> State {
        let k1 = self.derivative(x, u);
        let k2 = self.derivative(&(x + k1 * (dt / 2.0)), u);
        let k3 = self.derivative(&(x + k2 * (dt / 2.0)), u);
        let k4 = self.derivative(&(x + k3 * dt), u);
        x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0)
    }

    /// One RK4 step and its exact Jacobians `(x+, dx+/dx, dx+/du)`, by propagating the
    /// sensitivities through the four stages (by their nonzero columns, see `blocks`). This is
    /// the discrete model a linear time-varying predictor needs.
    pub fn rk4_step_with_jacobians(
        &self,
        x: &State,
        u: &Input,
        dt: f64,
    ) -> (State, StateMatrix, InputMatrix) {
        // Derivative and Jacobian columns of one stage, sharing the trigonometry.
        let mut j = [[0.0; N_STATES]; blocks::N_COLUMNS];
        let stage = |x: &State, j: &mut Columns| {
            let trig = Trig::of(x);
            self.jacobian_columns(x, u, &trig, j);
            self.derivative_with(x, u, &trig)
        };
        // Stage sensitivities k_ix = dk_i/dx, k_iu = dk_i/du by the chain rule:
        // k_ix = A_i (I + c_i k_(i-1)x), k_iu = A_i c_i k_(i-1)u + B_i; the weighted sums
        // accumulate as the stages go.
        let mut k = stage(x, &mut j);
        let mut s = Sensitivity::first(&j);
        let (mut sum, mut sum_s) = (k, s);
        // Stages 2-4: offset along the previous stage, weight in the RK4 sum.
        for (offset, weight) in [(dt / 2.0, 2.0), (dt / 2.0, 2.0), (dt, 1.0)] {
            let next_k = stage(&(x + k * offset), &mut j);
            s.advance(&j, offset);
            sum_s.add_scaled(&s, weight);
            sum += next_k * weight;
            k = next_k;
        }
        let (ad, bd) = sum_s.discrete(dt / 6.0);
        (x + sum * (dt / 6.0), ad, bd)
    }

    /// Discrete Jacobians of one RK4 step of length `dt` at hover (position and yaw zero, hover
    /// thrust): the linear model of the LQR.
    pub fn hover_discrete_jacobians(&self, dt: f64) -> (StateMatrix, InputMatrix) {
        let (_, ad, bd) = self.rk4_step_with_jacobians(&State::zeros(), &self.hover_input(), dt);
        (ad, bd)
    }
}

#[cfg(test)]
mod test;
