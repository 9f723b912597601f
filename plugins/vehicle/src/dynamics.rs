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
use nalgebra::{Matrix3, SMatrix, Vector3};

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

/// The `(row, column)` offsets of the 3x3 blocks of a continuous state Jacobian of
/// [`QuadrotorModel::jacobians`] that may be nonzero: velocity rows depend on the angles only,
/// Euler-rate rows on the angles and body rates, body-rate rows on the body rates (position rows
/// on the velocity).
const JACOBIAN_BLOCKS: [(usize, usize); 5] = [(0, 3), (3, 6), (6, 6), (6, 9), (9, 9)];

/// `out + h * a * m` for a continuous state Jacobian `a` of [`QuadrotorModel::jacobians`], from
/// its five 3x3 blocks instead of the full 12x12 product (only structurally zero terms are left
/// out), written into `out` in place.
fn jacobian_mul_add<const C: usize>(
    a: &StateMatrix,
    m: &SMatrix<f64, N_STATES, C>,
    h: f64,
    out: &mut SMatrix<f64, N_STATES, C>,
) {
    debug_assert!(
        (0..N_STATES).all(|r| (0..N_STATES).all(|c| a[(r, c)] == 0.0 || in_jacobian_blocks(r, c))),
        "state Jacobian has entries outside its block structure"
    );
    for c in 0..C {
        for &(r0, k0) in &JACOBIAN_BLOCKS {
            let (m0, m1, m2) = (m[(k0, c)], m[(k0 + 1, c)], m[(k0 + 2, c)]);
            for r in r0..r0 + 3 {
                out[(r, c)] += h * (a[(r, k0)] * m0 + a[(r, k0 + 1)] * m1 + a[(r, k0 + 2)] * m2);
            }
        }
    }
}

/// `acc += w * m`, in place.
fn add_scaled<const C: usize>(acc: &mut SMatrix<f64, N_STATES, C>, m: &SMatrix<f64, N_STATES, C>, w: f64) {
    for (a, v) in acc.as_mut_slice().iter_mut().zip(m.as_slice()) {
        *a += w * v;
    }
}

#[cfg(test)]
fn mul_state_jacobian<const C: usize>(
    a: &StateMatrix,
    m: &SMatrix<f64, N_STATES, C>,
) -> SMatrix<f64, N_STATES, C> {
    let mut out = SMatrix::<f64, N_STATES, C>::zeros();
    jacobian_mul_add(a, m, 1.0, &mut out);
    out
}

/// Whether `(r, c)` lies in one of the blocks [`mul_state_jacobian`] uses.
fn in_jacobian_blocks(r: usize, c: usize) -> bool {
    match r / 3 {
        0 => (3..6).contains(&c),
        1 => (6..9).contains(&c),
        2 => (6..12).contains(&c),
        _ => (9..12).contains(&c),
    }
}

impl QuadrotorModel {
    /// Builds the model of a vehicle (the parameters should have been validated).
    pub fn new(params: VehicleParams) -> Self {
        let mixer = Mixer::new(&params);
        let inertia = Vector3::from(params.inertia_kg_m2);
        Self { params, mixer, inertia }
    }

