//! One step's search for a certified plan: `u_des` itself, then the sequential QP around a
//! nominal, each QP through one seam ([`PredictiveFilter::solve_qp`]) that tries the dual
//! active-set method and hands over to Clarabel.

use super::shooting::{Relinearise, SqpProgress};
use super::{FilterRequest, PredictiveFilter, QpAnswer};
use crate::active_set::GiveUp;
use crate::backup::Plan;
use crate::outcome::{FilterOutcome, FilterStatus};
use crate::qp_layout::Row;
use nalgebra::Vector3;
use safeflight_vehicle::{Input, N_INPUTS, N_STATES, StateIndex};
use std::time::Instant;

/// The dual active-set method's feasibility tolerance (QP units).
const ACTIVE_SET_TOL: f64 = 1e-10;

/// Proximal iterations of the active-set method on the exact eq. 7 before Clarabel takes over.
const PROX_ITERATIONS: usize = 60;

/// Proximal iterations of a provisional QP (see [`Effort::Provisional`]).
const PROVISIONAL_PROX_ITERATIONS: usize = 8;

/// The proximal iterations stop when `u(0)` moves less than this between two of them \[N\].
const PROX_TOL_N: f64 = 1e-8;

/// A QP solution that changes an input of its nominal by more than this \[N\] is checked on a
/// rollout with Jacobians (see `sequential_qp`): on the problems recorded with `record-problems
/// --manoeuvre diagonal-climb --seed 1`, 1431 of the 1438 such plans failed their check, against
/// 186 of the 626 closer ones (zig-zag: 2099 of 2111 against 85 of 511). Only time depends on it.
const FAR_STEP_N: f64 = 1e-4;

/// The largest Jacobian entry outside the QP's pattern that the filter accepts.
const DROPPED_TOL: f64 = 1e-9;

impl PredictiveFilter {
    /// The last accepted active set, one step later: each row moved one step earlier, plus the
    /// terminal rows as they were.
    pub(super) fn shifted_active_rows(&self) -> Vec<usize> {
        let t = self.settings.horizon;
        let mut out = Vec::new();
        for &(row, obstacle) in &self.active_rows {
            if let (Row::Plane { i, .. }, Some(o)) = (row, obstacle) {
                // The plane against the same obstacle one step earlier (and at T, at T).
                if i >= 2 {
                    out.extend(self.position.plane_row_for(&self.layout, i - 1, o));
                }
                if i == t {
                    out.extend(self.position.plane_row_for(&self.layout, t, o));
                }
                continue;
            }
            let shifted = match row {
                Row::InputUpper { i, m } if i >= 1 => Some(Row::InputUpper { i: i - 1, m }),
                Row::InputLower { i, m } if i >= 1 => Some(Row::InputLower { i: i - 1, m }),
                Row::StateUpper { i, c } if i >= 2 => Some(Row::StateUpper { i: i - 1, c }),
                Row::StateLower { i, c } if i >= 2 => Some(Row::StateLower { i: i - 1, c }),
                _ => None,
            };
            if let Some(k) = shifted.and_then(|r| self.layout.row_index(&r)) {
                out.push(k);
            }
            if matches!(row, Row::StateUpper { i, .. } | Row::StateLower { i, .. } if i == t)
                || matches!(row, Row::Tail { .. })
            {
                out.extend(self.layout.row_index(&row));
            }
        }
        out.sort_unstable();
        out.dedup();
        out
    }

    pub(super) fn certify_or_solve(&mut self, req: &FilterRequest<'_>, started: Instant) -> FilterOutcome {
        let (x, u_des) = (req.state, req.u_des);
        if self.settings.certify_desired_first && self.desired_rollout_is_safe(req.free_space, x, u_des) {
            self.accept_nominal_as_plan();
            return self.outcome(*u_des, u_des, FilterStatus::DesiredCertified, 0, 0, None, started);
        }
        let mut tally = Tally::default();
        let mut failure = None;
        let nominals = if self.settings.retry_nominals { &NOMINALS[..] } else { &NOMINALS[..1] };
        for &nominal in nominals {
            match self.sequential_qp(req, nominal, &mut tally, 0.0) {
                Ok(status) => return self.solved_outcome(u_des, status, &tally, started),
                Err(status) => {
                    failure.get_or_insert(status);
                }
            }
        }
        if let Some(status) = self.tightened_retry(req, &mut tally) {
            return self.solved_outcome(u_des, status, &tally, started);
        }
        let status = failure.unwrap_or(FilterStatus::NotVerified);
        self.fallback(x, u_des, status, tally.iterations, tally.solves, started)
    }

