//! Rollouts of the prediction model and the checks on them: the certificate of every plan.

use super::PredictiveFilter;
use crate::backup::Plan;
use safeflight_free_space::FreeSpace;
use safeflight_vehicle::{Input, N_STATES, State, StateIndex};

/// Over-correction of [`PredictiveFilter::back_off`]: the next QP's linearisation error at a
/// violated bound is about the last one (a little less, as the nominal moves closer).
const BACK_OFF_GAIN: f64 = 1.25;

impl PredictiveFilter {
    /// Rolls the prediction model out from `x` following `plan` (from its cursor): `first` (or
    /// the plan's input) at step 0, then the plan's inputs with feedback towards its states, then
    /// the backup's end (see `backup`); inputs clamped to the tightened U; then the braking tail
    /// from `x(T)`.
    /// With `jacobians`, writes the step Jacobians of the horizon into the QP. Returns the
    /// largest Jacobian entry outside the pattern.
    pub(super) fn rollout(
        &mut self,
        plan: Option<&Plan>,
        x: &State,
        first: Option<&Input>,
        jacobians: bool,
    ) -> f64 {
        match plan {
            Some(p) => self.rollout_with(p, x, first, jacobians),
            None => {
                let p = self.plan.take().expect("plan exists during a step");
                let dropped = self.rollout_with(&p, x, first, jacobians);
                self.plan = Some(p);
                dropped
            }
        }
    }

    pub(super) fn rollout_with(
        &mut self,
        plan: &Plan,
        x: &State,
        first: Option<&Input>,
        jacobians: bool,
    ) -> f64 {
        self.nom_x[0] = *x;
        let mut dropped: f64 = 0.0;
        for i in 0..self.settings.horizon {
            let xi = self.nom_x[i];
            let u = match (i, first) {
                (0, Some(u)) => *u,
                // The feedback acts on what the plant reports, as it will in the plant.
                _ => plan
                    .input(i, &self.plant_view(&xi), &self.k, &self.u_hover)
                    .sup(&self.u_lo[i])
                    .inf(&self.u_hi[i]),
            };
            self.nom_u[i] = u;
            self.nom_x[i + 1] = if jacobians {
                self.lin_x[i] = xi;
                self.lin_u[i] = u;
                let (next, a, b) = self.predictor.step_with_jacobians(&xi, &u);
                dropped = dropped.max(self.layout.dropped(i, &a, &b));
                self.jac[i] = (a, b);
                self.qp_dynamics_stale = true;
                next
            } else {
                self.predictor.step(&xi, &u)
            };
        }
        self.roll_tail();
        dropped
    }

    /// The braking tail's rollout from `nom_x[T]` into the rest of `nom_x`/`nom_u`.
    pub(super) fn roll_tail(&mut self) {
        if let Some(tail) = &self.tail {
            let t = self.settings.horizon;
            let limits = (&self.u_lo[..], &self.u_hi[..]);
            tail.roll(&self.predictor, t, (&mut self.nom_x, &mut self.nom_u), limits, &self.u_hover);
        }
    }

    /// Writes the Jacobians of the current nominal into the QP's `A`, if it lags behind (only
    /// Clarabel and the sparse violation check read `A`: most steps never need it).
    pub(super) fn sync_qp_dynamics(&mut self) {
        if self.qp_dynamics_stale {
            for (i, (a, b)) in self.jac.iter().enumerate() {
                self.layout.set_dynamics(i, a, b);
            }
            self.qp_dynamics_stale = false;
        }
    }

    /// Rolls the prediction model out from `x` with `u_des` first, then the backup with feedback
    /// (as [`Self::rollout`]), stopping at the first input or state outside the tightened
    /// constraints: whether the whole rollout is safe (then `nom_x`/`nom_u` hold it).
    pub(super) fn desired_rollout_is_safe(&mut self, space: &FreeSpace, x: &State, u_des: &Input) -> bool {
        let plan = self.plan.take().expect("plan exists during a step");
        self.nom_x[0] = *x;
        let mut safe = true;
        for i in 0..self.settings.horizon {
            let xi = self.nom_x[i];
            let u = if i == 0 {
                *u_des
            } else {
                plan.input(i, &self.plant_view(&xi), &self.k, &self.u_hover)
                    .sup(&self.u_lo[i])
                    .inf(&self.u_hi[i])
            };
            self.nom_u[i] = u;
            let next = self.predictor.step(&xi, &u);
            self.nom_x[i + 1] = next;
            let input_ok = (0..4).all(|m| u[m] >= self.u_lo[i][m] && u[m] <= self.u_hi[i][m]);
            let state_ok = self.plant_state_within(&next, i + 1, None);
            if !(input_ok && state_ok) {
                safe = false;
                break;
            }
        }
        self.plan = Some(plan);
        if safe && self.tail.is_some() {
            self.roll_tail();
            let t = self.settings.horizon;
            safe = (t..self.nom_u.len()).all(|i| {
                let u = &self.nom_u[i];
                (0..4).all(|m| u[m] >= self.u_lo[i][m] && u[m] <= self.u_hi[i][m])
                    && self.plant_state_within(&self.nom_x[i + 1], i + 1, None)
            });
        }
        safe && self.position.rollout_clear(space, &self.nom_x, true)
    }

