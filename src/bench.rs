//! `safeflight bench`: timings users care about, measured in this build on this machine.
//!
//! Wall-clock numbers are noisy on a shared machine: every figure is the median over several
//! repetitions, and the spread is reported with it.

use crate::app::RunOptions;
use crate::scenario::LoadedScenario;
use crate::simulation::Simulation;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Distribution of one timing \[us\].
#[derive(Clone, Debug, Serialize)]
pub struct Timing {
    /// What was timed.
    pub name: String,
    /// Samples.
    pub samples: usize,
    /// Median \[us\].
    pub median_us: f64,
    /// Mean \[us\] (with the rare long samples, such as the steps that replan).
    pub mean_us: f64,
    /// 90th percentile \[us\].
    pub p90_us: f64,
    /// 99th percentile \[us\].
    pub p99_us: f64,
    /// Largest sample \[us\].
    pub max_us: f64,
}

impl Timing {
    /// Summarises samples \[us\].
    pub fn from_samples(name: &str, mut samples: Vec<f64>) -> Self {
        samples.sort_by(f64::total_cmp);
        let q = |p: f64| samples[((samples.len() - 1) as f64 * p).round() as usize];
        Self {
            name: name.to_owned(),
            samples: samples.len(),
            median_us: q(0.5),
            mean_us: samples.iter().sum::<f64>() / samples.len().max(1) as f64,
            p90_us: q(0.9),
            p99_us: q(0.99),
            max_us: *samples.last().unwrap_or(&0.0),
        }
    }
}

/// Times every step of `repetitions` runs of a scenario; `log` writes the MCAP log to a
/// temporary file as a real run does.
pub fn time_steps(loaded: &LoadedScenario, repetitions: usize, steps: u64, log: bool) -> Timing {
    time_steps_on(loaded, repetitions, steps, log, Some(1))
}

/// [`time_steps`] with the drones' filters on `threads` threads (`None`: one per core).
pub fn time_steps_on(
    loaded: &LoadedScenario,
    repetitions: usize,
    steps: u64,
    log: bool,
    threads: Option<usize>,
) -> Timing {
    let mut samples = Vec::new();
    let dir = std::env::temp_dir();
    for rep in 0..repetitions {
        let log_path = log.then(|| dir.join(format!("safeflight-bench-{}-{rep}.mcap", std::process::id())));
        let options = RunOptions { log_path: log_path.clone(), threads, ..Default::default() };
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
    let log = if log { "with log" } else { "no log" };
    let name = format!("{} step (plant+LQR, {log})", loaded.scenario.name);
    Timing::from_samples(&name, samples)
}

/// A whole mission: wall time and real-time factor (medians over the repetitions).
#[derive(Clone, Debug, Serialize)]
pub struct MissionTiming {
    /// What was run.
    pub name: String,
    /// Simulated time \[s\].
    pub sim_time_s: f64,
    /// Median wall time of the step loop \[s\].
    pub wall_time_s: f64,
    /// Simulated over wall time.
    pub real_time_factor: f64,
    /// Median CPU time of the step loop's thread \[s\] (`None` where Linux's
    /// `/proc/thread-self/schedstat` is missing): wall time minus the time the thread waited
    /// for a core, so the load of other processes changes it much less (in 4 ms ticks on the
    /// development VM).
    pub cpu_time_s: Option<f64>,
    /// Simulated over CPU time.
    pub cpu_real_time_factor: Option<f64>,
    /// Median of [`yardstick_ms`] timed before each repetition: how fast the host was.
    pub yardstick_ms: f64,
}

/// A fixed workload that is none of safeflight's code, timed next to the missions so that a
/// slow host can be told from a slow build \[ms of wall time\]: a hundred products of two
/// 96 x 96 matrices by plain loops (about 180 M floating-point operations). Wall time, because
/// this VM's `/proc/thread-self/schedstat` counts CPU time in 4 ms ticks.
pub fn yardstick_ms() -> f64 {
    const N: usize = 96;
    let a: Vec<f64> = (0..N * N).map(|k| ((k * 7919) % 1000) as f64 / 1000.0).collect();
    let mut c = vec![0.0; N * N];
    let started = std::time::Instant::now();
    for _ in 0..100 {
        for (i, row) in c.chunks_exact_mut(N).enumerate() {
            for (k, &aik) in a[i * N..(i + 1) * N].iter().enumerate() {
                for (c, b) in row.iter_mut().zip(&a[k * N..(k + 1) * N]) {
                    *c += aik * b;
                }
            }
        }
        std::hint::black_box(&mut c);
    }
    started.elapsed().as_secs_f64() * 1e3
}

/// CPU time \[s\] the calling thread has run, from `/proc/thread-self/schedstat` (nanoseconds).
pub fn thread_cpu_time_s() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: u64 = text.split_whitespace().next()?.parse().ok()?;
    Some(ns as f64 * 1e-9)
}

