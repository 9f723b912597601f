//! Per-drone components of the filter plugin.

use bevy_ecs::prelude::Component;
use safeflight_core::FilteredCommand;
use safeflight_filter::{FallbackKind, FilterOutcome, FilterStatus, PredictiveFilter};
use safeflight_vehicle::Input;

/// The drone's predictive safety filter. Drones without it are not filtered.
#[derive(Component)]
#[require(FilteredCommand)]
pub struct SafetyFilter(pub Box<PredictiveFilter>);

impl SafetyFilter {
    /// Wraps a filter.
    pub fn new(filter: PredictiveFilter) -> Self {
        Self(Box::new(filter))
    }
}

/// Whether the drones' filters keep the drones apart (the resource; absent: yes). With it, the
/// filters run one after the other in `Drone::index` order, each keeping its plan off the
/// others' plans (see `predictions`); without it they run independently (in parallel with
/// `DroneThreads`), and nothing keeps two drones apart.
#[derive(bevy_ecs::prelude::Resource, Clone, Copy, Debug, PartialEq, Eq)]
pub struct DroneSeparation(pub bool);

/// The moving boxes whose constant-velocity forecast missed its error bound, each the first
/// time it did (the resource, filled by `filter_controls`): from then on the filter's
/// certificate does not hold for that box.
#[derive(bevy_ecs::prelude::Resource, Clone, Debug, Default)]
pub struct ForecastMisses(pub Vec<(f64, crate::predictions::ForecastMiss)>);

/// Counters and timings of a drone's filter over the run.
#[derive(Component, Clone, Debug, Default)]
pub struct FilterStats {
    /// Steps filtered.
    pub steps: u64,
    /// Steps with `||u_safe - u_des|| > intervention_tol_n`.
    pub interventions: u64,
    /// Steps that solved a QP.
    pub qp_solves: u64,
    /// Steps that applied a backup input.
    pub fallbacks: u64,
    /// Steps whose QP was infeasible.
    pub infeasible: u64,
    /// Steps whose solver failed or whose solution was rejected.
    pub solver_failures: u64,
    /// Fallback steps before any plan was certified (nothing guaranteed the input).
    pub uncertified_steps: u64,
    /// Steps certified by the tightened retry ([`FilterStatus::SolvedTightened`]: a certified
    /// plan, not the exact minimiser of eq. 7).
    pub tightened: u64,
    /// Moving obstacles (boxes and other drones) the filter kept its plans off, summed over
    /// the steps: over `steps`, the mean number of neighbours.
    pub moving_near_sum: u64,
    /// Wall-clock time of each step \[us\] (reports only).
    pub solve_times_us: Vec<f64>,
    /// `sum_k ||(u_safe(k) - u_safe(k-1)) f_ctrl||^2` [N^2/s^2].
    pub input_rate_sq_sum: f64,
    /// Control rate f_ctrl \[Hz\].
    pub control_rate_hz: f64,
    /// The previous step's applied input \[N\].
    pub last_u_safe: Option<Input>,
    /// The previous step's status and fallback (to journal transitions only).
    pub last_status: Option<(FilterStatus, Option<FallbackKind>)>,
}

impl FilterStats {
    /// Empty statistics for a controller running at `control_rate_hz` \[Hz\].
    pub fn new(control_rate_hz: f64) -> Self {
        Self { control_rate_hz, ..Default::default() }
    }

    /// Adds one step's outcome.
    pub fn record(&mut self, out: &FilterOutcome) {
        self.steps += 1;
        self.interventions += u64::from(out.intervened);
        self.qp_solves += u64::from(out.qp_solved);
        self.fallbacks += u64::from(out.fallback.is_some());
        self.infeasible += u64::from(out.status == FilterStatus::Infeasible);
        self.solver_failures += u64::from(matches!(
            out.status,
            FilterStatus::MaxIterations | FilterStatus::SolverFailure | FilterStatus::SolutionRejected
        ));
        self.uncertified_steps += u64::from(out.fallback == Some(FallbackKind::NoCertifiedPlan));
        self.tightened += u64::from(out.status == FilterStatus::SolvedTightened);
        self.solve_times_us.push(out.solve_time_us);
        if let Some(prev) = self.last_u_safe {
            self.input_rate_sq_sum += ((out.u_safe - prev) * self.control_rate_hz).norm_squared();
        }
        self.last_u_safe = Some(out.u_safe);
        self.last_status = Some((out.status, out.fallback));
    }

    /// Chattering: the Frobenius norm of the applied input's rate of change over the run,
    /// `sqrt(sum_k ||(u_safe(k) - u_safe(k-1)) f_ctrl||^2)` [N/s].
    pub fn chattering(&self) -> f64 {
        self.input_rate_sq_sum.sqrt()
    }

    /// The `p`-quantile (0..=1, nearest rank) of the step times \[us\].
    pub fn solve_time_quantile_us(&self, p: f64) -> Option<f64> {
        quantile(&self.solve_times_us, p)
    }
}

pub use safeflight_core::stats::quantile;
