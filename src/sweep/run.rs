//! Flying a sweep's runs: a pool of worker threads takes the runs in order, the main thread
//! appends each finished run to the journal, keeps the tally and prints the progress.

use super::experiment::{Experiment, LogPolicy, RunRef};
use super::journal::{self, Header, Journal, Record};
use super::rows::{self, Outcome, Row};
use super::shard::Shard;
use super::tables;
use crate::app::RunOptions;
use crate::simulation::{RunEnd, Simulation};
use std::io::{IsTerminal, Write};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// How to run a sweep.
#[derive(Clone, Debug)]
pub struct SweepOptions {
    /// The sweep's folder (a shard writes to `out/shard-I-of-N`).
    pub out: PathBuf,
    /// Runs flown at once (threads).
    pub jobs: usize,
    /// Only this shard's runs.
    pub shard: Option<Shard>,
    /// Keep the wall-clock columns in the tables.
    pub wall_clock: bool,
    /// Wall time between progress lines (`None`: no progress).
    pub progress_every: Option<Duration>,
}

/// The running tally, over the drones' rows of the finished runs.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Tally {
    /// Runs finished (in this folder, resumed ones included).
    pub runs: u64,
    /// Drone rows.
    pub drones: u64,
    /// Drones that reached their goal.
    pub goals: u64,
    /// Drones that exceeded an angle bound at least once.
    pub over_bound: u64,
    /// Drones with at least one collision.
    pub collided: u64,
    /// Runs that failed (interrupted by nothing but an internal failure).
    pub failed: u64,
    /// Runs that could not be set up.
    pub refused: u64,
}

impl Tally {
    fn add(&mut self, rows: &[Row]) {
        self.runs += 1;
        let flag = |r: &Row, k: &str| r.get(k).and_then(serde_json::Value::as_bool).unwrap_or(false);
        let count = |r: &Row, k: &str| r.get(k).and_then(serde_json::Value::as_u64).unwrap_or(0);
        match rows.first().and_then(|r| r.get("status")).and_then(|s| s.as_str()) {
            Some("refused") => self.refused += 1,
            Some("failed") => self.failed += 1,
            _ => {}
        }
        for r in rows.iter().filter(|r| r.get("drone").is_some_and(|d| !d.is_null())) {
            self.drones += 1;
            self.goals += u64::from(flag(r, "reached_goal"));
            self.over_bound += u64::from(count(r, "violation_steps") > 0);
            self.collided += u64::from(count(r, "collisions") > 0);
        }
    }

    /// The tally as one line.
    pub fn line(&self) -> String {
        format!(
            "goals {}/{} drones, over a bound {}, collided {}, failed {}, refused {}",
            self.goals, self.drones, self.over_bound, self.collided, self.failed, self.refused
        )
    }
}

/// What a sweep did.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SweepResult {
    /// The folder written.
    pub dir: PathBuf,
    /// Runs of this folder (its shard's, or all).
    pub planned: u64,
    /// Runs found done when it started.
    pub resumed: u64,
    /// Runs flown now.
    pub flown: u64,
    /// The tally over every finished run of the folder.
    pub tally: Tally,
    /// Wall time \[s\].
    pub wall_time_s: f64,
    /// Whether a stop signal ended it early.
    pub interrupted: bool,
}

