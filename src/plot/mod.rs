//! Figures of a run from its MCAP log, after Tavoulareas & Cescon (Figs. 4-6).
//!
//! [`read_run`] decodes any safeflight log into per-drone time series ([`RunData`]);
//! [`plot_run`] draws, for every drone, PNG and SVG files:
//!
//! | file | content | paper |
//! |---|---|---|
//! | `<drone>_angles` | roll, pitch, yaw against time; safe set shaded green, violations red, bounds as dark red lines; under them, once, the filter's intervention ‖u_safe − u_des‖ \[N\] on its own axis | Fig. 4 |
//! | `<drone>_body_rates` | p, q, r against time with the constraint set's rate bounds (when the scenario has them) and the terminal set's rate bound (with a filter) | Fig. 4 ("angular velocities") |
//! | `<drone>_velocity_xy`, `<drone>_velocity_xz` | vx against vy and vz at true aspect, with the reference velocity, arrows of time, the start (ring) and end (square), the plan's speed limit and the terminal set's speed box | Fig. 5a,b |
//! | `<drone>_position_3d` | 3D trajectory, looking along the walls, with its shadow and drop lines to the floor and the adopted RRT* plans | Fig. 5c |
//! | `<drone>_top_view` | x-y view with the walls, the zones within the vehicle's, the filter's and the planner's radii, the vehicle at true size every few seconds, the first and last adopted plans | Fig. 6 |
//! | `<drone>_inputs` | u_des and u_safe per motor against time, within the motor bounds | |
//! | `<drone>_proximity` | its separation from the nearest other drone and its clearance from the nearest wall or box (sphere gaps) against time, with contact and the near-miss threshold (only when the log has `/<drone>/proximity`) | |
//! | `<drone>_solve_times` | the filter's solve time per step and its median (only with a timing field) | |
//!
//! Colours follow the paper's Fig. 4: a filtered run red, a bare-LQR run blue (whether a log
//! had the filter is read from its `/<drone>/filter` channel). The overlay is dashed, labelled
//! by its own log (filter on or off, scenario, seed), and orange when it is of the plotted
//! run's kind.
//!
//! ```no_run
//! # use safeflight::plot::{read_run, plot_run, PlotOptions};
//! # use std::path::Path;
//! let filtered = read_run(Path::new("out/filtered.mcap"))?;
//! let bare = read_run(Path::new("out/bare.mcap"))?;
//! let files = plot_run(&filtered, Some(&bare), Path::new("out/figures"), &PlotOptions::default())?;
//! # Ok::<(), safeflight::plot::PlotError>(())
//! ```

mod data;
mod error;
mod figures;
mod layout;
mod marks;
mod quantities;
mod read;
pub(crate) mod style;

pub use data::{CORRIDOR_SAMPLE_S, DroneData, RunData, Scene, SceneBox, Series, TimedPath};
pub use error::PlotError;
pub use quantities::{Gap, Motor, Trace};
pub use read::read_run;

use figures::{Angles, BodyRates, Inputs, Plane, Position3d, Proximity, SolveTimes, TopView, Velocity};
use layout::{Input, write_figure};
use std::path::{Path, PathBuf};

/// What the figures show beyond the log: the limits of the scenario the run flew (read from
/// the scenario attached to the log by `safeflight plot`; the defaults are the paper's angle
/// bounds and nothing else).
#[derive(Clone, Debug, PartialEq)]
pub struct PlotOptions {
    /// Bounds of |roll|, |pitch|, |yaw| \[rad\] (the constraint set C). Default the paper's
    /// `[0.2, 0.05, 0.2]`.
    pub bounds_rad: [f64; 3],
    /// Bounds of |p|, |q|, |r| [rad/s] in C, when the scenario's filter has them.
    pub body_rate_bounds_radps: Option<[f64; 3]>,
    /// Bounds of |vx|, |vy|, |vz| [m/s] in C, when the scenario's filter has them.
    pub velocity_bounds_mps: Option<[f64; 3]>,
    /// The filter's terminal set S_T (what every plan reaches at the end of its horizon), when
    /// the run had a filter.
    pub terminal_set: Option<TerminalSet>,
    /// Intervention norm above which a step counts as a filter intervention \[N\]. Default 1e-6.
    pub intervention_threshold_n: f64,
    /// Each drone's radii, speed limit and motor bounds, by drone name.
    pub drones: std::collections::BTreeMap<String, DroneLimits>,
}

