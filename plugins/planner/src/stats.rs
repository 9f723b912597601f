//! Planner statistics.

use std::time::Duration;

/// What a planning run did. Wall times are statistics only: no result depends on them
/// (except under [`crate::Budget::Time`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlannerStats {
    /// Sampling iterations run.
    pub iterations: u64,
    /// Nodes in the tree at the end (start included).
    pub tree_size: usize,
    /// Point + segment collision checks run by the planner and the path shortener (the change
    /// of [`crate::PlanningWorld::collision_checks`] during the call, so it includes checks
    /// made on the same world by other threads meanwhile).
    pub collision_checks: u64,
    /// Segment (edge, swept-sphere) checks run by this call alone: choose-parent, rewiring,
    /// goal connections, the warm-start seed and the path shortener. Counted locally, never
    /// shared: the number to divide by [`PlannerStats::planning_time`] for a check rate.
    pub segment_checks: u64,
    /// Iteration at which the tree first reached the goal ball.
    pub first_solution_iteration: Option<u64>,
    /// Wall time from the start of planning to the first solution (before shortening).
    pub time_to_first_solution: Option<Duration>,
    /// Cost of the best path in the tree, before shortening \[m\].
    pub tree_cost: f64,
    /// Length of the returned path \[m\].
    pub final_cost: f64,
    /// Number of times a tree path was shortened (each time the tree cost improved enough).
    pub shortenings: u32,
    /// Total wall time of the call.
    pub planning_time: Duration,
}
