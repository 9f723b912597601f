//! MCAP log sink of a safeflight run, readable by Foxglove, Lichtblick and PlotJuggler.
//!
//! One file per run, zstd-compressed chunks (closed every `chunk_period_s` of simulation time, or
//! sooner at `chunk_size_bytes`, so that a killed run stays readable), a summary and an index.
//! Messages are JSON (`message_encoding = "json"`) with inlined JSON Schemas (`jsonschema`, no
//! `$ref`). Time stamps are simulation time (`log_time = publish_time = SimClock::time_ns()`),
//! so two runs of one seed give byte-identical files.
//!
//! # Channels
//! | topic | schema | when |
//! |---|---|---|
//! | `/tf` | `foxglove.FrameTransform` (`world` -> drone name, ZYX angles) | each logged step, per drone |
//! | `/scene` | `foxglove.SceneUpdate` (room edges, obstacle cubes, telemetry paths; per drone its body in its frame, start, goal and trail) | every `scene_period_s`, and when a path changes |
//! | `/scene/moving` | `foxglove.SceneUpdate` (one translucent orange cube `moving/<name>` per moving obstacle, where it is) | each logged step, if the run has moving obstacles |
//! | `/<drone>/state` | `safeflight.State` (x, y, z, vx, vy, vz, roll, pitch, yaw, p, q, r) | each logged step |
//! | `/<drone>/reference` | `safeflight.Reference` (x, y, z, vx, vy, vz, yaw) | each logged step |
//! | `/<drone>/u_des`, `/<drone>/u_safe` | `safeflight.MotorThrusts` (f1..f4, total \[N\]) | each logged step |
//! | `/events` | `foxglove.Log` (level, message, name = the drone or `safeflight`, timestamp = the entry's time) | each journal entry, at the step it happens, in order |
//! | `/<drone>/<topic>` | `safeflight.telemetry.<topic>` (the record's numbers, booleans and names) | when the record's `step` is the current step |
//!
//! Every safeflight message also carries `timestamp: {sec, nsec}`; every field of a safeflight
//! schema is `required` and documented with its unit. The Foxglove schemas are the official ones,
//! vendored unchanged (`plugins/log/schemas/foxglove/`, MIT). A log created at a file path also
//! gets a Foxglove layout for its drones next to it (`run.layout.json`, see [`foxglove_layout`]). The file holds a metadata record
//! `safeflight` (scenario, seed, version, scenario_file) and the scenario text as an attachment.
//!
//! Logging is a sink: the simulation runs without this plugin. With it, the runner calls
//! [`finish_log`] on every exit path.
#![warn(missing_docs)]

mod background;
mod drone_marks;
mod error;
pub mod foxglove;
mod layout;
mod messages;
mod plugin;
mod recorder;
mod recovery;
mod scene;
pub mod schemas;
mod settings;
mod systems;
mod trail;

pub use drone_marks::{DroneBody, GoalRegion};
pub use error::{LogError, SettingsError};
pub use layout::{LayoutDrone, foxglove_layout, layout_path, write_layout};
pub use messages::RUN_LOG_NAME;
pub use plugin::{McapLog, McapLogPlugin, finish_log};
pub use recorder::{
    DroneId, EVENTS_TOPIC, METADATA_NAME, MOVING_SCENE_TOPIC, McapRecorder, RunInfo, SCENE_TOPIC, SceneDrone,
    ScenePath, TF_TOPIC, WORLD_FRAME,
};
pub use recovery::readable_until_s;
pub use scene::MovingBoxPose;
pub use settings::LogSettings;
pub use systems::{
    WALL_CLOCK_PREFIX, close_chunk_on_period, log_drones, log_events, log_moving_obstacles, log_scene,
    write_layout_once,
};

/// Everything a runner usually needs.
pub mod prelude {
    pub use crate::{LogError, LogSettings, McapLogPlugin, McapRecorder, RunInfo, finish_log};
}
