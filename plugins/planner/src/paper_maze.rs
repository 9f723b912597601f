//! The maze of the paper (Tavoulareas & Cescon, Section 4), as a ready-made [`PlanningWorld`].
//!
//! A 1.6 x 1.8 x 1.1 m room (floor at z = -0.1, so that the start is a hover point) with two
//! walls spanning its full height: `wall_a` (y = 0.40) leaves a gap at x in [0.8, 1.3],
//! `wall_b` (y = 0.85) one at x in [-0.3, 0.2]. A Crazyflie 2.0 (a 0.07 m sphere) flies from
//! [`PAPER_MAZE_START`] to [`PAPER_MAZE_GOAL`]; the straight line (1.640 m) is blocked and the
//! shortest collision-free path without margin is about [`PAPER_MAZE_SHORTEST_M`].
//!
//! The same world as the `paper_maze` scenario of the simulator; the planner's tests and
//! benchmarks use it, and it is a quick way to try the planner on a known problem.

use crate::error::WorldError;
use crate::world::{BoxObstacle, PlanningWorld, Room};

/// Start of the paper's flight \[m\], world frame.
pub const PAPER_MAZE_START: [f64; 3] = [0.0, 0.0, 0.0];

/// Centre of the paper's goal region \[m\], world frame.
pub const PAPER_MAZE_GOAL: [f64; 3] = [1.0, 1.2, 0.5];

/// Length of the shortest path from [`PAPER_MAZE_START`] to [`PAPER_MAZE_GOAL`] with no
/// safety margin \[m\] (to 1 mm; the best the planner has found over many seeds and long runs).
pub const PAPER_MAZE_SHORTEST_M: f64 = 2.930;

/// The paper maze for a 0.07 m robot sphere (Crazyflie 2.0) keeping `safety_margin` \[m\]
/// (>= 0) from every surface.
///
/// Errors: [`WorldError::InvalidRobot`] if `safety_margin` is negative or not finite.
///
/// ```
/// use nalgebra::Vector3;
/// use rand::SeedableRng;
/// use safeflight_planner::{PAPER_MAZE_GOAL, PAPER_MAZE_START, PlannerSettings, paper_maze, plan};
///
/// let world = paper_maze(0.02)?;
/// let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(1);
/// let (start, goal) = (Vector3::from(PAPER_MAZE_START), Vector3::from(PAPER_MAZE_GOAL));
/// let found = plan(&world, start, goal, &PlannerSettings::default(), &mut rng)?;
/// assert!(found.cost < 3.2);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn paper_maze(safety_margin: f64) -> Result<PlanningWorld, WorldError> {
    PlanningWorld::new(
        Room { min: [-0.3, -0.3, -0.1], max: [1.3, 1.5, 1.0] },
        vec![
            BoxObstacle::new("wall_a", [0.25, 0.40, 0.45], [0.55, 0.025, 0.55]),
            BoxObstacle::new("wall_b", [0.75, 0.85, 0.45], [0.55, 0.025, 0.55]),
        ],
        0.07,
        safety_margin,
    )
}
