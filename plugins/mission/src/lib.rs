//! Missions and monitoring: waypoint routes that fill each drone's reference, goal detection,
//! angle-bound bookkeeping, the collision policy, and each drone's separation from the others
//! and clearance from the scene ([`proximity`]), and whether it still gets closer to its goal
//! ([`progress`]).
#![warn(missing_docs)]

pub mod geodesic;
mod monitor;
mod plugin;
pub mod progress;
pub mod proximity;
mod route;

pub use geodesic::GoalDistance;
pub use monitor::{AngleBounds, CollisionPolicy, FlightStats};
pub use plugin::{
    Goal, Mission, MissionPlugin, ProximityScratch, finish_runs, follow_missions, monitor_flights,
    monitor_progress, monitor_proximity,
};
pub use progress::{ProgressEvent, ProgressSettings, ProgressStats, ProgressTracker, StallEpisode};
pub use proximity::{
    ClosestApproach, CollisionCounts, CollisionKind, GapTrack, Nearest, Obstruction, ProximitySettings,
    ProximityStats, Sphere, nearest_drones, nearest_obstacle,
};
pub use route::{RouteFollower, Waypoint};
