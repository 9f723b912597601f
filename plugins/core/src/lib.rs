//! Shared vocabulary of the safeflight ECS: the simulation clock, the step schedule and its
//! ordered system sets, and the components that several plugins read or write.
//!
//! One step of [`SimStep`] is one control period (20 ms at 50 Hz). Within a step the sets run in
//! the order of [`SimSystems`]: sense, plan, reference, control, filter, actuate (physics),
//! monitor, log; the clock advances after the log. Nothing reads the wall clock.
#![warn(missing_docs)]

pub mod bench_baseline;
mod clock;
mod components;
mod journal;
mod plugin;
mod schedule;
pub mod stats;
mod telemetry;
mod threads;

pub use clock::{RunState, SimClock};
pub use components::{
    AppliedControl, CollisionRecord, Collisions, DesiredControl, Drone, FilteredCommand, InitialState,
    MeasuredState, MissionPhase, MissionStatus, MovingObstacle, Obstacle, ObstaclePrediction, Reference,
    Room, RouteDetour, SceneFreeSpace, Vehicle,
};
pub use journal::{Journal, JournalEntry, Severity};
pub use plugin::{SimCorePlugin, pass_through_commands};
pub use schedule::{SimStep, SimSystems};
pub use telemetry::{PathKind, Telemetry, TelemetryPath, TelemetryRecord, TelemetryValue};
pub use threads::{DroneThreads, map_in_groups};

/// Everything a plugin or a test usually needs.
pub mod prelude {
    pub use crate::{
        AppliedControl, Collisions, DesiredControl, Drone, InitialState, Journal, MeasuredState,
        MissionPhase, MissionStatus, Obstacle, Reference, Room, RunState, SimClock, SimCorePlugin, SimStep,
        SimSystems, Telemetry, Vehicle,
    };
}