/// Runs (or resumes) the sweep, then writes its tables.
pub fn sweep(
    experiment: &Experiment,
    options: &SweepOptions,
    stop: &AtomicBool,
) -> Result<SweepResult, String> {
    let start = Instant::now();
    let total = experiment.run_count();
    let dir = match options.shard {
        Some(s) => options.out.join(s.folder()),
        None => options.out.clone(),
    };
    let columns = rows::schema(experiment);
    let header = Header {
        experiment: experiment.name.clone(),
        file: experiment.file.clone(),
        fingerprint: experiment.fingerprint(),
        runs: total,
        shard: options.shard.map(|s| [s.index, s.count]),
        swept: experiment.swept.clone(),
        columns: Header::describe_columns(&columns),
    };
    let (mut journal, done) = Journal::open(&dir, &header)?;
    let mine = |i: &u64| options.shard.is_none_or(|s| s.holds(*i));
    let planned = (0..total).filter(mine).count() as u64;
    let mut todo: Vec<u64> = (0..total).filter(|i| mine(i) && !done.contains_key(i)).collect();
    // Flown seed by seed across the configurations, so that the running tally and the ETA
    // speak for the whole experiment from the start (the table is in run order anyway).
    let seeds = experiment.seeds.len() as u64;
    todo.sort_by_key(|i| (i % seeds, i / seeds));
    let mut tally = Tally::default();
    for batch in journal::batches(std::slice::from_ref(&dir), &done, tables::ROW_GROUP) {
        let batch =
            batch.map_err(|e| format!("cannot read {}: {e}", dir.join(journal::RUNS_FILE).display()))?;
        for run_rows in group_by_run(&batch) {
            tally.add(run_rows);
        }
    }
    let resumed = done.len() as u64;
    let log_dir = dir.join("logs");
    if experiment.logs != LogPolicy::None {
        std::fs::create_dir_all(&log_dir).map_err(|e| format!("cannot create {}: {e}", log_dir.display()))?;
    }
    let progress = Progress::new(options.progress_every, planned, resumed);
    let cursor = AtomicUsize::new(0);
    let (send, receive) = mpsc::channel::<Record>();
    let mut flown = 0u64;
    let mut write_error = None;
    std::thread::scope(|scope| {
        for _ in 0..options.jobs.max(1).min(todo.len().max(1)) {
            let send = send.clone();
            let (todo, cursor, log_dir) = (&todo, &cursor, &log_dir);
            scope.spawn(move || {
                while !stop.load(Ordering::Relaxed) {
                    let Some(&index) = todo.get(cursor.fetch_add(1, Ordering::Relaxed)) else { break };
                    let run = experiment.run(index);
                    if let Some(record) = fly(experiment, run, log_dir, stop)
                        && send.send(record).is_err()
                    {
                        break;
                    }
                }
            });
        }
        drop(send);
        let mut progress = progress;
        loop {
            match receive.recv_timeout(Duration::from_millis(200)) {
                Ok(record) => {
                    if write_error.is_none()
                        && let Err(e) = journal.append(&record)
                    {
                        // Nothing more would be kept: stop the workers.
                        write_error = Some(e);
                        stop.store(true, Ordering::Relaxed);
                    }
                    tally.add(&record.rows);
                    flown += 1;
                    progress.tick(&tally, false);
                }
                Err(mpsc::RecvTimeoutError::Timeout) => progress.tick(&tally, false),
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
        }
        progress.tick(&tally, true);
    });
    if let Some(e) = write_error {
        return Err(e);
    }
    write_tables(&dir, &columns, options.wall_clock)?;
    Ok(SweepResult {
        dir,
        planned,
        resumed,
        flown,
        tally,
        wall_time_s: start.elapsed().as_secs_f64(),
        interrupted: flown + resumed < planned,
    })
}

/// Rebuilds `runs.csv` and `runs.parquet` of a folder from its journal, in run order.
pub fn write_tables(dir: &Path, columns: &[super::rows::Column], wall_clock: bool) -> Result<(), String> {
    let index = journal::index_of(dir, 0)?;
    let columns = if wall_clock { columns.to_vec() } else { tables::without_wall_clock(columns) };
    let files = [dir.to_path_buf()];
    let mut batches = journal::batches(&files, &index, tables::ROW_GROUP);
    tables::write(&columns, &mut batches, &dir.join(journal::CSV_FILE), &dir.join(journal::PARQUET_FILE))
}

/// Splits a batch of rows into runs (consecutive rows of one run number).
pub fn group_by_run(rows: &[Row]) -> impl Iterator<Item = &[Row]> {
    rows.chunk_by(|a, b| a.get("run") == b.get("run"))
}

/// Flies one run; `None` when a stop signal interrupted it (it is not recorded, and a rerun
/// flies it again).
fn fly(experiment: &Experiment, run: RunRef, log_dir: &Path, stop: &AtomicBool) -> Option<Record> {
    let variant = &experiment.variants[run.variant];
    let keep_log = experiment.logs != LogPolicy::None && variant.loaded.scenario.log.enabled;
    let log_path = keep_log.then(|| log_dir.join(format!("run-{:07}.mcap", run.index)));
    let options = RunOptions {
        seed: Some(run.seed),
        duration_s: experiment.duration_s,
        log_path: log_path.clone(),
        no_filter: false,
        threads: Some(1),
    };
    let outcome =
        catch_unwind(AssertUnwindSafe(|| match Simulation::new(variant.loaded.clone(), &options) {
            Ok(mut sim) => Outcome::Ran(Box::new(sim.run(stop, Duration::MAX, &mut |_| {}))),
            Err(e) => Outcome::Refused(e.to_string()),
        }))
        .unwrap_or_else(|panic| {
            let message = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| (*s).to_owned()))
                .unwrap_or_else(|| "unknown panic".into());
            Outcome::Refused(format!("internal error while setting up the run: {message}"))
        });
    let remove_log = || {
        if let Some(p) = &log_path {
            let _ = std::fs::remove_file(p);
            let _ = std::fs::remove_file(safeflight_log::layout_path(p));
        }
    };
    if let Outcome::Ran(s) = &outcome
        && s.end == RunEnd::Interrupted.describe()
    {
        remove_log();
        return None;
    }
    let keep = match (&outcome, experiment.logs) {
        (_, LogPolicy::All) => true,
        (Outcome::Ran(s), LogPolicy::Misses) => is_miss(s),
        (Outcome::Ran(s), LogPolicy::Failed) => !s.completed || s.drones.iter().any(|d| d.collisions > 0),
        _ => false,
    };
    let log = match (&log_path, keep, &outcome) {
        (Some(p), true, Outcome::Ran(_)) => {
            Some(p.file_name().map(|n| format!("logs/{}", n.to_string_lossy())))
        }
        _ => None,
    }
    .flatten();
    if log.is_none() {
        remove_log();
    }
    let rows = rows::rows(experiment, run, &outcome, log.as_deref());
    Some(Record { run: run.index, key: experiment.run_key(run), rows })
}

