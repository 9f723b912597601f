//! `safeflight compare`: one scenario, one seed, filtered and bare, side by side.

use crate::app::RunOptions;
use crate::scenario::LoadedScenario;
use crate::simulation::Simulation;
use crate::summary::{DroneSummary, Summary};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Duration;

/// The two runs of a comparison and where their files are.
pub struct Comparison {
    /// The filtered run.
    pub filtered: Summary,
    /// The bare-LQR run.
    pub bare: Summary,
    /// Logs, summaries (and figures) written.
    pub files: Vec<PathBuf>,
}

/// Runs `loaded` with and without the filter, writing `filtered.mcap`, `bare.mcap`,
/// `filtered.json` and `bare.json` into `out_dir`.
pub fn compare(
    loaded: &LoadedScenario,
    seed: Option<u64>,
    out_dir: &Path,
    interrupt: &AtomicBool,
) -> Result<Comparison, String> {
    if !loaded.scenario.filter.enabled {
        return Err(format!("{}: the scenario's safety filter is off: nothing to compare", loaded.origin));
    }
    std::fs::create_dir_all(out_dir).map_err(|e| format!("cannot create {}: {e}", out_dir.display()))?;
    let mut files = Vec::new();
    let mut run = |name: &str, no_filter: bool| -> Result<Summary, String> {
        let log = out_dir.join(format!("{name}.mcap"));
        let options = RunOptions { seed, log_path: Some(log.clone()), no_filter, ..Default::default() };
        let mut sim = Simulation::new(loaded.clone(), &options).map_err(|e| e.to_string())?;
        let summary = sim.run(interrupt, Duration::from_secs(3600), &mut |_| {});
        let json = out_dir.join(format!("{name}.json"));
        std::fs::write(&json, summary.to_json())
            .map_err(|e| format!("cannot write {}: {e}", json.display()))?;
        files.push(log);
        files.push(json);
        Ok(summary)
    };
    let filtered = run("filtered", false)?;
    let bare = run("bare", true)?;
    Ok(Comparison { filtered, bare, files })
}

fn opt_time(t: Option<f64>) -> String {
    t.map_or("never".into(), |t| format!("{t:.2} s"))
}

/// The side-by-side table.
pub fn to_text(c: &Comparison) -> String {
    let b = &c.filtered.angle_bounds_rad;
    let mut out =
        format!("scenario `{}`, seed {}: filtered vs bare LQR\n", c.filtered.scenario, c.filtered.seed);
    for (f, n) in c.filtered.drones.iter().zip(&c.bare.drones) {
        out += &format!("\ndrone {}\n  {:<30} {:>16} {:>16}\n", f.name, "", "filtered", "bare LQR");
        let row = |label: &str, a: String, b: String| format!("  {label:<30} {a:>16} {b:>16}\n");
        let filter_row = |d: &DroneSummary, g: &dyn Fn(&crate::summary::FilterSummary) -> String| {
            d.filter.as_ref().map_or("-".into(), g)
        };
        out += &row("goal reached", opt_time(f.time_to_goal_s), opt_time(n.time_to_goal_s));
        out += &row("collisions", f.collisions.to_string(), n.collisions.to_string());
        out += &row(
            &format!("max |roll| (bound {:.3}) [rad]", b.roll),
            format!("{:.4}", f.max_abs_angle_rad.roll),
            format!("{:.4}", n.max_abs_angle_rad.roll),
        );
        out += &row(
            &format!("max |pitch| (bound {:.3}) [rad]", b.pitch),
            format!("{:.4}", f.max_abs_angle_rad.pitch),
            format!("{:.4}", n.max_abs_angle_rad.pitch),
        );
        out += &row(
            &format!("max |yaw| (bound {:.3}) [rad]", b.yaw),
            format!("{:.4}", f.max_abs_angle_rad.yaw),
            format!("{:.4}", n.max_abs_angle_rad.yaw),
        );
        out += &row("violation steps", f.violation_steps.to_string(), n.violation_steps.to_string());
        out += &row(
            "interventions",
            filter_row(f, &|s| s.interventions.to_string()),
            filter_row(n, &|s| s.interventions.to_string()),
        );
        out += &row(
            "fallbacks",
            filter_row(f, &|s| s.fallbacks.to_string()),
            filter_row(n, &|s| s.fallbacks.to_string()),
        );
        out += &row(
            "filter step median / p99 [us]",
            filter_row(f, &|s| format!("{:.0} / {:.0}", s.solve_us.median, s.solve_us.p99)),
            filter_row(n, &|s| format!("{:.0} / {:.0}", s.solve_us.median, s.solve_us.p99)),
        );
        out += &row(
            "chattering [N/s]",
            filter_row(f, &|s| format!("{:.2}", s.chattering)),
            filter_row(n, &|s| format!("{:.2}", s.chattering)),
        );
    }
    out += "\nfiles:\n";
    for p in &c.files {
        out += &format!("  {}\n", p.display());
    }
    out
}
