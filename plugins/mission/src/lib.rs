//! Missions and monitoring: waypoint routes that fill each drone's reference, goal detection,
//! angle-bound bookkeeping and the collision policy.
#![warn(missing_docs)]

mod monitor;
mod plugin;
mod route;

pub use monitor::{AngleBounds, CollisionPolicy, FlightStats};
pub use plugin::{Goal, Mission, MissionPlugin, finish_runs, follow_missions, monitor_flights};
pub use route::{RouteFollower, Waypoint};
