//! `safeflight sweep EXPERIMENT.ron`, `sweep merge DIR...`, `sweep report DIR`: the command
//! line of [`crate::sweep`].
#![allow(rustdoc::broken_intra_doc_links, rustdoc::invalid_html_tags)]

use crate::cli::{EXIT_BAD_INPUT, EXIT_FAILURE, emit};
use crate::sweep::{self, Experiment, Shard, SweepOptions};
use clap::{Args, Subcommand};
use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

/// `sweep --help`: the experiment file and the folder.
pub const SWEEP_AFTER_HELP: &str = "\
The experiment file (RON) names the scenarios (files relative to it, built-in names, or
generated worlds \"generated:FAMILY:SEEDS\"), the seeds (\"1..=100\"), and overrides of any scenario
field by its path, as a grid ({\"filter.enabled\": [true, false]}) and/or a seeded random sample.
See experiments/*.ron and the README.

The folder gets runs.csv and runs.parquet (one row per drone of each run), report.md,
rates.png, distributions.png, the journal runs.jsonl and sweep.json. Rerun the same command to
resume: finished runs are skipped. SIGINT/SIGTERM stop after dropping the runs in flight (they
are flown again on resume), write the tables of what is done and exit 130/143.

Shards: --shard I/N (1-based), or from a Slurm array (SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_MIN,
SLURM_ARRAY_TASK_COUNT) or a Kubernetes Indexed Job (JOB_COMPLETION_INDEX and SAFEFLIGHT_SHARDS);
shard I writes DIR/shard-I-of-N; `safeflight sweep merge DIR --out MERGED` joins them.

Exit status: 0 done; 1 a file could not be written; 2 a bad experiment or option; 128 + N
stopped by signal N.";

/// Arguments of `sweep`.
#[derive(Args, Debug)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SweepArgs {
    /// `merge` or `report` (without one: run the experiment).
    #[command(subcommand)]
    pub action: Option<SweepAction>,
    /// The experiment file (RON).
    #[arg(required = true)]
    pub experiment: Option<PathBuf>,
    /// The sweep's folder (default: out/sweep/<experiment name>).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Runs flown at once (default: one per core).
    #[arg(long, value_name = "N", value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=1024))]
    pub jobs: Option<usize>,
    /// Only shard I of N (1-based); default: from a Slurm array or a Kubernetes Indexed Job.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Leave the wall-clock columns (wall_time_s, real_time_factor, plan_ms_*, filter_us_*) out
    /// of the tables, which are then the same bytes on any machine and for any --jobs.
    #[arg(long)]
    pub no_wall_clock: bool,
    /// Also write what the sweep did (runs, wall time, runs per second, peak memory, the tally)
    /// as JSON to this file.
    #[arg(long, value_name = "FILE")]
    pub summary_json: Option<PathBuf>,
    /// No progress lines.
    #[arg(long)]
    pub quiet: bool,
    /// Wall time [s] between progress lines (default: 1 on a terminal, 10 otherwise).
    #[arg(long, value_name = "S")]
    pub progress_every: Option<f64>,
}

/// `sweep merge` and `sweep report`.
#[derive(Subcommand, Debug)]
pub enum SweepAction {
    /// Merge the shards (or parts) of one sweep into one folder, with its tables and report.
    Merge {
        /// Sweep folders, or folders of shard-* folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// The merged folder.
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Leave the wall-clock columns out of the tables.
        #[arg(long)]
        no_wall_clock: bool,
    },
    /// Write a sweep folder's report (report.md and figures) and print it.
    Report {
        /// The sweep folder.
        dir: PathBuf,
    },
}

/// Runs `safeflight sweep ...`.
pub fn sweep_command(args: SweepArgs) -> ExitCode {
    match args.action {
        Some(SweepAction::Merge { dirs, out, no_wall_clock }) => merge(&dirs, &out, !no_wall_clock),
        Some(SweepAction::Report { dir }) => report(&dir),
        None => run(args),
    }
}

fn run(args: SweepArgs) -> ExitCode {
    let Some(file) = args.experiment.as_ref() else {
        eprintln!("error: name an experiment file (or `merge`, `report`)");
        return ExitCode::from(EXIT_BAD_INPUT);
    };
    let shard = match args.shard.as_deref().map(Shard::parse).transpose() {
        Ok(Some(s)) => Some(s),
        Ok(None) => match Shard::from_env(|k| std::env::var(k).ok()) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(EXIT_BAD_INPUT);
            }
        },
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    let progress_every = match args.progress_every {
        None => Some(if std::io::stderr().is_terminal() {
            Duration::from_secs(1)
        } else {
            Duration::from_secs(10)
        }),
        Some(s) if s.is_finite() && s >= 0.0 => Some(Duration::from_secs_f64(s)),
        Some(s) => {
            eprintln!("error: --progress-every = {s}: must be a finite number >= 0");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    let experiment = match Experiment::from_path(file) {
        Ok(e) => e,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    let jobs = args.jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, usize::from));
    let options = SweepOptions {
        out: args.out.unwrap_or_else(|| PathBuf::from("out/sweep").join(&experiment.name)),
        jobs,
        shard,
        wall_clock: !args.no_wall_clock,
        progress_every: if args.quiet { None } else { progress_every },
    };
    let result = match sweep::sweep(&experiment, &options, crate::signals::stop_requested()) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_FAILURE);
        }
    };
    let report = sweep::report::write(&result.dir);
    let mut out = String::new();
    let rate = if result.wall_time_s > 0.0 { result.flown as f64 / result.wall_time_s } else { 0.0 };
    let peak_mb = crate::bench::peak_rss_bytes().map(|b| b as f64 / 1e6);
    let _ = writeln!(
        out,
        "sweep `{}`{}: {} of {} runs done ({} flown now, {} resumed) in {} ({rate:.1} runs/s on {jobs} jobs{}){}",
        experiment.name,
        shard.map_or(String::new(), |s| format!(" shard {}/{}", s.index, s.count)),
        result.resumed + result.flown,
        result.planned,
        result.flown,
        result.resumed,
        sweep::run::format_duration(result.wall_time_s),
        peak_mb.map_or(String::new(), |m| format!(", peak memory {m:.0} MB")),
        if result.interrupted { "; INTERRUPTED: rerun the same command to resume" } else { "" }
    );
    let _ = writeln!(out, "  {}", result.tally.line());
    let _ = writeln!(
        out,
        "  table: {} and {}",
        result.dir.join("runs.csv").display(),
        result.dir.join("runs.parquet").display()
    );
    let code = match report {
        Ok((_, files)) => {
            let names: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
            let _ = writeln!(out, "  report: {}", names.join(", "));
            None
        }
        Err(e) => {
            eprintln!("error: the report: {e}");
            Some(ExitCode::from(EXIT_FAILURE))
        }
    };
    emit(&out);
    if let Some(path) = &args.summary_json {
        let json = serde_json::json!({
            "experiment": experiment.name,
            "jobs": jobs,
            "runs_per_s": rate,
            "peak_rss_mb": peak_mb,
            "result": result,
        });
        let text = serde_json::to_string_pretty(&json).expect("a summary serialises") + "\n";
        if let Err(e) = std::fs::write(path, text) {
            eprintln!("error: cannot write {}: {e}", path.display());
            return ExitCode::from(EXIT_FAILURE);
        }
    }
    if let Some(code) = crate::signals::exit_code() {
        return ExitCode::from(code);
    }
    code.unwrap_or(ExitCode::SUCCESS)
}

fn merge(dirs: &[PathBuf], out: &std::path::Path, wall_clock: bool) -> ExitCode {
    match sweep::merge(dirs, out, wall_clock) {
        Ok(m) => {
            let mut text = format!(
                "merged {} folder(s) into {}: {} runs{}\n",
                m.sources.len(),
                out.display(),
                m.runs,
                if m.missing > 0 {
                    format!(", {} MISSING (a shard not finished or not given)", m.missing)
                } else {
                    String::new()
                }
            );
            match sweep::report::write(out) {
                Ok((_, files)) => {
                    let names: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
                    let _ = writeln!(text, "  report: {}", names.join(", "));
                    emit(&text);
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    emit(&text);
                    eprintln!("error: the report: {e}");
                    ExitCode::from(EXIT_FAILURE)
                }
            }
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(EXIT_BAD_INPUT)
        }
    }
}

fn report(dir: &std::path::Path) -> ExitCode {
    match sweep::report::write(dir) {
        Ok((report, files)) => {
            let names: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
            emit(&format!("{}\nwritten: {}\n", sweep::report::markdown(&report), names.join(", ")));
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(EXIT_BAD_INPUT)
        }
    }
}
