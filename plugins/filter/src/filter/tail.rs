//! The braking tail: a terminal constraint that lets a plan end in motion.
//!
//! With S_T alone, the state at `T` must be near hover (0.05 m/s at the defaults), so a plan of
//! 0.4 s can never cruise faster than it can brake within its own horizon. The tail asks less:
//! from `x(T)`, a fixed braking law `u = u_hover - K_f (x - x_hold)` (an LQR of
//! [`crate::TerminalSetSettings::braking_q`], holding `x(T)`'s position and yaw) must keep C
//! and U for `M` more steps, inside the corridor of step `T`, and end in S_T. That set of
//! `x(T)` is control invariant by construction (the law takes it to S_T, where the certified
//! terminal law holds), so the plan followed by its tail is a certificate like any other; the
//! tail is part of the plan, and the backup follows it.
//!
//! The tail is a function of `x(T)` alone, so each of its constraints is one row of the QP
//! with twelve entries: the bounded quantity on the nominal's tail (rolled out on the
//! prediction model, so the rows are exact at the nominal) plus `w'δx(T)`, its first-order
//! change with the state at `T`. That change is the tail's derivative along the nominal's own
//! tail ([`BrakingTail::linearise_along`]): with `S` the selector of the held components
//! (position, yaw), the step Jacobians `(A_j, B_j)` of the prediction model along the tail and
//! `D_j` the motors not at a limit,
//!
//! ```text
//! G_0 = I,   H_j = -D_j K_f (G_j - S),   G_{j+1} = A_j G_j + B_j H_j
//! ```
//! (`G_j = d x(T+j) / d x(T)`, `H_j = d u(T+j) / d x(T)`). On the hover linearisation, at zero
//! yaw, this is `G_j = S + Φ_f^j (I - S)` with `Φ_f = A - B K_f`, which the rows used before
//! (and still do before the first linearisation): in motion it misses couplings of up to 7 %
//! (the yaw turns the tilt's acceleration, the thrust acts along the tilted axis), enough to
//! make the linearised QPs miss a thin end set: `paper_maze_wind`, whose 3 mN tube leaves 0.018
//! of S_T's 0.05 m/s along x, fell back on 95 steps a run with them and on 0.05 along the
//! rollout (seeds 1-20). The corridor rows (step `T`'s corridor planes at the tail's steps)
//! keep the hover-linear `G_j`: with the derivative along the tail on them too, the filters
//! fell back more often among other drones (seeds 1-20: `grid_16` 4569 against 2907 times,
//! `swap_8` 1439 against 1236, `maze_crossing` 70 against 37; the hover rows everywhere: 3401,
//! 1381, 96), while the generated clutter worlds flew 1.7 % faster (why the exact derivative
//! does worse on the planes is not known: neither its yaw, angle or rate columns alone nor the
//! motor limits explain it).
//!
//! The angle rows (and any rate or velocity bound) are written at every tail step, since the
//! braking law's tilt peaks anywhere in the tail; the position, input and corridor rows at the
//! first [`DENSE_STEPS`] tail steps and every [`STRIDE`]-th after (they move smoothly), and all
//! at the last. The certificate rolls the law out on the prediction
//! model and checks every tail step, the exact free space included.
//!
//! The law's axes are the world's (a law turned into the held yaw's frame, with rows to match,
//! was tried and fell back 3.5 times as often in closed loop: 283 against 81 fallbacks on
//! `paper_maze` seeds 1-16).

use crate::lqr::Gain;
use crate::position::{EMPTY_SLOT_SLACK_M, PositionConstraints};
use crate::predictor::{InputMatrix, Predictor, StateMatrix};
use crate::qp_layout::{QpLayout, TailRow};
use nalgebra::SMatrix;
use safeflight_vehicle::{Input, N_INPUTS, N_STATES, State, StateIndex, wrap_angle};

/// Tail steps with rows at every step.
const DENSE_STEPS: usize = 6;
/// Row spacing after [`DENSE_STEPS`].
const STRIDE: usize = 3;

/// What one tail row bounds.
#[derive(Clone, Copy, Debug)]
enum TailKind {
    /// Component `c` of the state at tail step `j` (absolute step `T + j`).
    State { j: usize, c: usize, upper: bool },
    /// Motor `m` of the input at tail step `j` (applied at absolute step `T + j`).
    Input { j: usize, m: usize, upper: bool },
    /// Plane `slot` of step `T`'s corridor at tail step `j`.
    Plane { j: usize, slot: usize },
}