    /// The outcome of a step whose plan a sequential QP accepted: its first input, and Clarabel's
    /// time only if Clarabel solved one of the step's QPs.
    fn solved_outcome(
        &self,
        u_des: &Input,
        status: FilterStatus,
        tally: &Tally,
        started: Instant,
    ) -> FilterOutcome {
        let u0 = self.plan.as_ref().expect("a sequential QP accepted a plan").inputs[0];
        let mut out = self.outcome(u0, u_des, status, tally.iterations, tally.solves, None, started);
        if !tally.clarabel {
            out.qp_time_us = 0.0;
        }
        out
    }

    /// The last try before a fallback (see [`crate::FilterSettings::tightened_retry`]): the
    /// sequential QP from the shifted plan with the bounds tightened by `ρ` of their half
    /// widths, where a plan's linearisation error up to that much still keeps the true bounds
    /// on its rollout (then, if it finds nothing, by the other multiples of `ρ` in
    /// [`TIGHTENED_FIRST`]); then from each accepted plan with that tightening times
    /// [`TIGHTENED_STEPS`], down to the exact bounds, while the QPs converge. From a certified plan, a QP plan that fails
    /// its check is not only the next linearisation point: the longest certified step towards
    /// it is taken first (see [`Self::certified_step_towards`]), so the plan's cost only goes
    /// down. `Some` with the status of the last plan accepted (that plan is the filter's),
    /// `None` when none was.
    fn tightened_retry(&mut self, req: &FilterRequest<'_>, tally: &mut Tally) -> Option<FilterStatus> {
        let rho = self.settings.tightened_retry;
        if rho <= 0.0 {
            return None;
        }
        let first = TIGHTENED_FIRST
            .iter()
            .map(|f| (f * rho).min(MAX_TIGHTENING))
            .find(|&tightening| self.sequential_qp(req, Nominal::ShiftedPlan, tally, tightening).is_ok())?;
        let mut status = FilterStatus::SolvedTightened;
        for factor in TIGHTENED_STEPS {
            match self.sequential_qp(req, Nominal::AcceptedPlan, tally, first * factor) {
                Ok(exact) if factor == 0.0 => status = exact,
                Ok(_) => {}
                Err(_) => break,
            }
        }
        Some(status)
    }

    /// The active set of this step's accepted plan, as row indices of the current layout.
    fn accepted_active_rows(&self) -> Vec<usize> {
        let mut out = Vec::new();
        for &(row, obstacle) in &self.active_rows {
            match (row, obstacle) {
                (Row::Plane { i, .. }, Some(o)) => {
                    out.extend(self.position.plane_row_for(&self.layout, i, o))
                }
                (Row::Plane { .. }, None) => {}
                _ => out.extend(self.layout.row_index(&row)),
            }
        }
        out.sort_unstable();
        out.dedup();
        out
    }