    /// Whether the current rollout satisfies every tightened constraint and S_T, the state bounds
    /// widened by the linearisation margins (verifying a QP plan against C itself rather than
    /// against the QP's tightened C).
    pub(super) fn rollout_is_safe_with_margins(&self) -> bool {
        let n = self.nom_u.len();
        let inputs_ok = (0..n).all(|i| {
            let u = &self.nom_u[i];
            (0..4).all(|m| u[m] >= self.u_lo[i][m] && u[m] <= self.u_hi[i][m])
        });
        inputs_ok && (1..=n).all(|i| self.plant_state_within(&self.nom_x[i], i, Some(&self.margins)))
    }

    /// Whether the current rollout is certified: [`Self::rollout_is_safe_with_margins`] and the
    /// exact clearance of every obstacle.
    pub(super) fn rollout_is_certified(&mut self, space: &FreeSpace) -> bool {
        self.rollout_is_safe_with_margins() && self.position.rollout_clear(space, &self.nom_x, false)
    }

    /// After a plan failed its re-check: moves each violated state bound of the next QP inwards
    /// by the linearisation error seen there (rollout minus QP prediction, less the margin the
    /// check allows), times [`BACK_OFF_GAIN`]. The check itself keeps the true bounds
    /// (`x_lo`/`x_hi`): a backed-off QP is only more conservative, never less safe.
    pub(super) fn back_off(&mut self, qp: &Plan) {
        // Positions are not backed off: the next QP's corridors are built around the rollout.
        // The plan's states run to the end of the braking tail.
        for i in 1..qp.states.len() {
            // Both as the plant will report them (see `plan_of`).
            let (r, q) = (self.plant_view(&self.nom_x[i]), qp.states[i]);
            for c in 3..N_STATES {
                let (r, q, w) = (r[c], q[c], self.margins[c]);
                if r > self.x_hi[i][c] + w {
                    self.qp_hi[i][c] -= BACK_OFF_GAIN * (r - q - w).max(0.0);
                }
                if r < self.x_lo[i][c] - w {
                    self.qp_lo[i][c] += BACK_OFF_GAIN * (q - r - w).max(0.0);
                }
            }
        }
    }

    /// Whether the state the plant will report where the model predicts `x` at step `i` lies in
    /// the step's bounds `x_lo`/`x_hi`, widened by `widen`. The lead is only evaluated when an
    /// angle is within its reach of a bound.
    fn plant_state_within(&self, x: &State, i: usize, widen: Option<&State>) -> bool {
        let (lo, hi) = (&self.x_lo[i], &self.x_hi[i]);
        let inside = |x: &State| match widen {
            None => (0..N_STATES).all(|c| x[c] >= lo[c] && x[c] <= hi[c]),
            Some(w) => (0..N_STATES).all(|c| x[c] >= lo[c] - w[c] && x[c] <= hi[c] + w[c]),
        };
        let Some(lead) = &self.lead else { return inside(x) };
        let reach = lead.reach(x);
        let w = |c: usize| widen.map_or(0.0, |w| w[c]);
        let clear = (StateIndex::ROLL..=StateIndex::YAW)
            .all(|c| x[c] - reach >= lo[c] - w(c) && x[c] + reach <= hi[c] + w(c));
        if clear { inside(x) } else { inside(&lead.plant_state(x)) }
    }

    /// The state the plant will report where the model predicts `x` (its angles moved by the
    /// plant's integration lead; `x` itself without one). Every check compares this with C.
    pub(super) fn plant_view(&self, x: &State) -> State {
        self.lead.map_or(*x, |lead| lead.plant_state(x))
    }

    /// The current rollout becomes the plan, its states as the plant will report them: the
    /// backup's feedback compares them with the plant's measurements.
    pub(super) fn accept_nominal_as_plan(&mut self) {
        let states = self.nom_x.iter().map(|x| self.plant_view(x)).collect();
        self.plan = Some(Plan { inputs: self.nom_u.clone(), states, cursor: 0 });
        self.certified_once = true;
    }
}
