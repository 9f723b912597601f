//! `safeflight plot`: figures from a log, with the limits of the scenario it ran.

use crate::plot::{DroneLimits, PlotError, PlotOptions, RunData, TerminalSet, plot_run, read_run};
use crate::scenario::{LoadedScenario, MissionSpec};
use std::path::{Path, PathBuf};

/// The plot options of a run, from the scenario file attached to its log: the angle bounds,
/// the filter's rate and velocity bounds and terminal set (when the run had a filter), and each
/// drone's radii, speed limit and motor bounds. The defaults when the log has no scenario.
pub fn options_for(run: &RunData) -> PlotOptions {
    let mut opts = PlotOptions::default();
    let Some(Ok(loaded)) =
        run.scenario_text.as_deref().map(|t| LoadedScenario::from_text(t, "attached", None))
    else {
        return opts;
    };
    let s = &loaded.scenario;
    let b = &s.angle_bounds_rad;
    opts.bounds_rad = [b.roll, b.pitch, b.yaw];
    let filtered = s.filter.enabled && run.has_filter();
    if filtered {
        opts.body_rate_bounds_radps = s.filter.body_rate_bound_radps;
        opts.velocity_bounds_mps = s.filter.velocity_bound_mps;
        let t = &s.filter.terminal;
        opts.terminal_set = Some(TerminalSet { speed_mps: t.speed_mps, body_rate_radps: t.body_rate_radps });
    }
    for (d, v) in s.drones.iter().zip(&loaded.vehicles) {
        let r = v.collision_radius_m;
        let (planner_m, max_speed_mps) = match &d.mission {
            MissionSpec::PlanTo(p) => (Some(r + s.planner.safety_margin_m), Some(p.max_speed_mps)),
            MissionSpec::Waypoints(w) => (None, w.max_speed_mps),
        };
        let limits = DroneLimits {
            vehicle_m: r,
            filter_m: filtered.then_some(r + s.filter.clearance_m),
            planner_m,
            max_speed_mps,
            motor_thrust_n: Some((v.motor_thrust_min_n, v.motor_thrust_max_n)),
        };
        opts.drones.insert(d.name.clone(), limits);
    }
    opts
}

/// Reads `log` (and `overlay`) and writes every figure into `out_dir`.
pub fn plot(log: &Path, overlay: Option<&Path>, out_dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    let run = read_run(log)?;
    let overlay = overlay.map(read_run).transpose()?;
    for r in std::iter::once(&run).chain(overlay.as_ref()) {
        if let Some((t, why)) = &r.truncated {
            eprintln!(
                "warning: {} breaks off after {t:.2} s of log time ({why}): plotted up to there",
                r.path.display()
            );
        }
    }
    plot_run(&run, overlay.as_ref(), out_dir, &options_for(&run))
}
