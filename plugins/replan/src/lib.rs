//! Replanning (the paper's Algorithm 1): every `T` control steps, and whenever the current plan
//! has become invalid, RRT* plans a path from the drone's reference to its goal and the path
//! becomes a smooth timed trajectory that starts at the current reference (position and
//! velocity continuous). Between replans the reference follows the trajectory.
//!
//! Drones that block each other are resolved by priority ([`detour`]): the lower-priority one
//! yields with a detour goal, planned by the same replanner, then returns to its own goal.
//! [`spacetime`] checks the trajectories against the moving boxes in time (a conflict triggers
//! a replan; a replan that still meets a box becomes a wait).
//!
//! The algorithms live in `safeflight_planner` (pure) and [`detour`] (pure); this crate only
//! holds the per-drone state and thin systems.
#![warn(missing_docs)]

mod components;
pub mod detour;
mod plugin;
pub mod spacetime;
mod systems;
mod yielding;

pub use components::{PlannedFlight, PlannerLog, ReplanSettings};
pub use detour::{Release, YieldSettings, YieldState};
pub use plugin::ReplanPlugin;
pub use spacetime::{SpaceTimeSettings, SpaceTimeState, Timing, Waiting};
pub use systems::{follow_trajectories, replan_paths};
pub use yielding::{RouteWorld, Yielding, resolve_deadlocks};