    /// Thrust of each motor at hover, `m g / 4` [N].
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
        let (mut a, mut b) = (StateMatrix::zeros(), InputMatrix::zeros());
        self.jacobians_into(x, u, &Trig::of(x), &mut a, &mut b);
        (a, b)
    }

    /// [`Self::jacobians`] written into `a` and `b`, which must be zero on entry.
    fn jacobians_into(&self, x: &State, u: &Input, trig: &Trig, a: &mut StateMatrix, b: &mut InputMatrix) {
        let m = self.params.mass_kg;
        let (p, q, r) = (x[9], x[10], x[11]);
        let (thrust, _) = self.mixer.wrench(u);
        let (dir, d_dir) = (trig.thrust_direction(), trig.thrust_direction_jacobian());
        let Trig { sf, cf, st, ct, .. } = *trig;
        let tt = st / ct;
        let sec2 = 1.0 / (ct * ct);

        a.fixed_view_mut::<3, 3>(0, 3).copy_from(&Matrix3::identity());
        a.fixed_view_mut::<3, 3>(3, 6).copy_from(&(d_dir * (thrust / m)));
        // Euler rates by angles.
        a[(6, 6)] = cf * tt * q - sf * tt * r;
        a[(6, 7)] = (sf * q + cf * r) * sec2;
        a[(7, 6)] = -sf * q - cf * r;
        a[(8, 6)] = (cf * q - sf * r) / ct;
        a[(8, 7)] = (sf * q + cf * r) * st * sec2;
        // Euler rates by body rates: W(phi, theta).
        #[rustfmt::skip]
        let w = Matrix3::new(
            1.0, sf * tt, cf * tt,
            0.0, cf, -sf,
            0.0, sf / ct, cf / ct,
        );
        a.fixed_view_mut::<3, 3>(6, 9).copy_from(&w);
        // omega' = J^-1 (tau - omega x J omega): d/domega = -J^-1 ([omega]x J - [J omega]x).
        let omega = Vector3::new(p, q, r);
        let j = Matrix3::from_diagonal(&self.inertia);
        let j_inv = Matrix3::from_diagonal(&self.inertia.map(|i| 1.0 / i));
        let gyro = omega.cross_matrix() * j - (j * omega).cross_matrix();
        a.fixed_view_mut::<3, 3>(9, 9).copy_from(&(-j_inv * gyro));

        let torque_rows = self.mixer.forward.fixed_view::<3, 4>(1, 0);
        for col in 0..N_INPUTS {
            b.fixed_view_mut::<3, 1>(3, col).copy_from(&(dir / m));
        }
        b.fixed_view_mut::<3, 4>(9, 0).copy_from(&(j_inv * torque_rows));
    }

    /// One classical Runge-Kutta step of length `dt` [s] with `u` held constant.
    pub fn rk4_step(&self, x: &State, u: &Input, dt: f64) -> State {
        let k1 = self.derivative(x, u);
        let k2 = self.derivative(&(x + k1 * (dt / 2.0)), u);
        let k3 = self.derivative(&(x + k2 * (dt / 2.0)), u);
        let k4 = self.derivative(&(x + k3 * dt), u);
        x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0)
    }

    /// One RK4 step and its exact Jacobians `(x+, dx+/dx, dx+/du)`, by propagating the
    /// sensitivities through the four stages. This is the discrete model a linear time-varying
    /// predictor needs.
    pub fn rk4_step_with_jacobians(
        &self,
        x: &State,
        u: &Input,
        dt: f64,
    ) -> (State, StateMatrix, InputMatrix) {
        // Derivative and Jacobians of one stage, sharing the trigonometry.
        let stage = |x: &State, a: &mut StateMatrix, b: &mut InputMatrix| {
            let trig = Trig::of(x);
            self.jacobians_into(x, u, &trig, a, b);
            self.derivative_with(x, u, &trig)
        };
        // Stage sensitivities k_ix = dk_i/dx, k_iu = dk_i/du by the chain rule:
        // k_ix = A_i (I + c_i k_(i-1)x), k_iu = A_i c_i k_(i-1)u + B_i; the weighted sums
        // accumulate as the stages go.
        let (mut kx, mut ku) = (StateMatrix::zeros(), InputMatrix::zeros());
        let mut k = stage(x, &mut kx, &mut ku);
        let (mut sum, mut sum_x, mut sum_u) = (k, kx, ku);
        // Stages 2-4: offset along the previous stage, weight in the RK4 sum.
        for (offset, weight) in [(dt / 2.0, 2.0), (dt / 2.0, 2.0), (dt, 1.0)] {
            let (mut next_x, mut next_u) = (StateMatrix::zeros(), InputMatrix::zeros());
            let next_k = stage(&(x + k * offset), &mut next_x, &mut next_u);
            let a = next_x;
            jacobian_mul_add(&a, &kx, offset, &mut next_x);
            jacobian_mul_add(&a, &ku, offset, &mut next_u);
            add_scaled(&mut sum_x, &next_x, weight);
            add_scaled(&mut sum_u, &next_u, weight);
            sum += next_k * weight;
            (k, kx, ku) = (next_k, next_x, next_u);
        }
        sum_x *= dt / 6.0;
        for i in 0..N_STATES {
            sum_x[(i, i)] += 1.0;
        }
        sum_u *= dt / 6.0;
        (x + sum * (dt / 6.0), sum_x, sum_u)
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
