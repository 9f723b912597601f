//! `safeflight run`: the outputs checked before the first step, the run, the summary, and an
//! exit status that says how it ended.
//!
//! Exit status: 0 the run completed; 1 it failed, or an output (the log, the summary file,
//! stdout) could not be created or written (the OS error is on stderr); 2 bad input (the
//! scenario, an option); 128 + N stopped by signal N (see [`crate::signals`]).

use crate::app::{RunOptions, SetupError};
use crate::cli::{EXIT_BAD_INPUT, EXIT_FAILURE, RunArgs, emit, load};
use crate::scenario::DEFAULT_SCENARIO;
use crate::simulation::{Progress, Simulation};
use crate::summary::Summary;
use std::fs::File;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

/// Default wall time between progress lines on a terminal and elsewhere (a CI or Slurm log).
const PROGRESS_EVERY_TTY: Duration = Duration::from_millis(100);
const PROGRESS_EVERY_PIPE: Duration = Duration::from_secs(5);

/// Runs `safeflight run`.
pub(crate) fn run(args: RunArgs) -> ExitCode {
    let loaded = match load(args.scenario.as_deref().unwrap_or(DEFAULT_SCENARIO)) {
        Ok(l) => l,
        Err(code) => return code,
    };
    let seed = args.seed.unwrap_or(loaded.scenario.seed);
    let log_path = if args.no_log || !loaded.scenario.log.enabled {
        None
    } else {
        Some(
            args.out
                .clone()
                .unwrap_or_else(|| PathBuf::from(format!("out/{}-seed{seed}.mcap", loaded.scenario.name))),
        )
    };
    let progress_every = match progress_interval(args.progress_every) {
        Ok(every) => every,
        Err(message) => {
            eprintln!("error: {message}");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    let mut summary_file = match open_outputs(log_path.as_deref(), args.summary_json.as_deref()) {
        Ok(file) => file,
        Err(message) => {
            eprintln!("error: {message}");
            return ExitCode::from(EXIT_FAILURE);
        }
    };
    let options = RunOptions {
        seed: args.seed,
        duration_s: args.duration,
        log_path,
        no_filter: args.no_filter,
        threads: args.threads,
    };
    let origin = loaded.origin.clone();
    let mut sim = match Simulation::new(loaded, &options) {
        Ok(s) => s,
        Err(e) => {
            match &e {
                // An output's error names the output.
                SetupError::Log(_) => eprintln!("error: {e}"),
                // The scenario's, as `check` reports it.
                _ => eprintln!("error: {origin}: {e}"),
            }
            if let (Some(path), Some(_)) = (&args.summary_json, summary_file.take()) {
                // Created empty a moment ago: do not leave it behind.
                let _ = std::fs::remove_file(path);
            }
            return ExitCode::from(setup_exit_code(&e));
        }
    };
    let show_progress = !args.quiet;
    let tty = std::io::stderr().is_terminal();
    let mut progress = |p: Progress| {
        if show_progress {
            print_progress(&p, tty);
        }
    };
    let every = progress_every.unwrap_or(if tty { PROGRESS_EVERY_TTY } else { PROGRESS_EVERY_PIPE });
    let summary = sim.run(crate::signals::stop_requested(), every, &mut progress);
    if show_progress {
        print_final_progress(&summary, tty);
    }
    emit(&summary.to_text());
    report(&summary, args.summary_json.as_deref().zip(summary_file.as_mut()))
}

/// The exit status of a run that could not be set up: an output error is not bad input.
fn setup_exit_code(e: &SetupError) -> u8 {
    use safeflight_log::LogError;
    match e {
        SetupError::Log(LogError::Settings(_)) => EXIT_BAD_INPUT,
        SetupError::Log(_) => EXIT_FAILURE,
        _ => EXIT_BAD_INPUT,
    }
}

/// `--progress-every` as a duration; `None` for the default.
fn progress_interval(seconds: Option<f64>) -> Result<Option<Duration>, String> {
    match seconds {
        None => Ok(None),
        Some(s) if s.is_finite() && s >= 0.0 => Ok(Some(Duration::from_secs_f64(s))),
        Some(s) => Err(format!("--progress-every = {s}: must be a finite number >= 0")),
    }
}

/// Creates the folders of the log and of the summary file and creates (truncates) the summary
/// file, so that an unwritable path fails before the first step, naming the path and the OS
/// error. The log file itself is created with the run (before its first step).
fn open_outputs(log: Option<&Path>, summary_json: Option<&Path>) -> Result<Option<File>, String> {
    for path in log.iter().chain(summary_json.iter()) {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| {
                format!("cannot create the folder {} of {}: {e}", dir.display(), path.display())
            })?;
        }
    }
    summary_json
        .map(|path| {
            File::create(path).map_err(|e| format!("cannot create the summary file {}: {e}", path.display()))
        })
        .transpose()
}

/// Writes the summary file, reports a log error on stderr, and returns the exit status.
fn report(summary: &Summary, summary_file: Option<(&Path, &mut File)>) -> ExitCode {
    let mut failed = false;
    if let Some(e) = &summary.log_error {
        eprintln!("error: {e}");
        failed = true;
    }
    if let Some((path, file)) = summary_file
        && let Err(e) = file.write_all(summary.to_json().as_bytes()).and_then(|()| file.flush())
    {
        eprintln!("error: cannot write the summary to {}: {e}", path.display());
        failed = true;
    }
    if failed {
        return ExitCode::from(EXIT_FAILURE);
    }
    if let Some(code) = crate::signals::exit_code() {
        return ExitCode::from(code);
    }
    if summary.completed { ExitCode::SUCCESS } else { ExitCode::from(EXIT_FAILURE) }
}

/// The progress line's last word: where the run ended (it may end before its duration, when
/// every drone has finished; the bar is then full, not stuck where it stopped).
fn print_final_progress(summary: &Summary, tty: bool) {
    let mut err = std::io::stderr().lock();
    let line = format!("{:.2} s simulated; ended: {}", summary.sim_time_s, summary.end);
    let _ = if tty {
        writeln!(err, "\r[{}] {line}{}", "#".repeat(30), " ".repeat(20))
    } else {
        writeln!(err, "progress: done, {line}")
    };
}

fn print_progress(p: &Progress, tty: bool) {
    let frac = if p.total_steps > 0 { p.step as f64 / p.total_steps as f64 } else { 1.0 };
    let rtf = if p.wall_time_s > 0.0 { p.sim_time_s / p.wall_time_s } else { 0.0 };
    let mut err = std::io::stderr().lock();
    if tty {
        let width = 30;
        let filled = ((frac * width as f64).round() as usize).min(width);
        let _ = write!(
            err,
            "\r[{}{}] {:6.2} s simulated, {:>7} real time ",
            "#".repeat(filled),
            ".".repeat(width - filled),
            p.sim_time_s,
            crate::summary::real_time(rtf)
        );
    } else {
        let _ = writeln!(
            err,
            "progress: {:5.1} % ({:.2} s simulated, {} real time)",
            frac * 100.0,
            p.sim_time_s,
            crate::summary::real_time(rtf)
        );
    }
    let _ = err.flush();
}
