//! Replanning (the paper's Algorithm 1): every `T` control steps, and whenever the current plan
//! has become invalid, RRT* plans a path from the drone's reference to its goal and the path
//! becomes a smooth timed trajectory that starts at the current reference (position and
//! velocity continuous). Between replans the reference follows the trajectory.
//!
//! The algorithms live in `safeflight_planner` (pure); this crate only holds the per-drone
//! state and two thin systems.
#![warn(missing_docs)]

mod components;
mod plugin;
mod systems;

pub use components::{PlannedFlight, PlannerLog, ReplanSettings};
pub use plugin::ReplanPlugin;
pub use systems::{follow_trajectories, replan_paths};
