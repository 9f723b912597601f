//! `safeflight record-problems`: safety-filter problems in the fixture's format from a closed
//! loop like the one behind `shared/fixtures/psf_replay` (its README): the fixture's LQR
//! (`Q = diag(1 x 9, 0.01 x 3)`, `R = 10 I` in hover units, from the RK4 Jacobians at hover)
//! tracks a reference, the filter of the replay settings rewrites each command, and the
//! nominal RK4 model is the plant, pushed by a bounded random disturbance (uniform, at most
//! 0.05 m/s^2 per axis and 0.5 rad/s^2 per body axis, held over each step).
//!
//! Each step's measured state and desired input is one problem (columns `k, x0..x11,
//! udes0_N..udes3_N`), so that another solver can be fed the same problems and compared with
//! `replay-filter` on manoeuvres the fixture does not hold.

use crate::replay::{Problem, ReplayError, ReplaySettings};
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use safeflight_filter::{FilterRequest, FreeSpace, PredictiveFilter, Room, discrete_lqr_gain};
use safeflight_vehicle::{QuadrotorModel, State, StateIndex, wrap_angle};
use std::fmt::Write;
use std::sync::Arc;

/// Control period of the recorded loop \[s\].
pub const DT_S: f64 = 0.02;

/// Largest disturbing acceleration per world axis \[m/s^2\] (the fixture's).
const ACCEL_MPS2: f64 = 0.05;

/// Largest disturbing angular acceleration per body axis \[rad/s^2\] (the fixture's).
const ANGULAR_ACCEL_RADPS2: f64 = 0.5;

/// The reference the LQR tracks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Manoeuvre {
    /// The fixture's: from (0, 0, 1) to (1, 1, 1) at 1 s, to (0.5, 0.5, 1.2) with yaw 0.4 rad
    /// (outside the 0.2 rad bound) at 5.5 s.
    Steps,
    /// A 1.7 m diagonal step with a 0.4 rad yaw step at 1 s, then a 0.8 m climb at 5 s.
    DiagonalClimb,
    /// Three steps back and forth across the room, with yaw steps of both signs.
    ZigZag,
    /// A circle of 0.8 m radius at 1.2 rad/s with a slow altitude and yaw wave.
    Circle,
}

impl Manoeuvre {
    /// The reference state at time `t` \[s\]: position and yaw, the rest zero.
    pub fn reference(self, t: f64) -> State {
        let (p, yaw) = match self {
            Manoeuvre::Steps if t < 1.0 => ([0.0, 0.0, 1.0], 0.0),
            Manoeuvre::Steps if t < 5.5 => ([1.0, 1.0, 1.0], 0.0),
            Manoeuvre::Steps => ([0.5, 0.5, 1.2], 0.4),
            Manoeuvre::DiagonalClimb if t < 1.0 => ([0.0, 0.0, 1.0], 0.0),
            Manoeuvre::DiagonalClimb if t < 5.0 => ([1.2, 1.2, 1.0], 0.4),
            Manoeuvre::DiagonalClimb => ([1.2, 1.2, 1.8], 0.4),
            Manoeuvre::ZigZag if t < 1.0 => ([0.0, 0.0, 1.0], 0.0),
            Manoeuvre::ZigZag if t < 4.0 => ([-1.0, 0.6, 1.3], -0.3),
            Manoeuvre::ZigZag if t < 7.0 => ([0.5, -0.8, 0.9], 0.3),
            Manoeuvre::ZigZag => ([0.0, 0.0, 1.0], 0.0),
            Manoeuvre::Circle => {
                let w = 1.2;
                (
                    [0.8 * (w * t).sin(), 0.8 * (w * t).cos() - 0.8, 1.0 + 0.2 * (0.5 * t).sin()],
                    0.3 * (0.7 * t).sin(),
                )
            }
        };
        let mut x = State::zeros();
        x.fixed_rows_mut::<3>(StateIndex::POS).copy_from_slice(&p);
        x[StateIndex::YAW] = yaw;
        x
    }
}