/// The braking law, its linear rollout and the rows it puts into the QP.
pub(super) struct BrakingTail {
    /// `K_f` \[N per state unit\].
    gain: Gain,
    /// `M` \[steps\].
    steps: usize,
    rows: Vec<TailKind>,
    /// `S`: the held components.
    held: StateMatrix,
    /// The rows' derivatives: along the last linearised tail (see
    /// [`Self::linearise_along`]), on the hover linearisation before the first.
    along: Sensitivities,
    /// `G_j` on the hover linearisation, which the corridor rows keep (see the module docs).
    corridor_g: Vec<StateMatrix>,
}

/// `G_j = d x(T+j) / d x(T)` (`j = 0..=M`) and `H_j = d u(T+j) / d x(T)` (`j = 0..M`) of the
/// braking rollout, by the chain rule through its step Jacobians and its law (a motor at its
/// limit does not move).
struct Sensitivities {
    g: Vec<StateMatrix>,
    h: Vec<SMatrix<f64, N_INPUTS, N_STATES>>,
}

/// The held components (position, yaw) of `x`: the hover state the braking law steers to.
fn hold_of(x: &State) -> State {
    let mut hold = State::zeros();
    for c in [0, 1, 2, StateIndex::YAW] {
        hold[c] = x[c];
    }
    hold
}

impl BrakingTail {
    /// The tail of `steps` steps for the braking gain `gain` on the hover Jacobians `(a, b)`,
    /// with rows on the components `inter` before its last step (all twelve at the last) and
    /// `planes` corridor planes a row step.
    pub(super) fn new(
        gain: Gain,
        steps: usize,
        (a, b): (&StateMatrix, &InputMatrix),
        inter: &[usize],
        planes: usize,
    ) -> Self {
        let phi = a - b * gain;
        let mut free = StateMatrix::identity();
        let mut held = StateMatrix::zeros();
        for c in [0, 1, 2, StateIndex::YAW] {
            free[(c, c)] = 0.0;
            held[(c, c)] = 1.0;
        }
        let mut power = StateMatrix::identity();
        let (mut g, mut h) = (Vec::with_capacity(steps + 1), Vec::with_capacity(steps));
        for _ in 0..=steps {
            g.push(held + power * free);
            h.push(-gain * power * free);
            power = phi * power;
        }
        h.truncate(steps);
        let mut rows = Vec::new();
        for j in 1..=steps {
            let sampled = j <= DENSE_STEPS || j % STRIDE == 0 || j == steps;
            // Angles (and rate or velocity bounds) peak between samples: every step.
            let comps: Vec<usize> = match (j < steps, sampled) {
                (false, _) => (0..N_STATES).collect(),
                (true, true) => inter.to_vec(),
                (true, false) => inter.iter().copied().filter(|&c| c >= 3).collect(),
            };
            for c in comps {
                rows.push(TailKind::State { j, c, upper: true });
                rows.push(TailKind::State { j, c, upper: false });
            }
            if !sampled {
                continue;
            }
            for m in 0..N_INPUTS {
                rows.push(TailKind::Input { j: j - 1, m, upper: true });
                rows.push(TailKind::Input { j: j - 1, m, upper: false });
            }
            rows.extend((0..planes).map(|slot| TailKind::Plane { j, slot }));
        }
        Self { gain, steps, rows, held, corridor_g: g.clone(), along: Sensitivities { g, h } }
    }

    /// Number of QP rows.
    pub(super) fn n_rows(&self) -> usize {
        self.rows.len()
    }

