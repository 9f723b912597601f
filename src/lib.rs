//! safeflight: a headless simulator and toolkit for safe kinodynamic motion planning of
//! quadrotors (Crazyflie 2.0), after Tavoulareas & Cescon.
//!
//! This crate holds the application: scenario files, the assembly of the bevy `App` from the
//! plugin crates under `plugins/`, the run loop, the summary and the command line.
#![warn(missing_docs)]

pub mod app;
pub mod bench;
pub mod cli;
pub mod compare;
pub mod disturbance_sweep;
pub mod generate;
pub mod plan_cmd;
pub mod plant_gap;
pub mod plot;
pub mod plot_cli;
pub mod problem_set;
pub mod replay;
mod run_cmd;
pub mod scenario;
pub mod signals;
pub mod simulation;
pub mod summary;
pub mod sweep;
mod sweep_cmd;

pub use app::{RunOptions, build_app};
pub use scenario::LoadedScenario;
pub use simulation::{RunEnd, Simulation};
pub use summary::Summary;