/// What a recorded loop did, besides its problems.
#[derive(Clone, Debug, PartialEq)]
pub struct LoopSummary {
    /// Steps whose applied input came without a certified plan.
    pub uncertified: usize,
    /// Largest |roll|, |pitch|, |yaw| of the flown states \[rad\].
    pub max_angles: [f64; 3],
}

/// Flies `steps` control steps of `manoeuvre` from hover at (0, 0, 1) (see the module docs) and
/// returns each step's problem; `seed` draws the disturbance.
pub fn record(
    settings: &ReplaySettings,
    manoeuvre: Manoeuvre,
    seed: u64,
    steps: usize,
) -> Result<(Vec<Problem>, LoopSummary), ReplayError> {
    let invalid = |message: String| ReplayError::Invalid { file: "settings".into(), message };
    let model = Arc::new(QuadrotorModel::new(settings.vehicle.clone()));
    let (a, b) = model.hover_discrete_jacobians(DT_S);
    let hover = model.hover_input();
    let q = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.01, 0.01, 0.01];
    // `R = 10 I` on the inputs in hover units is `10 / h^2` on newtons.
    let gain =
        discrete_lqr_gain(&a, &b, &q, 10.0 / (hover[0] * hover[0])).map_err(|e| invalid(e.to_string()))?;
    let mut filter =
        PredictiveFilter::new(model.clone(), settings.filter.clone()).map_err(|e| invalid(e.to_string()))?;
    let space = FreeSpace::new(Room { min: [-1e3; 3], max: [1e3; 3] }, Vec::new()).expect("a valid room");
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut x = State::zeros();
    x[2] = 1.0;
    let mut problems = Vec::with_capacity(steps);
    let mut summary = LoopSummary { uncertified: 0, max_angles: [0.0; 3] };
    for k in 0..steps {
        let mut e = x - manoeuvre.reference(k as f64 * DT_S);
        e[StateIndex::YAW] = wrap_angle(e[StateIndex::YAW]);
        let u_des = model.clamp_input(&(hover - gain * e));
        problems.push(Problem { k: k as i64, state: x, u_des, reference_u: None, reference_excess: None });
        let outcome = filter.step(&FilterRequest::new(&x, &u_des, &x, &space));
        summary.uncertified += usize::from(!outcome.status.is_certified());
        x = model.rk4_step(&x, &outcome.u_safe, DT_S);
        for c in 0..3 {
            x[StateIndex::VEL + c] += ACCEL_MPS2 * rng.random_range(-1.0..=1.0) * DT_S;
            x[StateIndex::RATES + c] += ANGULAR_ACCEL_RADPS2 * rng.random_range(-1.0..=1.0) * DT_S;
        }
        for (m, c) in summary.max_angles.iter_mut().zip(StateIndex::ROLL..=StateIndex::YAW) {
            *m = m.max(x[c].abs());
        }
        if !x.iter().all(|v| v.is_finite()) {
            return Err(invalid(format!("the loop diverged at step {k}")));
        }
    }
    Ok((problems, summary))
}

/// The problems as CSV in the fixture's columns (`replay-filter` reads them back bit for bit).
pub fn problems_csv(problems: &[Problem]) -> String {
    let mut out = String::from("k");
    (0..12).for_each(|i| {
        let _ = write!(out, ",x{i}");
    });
    (0..4).for_each(|i| {
        let _ = write!(out, ",udes{i}_N");
    });
    out.push('\n');
    for p in problems {
        let _ = write!(out, "{}", p.k);
        for v in p.state.iter().chain(p.u_des.iter()) {
            // `{:e}` prints the shortest digits that parse back to the same f64.
            let _ = write!(out, ",{v:e}");
        }
        out.push('\n');
    }
    out
}
