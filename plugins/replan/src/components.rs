//! Per-drone planning state and the replanning settings.

use crate::spacetime::{SpaceTimeSettings, SpaceTimeState};
use bevy_ecs::prelude::{Component, Resource};
use nalgebra::Vector3;
use rand::rngs::ChaCha8Rng;
use safeflight_planner::{PlannerSettings, PlanningWorld, Trajectory, TrajectorySettings};
use std::sync::Arc;

/// How and when to replan.
#[derive(Resource, Clone, Debug)]
pub struct ReplanSettings {
    /// Replan every this many control steps (the paper's T, default 20).
    pub replan_every_steps: u64,
    /// RRT* settings (an iteration budget keeps runs deterministic) of a cold plan: the first
    /// one, and after the drone has left its plan.
    pub planner: PlannerSettings,
    /// RRT* settings of a regular, warm-started replan (the path being flown seeds it, so a
    /// smaller budget suffices to look for a shorter way).
    pub warm_planner: PlannerSettings,
    /// A drone further than this from its reference \[m\] has left its plan: replan from where
    /// it is.
    pub max_tracking_error_m: f64,
    /// A regular replan replaces a still-valid trajectory only when its path is shorter than
    /// what remains of the current one by at least this fraction (0.02: 2 %). Without it every
    /// replan would swap one random near-shortest path for another and the drone would never
    /// settle on one.
    pub min_improvement: f64,
    /// The space-time checks against the moving boxes (see `crate::spacetime`).
    pub spacetime: SpaceTimeSettings,
}

impl Default for ReplanSettings {
    fn default() -> Self {
        Self {
            replan_every_steps: 20,
            planner: PlannerSettings::default(),
            warm_planner: PlannerSettings::default(),
            max_tracking_error_m: 0.25,
            min_improvement: 0.02,
            spacetime: SpaceTimeSettings::default(),
        }
    }
}

/// What the planner did for one drone: counts and wall-clock planning times (statistics only;
/// they never influence the flight).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlannerLog {
    /// Successful plans (the first one included).
    pub replans: u64,
    /// Plans that failed (no path in the budget, no valid trajectory); the previous
    /// trajectory was kept.
    pub failures: u64,
    /// The failures by reason (`PlanError::kind`, `TrajectoryError::kind`).
    pub failure_reasons: std::collections::BTreeMap<&'static str, u64>,
    /// Successful plans that replaced the trajectory being flown.
    pub adopted: u64,
    /// Wall time of each planning call \[ms\].
    pub plan_ms: Vec<f64>,
    /// Cost of the latest adopted path \[m\].
    pub last_cost_m: f64,
    /// Steps at which a plan was attempted.
    pub attempt_steps: Vec<u64>,
    /// Replans at which the trajectory being flown would meet a moving box within the
    /// look-ahead (the replans such a conflict triggered, and the regular ones that found one).
    pub spacetime_conflicts: u64,
    /// Conflicts avoided by a clear replan (a detour, or a later passage) without waiting.
    pub avoided: u64,
    /// Waits begun: trajectories stopping short of a moving box until the way is clear.
    pub waits: u64,
    /// Time spent in finished waits \[s\].
    pub wait_s: f64,
}

/// A drone flying to a goal on planned trajectories.
#[derive(Component, Debug)]
pub struct PlannedFlight {
    /// Goal position \[m\].
    pub goal: Vector3<f64>,
    /// The drone's configuration space (its radius plus the safety margin).
    pub world: Arc<PlanningWorld>,
    /// Speed and acceleration limits of the trajectories.
    pub limits: TrajectorySettings,
    /// The trajectory being followed and the simulation time at which it starts \[s\].
    pub trajectory: Option<(Trajectory, f64)>,
    /// The latest geometric path.
    pub path: Vec<Vector3<f64>>,
    /// This drone's random stream (seeded from the run's seed and the drone's index).
    pub rng: ChaCha8Rng,
    /// Statistics.
    pub log: PlannerLog,
    /// The wait being flown, if any (see `crate::spacetime`).
    pub spacetime: SpaceTimeState,
}

impl PlannedFlight {
    /// Length of the current path from the point nearest `p` \[m\] to the goal \[m\].
    pub fn remaining_length(&self, p: &Vector3<f64>) -> f64 {
        let path = &self.path;
        if path.len() < 2 {
            return (p - self.goal).norm();
        }
        let mut best = (f64::INFINITY, 0.0);
        let mut after: f64 = path.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
        for w in path.windows(2) {
            let (a, b) = (w[0], w[1]);
            let seg = b - a;
            after -= seg.norm();
            let s = if seg.norm_squared() > 0.0 {
                ((p - a).dot(&seg) / seg.norm_squared()).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let q = a + seg * s;
            let d = (p - q).norm();
            if d < best.0 {
                best = (d, d + (b - q).norm() + after);
            }
        }
        best.1
    }
}