    /// Writes every tail row into `layout` for the bounds `lo`/`hi` (states, steps `0..=N`) and
    /// `u_lo`/`u_hi` (inputs, `0..N`), the corridor of step `T` in `position` and the nominal
    /// `(x̄, ū)` (its tail rolled out by [`Self::roll`]), linearised along that tail on
    /// `predictor` (see [`Self::linearise_along`]).
    pub(super) fn write_rows(
        &mut self,
        predictor: &Predictor,
        layout: &mut QpLayout,
        position: &PositionConstraints,
        (lo, hi): (&[State], &[State]),
        (u_lo, u_hi): (&[Input], &[Input]),
        (x_nom, u_nom): (&[State], &[Input]),
    ) {
        self.linearise_along(predictor, (x_nom, u_nom), (u_lo, u_hi));
        let (t, sigma) = (layout.t, layout.sigma);
        let (gm, hm) = (&self.along.g, &self.along.h);
        let g_row = |j: usize, c: usize| -> [f64; N_STATES] { std::array::from_fn(|s| gm[j][(c, s)]) };
        for (k, kind) in self.rows.iter().enumerate() {
            let row = match *kind {
                TailKind::State { j, c, upper } => {
                    let beta = if upper { hi[t + j][c] } else { -lo[t + j][c] };
                    signed(g_row(j, c), beta, x_nom[t + j][c], upper)
                }
                TailKind::Input { j, m, upper } => {
                    let h: [f64; N_STATES] = std::array::from_fn(|s| hm[j][(m, s)] / sigma);
                    let beta = if upper { u_hi[t + j][m] } else { -u_lo[t + j][m] } / sigma;
                    signed(h, beta, u_nom[t + j][m] / sigma, upper)
                }
                TailKind::Plane { j, slot } => {
                    let p = &x_nom[t + j];
                    match position.tail_plane(t + j, slot) {
                        Some(plane) => {
                            let g = &self.corridor_g[j];
                            let rows: [[f64; N_STATES]; 3] =
                                std::array::from_fn(|c| std::array::from_fn(|s| g[(c, s)]));
                            TailRow {
                                w: std::array::from_fn(|s| (0..3).map(|c| plane.a[c] * rows[c][s]).sum()),
                                beta: plane.beta,
                                nominal: (0..3).map(|c| plane.a[c] * p[c]).sum(),
                            }
                        }
                        None => {
                            TailRow { w: g_row(j, 0), beta: hi[t + j][0] + EMPTY_SLOT_SLACK_M, nominal: p[0] }
                        }
                    }
                }
            };
            layout.set_tail(k, row);
        }
    }

    /// The QP's prediction of the tail for the state `x_t` at `T`, about the nominal tail
    /// `x_nom[T..]`: `x̄(T+j) + G_j (x_t - x̄(T))`, `j = 1..=M`.
    pub(super) fn predict<'a>(&'a self, x_nom: &'a [State], x_t: &State) -> impl Iterator<Item = State> + 'a {
        let t = x_nom.len() - 1 - self.steps;
        let dx = x_t - x_nom[t];
        (1..=self.steps).map(move |j| x_nom[t + j] + self.along.g[j] * dx)
    }

    /// Rolls the braking law out on `predictor` from `x[t]`: `x[t+1..=t+M]`, `u[t..t+M]`, the
    /// inputs clamped to `u_lo`/`u_hi`.
    pub(super) fn roll(
        &self,
        predictor: &Predictor,
        t: usize,
        (x, u): (&mut [State], &mut [Input]),
        (u_lo, u_hi): (&[Input], &[Input]),
        u_hover: &Input,
    ) {
        let hold = hold_of(&x[t]);
        for i in t..t + self.steps {
            let mut e = x[i] - hold;
            e[StateIndex::YAW] = wrap_angle(e[StateIndex::YAW]);
            u[i] = (u_hover - self.gain * e).sup(&u_lo[i]).inf(&u_hi[i]);
            x[i + 1] = predictor.step(&x[i], &u[i]);
        }
    }

    /// The tail's derivatives with respect to `x(T)` along the nominal's tail `x̄[T..]`,
    /// `ū[T..]` (as [`Self::roll`] left it), by the chain rule through `predictor`'s step
    /// Jacobians and the law (a motor at a limit of `u_lo`/`u_hi` does not move): what the rows
    /// and [`Self::predict`] use from then on.
    pub(super) fn linearise_along(
        &mut self,
        predictor: &Predictor,
        (x_nom, u_nom): (&[State], &[Input]),
        (u_lo, u_hi): (&[Input], &[Input]),
    ) {
        let t = x_nom.len() - 1 - self.steps;
        let along = &mut self.along;
        along.g.clear();
        along.h.clear();
        along.g.push(StateMatrix::identity());
        for i in t..t + self.steps {
            // d u(T+j) / d x(T) = -K_f (G_j - S), nothing on a motor at its limit.
            let g = along.g[i - t];
            let mut h = -self.gain * (g - self.held);
            for m in 0..N_INPUTS {
                if u_nom[i][m] <= u_lo[i][m] || u_nom[i][m] >= u_hi[i][m] {
                    h.row_mut(m).fill(0.0);
                }
            }
            let (_, a, b) = predictor.step_with_jacobians(&x_nom[i], &u_nom[i]);
            along.g.push(a * g + b * h);
            along.h.push(h);
        }
    }
}