    /// The sequential QP from `nominal`: up to `max_qp_solves` QPs, each linearised around the
    /// rollout of the last one, until a plan passes its certificate on the rollout. The QPs'
    /// bounds on the angles, rates and velocities are tightened by `tightening` of their half
    /// widths (the certificate keeps the true ones). On success the plan is the filter's and
    /// the status says which solver found it.
    fn sequential_qp(
        &mut self,
        req: &FilterRequest<'_>,
        nominal: Nominal,
        tally: &mut Tally,
        tightening: f64,
    ) -> Result<FilterStatus, FilterStatus> {
        let (x, space) = (req.state, req.free_space);
        self.qp_lo.copy_from_slice(&self.x_lo);
        self.qp_hi.copy_from_slice(&self.x_hi);
        if tightening > 0.0 {
            for (lo, hi) in self.qp_lo.iter_mut().zip(self.qp_hi.iter_mut()) {
                for c in StateIndex::VEL..N_STATES {
                    let half = 0.5 * (hi[c] - lo[c]);
                    if half.is_finite() {
                        lo[c] += tightening * half;
                        hi[c] -= tightening * half;
                    }
                }
            }
        }
        let (mut dropped, mut guess) = match nominal {
            Nominal::ShiftedPlan => (self.rollout(None, x, None, true), self.shifted_active_rows()),
            Nominal::AcceptedPlan => (self.rollout(None, x, None, true), self.accepted_active_rows()),
            Nominal::HoverHold => (self.rollout(Some(&Plan::hold(x)), x, None, true), Vec::new()),
            Nominal::RelaxedTerminal => (self.rollout(Some(&Plan::hold(x)), x, None, true), Vec::new()),
        };
        self.set_corridors(space);
        if nominal == Nominal::RelaxedTerminal {
            for factor in RELAXED_TERMINAL_FACTORS {
                dropped = self.relaxed_terminal_nominal(req, factor, tally)?;
                self.set_corridors(space);
            }
        }
        // Whether the next QP must be solved exactly (a plan that is not the QP's minimiser
        // passed its check: the minimiser, linearised there, comes next).
        let mut need_exact = false;
        let mut progress = SqpProgress::new(self.settings.sqp_shooting);
        let max_solves = self.settings.max_qp_solves;
        for solve in 1..=max_solves {
            tally.solves += 1;
            self.set_qp_vectors(req);
            let effort = if need_exact || solve == max_solves { Effort::Exact } else { Effort::Provisional };
            let answer = self.solve_qp(&guess, effort)?;
            tally.iterations += answer.iterations;
            tally.clarabel |= answer.clarabel;
            let z = &answer.z;
            let (eq, ineq) = if dropped == 0.0 {
                self.layout.violation_by_steps(z, &self.jac)
            } else {
                self.sync_qp_dynamics();
                self.layout.violation(z)
            };
            let tol = self.settings.accept_tol;
            if !(z.iter().all(|v| v.is_finite()) && eq <= tol && ineq <= tol && dropped <= DROPPED_TOL) {
                return Err(FilterStatus::SolutionRejected);
            }
            let qp_plan = self.plan_of(z, x);
            // Verify on the prediction model itself; if that fails, the same rollout with
            // Jacobians is the next nominal. A plan far from its linearisation point almost
            // never passes (the linearisation error grows with the square of the step), so its
            // check computes the Jacobians at once instead of rolling the plan out twice (the
            // linearisation point is kept for a multiple-shooting step).
            let far = solve < max_solves && self.input_step_n(z) > FAR_STEP_N;
            let last_point = far.then(|| (self.lin_x.clone(), self.lin_u.clone()));
            let rolled_dropped = self.rollout(Some(&qp_plan), x, None, far);
            let certified = self.rollout_is_certified(space);
            if certified && answer.exact {
                self.accept_nominal_as_plan();
                self.active_rows = answer
                    .active
                    .iter()
                    .map(|&k| (self.layout.rows[k], self.position.row_obstacle(&self.layout, k)))
                    .collect();
                return Ok(answer.status);
            }
            need_exact |= certified;
            if nominal == Nominal::AcceptedPlan && !certified && solve < max_solves {
                // From a certified plan, a failed QP plan still points to a lower cost: the
                // longest certified step towards it is the next plan and linearisation point.
                if let Some(rolled) = self.certified_step_towards(&qp_plan, req) {
                    dropped = rolled;
                    progress = SqpProgress::new(self.settings.sqp_shooting);
                    self.set_corridors(space);
                    guess = answer.active;
                    continue;
                }
            }
            if solve < max_solves {
                if self.settings.sqp_back_off {
                    self.back_off(&qp_plan);
                }
                dropped = match (progress.next(|| self.rollout_violation(), certified), last_point) {
                    (Relinearise::Rollout, Some(_)) => rolled_dropped,
                    (Relinearise::Rollout, None) => self.rollout(Some(&qp_plan), x, None, true),
                    (Relinearise::Shooting { step }, last_point) => {
                        if let Some((lin_x, lin_u)) = last_point {
                            (self.lin_x, self.lin_u) = (lin_x, lin_u);
                        }
                        self.linearise_at(&qp_plan, x, step)
                    }
                };
                self.set_corridors(space);
                guess = answer.active;
            }
        }
        Err(FilterStatus::NotVerified)
    }