/// CPU time \[s\] of this whole process so far, every thread (finished ones included), user
/// plus system, from `/proc/self/stat` (in clock ticks, 10 ms on Linux; `None` elsewhere).
pub fn process_cpu_time_s() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the command name (which is in parentheses and may hold spaces): state is
    // field 3, utime 14 and stime 15.
    let rest = text.rsplit_once(')')?.1;
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |k: usize| fields.get(k - 3)?.parse::<u64>().ok();
    Some((ticks(14)? + ticks(15)?) as f64 / 100.0)
}

/// The median of `values` (not empty).
fn median(values: &mut [f64]) -> f64 {
    safeflight_core::stats::median(values).expect("at least one repetition")
}

/// Runs a whole scenario `repetitions` times (no log, the filters on this thread) and reports
/// the median wall and CPU times.
pub fn time_mission(loaded: &LoadedScenario, repetitions: usize, no_filter: bool) -> MissionTiming {
    let (mut walls, mut cpus, mut yardsticks) = (Vec::new(), Vec::new(), Vec::new());
    let mut sim_time_s = 0.0;
    for _ in 0..repetitions {
        yardsticks.push(yardstick_ms());
        let options = RunOptions { no_filter, threads: Some(1), ..Default::default() };
        let mut sim = Simulation::new(loaded.clone(), &options).expect("bench scenario builds");
        let cpu0 = thread_cpu_time_s();
        let s = sim.run(
            &std::sync::atomic::AtomicBool::new(false),
            std::time::Duration::from_secs(3600),
            &mut |_| {},
        );
        if let (Some(a), Some(b)) = (cpu0, thread_cpu_time_s()) {
            cpus.push(b - a);
        }
        sim_time_s = s.sim_time_s;
        walls.push(s.wall_time_s);
    }
    let wall = median(&mut walls);
    let cpu = (cpus.len() == walls.len()).then(|| median(&mut cpus));
    let name = format!(
        "{} mission ({})",
        loaded.scenario.name,
        if no_filter { "bare LQR" } else { "as configured" }
    );
    MissionTiming {
        name,
        sim_time_s,
        wall_time_s: wall,
        real_time_factor: sim_time_s / wall,
        cpu_time_s: cpu,
        cpu_real_time_factor: cpu.map(|c| sim_time_s / c),
        yardstick_ms: median(&mut yardsticks),
    }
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
    /// Whole missions.
    pub missions: Vec<MissionTiming>,
}

/// Runs the benchmark suite.
pub fn run_suite(repetitions: usize) -> BenchReport {
    let maze = LoadedScenario::builtin("paper_maze_waypoints").expect("built in").expect("valid");
    let paper = LoadedScenario::builtin("paper_maze").expect("built in").expect("valid");
    let steps = LoadedScenario::builtin("step_tracking").expect("built in").expect("valid");
    let missions = vec![
        time_mission(&paper, repetitions, false),
        time_mission(&paper, repetitions, true),
        time_mission(&steps, repetitions, false),
    ];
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
        missions,
    }
}

/// The report as text.
pub fn to_text(r: &BenchReport) -> String {
    let mut out = format!("safeflight {} bench (release build: {})\n", r.version, !cfg!(debug_assertions));
    out += &format!(
        "  {:<52} {:>8} {:>10} {:>10} {:>10} {:>10}\n",
        "timing", "samples", "median us", "p90 us", "p99 us", "max us"
    );
    for t in &r.timings {
        out += &format!(
            "  {:<52} {:>8} {:>10.1} {:>10.1} {:>10.1} {:>10.1}\n",
            t.name, t.samples, t.median_us, t.p90_us, t.p99_us, t.max_us
        );
    }
    out += &format!(
        "  real-time factor of one drone with log (from the median step): {:.0}x\n",
        r.real_time_factor_with_log
    );
    for m in &r.missions {
        out += &format!(
            "  {:<52} {:>8.2} s simulated in {:.3} s wall: {} real time",
            m.name,
            m.sim_time_s,
            m.wall_time_s,
            crate::summary::real_time(m.real_time_factor)
        );
        if let (Some(c), Some(f)) = (m.cpu_time_s, m.cpu_real_time_factor) {
            out += &format!(" ({c:.3} s CPU: {})", crate::summary::real_time(f));
        }
        out += &format!("; host yardstick {:.1} ms\n", m.yardstick_ms);
    }
    out
}

