//! Shared fixtures of the integration tests: the paper's LQR, the nominal plant, the
//! step-tracking reference and a closed-loop runner.
#![allow(dead_code)]

use nalgebra::Vector3;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use safeflight_filter::tube::disturbance_input;
use safeflight_filter::{
    Aabb, BoxObstacle, FilterOutcome, FilterRequest, FreeSpace, Gain, PredictiveFilter, Room,
    discrete_lqr_gain,
};
use safeflight_vehicle::{Input, QuadrotorModel, State, VehicleParams, wrap_angle};
use std::sync::Arc;

pub const DT: f64 = 0.02;

pub fn model() -> Arc<QuadrotorModel> {
    Arc::new(QuadrotorModel::new(VehicleParams::crazyflie2()))
}

/// The published code's LQR (MODEL.md): Q = 5 on positions, 0.1 elsewhere, R = 0.1 I [1/N^2],
/// on the hover RK4 Jacobians.
pub fn controller_gain(model: &QuadrotorModel) -> Gain {
    let (a, b) = model.hover_discrete_jacobians(DT);
    let q = [5.0, 5.0, 5.0, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1];
    discrete_lqr_gain(&a, &b, &q, 0.1).unwrap()
}

/// `u = clamp(u_hover - K (x - x_ref))`.
pub fn lqr_input(model: &QuadrotorModel, k: &Gain, x: &State, x_ref: &State) -> Input {
    let mut e = x - x_ref;
    e[8] = wrap_angle(e[8]);
    model.clamp_input(&(model.hover_input() - k * e))
}

/// The step-tracking reference: hover at (0,0,1); (1,1,1) from 1 s; (0.5,0.5,1.2) with yaw 0.4
/// from 5.5 s.
pub fn step_reference(t: f64) -> State {
    let mut x = State::zeros();
    let (p, yaw) = if t < 1.0 {
        (Vector3::new(0.0, 0.0, 1.0), 0.0)
    } else if t < 5.5 {
        (Vector3::new(1.0, 1.0, 1.0), 0.0)
    } else {
        (Vector3::new(0.5, 0.5, 1.2), 0.4)
    };
    x.fixed_rows_mut::<3>(0).copy_from(&p);
    x[8] = yaw;
    x
}

pub fn hover_at(p: Vector3<f64>) -> State {
    let mut x = State::zeros();
    x.fixed_rows_mut::<3>(0).copy_from(&p);
    x
}

/// The plant: one RK4 step of the nominal model with the motor clamp, plus a disturbance
/// `[F (world, N), tau (body, N m)]` held over the step.
pub fn plant_step(model: &QuadrotorModel, x: &State, u: &Input, w: &[f64; 6]) -> State {
    let u = model.clamp_input(u);
    let g = disturbance_input(model);
    let wv = nalgebra::SVector::<f64, 6>::from_column_slice(w);
    let f = |x: &State| model.derivative(x, &u) + g * wv;
    let k1 = f(x);
    let k2 = f(&(x + k1 * (DT / 2.0)));
    let k3 = f(&(x + k2 * (DT / 2.0)));
    let k4 = f(&(x + k3 * DT));
    x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (DT / 6.0)
}

pub fn room() -> Room {
    Room { min: [-3.0, -3.0, 0.0], max: [3.0, 3.0, 3.0] }
}

/// The test room with the obstacle boxes `obstacles`.
pub fn space_with(obstacles: &[Aabb]) -> FreeSpace {
    let boxes = obstacles
        .iter()
        .enumerate()
        .map(|(i, b)| {
            BoxObstacle::new(
                format!("box{i}"),
                ((b.min + b.max) / 2.0).into(),
                ((b.max - b.min) / 2.0).into(),
            )
        })
        .collect();
    FreeSpace::new(room(), boxes).unwrap()
}

/// An empty room whose centres at the filter's default clearance radius (0.075 m) may be
/// anywhere in `[-2, 2] x [-2, 2] x [0.1, 2.5]`.
pub fn open_space() -> FreeSpace {
    let r = 0.075;
    FreeSpace::new(Room { min: [-2.0 - r, -2.0 - r, 0.1 - r], max: [2.0 + r, 2.0 + r, 2.5 + r] }, Vec::new())
        .unwrap()
}

/// Result of a closed-loop run.
pub struct Run {
    pub states: Vec<State>,
    pub applied: Vec<Input>,
    pub desired: Vec<Input>,
    pub outcomes: Vec<FilterOutcome>,
}

impl Run {
    /// Largest |roll|, |pitch|, |yaw| over the run \[rad\].
    pub fn max_angles(&self) -> [f64; 3] {
        let mut m = [0.0f64; 3];
        for x in &self.states {
            for i in 0..3 {
                m[i] = m[i].max(x[6 + i].abs());
            }
        }
        m
    }
}

/// Disturbance: uniform in `[-force_n, force_n]^3 x [-torque_nm, torque_nm]^3`, seeded.
pub struct Disturbance {
    pub force_n: f64,
    pub torque_nm: f64,
    pub rng: ChaCha8Rng,
}

impl Disturbance {
    pub fn new(force_n: f64, torque_nm: f64, seed: u64) -> Self {
        Self { force_n, torque_nm, rng: ChaCha8Rng::seed_from_u64(seed) }
    }
    fn sample(&mut self) -> [f64; 6] {
        let mut w = [0.0; 6];
        for (i, wi) in w.iter_mut().enumerate() {
            let b = if i < 3 { self.force_n } else { self.torque_nm };
            *wi = if b > 0.0 { self.rng.random_range(-b..=b) } else { 0.0 };
        }
        w
    }
}

/// Runs the LQR (optionally filtered) for `duration_s` from `x0`, with the reference `reference`
/// and the obstacles `obstacles` (raw boxes).
pub fn run(
    model: &Arc<QuadrotorModel>,
    mut filter: Option<&mut PredictiveFilter>,
    x0: State,
    reference: &dyn Fn(f64) -> State,
    obstacles: &[Aabb],
    duration_s: f64,
    mut disturbance: Option<&mut Disturbance>,
) -> Run {
    let k = controller_gain(model);
    let space = space_with(obstacles);
    let steps = (duration_s / DT).round() as usize;
    let mut x = x0;
    let mut out = Run { states: vec![x], applied: Vec::new(), desired: Vec::new(), outcomes: Vec::new() };
    for s in 0..steps {
        let t = s as f64 * DT;
        let x_ref = reference(t);
        let u_des = lqr_input(model, &k, &x, &x_ref);
        let u = match filter.as_deref_mut() {
            Some(f) => {
                let o = f.step(&FilterRequest::new(&x, &u_des, &x_ref, &space));
                let u = o.u_safe;
                out.outcomes.push(o);
                u
            }
            None => u_des,
        };
        let w = disturbance.as_deref_mut().map_or([0.0; 6], |d| d.sample());
        x = plant_step(model, &x, &u, &w);
        out.states.push(x);
        out.applied.push(u);
        out.desired.push(u_des);
    }
    out
}
