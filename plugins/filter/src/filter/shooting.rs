//! Where the sequential QP re-linearises after a plan fails its check.
//!
//! The first choice is the plan's own closed-loop rollout (see `rollout`): a feasible-path
//! Newton step that, on most steps, certifies the next QP's plan. When a plan sits at the edge
//! of what the vehicle can do (braking with roll, pitch and yaw on their bounds for most of the
//! horizon and the motors switching between their limits), those rollouts can cycle: the
//! violation goes up and down from one QP to the next and never reaches the margins. Then the
//! sequential QP switches to the multiple-shooting Gauss-Newton step, the form IPOPT solves the
//! paper's problem in: the next linearisation point is the QP's own predicted states and inputs
//! (not a rollout of them), with the defects carried as offsets, and the step towards it is
//! halved while it does not lower the violation (a damped step breaks the cycles). Every plan
//! is still checked on the nonlinear rollout: the switch changes where a plan is looked for,
//! never what is certified.

use super::PredictiveFilter;
use crate::backup::Plan;
use safeflight_vehicle::{N_STATES, State, StateIndex};

/// The closed-loop rollouts are kept while each QP's rollout violation is at most this
/// fraction of the best one so far (a Newton step converging); the first QP that falls short
/// switches the rest of the sequential QP to multiple shooting.
const ROLLOUT_CONTRACTION: f64 = 0.3;

/// A multiple-shooting step is taken in full when its rollout violation is below this fraction
/// of the best so far, and halved otherwise.
const SHOOTING_PROGRESS: f64 = 0.9;

/// The smallest multiple-shooting step.
const MIN_SHOOTING_STEP: f64 = 0.125;

/// How the next QP of a sequential QP is linearised.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Relinearise {
    /// About the closed-loop rollout of the failed plan.
    Rollout,
    /// About the point `step` of the way from the last linearisation point to the failed
    /// plan's predicted states and inputs.
    Shooting { step: f64 },
}

/// The rule above, over one sequential QP.
#[derive(Clone, Copy, Debug)]
pub(super) struct SqpProgress {
    best_violation: f64,
    /// Whether a stall switches to multiple shooting at all (`FilterSettings::sqp_shooting`).
    switch: bool,
    shooting: bool,
    step: f64,
}

impl SqpProgress {
    /// The rule, or (`switch` false) the closed-loop rollouts throughout.
    pub(super) fn new(switch: bool) -> Self {
        Self { best_violation: f64::INFINITY, switch, shooting: false, step: 1.0 }
    }

    /// The next linearisation after a plan whose rollout leaves its bounds by `violation()`
    /// (a certified rollout, violation 0, is always the next point: it is feasible). Without
    /// the switch the violation is not computed.
    pub(super) fn next(&mut self, violation: impl FnOnce() -> f64, certified: bool) -> Relinearise {
        if !self.switch {
            return Relinearise::Rollout;
        }
        let violation = violation();
        let best = self.best_violation;
        self.step =
            if violation < SHOOTING_PROGRESS * best { 1.0 } else { (0.5 * self.step).max(MIN_SHOOTING_STEP) };
        // A NaN violation contracts nothing.
        let contracted = violation <= ROLLOUT_CONTRACTION * best;
        if !contracted && best.is_finite() {
            self.shooting = true;
        }
        self.best_violation = best.min(violation);
        if self.shooting && !certified {
            Relinearise::Shooting { step: self.step }
        } else {
            Relinearise::Rollout
        }
    }
}

