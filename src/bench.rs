//! `safeflight bench`: timings users care about, measured in this build on this machine.
//!
//! Wall-clock numbers are noisy on a shared machine: every figure is the median over several
//! repetitions, and the spread is reported with it.

use crate::app::RunOptions;
use crate::scenario::LoadedScenario;
use crate::simulation::Simulation;
use serde::Serialize;
use std::time::Instant;

/// Distribution of one timing [us].
#[derive(Clone, Debug, Serialize)]
pub struct Timing {
    /// What was timed.
    pub name: String,
    /// Samples.
    pub samples: usize,
    /// Median [us].
    pub median_us: f64,
    /// 90th percentile [us].
    pub p90_us: f64,
    /// 99th percentile [us].
    pub p99_us: f64,
    /// Largest sample [us].
    pub max_us: f64,
}

impl Timing {
    /// Summarises samples [us].
    pub fn from_samples(name: &str, mut samples: Vec<f64>) -> Self {
        samples.sort_by(f64::total_cmp);
        let q = |p: f64| samples[((samples.len() - 1) as f64 * p).round() as usize];
        Self {
            name: name.to_owned(),
            samples: samples.len(),
            median_us: q(0.5),
            p90_us: q(0.9),
            p99_us: q(0.99),
            max_us: *samples.last().unwrap_or(&0.0),
        }
    }
}

/// Times every step of `repetitions` runs of a scenario; `log` writes the MCAP log to a
/// temporary file as a real run does.
pub fn time_steps(loaded: &LoadedScenario, repetitions: usize, steps: u64, log: bool) -> Timing {
    let mut samples = Vec::new();
    let dir = std::env::temp_dir();
    for rep in 0..repetitions {
        let log_path = log.then(|| dir.join(format!("safeflight-bench-{}-{rep}.mcap", std::process::id())));
        let options = RunOptions { log_path: log_path.clone(), ..Default::default() };
        let mut sim = Simulation::new(loaded.clone(), &options).expect("bench scenario builds");
        for _ in 0..steps.min(sim.total_steps()) {
            let t = Instant::now();
            sim.step();
            samples.push(t.elapsed().as_secs_f64() * 1e6);
        }
        drop(sim);
        if let Some(p) = log_path {
            let _ = std::fs::remove_file(p);
        }
    }
    let name = format!(
        "{} step ({}, {})",
        loaded.scenario.name,
        if log { "with log" } else { "no log" },
        "plant+LQR"
    );
    Timing::from_samples(&name, samples)
}

/// The results of `safeflight bench`.
#[derive(Clone, Debug, Serialize)]
pub struct BenchReport {
    /// Program version.
    pub version: String,
    /// Timings.
    pub timings: Vec<Timing>,
    /// Real-time factor of the whole step loop of the default scenario with its log.
    pub real_time_factor_with_log: f64,
}

/// Runs the benchmark suite.
pub fn run_suite(repetitions: usize) -> BenchReport {
    let maze = LoadedScenario::builtin("paper_maze").expect("built in").expect("valid");
    let hover = LoadedScenario::builtin("hover").expect("built in").expect("valid");
    let with_log = time_steps(&maze, repetitions, u64::MAX, true);
    let timings = vec![
        with_log.clone(),
        time_steps(&maze, repetitions, u64::MAX, false),
        time_steps(&hover, repetitions, 500, true),
    ];
    let dt_us = 1e6 / maze.scenario.control_rate_hz;
    BenchReport {
        version: env!("CARGO_PKG_VERSION").into(),
        real_time_factor_with_log: dt_us / with_log.median_us,
        timings,
    }
}

/// The report as text.
pub fn to_text(r: &BenchReport) -> String {
    let mut out = format!("safeflight {} bench (release build: {})\n", r.version, !cfg!(debug_assertions));
    out += &format!(
        "  {:<44} {:>8} {:>10} {:>10} {:>10} {:>10}\n",
        "timing", "samples", "median us", "p90 us", "p99 us", "max us"
    );
    for t in &r.timings {
        out += &format!(
            "  {:<44} {:>8} {:>10.1} {:>10.1} {:>10.1} {:>10.1}\n",
            t.name, t.samples, t.median_us, t.p90_us, t.p99_us, t.max_us
        );
    }
    out += &format!(
        "  real-time factor of one drone with log (from the median step): {:.0}x\n",
        r.real_time_factor_with_log
    );
    out
}
