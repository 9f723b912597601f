//! Replanning (the paper's Algorithm 1): every `T` control steps, and whenever the current plan
//! has become invalid, RRT* plans a path from the drone's reference to its goal and the path
//! becomes a smooth timed trajectory that starts at the current reference (position and
//! velocity continuous). Between replans the reference follows the trajectory.
//!
//! The algorithms live in `safeflight_planner` (pure); this crate only holds the per-drone
//! state and two thin systems; [`spacetime`] checks the trajectories against the moving boxes
//! in time (a conflict triggers a replan; a replan that still meets a box becomes a wait).
#![warn(missing_docs)]

mod components;
mod plugin;
pub mod spacetime;
mod systems;

pub use components::{PlannedFlight, PlannerLog, ReplanSettings};
pub use plugin::ReplanPlugin;
pub use spacetime::{SpaceTimeSettings, SpaceTimeState, Timing, Waiting};
pub use systems::{follow_trajectories, replan_paths};