/// A scenario of `n` drones on a 1 m grid, each flying a planned, filtered trajectory across its
/// own cell (no two paths cross): the many-drone benchmark.
pub fn grid_scenario(n: usize, duration_s: f64) -> String {
    let side = (n as f64).sqrt().ceil() as usize;
    let drones: Vec<String> = (0..n)
        .map(|k| {
            let (i, j) = ((k % side) as f64, (k / side) as f64);
            format!(
                "(name: \"cf{k}\", start: ({i}, {j}, 0.5), mission: PlanTo((goal: ({}, {}, 1.0), max_speed_mps: 0.5)))",
                i + 0.5,
                j + 0.5
            )
        })
        .collect();
    format!(
        "Scenario(name: \"grid{n}\", seed: 7, duration_s: {duration_s}, \
         room: (min: (-0.5, -0.5, -0.1), max: ({m}, {m}, 2.0)), drones: [{}], \
         filter: (enabled: true), disturbance: (force_box_n: (0.001, 0.001, 0.001)), on_collision: Continue)",
        drones.join(", "),
        m = side as f64 + 0.5
    )
}

/// Peak resident memory of this process so far \[bytes\] (Linux `VmHWM`; `None` elsewhere).
///
/// The kernel keeps one high-water mark per process and it cannot be reset here (writing `5` to
/// `/proc/self/clear_refs` is refused on some kernels), so [`scaling`] runs each case in its own
/// process and reads this at the end of it.
pub fn peak_rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Per-step cost of many drones in one world.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ScalingPoint {
    /// Drones.
    pub drones: usize,
    /// Threads for the drones' filters and plans.
    pub threads: usize,
    /// Median wall time of a step \[us\].
    pub step_median_us: f64,
    /// Mean wall time of a step \[us\]: with the steps that replan, whose plans run in parallel
    /// too.
    pub step_mean_us: f64,
    /// Median step time per drone \[us\].
    pub per_drone_us: f64,
    /// Mean step time per drone \[us\]: the cost of a drone-step, replanning included.
    pub per_drone_mean_us: f64,
    /// Mean number of neighbours per drone and step: the other drones (and moving boxes)
    /// whose reach came near the drone's region, which its filter kept its plans off.
    pub neighbours_mean: f64,
    /// Real-time factor of the whole run: simulated time over wall time, i.e. the control
    /// period over the mean step (replanning steps included).
    pub real_time_factor: f64,
    /// The control period over the median step (what a typical step allows; above the whole
    /// run's factor when some steps replan).
    pub real_time_factor_median: f64,
    /// CPU time of the step loop, every thread, over its simulated time \[s/s\] (`None` where
    /// `/proc/self/stat` is missing): the real-time factor is at most its inverse times the
    /// threads, and on a loaded host it is what the run costs, whatever the other processes do.
    pub cpu_per_sim_s: Option<f64>,
    /// Peak resident memory of the process that ran this case alone, not counting the log (none
    /// is written) \[MB\]; `None` where the system does not report it.
    pub peak_rss_mb: Option<f64>,
}

/// Why [`scaling`] could not measure a case.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// The program could not find or start itself.
    #[error("cannot start the bench case {drones} drone(s), {threads} thread(s): {source}")]
    Spawn {
        /// Drones of the case.
        drones: usize,
        /// Threads of the case.
        threads: usize,
        /// The cause.
        source: std::io::Error,
    },
    /// The case's process failed.
    #[error("bench case {drones} drone(s), {threads} thread(s) failed ({status}): {stderr}")]
    Case {
        /// Drones of the case.
        drones: usize,
        /// Threads of the case.
        threads: usize,
        /// Its exit status.
        status: std::process::ExitStatus,
        /// What it printed on stderr.
        stderr: String,
    },
    /// The case's process printed something else than a [`ScalingPoint`].
    #[error("bench case {drones} drone(s), {threads} thread(s): unreadable result: {source}")]
    Output {
        /// Drones of the case.
        drones: usize,
        /// Threads of the case.
        threads: usize,
        /// The cause.
        source: serde_json::Error,
    },
}

/// The hidden sub-command that runs one case of [`scaling`] and prints its [`ScalingPoint`] as
/// JSON (`safeflight bench-case --drones N --threads T`).
pub const SCALING_CASE_COMMAND: &str = "bench-case";