/// The filter's terminal set S_T, per axis.
#[derive(Clone, Debug, PartialEq)]
pub struct TerminalSet {
    /// |vx|, |vy|, |vz| bounds [m/s].
    pub speed_mps: [f64; 3],
    /// |p|, |q|, |r| bounds [rad/s].
    pub body_rate_radps: [f64; 3],
}

/// What bounds one drone \[m, m/s, N\] (see `safeflight_free_space` for the radii).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DroneLimits {
    /// The vehicle's collision radius \[m\]: its centre closer than this to a surface is a
    /// collision.
    pub vehicle_m: f64,
    /// The safety filter's radius (the vehicle's plus its clearance) \[m\], when it ran.
    pub filter_m: Option<f64>,
    /// The planner's radius (the vehicle's plus its margin) \[m\], when it planned.
    pub planner_m: Option<f64>,
    /// Speed limit of the planned trajectory or of the waypoint reference [m/s], if any.
    pub max_speed_mps: Option<f64>,
    /// Smallest and largest thrust of one motor \[N\].
    pub motor_thrust_n: Option<(f64, f64)>,
}

impl Default for PlotOptions {
    fn default() -> Self {
        Self {
            bounds_rad: [0.2, 0.05, 0.2],
            body_rate_bounds_radps: None,
            velocity_bounds_mps: None,
            terminal_set: None,
            intervention_threshold_n: 1e-6,
            drones: Default::default(),
        }
    }
}

/// Draws every figure of every drone of `run` into `out_dir` (created if missing), as PNG and
/// SVG, and returns the files written (PNG then SVG of each figure, drone by drone).
///
/// - `overlay`: a second run (the bare LQR of a comparison) drawn dashed over the first; its
///   drones are matched by name, drones it lacks are drawn alone.
/// - `opts`: angle bounds, intervention threshold, legend labels.
///
/// The solve-time figure is drawn only for drones with a filter channel carrying a solve time,
/// the proximity figure only for drones whose log has their `proximity` record.
///
/// # Errors
/// [`PlotError::CreateDir`] if `out_dir` cannot be created, [`PlotError::Draw`] if a figure
/// cannot be drawn or written.
pub fn plot_run(
    run: &RunData,
    overlay: Option<&RunData>,
    out_dir: &Path,
    opts: &PlotOptions,
) -> Result<Vec<PathBuf>, PlotError> {
    style::register_font();
    std::fs::create_dir_all(out_dir)
        .map_err(|source| PlotError::CreateDir { path: out_dir.into(), source })?;
    let mut written = Vec::new();
    for drone in &run.drones {
        let input = Input {
            run,
            drone,
            overlay: overlay.and_then(|o| o.drone(&drone.name)),
            overlay_run: overlay,
            opts,
        };
        let stem = |what: &str| format!("{}_{what}", file_safe(&drone.name));
        written.extend(write_figure(&Angles(&input), out_dir, &stem("angles"))?);
        written.extend(write_figure(&BodyRates(&input), out_dir, &stem("body_rates"))?);
        written.extend(write_figure(&Velocity(&input, Plane::Xy), out_dir, &stem("velocity_xy"))?);
        written.extend(write_figure(&Velocity(&input, Plane::Xz), out_dir, &stem("velocity_xz"))?);
        written.extend(write_figure(&Position3d(&input), out_dir, &stem("position_3d"))?);
        written.extend(write_figure(&TopView(&input), out_dir, &stem("top_view"))?);
        written.extend(write_figure(&Inputs(&input), out_dir, &stem("inputs"))?);
        if Proximity::available(&input) {
            written.extend(write_figure(&Proximity(&input), out_dir, &stem("proximity"))?);
        }
        if SolveTimes::available(&input) {
            written.extend(write_figure(&SolveTimes(&input), out_dir, &stem("solve_times"))?);
        }
    }
    Ok(written)
}

/// A drone name usable in a file name (path separators and the like replaced by `_`).
fn file_safe(name: &str) -> String {
    name.chars().map(|c| if c.is_alphanumeric() || matches!(c, '-' | '_' | '.') { c } else { '_' }).collect()
}