impl PredictiveFilter {
    /// Linearises the horizon at `step` of the way from the last linearisation point to the
    /// plan's own states and inputs `(x_q(i), u_q(i))`: the Jacobians there, and as the nominal
    /// the first-order prediction `x̃(i+1) = f(x_q(i), u_q(i)) + A_i (x̃(i) - x_q(i))` from
    /// `x̃(0) = x`, so that the next QP's dynamics are the linear model about that point with
    /// its defects as offsets. The braking tail is rolled out from `x̃(T)`. Returns the largest
    /// Jacobian entry outside the QP's pattern.
    pub(super) fn linearise_at(&mut self, plan: &Plan, x: &State, step: f64) -> f64 {
        self.nom_x[0] = *x;
        let mut dropped: f64 = 0.0;
        for i in 0..self.settings.horizon {
            // The plan's states are the plant's view (see `plan_of`): back to the model's (to
            // within the lead's change over the lead itself, h/2 |dW/dx| per rad/s).
            let mut planned = plan.states[i];
            if let Some(lead) = &self.lead {
                let d = lead.angles(&planned);
                for a in 0..3 {
                    planned[StateIndex::ROLL + a] -= d[a];
                }
            }
            let xq = self.lin_x[i] + step * (planned - self.lin_x[i]);
            let uq = (self.lin_u[i] + step * (plan.inputs[i] - self.lin_u[i]))
                .sup(&self.u_lo[i])
                .inf(&self.u_hi[i]);
            let (next, a, b) = self.predictor.step_with_jacobians(&xq, &uq);
            dropped = dropped.max(self.layout.dropped(i, &a, &b));
            self.nom_x[i + 1] = next + a * (self.nom_x[i] - xq);
            self.nom_u[i] = uq;
            self.lin_x[i] = xq;
            self.lin_u[i] = uq;
            self.jac[i] = (a, b);
        }
        self.qp_dynamics_stale = true;
        self.roll_tail();
        dropped
    }

    /// The largest amount by which the current rollout leaves a state bound beyond its margin
    /// (0 when it leaves none).
    pub(super) fn rollout_violation(&self) -> f64 {
        let mut worst: f64 = 0.0;
        for (i, x) in self.nom_x.iter().enumerate().skip(1) {
            let x = self.plant_view(x);
            for c in 0..N_STATES {
                let w = self.margins[c];
                worst = worst.max(self.x_lo[i][c] - w - x[c]).max(x[c] - self.x_hi[i][c] - w);
            }
        }
        worst
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rollouts_are_kept_while_the_violation_contracts() {
        let mut p = SqpProgress::new(true);
        assert_eq!(p.next(|| 1e-2, false), Relinearise::Rollout);
        assert_eq!(p.next(|| 1e-3, false), Relinearise::Rollout);
        assert_eq!(p.next(|| 2e-4, false), Relinearise::Rollout);
    }

    #[test]
    fn a_stall_switches_to_damped_shooting_steps() {
        let mut p = SqpProgress::new(true);
        assert_eq!(p.next(|| 1e-2, false), Relinearise::Rollout);
        // Not below 0.3 of the best: the rollouts cycle. Below 0.9 of it: a full step.
        assert_eq!(p.next(|| 5e-3, false), Relinearise::Shooting { step: 1.0 });
        // No progress: halve, down to the floor.
        assert_eq!(p.next(|| 6e-3, false), Relinearise::Shooting { step: 0.5 });
        assert_eq!(p.next(|| 6e-3, false), Relinearise::Shooting { step: 0.25 });
        assert_eq!(p.next(|| 6e-3, false), Relinearise::Shooting { step: 0.125 });
        assert_eq!(p.next(|| 6e-3, false), Relinearise::Shooting { step: 0.125 });
        // Progress: a full step again.
        assert_eq!(p.next(|| 1e-3, false), Relinearise::Shooting { step: 1.0 });
        // A certified rollout is the next point whatever the mode.
        assert_eq!(p.next(|| 0.0, true), Relinearise::Rollout);
    }

    #[test]
    fn without_the_switch_the_rollouts_are_kept() {
        let mut p = SqpProgress::new(false);
        for v in [1e-2, 5e-3, 6e-3, f64::NAN, 1e-3] {
            assert_eq!(p.next(|| v, false), Relinearise::Rollout);
        }
    }

    #[test]
    fn a_non_finite_violation_counts_as_no_progress() {
        let mut p = SqpProgress::new(true);
        assert_eq!(p.next(|| 1e-2, false), Relinearise::Rollout);
        assert_eq!(p.next(|| f64::NAN, false), Relinearise::Shooting { step: 0.5 });
        assert_eq!(p.next(|| f64::NAN, false), Relinearise::Shooting { step: 0.25 });
    }
}