/// Times `grid_scenario(n)` (2 s of flight, no log) with the filters on `threads` threads, in
/// this process: each step's wall time, the step loop's CPU time, and the neighbours each
/// drone's filter kept off (from its `FilterStats`); the peak memory is this process's, so it is the case's own only in a process
/// that ran nothing else (as [`scaling`] arranges).
pub fn scaling_case(n: usize, threads: usize) -> ScalingPoint {
    let text = grid_scenario(n, 2.0);
    let loaded = LoadedScenario::from_text(&text, "bench:grid", None).expect("grid scenario is valid");
    let options = RunOptions { threads: Some(threads), ..Default::default() };
    let mut sim = Simulation::new(loaded.clone(), &options).expect("bench scenario builds");
    let steps = sim.total_steps();
    let mut samples = Vec::new();
    let cpu0 = process_cpu_time_s();
    for _ in 0..steps {
        let started = Instant::now();
        sim.step();
        samples.push(started.elapsed().as_secs_f64() * 1e6);
    }
    let cpu_s = cpu0.zip(process_cpu_time_s()).map(|(a, b)| b - a);
    let (mut near, mut drone_steps) = (0u64, 0u64);
    for stats in sim.app().world().iter_entities().filter_map(|e| e.get::<safeflight_safety::FilterStats>()) {
        near += stats.moving_near_sum;
        drone_steps += stats.steps;
    }
    let sim_s = steps as f64 / loaded.scenario.control_rate_hz;
    let t = Timing::from_samples("grid step", samples);
    ScalingPoint {
        drones: n,
        threads,
        step_median_us: t.median_us,
        step_mean_us: t.mean_us,
        per_drone_us: t.median_us / n as f64,
        per_drone_mean_us: t.mean_us / n as f64,
        neighbours_mean: near as f64 / drone_steps.max(1) as f64,
        cpu_per_sim_s: cpu_s.map(|c| c / sim_s),
        real_time_factor: 1e6 / loaded.scenario.control_rate_hz / t.mean_us,
        real_time_factor_median: 1e6 / loaded.scenario.control_rate_hz / t.median_us,
        peak_rss_mb: peak_rss_bytes().map(|b| b as f64 / 1e6),
    }
}

/// Times `grid_scenario(n)` for each `n` (2 s of flight each, no log), with the filters on one
/// thread and on `threads`. Each case runs in a fresh process (this program, re-run with the
/// hidden [`SCALING_CASE_COMMAND`]), one after the other, so that every row reports its own
/// peak memory and no case inherits another's heap.
pub fn scaling(counts: &[usize], threads: usize) -> Result<Vec<ScalingPoint>, BenchError> {
    let mut runs: Vec<(usize, usize)> = counts.iter().map(|&n| (n, 1)).collect();
    if threads > 1 {
        runs.extend(counts.iter().filter(|&&n| n > 1).map(|&n| (n, threads)));
    }
    runs.into_iter().map(|(n, threads)| scaling_case_in_child(n, threads)).collect()
}

fn scaling_case_in_child(drones: usize, threads: usize) -> Result<ScalingPoint, BenchError> {
    let output = std::env::current_exe()
        .and_then(|exe| {
            std::process::Command::new(exe)
                .args([
                    SCALING_CASE_COMMAND,
                    "--drones",
                    &drones.to_string(),
                    "--threads",
                    &threads.to_string(),
                ])
                .stdin(std::process::Stdio::null())
                .output()
        })
        .map_err(|source| BenchError::Spawn { drones, threads, source })?;
    if !output.status.success() {
        return Err(BenchError::Case {
            drones,
            threads,
            status: output.status,
            stderr: String::from_utf8_lossy(&output.stderr).trim().to_owned(),
        });
    }
    serde_json::from_slice(&output.stdout).map_err(|source| BenchError::Output { drones, threads, source })
}

/// The scaling table as text.
pub fn scaling_text(points: &[ScalingPoint]) -> String {
    let mut out = String::from(
        "  drones  threads   step median   step mean   neighbours   per drone-step (median, mean)   real time (mean)   (median)   CPU s/sim s   peak RSS\n",
    );
    for p in points {
        out += &format!(
            "  {:>6} {:>8} {:>10.0} us {:>9.0} us {:>12.1} {:>16.0} us {:>8.0} us {:>17.1}x {:>9.1}x {:>13} {:>8} MB\n",
            p.drones,
            p.threads,
            p.step_median_us,
            p.step_mean_us,
            p.neighbours_mean,
            p.per_drone_us,
            p.per_drone_mean_us,
            p.real_time_factor,
            p.real_time_factor_median,
            p.cpu_per_sim_s.map_or("-".into(), |c| format!("{c:.2}")),
            p.peak_rss_mb.map_or("-".into(), |m| format!("{m:.0}"))
        );
    }
    out
}
