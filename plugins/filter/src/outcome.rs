//! What one filter step did: data, not errors.

use safeflight_vehicle::{Input, State};

/// How the applied input was certified, or why it could not be.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FilterStatus {
    /// `u_des` followed by the shifted backup passed every constraint on the prediction model:
    /// applied unchanged, no QP.
    DesiredCertified,
    /// Clarabel returned `Solved` and the solution passed the filter's own constraint check.
    Solved,
    /// The active-set shortcut found the QP's optimum (KKT conditions verified), no Clarabel.
    SolvedByActiveSet,
    /// Clarabel returned `AlmostSolved` and the solution passed the constraint check.
    AlmostSolved,
    /// No QP of the exact problem led to a certified plan, one of the tightened retry did (see
    /// [`crate::FilterSettings::tightened_retry`]): the plan keeps every true bound on the
    /// rollout, but `u(0)` is not the exact minimiser of eq. 7 (it minimises eq. 7 with the
    /// bounds tightened, or lies on a certified step towards such a minimiser).
    SolvedTightened,
    /// The solver claimed success but the solution violated the constraints by more than
    /// `accept_tol`: rejected.
    SolutionRejected,
    /// The QP is infeasible (no input keeps the prediction inside C and reaches S_T).
    Infeasible,
    /// Clarabel hit its iteration limit.
    MaxIterations,
    /// Clarabel failed numerically (numerical error, insufficient progress, dual infeasible...).
    SolverFailure,
    /// A non-finite state, input or region was given: nothing was solved.
    NonFiniteInput,
    /// Every QP plan violated C on the prediction model (the linearisation error exceeded
    /// `angle_margin_rad`), even after `max_qp_solves - 1` re-linearisations.
    NotVerified,
}

impl FilterStatus {
    /// Whether the applied input is `u(0)` of a freshly certified plan.
    pub fn is_certified(self) -> bool {
        matches!(
            self,
            FilterStatus::DesiredCertified
                | FilterStatus::Solved
                | FilterStatus::SolvedByActiveSet
                | FilterStatus::AlmostSolved
                | FilterStatus::SolvedTightened
        )
    }

    /// A stable numeric code for logs: 0 certified u_des, 1 solved, 2 almost solved, 3 rejected,
    /// 4 infeasible, 5 max iterations, 6 solver failure, 7 non-finite input, 8 not verified, 9 solved by the active-set shortcut,
    /// 10 solved with tightened bounds.
    pub fn code(self) -> u8 {
        match self {
            FilterStatus::DesiredCertified => 0,
            FilterStatus::Solved => 1,
            FilterStatus::AlmostSolved => 2,
            FilterStatus::SolutionRejected => 3,
            FilterStatus::Infeasible => 4,
            FilterStatus::MaxIterations => 5,
            FilterStatus::SolverFailure => 6,
            FilterStatus::NonFiniteInput => 7,
            FilterStatus::NotVerified => 8,
            FilterStatus::SolvedByActiveSet => 9,
            FilterStatus::SolvedTightened => 10,
        }
    }

    /// The variant's name, as logged (`"SolvedByActiveSet"`).
    pub fn name(self) -> &'static str {
        match self {
            FilterStatus::DesiredCertified => "DesiredCertified",
            FilterStatus::Solved => "Solved",
            FilterStatus::SolvedByActiveSet => "SolvedByActiveSet",
            FilterStatus::AlmostSolved => "AlmostSolved",
            FilterStatus::SolvedTightened => "SolvedTightened",
            FilterStatus::SolutionRejected => "SolutionRejected",
            FilterStatus::Infeasible => "Infeasible",
            FilterStatus::MaxIterations => "MaxIterations",
            FilterStatus::SolverFailure => "SolverFailure",
            FilterStatus::NonFiniteInput => "NonFiniteInput",
            FilterStatus::NotVerified => "NotVerified",
        }
    }

    /// What happened, for a sentence: "the QP was infeasible".
    pub fn describe(self) -> &'static str {
        match self {
            FilterStatus::DesiredCertified => "u_des was certified",
            FilterStatus::Solved => "the QP was solved",
            FilterStatus::SolvedByActiveSet => "the QP was solved by the active-set shortcut",
            FilterStatus::AlmostSolved => "the QP was almost solved",
            FilterStatus::SolvedTightened => "a QP with tightened bounds was solved",
            FilterStatus::SolutionRejected => "the solver's solution violated the constraints",
            FilterStatus::Infeasible => "the QP was infeasible",
            FilterStatus::MaxIterations => "the solver hit its iteration limit",
            FilterStatus::SolverFailure => "the solver failed numerically",
            FilterStatus::NonFiniteInput => "the state, input or region was not finite",
            FilterStatus::NotVerified => "no plan passed the check on the prediction model",
        }
    }
}