    /// The longest of the steps [`CERTIFIED_STEPS`] from the filter's plan (certified this
    /// step) towards `target` whose rollout (with Jacobians) is certified: that rollout becomes
    /// the filter's plan, and what it dropped from the QP's pattern is returned. `None` (the
    /// plan kept) when no step certifies. Since the target's `u(0)` costs no more than the
    /// plan's and the cost is convex, each such step lowers the cost or keeps it.
    fn certified_step_towards(&mut self, target: &Plan, req: &FilterRequest<'_>) -> Option<f64> {
        let from = self.plan.clone().expect("a plan exists during a step");
        let t = self.settings.horizon;
        for alpha in CERTIFIED_STEPS {
            let blend = Plan {
                inputs: (0..t)
                    .map(|i| from.inputs[i] + alpha * (target.inputs[i] - from.inputs[i]))
                    .collect(),
                states: from.states.iter().zip(&target.states).map(|(a, b)| a + alpha * (b - a)).collect(),
                cursor: 0,
            };
            let dropped = self.rollout(Some(&blend), req.state, None, true);
            if self.rollout_is_certified(req.free_space) {
                self.accept_nominal_as_plan();
                return Some(dropped);
            }
        }
        None
    }

    /// The largest change of an input the QP solution `z` makes to its nominal \[N\].
    fn input_step_n(&self, z: &[f64]) -> f64 {
        let n_u = N_INPUTS * self.settings.horizon;
        z[..n_u].iter().fold(0.0, |m: f64, v| m.max(v.abs())) * self.layout.sigma
    }

    /// The plan of the QP whose terminal set is widened `factor` times (the
    /// angles no wider than C), rolled out with Jacobians as the next nominal: a step of a
    /// homotopy towards a plan that reaches the true terminal set, when no linearisation at
    /// hand reaches it (braking hard with the yaw-roll couplings, say). Returns what the
    /// rollout dropped from the QP's pattern.
    fn relaxed_terminal_nominal(
        &mut self,
        req: &FilterRequest<'_>,
        factor: f64,
        tally: &mut Tally,
    ) -> Result<f64, FilterStatus> {
        // The terminal set's step: `T`, or the end of the braking tail.
        let t = self.settings.horizon + self.settings.tail_steps();
        let (lo, hi) = (self.qp_lo[t], self.qp_hi[t]);
        let b = &self.settings.bounds;
        let cap = [b.roll_rad, b.pitch_rad, b.yaw_rad];
        for c in 3..N_STATES {
            let (mid, half) = (0.5 * (hi[c] + lo[c]), 0.5 * (hi[c] - lo[c]));
            let mut wide = half * factor;
            if (StateIndex::ROLL..=StateIndex::YAW).contains(&c) {
                wide = wide.min(cap[c - StateIndex::ROLL]).max(half);
            }
            if wide.is_finite() {
                self.qp_lo[t][c] = mid - wide;
                self.qp_hi[t][c] = mid + wide;
            }
        }
        tally.solves += 1;
        self.set_qp_vectors(req);
        let answer = self.solve_qp(&[], Effort::Provisional);
        self.qp_lo[t] = lo;
        self.qp_hi[t] = hi;
        let answer = answer?;
        tally.iterations += answer.iterations;
        tally.clarabel |= answer.clarabel;
        let z = &answer.z;
        let plan = self.plan_of(z, req.state);
        Ok(self.rollout(Some(&plan), req.state, None, true))
    }

    /// Writes the QP's vectors for the current nominal and bounds.
    fn set_qp_vectors(&mut self, req: &FilterRequest<'_>) {
        let (lo, hi) = match &self.lead {
            None => (&self.qp_lo[..], &self.qp_hi[..]),
            Some(lead) => {
                // Bounds on the model's angles that keep the plant's inside `qp_lo`/`qp_hi`,
                // with the lead taken at the nominal (it changes by h/2 per rad/s of rate the
                // QP moves away from it, covered by the margins and the check).
                for i in 0..self.nom_x.len() {
                    let d = if i == 0 { Vector3::zeros() } else { lead.angles(&self.nom_x[i]) };
                    self.model_lo[i] = self.qp_lo[i];
                    self.model_hi[i] = self.qp_hi[i];
                    for a in 0..3 {
                        self.model_lo[i][StateIndex::ROLL + a] -= d[a];
                        self.model_hi[i][StateIndex::ROLL + a] -= d[a];
                    }
                }
                (&self.model_lo[..], &self.model_hi[..])
            }
        };
        if let Some(tail) = &mut self.tail {
            let bounds = (lo, hi);
            let nominal = (&self.nom_x[..], &self.nom_u[..]);
            let limits = (&self.u_lo[..], &self.u_hi[..]);
            tail.write_rows(&self.predictor, &mut self.layout, &self.position, bounds, limits, nominal);
        }
        self.layout.set_vectors(
            &self.nom_x,
            &self.nom_u,
            lo,
            hi,
            &self.u_lo,
            &self.u_hi,
            req.u_des,
            &self.u_hover,
            req.reference,
        );
    }

