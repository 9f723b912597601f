//! `safeflight plot`: figures from a log, with the angle bounds of the scenario it ran.

use crate::plot::{DroneClearances, PlotError, PlotOptions, RunData, plot_run, read_run};
use crate::scenario::LoadedScenario;
use std::path::{Path, PathBuf};

/// The plot options of a run: its scenario's angle bounds and each drone's clearances (from the
/// scenario file attached to the log), the defaults otherwise.
pub fn options_for(run: &RunData) -> PlotOptions {
    let mut opts = PlotOptions::default();
    if let Some(Ok(loaded)) =
        run.scenario_text.as_deref().map(|t| LoadedScenario::from_text(t, "attached", None))
    {
        let s = &loaded.scenario;
        let b = &s.angle_bounds_rad;
        opts.bounds_rad = [b.roll, b.pitch, b.yaw];
        let filtered = s.filter.enabled && run.has_filter();
        for (d, v) in s.drones.iter().zip(&loaded.vehicles) {
            let r = v.collision_radius_m;
            let planned = matches!(d.mission, crate::scenario::MissionSpec::PlanTo(_));
            opts.clearances.insert(
                d.name.clone(),
                DroneClearances {
                    vehicle_m: r,
                    filter_m: filtered.then_some(r + s.filter.clearance_m),
                    planner_m: planned.then_some(r + s.planner.safety_margin_m),
                },
            );
        }
    }
    opts
}

/// Reads `log` (and `overlay`) and writes every figure into `out_dir`.
pub fn plot(log: &Path, overlay: Option<&Path>, out_dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    let run = read_run(log)?;
    let overlay = overlay.map(read_run).transpose()?;
    plot_run(&run, overlay.as_ref(), out_dir, &options_for(&run))
}
