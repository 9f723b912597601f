//! The command line: `safeflight run | check | generate | plan | compare | plot | bench | scenarios`.
//!
//! The doc comments of the argument structs are clap's `--help` text, written for a terminal
//! (`[s]`, `<scenario>`), not as rustdoc markup.
#![allow(rustdoc::broken_intra_doc_links, rustdoc::invalid_html_tags)]

use crate::app::RunOptions;
use crate::scenario::{BUILTIN_SCENARIOS, DEFAULT_SCENARIO, LoadedScenario};
use crate::simulation::{Progress, Simulation};
use clap::{Args, Parser, Subcommand};
use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// Exit status of a run that was interrupted (128 + SIGINT).
const EXIT_INTERRUPTED: u8 = 130;
/// Exit status of bad input.
const EXIT_BAD_INPUT: u8 = 2;
/// Exit status of an internal failure.
const EXIT_FAILURE: u8 = 1;
/// Seeds of the paper maze flown by `bench --worlds`.
const PAPER_MAZE_SEEDS: u64 = 60;

/// Headless simulator of safe kinodynamic motion planning for quadrotors.
#[derive(Parser, Debug)]
#[command(name = "safeflight", version, about, long_about = None)]
pub struct Cli {
    /// What to do (default: `run` on the built-in paper_maze scenario).
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// Sub-commands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run a scenario and print its summary.
    Run(RunArgs),
    /// Validate scenario files without running them.
    Check {
        /// Scenario files (or built-in names).
        #[arg(required = true)]
        files: Vec<String>,
    },
    /// Run a scenario filtered and bare with one seed; write both logs, both summaries and the
    /// figures, and print a side-by-side table.
    Compare {
        /// Scenario file or built-in name (default: paper_maze).
        scenario: Option<String>,
        /// Output folder.
        #[arg(long, default_value = "out/compare")]
        out: PathBuf,
        /// Seed instead of the scenario's.
        #[arg(long)]
        seed: Option<u64>,
    },
    /// Draw the paper's figures (PNG and SVG) from a run's log.
    Plot {
        /// The MCAP log of a safeflight run.
        log: PathBuf,
        /// Another run's log to overlay (e.g. the bare run).
        #[arg(long)]
        overlay: Option<PathBuf>,
        /// Output folder.
        #[arg(long, default_value = "out/figures")]
        out: PathBuf,
    },
    /// Run only the planner, from each drone's start to its goal, and print the paths.
    Plan {
        /// Scenario file or built-in name.
        scenario: String,
        /// RRT* iterations (deterministic; default: the scenario's budget).
        #[arg(long, conflicts_with = "time_ms")]
        iterations: Option<u64>,
        /// Wall-clock budget [ms] instead of iterations (results depend on the machine).
        #[arg(long)]
        time_ms: Option<f64>,
        /// Seed instead of the scenario's.
        #[arg(long)]
        seed: Option<u64>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// List the built-in scenarios.
    Scenarios,
    /// Feed recorded safety-filter problems (CSV: k, x0..x11, udes0_N..udes3_N) to the filter in
    /// order and write its answers; compare with recorded answers (ipopt_u0_N..) when present.
    #[command(name = "replay-filter")]
    ReplayFilter {
        /// The problems (e.g. tests/data/psf_replay_problems.csv, the recorded IPOPT filter).
        problems: PathBuf,
        /// Vehicle and filter settings (RON; default: the fixture's problem,
        /// assets/filter/psf_replay.ron).
        #[arg(long, value_name = "FILE.ron")]
        settings: Option<PathBuf>,
        /// Write the answers here (CSV: k, certified, status, u0_N..u3_N, solve_us).
        #[arg(long, value_name = "ANSWERS.csv")]
        out: Option<PathBuf>,
    },
    /// Write a seeded, solvable world of a family as a scenario file (stdout, or --out).
    Generate {
        /// The family.
        family: crate::generate::Family,
        /// Seed of the world (the same seed gives the same file).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Pillars (forest), walls (slalom) or boxes (clutter) (default: 40, 5, 25).
        #[arg(long, alias = "pillars", alias = "walls", alias = "boxes")]
        count: Option<usize>,
        /// Smallest gap between obstacles on the way [m] (default: the planner's inflated
        /// diameter plus 3 cm, 0.25 m).
        #[arg(long)]
        min_gap: Option<f64>,
        /// Write the scenario here instead of stdout.
        #[arg(long, value_name = "FILE.ron")]
        out: Option<PathBuf>,
    },
    /// Measure step times on this machine (build with --release).
    Bench {
        /// Repetitions of each measurement (the median is over all of them).
        #[arg(long, default_value_t = 5)]
        repetitions: usize,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
        /// Also time many drones in one world (1, 4, 16, 64), each with its own plan and filter.
        #[arg(long)]
        scaling: bool,
        /// Instead: fly the generated worlds (every family, seeds 1..=N), filtered and bare, and
        /// print how they did.
        #[arg(long, value_name = "N", conflicts_with = "scaling")]
        worlds: Option<u64>,
    },
    /// One case of `bench --scaling`, run in its own process so that its peak memory is its
    /// own; prints the result as JSON (used by `bench --scaling`, not meant to be typed).
    #[command(name = crate::bench::SCALING_CASE_COMMAND, hide = true)]
    BenchCase {
        /// Drones in the grid.
        #[arg(long)]
        drones: usize,
        /// Threads for the filters.
        #[arg(long)]
        threads: usize,
    },
}

/// Arguments of `run`.
#[derive(Args, Debug, Default)]
pub struct RunArgs {
    /// Scenario file, or the name of a built-in scenario (default: paper_maze).
    pub scenario: Option<String>,
    /// MCAP log to write (default: out/<scenario>-seed<seed>.mcap).
    #[arg(long, value_name = "FILE.mcap")]
    pub out: Option<PathBuf>,
    /// Write no log.
    #[arg(long, conflicts_with = "out")]
    pub no_log: bool,
    /// Seed instead of the scenario's.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Run without the safety filter even if the scenario enables it (the bare LQR).
    #[arg(long)]
    pub no_filter: bool,
    /// Threads for the drones' safety filters and replans (default: one per core; results are identical).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Duration [s] instead of the scenario's.
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// Also write the summary as JSON to this file.
    #[arg(long, value_name = "FILE")]
    pub summary_json: Option<PathBuf>,
    /// No progress bar; print the summary only.
    #[arg(long)]
    pub quiet: bool,
}

/// Runs the command line and returns the exit status.
pub fn main_with(cli: Cli) -> ExitCode {
    match cli.command.unwrap_or(Command::Run(RunArgs::default())) {
        Command::Run(args) => run(args),
        Command::Check { files } => check(&files),
        Command::ReplayFilter { problems, settings, out } => {
            replay_filter(&problems, settings.as_deref(), out.as_deref())
        }
        Command::Generate { family, seed, count, min_gap, out } => {
            let options = crate::generate::GenerateOptions { family, seed, count, min_gap_m: min_gap };
            match crate::generate::generate(&options) {
                Ok(text) => match out {
                    Some(path) => match std::fs::write(&path, text) {
                        Ok(()) => ExitCode::SUCCESS,
                        Err(e) => {
                            eprintln!("error: cannot write {}: {e}", path.display());
                            ExitCode::from(EXIT_FAILURE)
                        }
                    },
                    None => {
                        emit(&text);
                        ExitCode::SUCCESS
                    }
                },
                Err(e @ crate::generate::GenerateError::Option { .. }) => {
                    eprintln!("error: {e}");
                    ExitCode::from(EXIT_BAD_INPUT)
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::from(EXIT_BAD_INPUT)
                }
            }
        }
        Command::Bench { worlds: Some(n), json, .. } => {
            let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
            use crate::generate::suite::WorldSource;
            let n = n.max(1);
            let mut sources: Vec<_> =
                crate::generate::Family::ALL.iter().map(|&f| (WorldSource::Generated(f), 1..=n)).collect();
            sources.push((WorldSource::PaperMaze, 1..=PAPER_MAZE_SEEDS));
            eprintln!(
                "flying {} generated worlds and paper_maze seeds 1..={PAPER_MAZE_SEEDS}, each filtered and bare, on {cores} threads",
                5 * n
            );
            let runs = crate::generate::suite::fly_all(&sources, cores);
            if json {
                emit(&(serde_json::to_string_pretty(&runs).expect("serialises") + "\n"));
            } else {
                emit(&crate::generate::suite::table(&runs));
            }
            ExitCode::SUCCESS
        }
        Command::Bench { repetitions, json, scaling, .. } => {
            let report = crate::bench::run_suite(repetitions.max(1));
            let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
            let points = if scaling {
                match crate::bench::scaling(&[1, 4, 16, 64], cores) {
                    Ok(points) => points,
                    Err(e) => {
                        eprintln!("error: {e}");
                        return ExitCode::from(EXIT_FAILURE);
                    }
                }
            } else {
                Vec::new()
            };
            if json {
                let v = serde_json::json!({ "suite": report, "scaling": points });
                emit(&(serde_json::to_string_pretty(&v).expect("serialises") + "\n"));
            } else {
                emit(&crate::bench::to_text(&report));
                if scaling {
                    emit(&crate::bench::scaling_text(&points));
                }
            }
            ExitCode::SUCCESS
        }
        Command::BenchCase { drones, threads } => {
            if drones == 0 || threads == 0 {
                eprintln!("error: --drones and --threads must be >= 1");
                return ExitCode::from(EXIT_BAD_INPUT);
            }
            let point = crate::bench::scaling_case(drones, threads);
            emit(&(serde_json::to_string(&point).expect("serialises") + "\n"));
            ExitCode::SUCCESS
        }
        Command::Compare { scenario, out, seed } => compare(scenario.as_deref(), &out, seed),
        Command::Plot { log, overlay, out } => match crate::plot_cli::plot(&log, overlay.as_deref(), &out) {
            Ok(files) => {
                emit(&files.iter().map(|f| format!("{}\n", f.display())).collect::<String>());
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(EXIT_BAD_INPUT)
            }
        },
        Command::Plan { scenario, iterations, time_ms, seed, json } => {
            plan(&scenario, iterations, time_ms, seed, json)
        }
        Command::Scenarios => {
            for (name, text) in BUILTIN_SCENARIOS {
                let first =
                    text.lines().find(|l| l.starts_with("//")).unwrap_or("").trim_start_matches("//").trim();
                emit(&format!("{name:<24} {first}\n"));
            }
            ExitCode::SUCCESS
        }
    }
}

fn plan(
    scenario: &str,
    iterations: Option<u64>,
    time_ms: Option<f64>,
    seed: Option<u64>,
    json: bool,
) -> ExitCode {
    let loaded = match load(scenario) {
        Ok(l) => l,
        Err(code) => return code,
    };
    let budget = match (iterations, time_ms) {
        (Some(0), _) => {
            eprintln!("error: --iterations = 0: must be >= 1");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
        (Some(n), _) => Some(safeflight_planner::Budget::Iterations(n)),
        (None, Some(ms)) if !(ms.is_finite() && ms > 0.0) => {
            eprintln!("error: --time-ms = {ms}: must be a finite number > 0");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
        (None, Some(ms)) => Some(crate::plan_cmd::time_budget(ms)),
        (None, None) => None,
    };
    let reports = crate::plan_cmd::plan_scenario(&loaded, budget, seed);
    if json {
        emit(&(serde_json::to_string_pretty(&reports).expect("serialises") + "\n"));
    } else {
        emit(&crate::plan_cmd::to_text(&reports));
    }
    ExitCode::SUCCESS
}

fn compare(scenario: Option<&str>, out: &std::path::Path, seed: Option<u64>) -> ExitCode {
    let loaded = match load(scenario.unwrap_or(DEFAULT_SCENARIO)) {
        Ok(l) => l,
        Err(code) => return code,
    };
    let interrupt = Arc::new(AtomicBool::new(false));
    let flag = interrupt.clone();
    let _ = ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed));
    match crate::compare::compare(&loaded, seed, out, &interrupt) {
        Ok(mut c) => {
            let filtered = out.join("filtered.mcap");
            let bare = out.join("bare.mcap");
            match crate::plot_cli::plot(&filtered, Some(&bare), &out.join("figures")) {
                Ok(files) => {
                    c.files.extend(files.into_iter().filter(|f| f.extension().is_some_and(|e| e == "png")))
                }
                Err(e) => eprintln!("error: figures: {e}"),
            }
            emit(&crate::compare::to_text(&c));
            if interrupt.load(Ordering::Relaxed) {
                ExitCode::from(EXIT_INTERRUPTED)
            } else {
                ExitCode::SUCCESS
            }
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(EXIT_FAILURE)
        }
    }
}

fn replay_filter(
    problems: &std::path::Path,
    settings: Option<&std::path::Path>,
    out: Option<&std::path::Path>,
) -> ExitCode {
    use crate::replay;
    let settings = match settings {
        Some(path) => std::fs::read_to_string(path)
            .map_err(|source| replay::ReplayError::Io { path: path.display().to_string(), source })
            .and_then(|text| replay::parse_settings(&text, &path.display().to_string())),
        None => replay::parse_settings(replay::FIXTURE_SETTINGS, "assets/filter/psf_replay.ron"),
    };
    let run = settings.and_then(|s| {
        let problems = replay::read_problems(problems)?;
        let answers = replay::replay(&problems, &s)?;
        Ok((s, problems, answers))
    });
    let (s, problems, answers) = match run {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    if let Some(path) = out
        && let Err(e) = std::fs::write(path, replay::answers_csv(&answers))
    {
        eprintln!("error: cannot write {}: {e}", path.display());
        return ExitCode::from(EXIT_FAILURE);
    }
    emit(&replay::summary(&problems, &answers, s.vehicle.hover_thrust_per_motor_n()));
    ExitCode::SUCCESS
}

/// Loads each scenario and builds its run exactly as `run` would (without a log), so that
/// `check` refuses what `run` refuses; prints what was checked.
fn check(files: &[String]) -> ExitCode {
    let mut ok = true;
    for f in files {
        let report = LoadedScenario::from_arg(f).map_err(|e| e.to_string()).and_then(|l| {
            let app = crate::app::build_app(&l, &RunOptions::default())
                .map_err(|e| format!("{}: {e}", l.origin))?;
            Ok(crate::app::check_report(&l, &app))
        });
        match report {
            Ok(text) => emit(&text),
            Err(e) => {
                eprintln!("error: {e}");
                ok = false;
            }
        }
    }
    if ok { ExitCode::SUCCESS } else { ExitCode::from(EXIT_BAD_INPUT) }
}

fn run(args: RunArgs) -> ExitCode {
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
    if let Some(dir) = log_path.as_ref().and_then(|p| p.parent()).filter(|d| !d.as_os_str().is_empty())
        && let Err(e) = std::fs::create_dir_all(dir)
    {
        eprintln!("error: cannot create the log's folder {}: {e}", dir.display());
        return ExitCode::from(EXIT_BAD_INPUT);
    }
    let options = RunOptions {
        seed: args.seed,
        duration_s: args.duration,
        log_path,
        no_filter: args.no_filter,
        threads: args.threads,
    };
    let mut sim = match Simulation::new(loaded, &options) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    let interrupt = Arc::new(AtomicBool::new(false));
    {
        let flag = interrupt.clone();
        // A second Ctrl-C while the log is being finished must not kill the process either.
        let _ = ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed));
    }
    let show_progress = !args.quiet;
    let tty = std::io::stderr().is_terminal();
    let every = if tty { Duration::from_millis(100) } else { Duration::from_secs(5) };
    let mut progress = |p: Progress| {
        if show_progress {
            print_progress(&p, tty);
        }
    };
    let summary = sim.run(&interrupt, every, &mut progress);
    if show_progress && tty {
        eprintln!();
    }
    emit(&summary.to_text());
    if let Some(path) = &args.summary_json
        && let Err(e) = std::fs::write(path, summary.to_json())
    {
        eprintln!("error: cannot write the summary to {}: {e}", path.display());
        return ExitCode::from(EXIT_FAILURE);
    }
    if summary.log_error.is_some() {
        return ExitCode::from(EXIT_FAILURE);
    }
    if interrupt.load(Ordering::Relaxed) {
        return ExitCode::from(EXIT_INTERRUPTED);
    }
    if summary.completed { ExitCode::SUCCESS } else { ExitCode::from(EXIT_FAILURE) }
}

/// Loads a scenario file or built-in; on error prints it and returns the exit status.
fn load(arg: &str) -> Result<LoadedScenario, ExitCode> {
    LoadedScenario::from_arg(arg).map_err(|e| {
        eprintln!("error: {e}");
        ExitCode::from(EXIT_BAD_INPUT)
    })
}

/// Writes to stdout; a closed pipe (`safeflight plan .. | head`) is not an error.
fn emit(text: &str) {
    let mut out = std::io::stdout().lock();
    let _ = out.write_all(text.as_bytes()).and_then(|()| out.flush());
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
            "\r[{}{}] {:6.2} s simulated, {:6.0}x real time ",
            "#".repeat(filled),
            ".".repeat(width - filled),
            p.sim_time_s,
            rtf
        );
    } else {
        let _ = writeln!(
            err,
            "progress: {:5.1} % ({:.2} s simulated, {:.0}x real time)",
            frac * 100.0,
            p.sim_time_s,
            rtf
        );
    }
    let _ = err.flush();
}