    /// The plan of the QP solution `z` from the measured state `x`: its `T` inputs, and the states
    /// the QP predicts for the horizon and the braking tail (which [`Self::back_off`] compares
    /// with the rollout), as the plant will report them.
    fn plan_of(&self, z: &[f64], x: &safeflight_vehicle::State) -> Plan {
        let t = self.settings.horizon;
        let inputs: Vec<Input> = (0..t).map(|i| self.layout.input(z, &self.nom_u[i], i)).collect();
        let mut states = Vec::with_capacity(self.nom_x.len());
        states.push(*x);
        states.extend((1..=t).map(|i| self.layout.state(z, &self.nom_x[i], i)));
        if let Some(tail) = &self.tail {
            let x_t = states[t];
            states.extend(tail.predict(&self.nom_x, &x_t));
        }
        if let Some(lead) = &self.lead {
            // As the plant will report them (the rollout's feedback compares them with the
            // plant's view of its own states).
            for x in states.iter_mut().skip(1) {
                *x = lead.plant_state(x);
            }
        }
        Plan { inputs, states, cursor: 0 }
    }

    /// One QP, the one held in the layout: the dual active-set method first (exact when it
    /// returns), warm-started from `guess`; Clarabel when it gives up (step budget, infeasible,
    /// degenerate, multi-step cost).
    ///
    /// Without a tail term in the cost (the exact eq. 7: `u(0)` closest to `u_des` among all
    /// certified plans, the tail left free), the active-set method runs proximal-point
    /// iterations on the tail: each QP adds `PROX_WEIGHT/2 ||ũ_tail - c||^2` with `c` the last
    /// iterate's tail, which converges to a minimiser of the exact problem (the tail term
    /// vanishes at the fixed point); it stops when `u(0)` moves less than `PROX_TOL_N` or lies
    /// within `PROX_TOL_N` of `u_des` (a zero cost: nothing is lower), and hands over to
    /// Clarabel (which solves the exact problem directly) after `PROX_ITERATIONS`. Only the
    /// linear term changes between two iterations, so the active-set method keeps its active
    /// set and factor ([`crate::active_set::DualActiveSet::resolve`]).
    ///
    /// With [`Effort::Provisional`] (a plan that will only be checked and, if it fails, serve
    /// as the next linearisation point) the proximal iterations stop after
    /// `PROVISIONAL_PROX_ITERATIONS` and return their last iterate, marked not exact, instead
    /// of handing over to Clarabel.
    fn solve_qp(&mut self, guess: &[usize], effort: Effort) -> Result<QpAnswer, FilterStatus> {
        if self.settings.active_set_shortcut {
            let budget = self.settings.active_set_max_iter * self.settings.horizon.div_ceil(20);
            let exact = self.layout.exact_tail;
            let n_tail = 4 * (self.settings.horizon - 1);
            let mut center = vec![0.0; n_tail];
            let mut last_u0: Option<[f64; 4]> = None;
            let iterations = match (exact, effort) {
                (false, _) => 1,
                (true, Effort::Exact) => PROX_ITERATIONS,
                (true, Effort::Provisional) => PROVISIONAL_PROX_ITERATIONS,
            };
            for it in 0..iterations {
                if exact {
                    self.layout.set_prox_center(Some(&center));
                }
                // Only the proximal centre (the linear term) changed since the last iteration:
                // the active-set method keeps its factor.
                let sol = if it == 0 {
                    self.active_set.solve(&self.layout, &self.jac, guess, budget, ACTIVE_SET_TOL)
                } else {
                    self.active_set.resolve(&self.layout, &self.jac, budget, ACTIVE_SET_TOL)
                };
                self.active_set_steps += self.active_set.steps_taken();
                let sol = match sol {
                    Ok(sol) => sol,
                    // The dual method's infeasibility is a certificate (a violated row no
                    // combination of the active ones can lift): Clarabel would only confirm it.
                    Err(GiveUp::Infeasible) => {
                        self.layout.set_prox_center(None);
                        return Err(FilterStatus::Infeasible);
                    }
                    Err(_) => break,
                };
                let u0 = [sol.z[0], sol.z[1], sol.z[2], sol.z[3]];
                let moved = last_u0.map_or(f64::INFINITY, |l| {
                    (0..4).map(|m| (u0[m] - l[m]).abs()).fold(0.0, f64::max) * self.layout.sigma
                });
                let active: Vec<usize> = sol.active.iter().map(|(k, _)| *k).collect();
                // `u(0) = u_des` (the first-input cost's target, `-q`) is the minimiser whatever
                // the tail: no proximal iteration can lower a zero cost.
                let at_target =
                    (0..4).all(|m| (u0[m] + self.layout.q[m]).abs() * self.layout.sigma <= PROX_TOL_N);
                let converged = !exact || moved <= PROX_TOL_N || at_target;
                if converged || (effort == Effort::Provisional && it + 1 == iterations) {
                    self.layout.set_prox_center(None);
                    return Ok(QpAnswer {
                        z: sol.z,
                        status: FilterStatus::SolvedByActiveSet,
                        active,
                        iterations: 0,
                        clarabel: false,
                        exact: converged,
                    });
                }
                last_u0 = Some(u0);
                center.copy_from_slice(&sol.z[4..4 + n_tail]);
            }
            if exact {
                self.layout.set_prox_center(None);
            }
        }
        self.solve_by_clarabel()
    }
}