/// A run worth its log: it failed, or a drone collided, left an angle bound or missed its goal.
fn is_miss(s: &crate::summary::Summary) -> bool {
    !s.completed || s.drones.iter().any(|d| d.collisions > 0 || d.violation_steps > 0 || !d.reached_goal)
}

/// The progress line: runs done of planned, the rate, the ETA and the tally.
struct Progress {
    every: Option<Duration>,
    tty: bool,
    start: Instant,
    last: Instant,
    planned: u64,
    resumed: u64,
}

impl Progress {
    fn new(every: Option<Duration>, planned: u64, resumed: u64) -> Self {
        let now = Instant::now();
        Self { every, tty: std::io::stderr().is_terminal(), start: now, last: now, planned, resumed }
    }

    fn tick(&mut self, tally: &Tally, last: bool) {
        let Some(every) = self.every else { return };
        if !last && self.last.elapsed() < every {
            return;
        }
        self.last = Instant::now();
        let elapsed = self.start.elapsed().as_secs_f64();
        let new = tally.runs.saturating_sub(self.resumed);
        let left = self.planned.saturating_sub(tally.runs);
        let eta = if new > 0 { format_duration(elapsed / new as f64 * left as f64) } else { "-".into() };
        let pct = if self.planned > 0 { 100.0 * tally.runs as f64 / self.planned as f64 } else { 100.0 };
        let line = format!(
            "sweep: {}/{} runs ({pct:.1} %), {} elapsed, ETA {eta}; {}",
            tally.runs,
            self.planned,
            format_duration(elapsed),
            tally.line()
        );
        let mut err = std::io::stderr().lock();
        let _ = if self.tty {
            write!(err, "\r{line}  {}", if last { "\n" } else { "" })
        } else {
            writeln!(err, "{line}")
        };
        let _ = err.flush();
    }
}

/// `95 s`, `4 min 05 s`, `2 h 03 min`.
pub fn format_duration(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    match s {
        0..60 => format!("{s} s"),
        60..3600 => format!("{} min {:02} s", s / 60, s % 60),
        _ => format!("{} h {:02} min", s / 3600, (s % 3600) / 60),
    }
}