/// Which backup was applied when nothing could be certified.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FallbackKind {
    /// Input `index` of the last certified plan, with LQR feedback towards its state.
    BackupPlan {
        /// Plan step applied.
        index: usize,
    },
    /// The last plan is used up: LQR holding its terminal hover state.
    HoverHold,
    /// No plan was ever certified: LQR holding the first measured position. Loud: nothing
    /// guarantees this input.
    NoCertifiedPlan,
}

impl FallbackKind {
    /// A numeric code for logs: 1 backup plan, 2 hover hold, 3 no certified plan (0 = none).
    pub fn code(self) -> u8 {
        match self {
            FallbackKind::BackupPlan { .. } => 1,
            FallbackKind::HoverHold => 2,
            FallbackKind::NoCertifiedPlan => 3,
        }
    }

    /// The variant's name, as logged (`"BackupPlan"`; the plan step is logged on its own).
    pub fn name(self) -> &'static str {
        match self {
            FallbackKind::BackupPlan { .. } => "BackupPlan",
            FallbackKind::HoverHold => "HoverHold",
            FallbackKind::NoCertifiedPlan => "NoCertifiedPlan",
        }
    }

    /// What was applied, for a sentence: "the backup plan (step 1)".
    pub fn describe(self) -> String {
        match self {
            FallbackKind::BackupPlan { index } => format!("the backup plan (step {index})"),
            FallbackKind::HoverHold => "a hover hold at the end of the backup plan".into(),
            FallbackKind::NoCertifiedPlan => {
                "a hover hold with no certified plan (nothing guarantees it)".into()
            }
        }
    }
}

/// The result of one filter step.
#[derive(Clone, Debug, PartialEq)]
pub struct FilterOutcome {
    /// The input to apply \[N\] (always inside the motor bounds).
    pub u_safe: Input,
    /// `||u_safe - u_des||_2` \[N\].
    pub intervention_n: f64,
    /// `intervention_n > intervention_tol_n`.
    pub intervened: bool,
    /// How `u_safe` was obtained.
    pub status: FilterStatus,
    /// Whether a QP was solved this step.
    pub qp_solved: bool,
    /// QPs solved this step (more than one when a plan failed verification on the prediction
    /// model and the dynamics were re-linearised around it).
    pub qp_solves: usize,
    /// Clarabel iterations (0 without a QP).
    pub iterations: u32,
    /// Steps of the dual active-set method after its warm start (rows added or removed), over
    /// all QPs of this step.
    pub active_set_steps: u32,
    /// Wall-clock time of the whole step \[us\]. Measured for reports only; never used in a
    /// decision.
    pub solve_time_us: f64,
    /// Of which inside Clarabel's `solve` (its own timer, which includes the KKT factorisations)
    /// \[us\]; 0 without a QP.
    pub qp_time_us: f64,
    /// The backup applied, if nothing could be certified.
    pub fallback: Option<FallbackKind>,
    /// Predicted states `x(0..=T)` of the applied plan (the backup's rollout on a fallback).
    pub predicted: Vec<State>,
    /// The plan's inputs `u(0..T)` \[N\] (`u(0)` is `u_safe`; the backup's on a fallback).
    pub planned_inputs: Vec<Input>,
}