/// Where a sequential QP starts from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Nominal {
    /// The last certified plan shifted by one step, tracked with the ancillary LQR (the backup).
    ShiftedPlan,
    /// A hover hold from the measured state: what a filter without a plan starts from. Tried
    /// when the shifted plan's linearisation loses a plan that exists (after a disturbance, a
    /// manoeuvre the last plan did not foresee).
    HoverHold,
    /// The hover hold, then the plan of a QP with a wider terminal set (see
    /// [`PredictiveFilter::relaxed_terminal_nominal`]).
    RelaxedTerminal,
    /// The plan this step accepted already (a step of the tightened retry), from its start.
    AcceptedPlan,
}

/// The nominals a step tries, in order.
const NOMINALS: [Nominal; 3] = [Nominal::ShiftedPlan, Nominal::HoverHold, Nominal::RelaxedTerminal];

/// How many times wider the terminal sets of [`Nominal::RelaxedTerminal`]'s first QPs are, in
/// turn (each QP linearised around the rollout of the last).
const RELAXED_TERMINAL_FACTORS: [f64; 7] = [8.0, 5.0, 3.5, 2.5, 1.8, 1.35, 1.1];

/// The tightened retry's first sequential QP: its tightening in multiples of
/// `tightened_retry`, tried in turn until one certifies a plan (at most [`MAX_TIGHTENING`]).
/// Which one does is not monotone in the tightening: on the fixture, three copies of it with
/// the states moved by 1e-6 and ten sets recorded with `record-problems`, the replay with the
/// second and third certified 0-7 problems a set more than with the first alone (24 in all).
const TIGHTENED_FIRST: [f64; 3] = [1.0, 0.3, 3.0];

/// The largest tightening, a fraction of each bound's half width.
const MAX_TIGHTENING: f64 = 0.5;

/// The tightened retry's tightenings after its first, as fractions of the first: each QP
/// sequence starts from the last one's plan, the last keeps the exact bounds.
const TIGHTENED_STEPS: [f64; 3] = [0.1, 0.01, 0.0];

/// The steps [`PredictiveFilter::certified_step_towards`] tries, longest first.
const CERTIFIED_STEPS: [f64; 3] = [0.5, 0.25, 0.125];

/// How exactly [`PredictiveFilter::solve_qp`] must solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Effort {
    /// The QP's minimiser (proximal iterations to convergence, then Clarabel).
    Exact,
    /// A plan to check and linearise around: at most `PROVISIONAL_PROX_ITERATIONS` proximal
    /// iterations.
    Provisional,
}

/// What a step's QPs cost.
#[derive(Clone, Copy, Debug, Default)]
struct Tally {
    iterations: u32,
    solves: usize,
    clarabel: bool,
}
