//! Safe geometric planning for a sphere robot (a Crazyflie 2.0 is a 0.07 m sphere here).
//!
//! Pure Rust, no ECS:
//!
//! - [`PlanningWorld`]: room bounds, named axis-aligned box obstacles, robot radius and safety
//!   margin; exact point and swept-sphere (capsule) checks against a parry BVH.
//! - [`plan`]: RRT* with k-nearest rewiring, goal bias, informed sampling and deterministic
//!   path shortening, driven by a borrowed, caller-seeded RNG; [`plan_warm`] warm-starts it
//!   from the path being flown (replanning: never returns a longer path than that one).
//! - [`Trajectory`]: a smooth (C^2) timed reference through the path (quintic Hermite pieces
//!   on a speed profile, closed form), within speed and acceleration limits, swept
//!   collision-free.
//! - [`first_conflict`]: when a timed trajectory's sphere would first touch a moving box
//!   (conservative bisection over swept hulls); [`plan_wait`]: a trajectory that stops short
//!   of it and holds.
//! - [`paper_maze`]: the maze of the paper, a ready-made world to try the planner on.
//!
//! Units: metres, seconds, radians; world frame, z up.
//!
//! ```
//! use nalgebra::Vector3;
//! use rand::SeedableRng;
//! use safeflight_planner::{BoxObstacle, PlannerSettings, PlanningWorld, Room, plan};
//!
//! let world = PlanningWorld::new(
//!     Room { min: [0.0, 0.0, 0.0], max: [2.0, 2.0, 1.0] },
//!     vec![BoxObstacle::new("pillar", [1.0, 1.0, 0.5], [0.2, 0.2, 0.5])],
//!     0.07,
//!     0.02,
//! )?;
//! let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(7);
//! let found = plan(
//!     &world,
//!     Vector3::new(0.3, 0.3, 0.5),
//!     Vector3::new(1.7, 1.7, 0.5),
//!     &PlannerSettings::default(),
//!     &mut rng,
//! )?;
//! assert!(found.cost < 2.2);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

mod error;
mod node_index;
mod paper_maze;
mod rrt_star;
mod sampling;
mod shortcut;
mod spacetime;
mod stats;
mod trajectory;
mod world;

#[cfg(test)]
mod test;

pub use error::{InvalidReason, PlanError, TrajectoryError, WorldError};
pub use paper_maze::{PAPER_MAZE_GOAL, PAPER_MAZE_SHORTEST_M, PAPER_MAZE_START, paper_maze};
pub use rrt_star::{Budget, Plan, PlanOutcome, PlannerSettings, plan, plan_warm};
pub use spacetime::{
    BoxPrediction, Conflict, SEED_INTERVAL_S, SpaceTimeQuery, WaitPlan, WaitQuery, arc_length_at,
    earliest_clear_start, first_conflict, plan_detour, plan_wait,
};
pub use stats::PlannerStats;
pub use trajectory::{RefSample, StartState, Trajectory, TrajectorySettings};
pub use world::{BoxObstacle, PlanningWorld, Room};

/// Shortens a collision-free polyline in `world` (greedy vertex reduction, then elastic
/// relaxation; deterministic). The result has the same end points and is never longer.
/// Every edge of the input must pass [`PlanningWorld::is_segment_valid`].
pub fn shorten_path(world: &PlanningWorld, path: &[nalgebra::Vector3<f64>]) -> Vec<nalgebra::Vector3<f64>> {
    let p: Vec<_> = path.iter().map(world::to_glam).collect();
    shortcut::shorten(world, &p, 8, &mut 0).into_iter().map(world::to_na).collect()
}