/// `value + w'δx <= beta` for an upper bound, `-(value + w'δx) <= beta` for a lower one.
fn signed(w: [f64; N_STATES], beta: f64, value: f64, upper: bool) -> TailRow {
    if upper {
        TailRow { w, beta, nominal: value }
    } else {
        TailRow { w: w.map(|v| -v), beta, nominal: -value }
    }
}

#[cfg(test)]
mod test {
    use super::*;
    use crate::Linearisation;
    use safeflight_vehicle::{QuadrotorModel, VehicleParams};
    use std::sync::Arc;

    /// The largest difference, over the tail, between the finite-difference derivative of the
    /// nonlinear braking rollout from `x0` and the rows' (`G_j`: along the rollout with
    /// `along`, on the hover linearisation without), relative to the largest entry of `G_j`.
    fn sensitivity_error(x0: State, along: bool) -> f64 {
        let model = Arc::new(QuadrotorModel::new(VehicleParams::crazyflie2()));
        let ts = crate::FilterSettings::default().terminal;
        let (a, b) = model.hover_discrete_jacobians(0.02);
        let gain = crate::lqr::discrete_lqr_gain(&a, &b, &ts.braking_q, ts.braking_r).unwrap();
        let m = ts.braking_steps;
        let mut tail = BrakingTail::new(gain, m, (&a, &b), &[0, 1, 2, 6, 7, 8], 0);
        let hover_g = tail.along.g.clone();
        let predictor = Predictor::new(Linearisation::Trajectory, model.clone(), 0.02);
        let (u_lo, u_hi) = (vec![Input::repeat(0.0); m], vec![Input::repeat(1.0); m]);
        let u_hover = model.hover_input();
        let roll = |tail: &BrakingTail, x0: State| {
            let (mut x, mut u) = (vec![x0; m + 1], vec![u_hover; m]);
            tail.roll(&predictor, 0, (&mut x, &mut u), (&u_lo, &u_hi), &u_hover);
            (x, u)
        };
        let (base, base_u) = roll(&tail, x0);
        if along {
            tail.linearise_along(&predictor, (&base, &base_u), (&u_lo, &u_hi));
        }
        let mut worst: f64 = 0.0;
        for c in [3, 4, 5, 6, 7, 9, 10] {
            let h = 1e-6;
            let mut x1 = x0;
            x1[c] += h;
            let (moved, _) = roll(&tail, x1);
            for (j, predicted) in (1..=m).zip(tail.predict(&base, &x1)) {
                let lin = (predicted - base[j]) / h;
                let fd = (moved[j] - base[j]) / h;
                worst = worst.max((fd - lin).amax() / hover_g[j].amax());
            }
        }
        worst
    }

    #[test]
    fn the_rows_are_the_derivative_of_the_braking_rollout_at_hover() {
        let mut x0 = State::zeros();
        x0[2] = 1.0;
        for along in [false, true] {
            let err = sensitivity_error(x0, along);
            assert!(err < 1e-3, "along {along}: relative error {err:.3e}");
        }
    }

    /// In motion the hover-linear sensitivity misses cross-couplings of up to 7 % (the yaw
    /// turns the tilt's acceleration, the thrust acts along the tilted axis); the one along the
    /// rollout is its derivative (to the finite difference's accuracy).
    #[test]
    fn in_motion_the_rows_along_the_rollout_are_its_derivative() {
        let mut x0 = State::zeros();
        x0[2] = 1.0;
        x0[3] = 0.25;
        x0[4] = -0.2;
        x0[5] = 0.07;
        x0[StateIndex::PITCH] = -0.03;
        x0[StateIndex::YAW] = 0.05;
        let hover = sensitivity_error(x0, false);
        let along = sensitivity_error(x0, true);
        println!("relative error in motion: hover-linear {hover:.3e}, along the rollout {along:.3e}");
        assert!(hover > 0.01 && hover < 0.1, "hover-linear: {hover:.3e}");
        assert!(along < 1e-4, "along the rollout: {along:.3e}");
    }
}
