//! `safeflight bench --sweep N`: the sweep's throughput on this machine, each sweep a child
//! process (`safeflight sweep`) so that each reports its own peak memory. The parallel
//! efficiency (runs per second on J jobs over J times runs per second on one) is the median of
//! three pairs of sweeps of N/4 runs, one job then J jobs, alternated so that a change in the
//! machine's load falls on both; then N runs on J jobs (the throughput, with the tables and the
//! report), and N/10 on J jobs (peak memory against the sweep's length).

use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// One sweep of the bench.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Point {
    /// Runs.
    pub runs: u64,
    /// Jobs.
    pub jobs: usize,
    /// Wall time of the whole command (expansion, runs, tables, report) \[s\].
    pub wall_s: f64,
    /// Runs per second of the runs alone.
    pub runs_per_s: f64,
    /// Peak resident memory of the process \[MB\].
    pub peak_rss_mb: Option<f64>,
}

/// The bench's result.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SweepBench {
    /// The alternated pairs of N/4 runs (one job, every core).
    pub pairs: Vec<(Point, Point)>,
    /// The median over the pairs of `all.runs_per_s / (jobs x one.runs_per_s)`.
    pub parallel_efficiency: f64,
    /// N runs on every core.
    pub all_jobs: Point,
    /// A tenth of the runs on every core (for the memory).
    pub tenth: Point,
}

/// Runs the bench with `runs` runs, in a scratch folder under `scratch`.
pub fn bench(runs: u64, jobs: usize, scratch: &Path) -> Result<SweepBench, String> {
    std::fs::create_dir_all(scratch).map_err(|e| format!("cannot create {}: {e}", scratch.display()))?;
    let point = |n: u64, jobs: usize| -> Result<Point, String> {
        let tag = format!("{n}-runs-{jobs}-jobs");
        let file = scratch.join(format!("{tag}.ron"));
        let text = format!("(name: \"bench-{tag}\", scenarios: [\"paper_maze\"], seeds: \"1..={n}\")\n");
        std::fs::write(&file, text).map_err(|e| format!("cannot write {}: {e}", file.display()))?;
        let out = scratch.join(&tag);
        let _ = std::fs::remove_dir_all(&out);
        let summary = scratch.join(format!("{tag}.json"));
        let exe = std::env::current_exe().map_err(|e| format!("cannot find this program: {e}"))?;
        let start = Instant::now();
        let status = std::process::Command::new(exe)
            .arg("sweep")
            .arg(&file)
            .arg("--out")
            .arg(&out)
            .args(["--quiet", "--jobs", &jobs.to_string(), "--summary-json"])
            .arg(&summary)
            .stdout(std::process::Stdio::null())
            .status()
            .map_err(|e| format!("cannot start a sweep: {e}"))?;
        let wall_s = start.elapsed().as_secs_f64();
        if !status.success() {
            return Err(format!("the sweep of {tag} failed ({status})"));
        }
        #[derive(Deserialize)]
        struct Summary {
            runs_per_s: f64,
            peak_rss_mb: Option<f64>,
        }
        let text = std::fs::read_to_string(&summary).map_err(|e| format!("{}: {e}", summary.display()))?;
        let s: Summary = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", summary.display()))?;
        let _ = std::fs::remove_dir_all(&out);
        Ok(Point { runs: n, jobs, wall_s, runs_per_s: s.runs_per_s, peak_rss_mb: s.peak_rss_mb })
    };
    let quarter = (runs / 4).max(1);
    let pairs: Vec<(Point, Point)> =
        (0..3).map(|_| Ok((point(quarter, 1)?, point(quarter, jobs)?))).collect::<Result<_, String>>()?;
    let ratios: Vec<f64> =
        pairs.iter().map(|(one, all)| all.runs_per_s / (jobs as f64 * one.runs_per_s)).collect();
    let parallel_efficiency = safeflight_core::stats::median(&ratios).unwrap_or(f64::NAN);
    let all_jobs = point(runs, jobs)?;
    let tenth = point((runs / 10).max(1), jobs)?;
    Ok(SweepBench { pairs, parallel_efficiency, all_jobs, tenth })
}

/// The bench as text.
pub fn text(b: &SweepBench) -> String {
    let mut out =
        String::from("sweep of paper_maze runs (filter on, no logs), each sweep a child process:\n");
    let _ = writeln!(out, "  {:>6} {:>5} {:>10} {:>10} {:>10}", "runs", "jobs", "wall", "runs/s", "peak RSS");
    let pairs = b.pairs.iter().flat_map(|(one, all)| [one, all]);
    for p in pairs.chain([&b.all_jobs, &b.tenth]) {
        let _ = writeln!(
            out,
            "  {:>6} {:>5} {:>8.1} s {:>10.2} {:>7} MB",
            p.runs,
            p.jobs,
            p.wall_s,
            p.runs_per_s,
            p.peak_rss_mb.map_or("-".into(), |m| format!("{m:.0}"))
        );
    }
    let _ = writeln!(
        out,
        "  parallel efficiency on {} jobs: {:.1} % (median of the {} pairs: runs/s over {} x runs/s on one job)",
        b.all_jobs.jobs,
        100.0 * b.parallel_efficiency,
        b.pairs.len(),
        b.all_jobs.jobs
    );
    out
}
