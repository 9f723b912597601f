//! The command line: `safeflight run | check | sweep | generate | plan | compare | plot | bench | scenarios`.
//!
//! The doc comments of the argument structs are clap's `--help` text, written for a terminal
//! (`[s]`, `<scenario>`), not as rustdoc markup.
#![allow(rustdoc::broken_intra_doc_links, rustdoc::invalid_html_tags)]

use crate::app::RunOptions;
use crate::scenario::{BUILTIN_SCENARIOS, DEFAULT_SCENARIO, LoadedScenario};
use clap::{Args, Parser, Subcommand};
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

/// Exit status of bad input (a scenario, an option).
pub(crate) const EXIT_BAD_INPUT: u8 = 2;
/// Exit status of a failure: a failed run, an output that could not be written.
pub(crate) const EXIT_FAILURE: u8 = 1;
/// Set when a write to stdout failed (other than a closed pipe): the command then exits 1.
static STDOUT_FAILED: AtomicBool = AtomicBool::new(false);
/// `run --help`: how a run stops and what its exit status means.
const RUN_AFTER_HELP: &str = "\
Stopping: SIGINT (Ctrl-C), SIGTERM (timeout, Slurm, Kubernetes, docker stop) and SIGHUP stop the
run after the current step: the log is finished, the summary printed, and the exit status is
130, 143 or 129 (128 + the signal). A second signal ends the process at once; the log is then
readable (by a streaming reader) up to its last chunk, at most 1 s of simulated time before
the end, as after a SIGKILL or a full disk.

Exit status: 0 the run completed; 1 the run failed, or the log, the summary file or stdout could
not be written (the OS error is on stderr); 2 bad input (scenario, options); 128 + N stopped by
signal N.";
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
    #[command(after_help = RUN_AFTER_HELP)]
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
    /// Run an experiment: scenarios x settings x seeds, on every core or as a shard of a
    /// cluster's job array; write the table (CSV, Parquet) and the report.
    #[command(after_help = crate::sweep_cmd::SWEEP_AFTER_HELP)]
    Sweep(crate::sweep_cmd::SweepArgs),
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
        /// Write each answer's whole plan here (CSV, a row per stage: k, certified, stage,
        /// u0_N..u3_N, x0..x11).
        #[arg(long, value_name = "PLANS.csv")]
        plans: Option<PathBuf>,
    },
    /// Record safety-filter problems (the CSV `replay-filter` reads) from a closed loop like the
    /// fixture's: its LQR tracks a manoeuvre, the filter of the replay settings rewrites each
    /// command, the RK4 model with a bounded random disturbance is the plant.
    #[command(name = "record-problems")]
    RecordProblems {
        /// The reference the LQR tracks.
        #[arg(long, value_enum, default_value_t = crate::problem_set::Manoeuvre::DiagonalClimb)]
        manoeuvre: crate::problem_set::Manoeuvre,
        /// Seed of the disturbance (the same seed gives the same file).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Control steps of 0.02 s.
        #[arg(long, default_value_t = 500, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
        steps: u64,
        /// Vehicle and filter settings (RON; default: the fixture's problem,
        /// assets/filter/psf_replay.ron).
        #[arg(long, value_name = "FILE.ron")]
        settings: Option<PathBuf>,
        /// Write the problems here (CSV: k, x0..x11, udes0_N..udes3_N).
        #[arg(long, value_name = "PROBLEMS.csv")]
        out: PathBuf,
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
        /// Instead: fly the paper maze under force boxes of 0, 2, 5 and 10 mN (seeds 1..=N),
        /// filtered and bare; print the table and write the figure to `--figure`.
        #[arg(long, value_name = "N", conflicts_with_all = ["scaling", "worlds"])]
        disturbance: Option<u64>,
        /// Instead: the sweep's throughput: three alternated pairs of N/4 paper_maze runs on one
        /// job and on every core (the parallel efficiency), then N and N/10 runs on every core
        /// (runs/s, peak memory); each sweep a child process.
        #[arg(long, value_name = "N", conflicts_with_all = ["scaling", "worlds", "disturbance"])]
        sweep: Option<u64>,
        /// Where `--disturbance` writes its figure (PNG).
        #[arg(long, value_name = "FILE.png", default_value = "out/disturbance.png")]
        figure: std::path::PathBuf,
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
    /// Threads for the drones' safety filters and replans, at least 1 (default: one per core;
    /// results are identical).
    #[arg(long, value_name = "N", value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=1024))]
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
    /// Wall time [s] between progress lines (default: 0.1 on a terminal, 5 otherwise).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub progress_every: Option<f64>,
}

/// Runs the command line and returns the exit status (see `run --help`).
///
/// Installs the stop-signal handlers if `main` has not (see [`crate::signals`]); commands other
/// than `run` and `compare` end at once on such a signal. A failed write to stdout turns a
/// success into exit status 1.
pub fn main_with(cli: Cli) -> ExitCode {
    if let Err(e) = crate::signals::install() {
        eprintln!("warning: {e}");
    }
    let command = cli.command.unwrap_or(Command::Run(RunArgs::default()));
    let polls_stop = match &command {
        Command::Run(_) | Command::Compare { .. } => true,
        Command::Sweep(args) => args.action.is_none(),
        _ => false,
    };
    if !polls_stop && let Some(code) = crate::signals::stop_at_once() {
        eprintln!("error: stopped by signal {} before starting", code - 128);
        return ExitCode::from(code);
    }
    let code = dispatch(command);
    if STDOUT_FAILED.load(Ordering::Relaxed) && code == ExitCode::SUCCESS {
        ExitCode::from(EXIT_FAILURE)
    } else {
        code
    }
}

fn dispatch(command: Command) -> ExitCode {
    match command {
        Command::Run(args) => crate::run_cmd::run(args),
        Command::Sweep(args) => crate::sweep_cmd::sweep_command(args),
        Command::Check { files } => check(&files),
        Command::ReplayFilter { problems, settings, out, plans } => {
            replay_filter(&problems, settings.as_deref(), out.as_deref(), plans.as_deref())
        }
        Command::RecordProblems { manoeuvre, seed, steps, settings, out } => {
            record_problems(manoeuvre, seed, steps as usize, settings.as_deref(), &out)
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
        Command::Bench { sweep: Some(n), json, .. } => {
            if n == 0 {
                eprintln!("error: --sweep = 0: must be >= 1 runs");
                return ExitCode::from(EXIT_BAD_INPUT);
            }
            let jobs = std::thread::available_parallelism().map_or(1, |n| n.get());
            let scratch = std::env::temp_dir().join(format!("safeflight-bench-sweep-{}", std::process::id()));
            eprintln!(
                "sweeps of paper_maze runs: 3 x ({q} on 1 job, {q} on {jobs}), then {n} and {} on {jobs}",
                (n / 10).max(1),
                q = (n / 4).max(1)
            );
            let result = crate::sweep::bench::bench(n, jobs, &scratch);
            let _ = std::fs::remove_dir_all(&scratch);
            match result {
                Ok(b) if json => emit(&(serde_json::to_string_pretty(&b).expect("serialises") + "\n")),
                Ok(b) => emit(&crate::sweep::bench::text(&b)),
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(EXIT_FAILURE);
                }
            }
            ExitCode::SUCCESS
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
        Command::Bench { disturbance: Some(n), figure, .. } => {
            if n == 0 {
                eprintln!("error: --disturbance = 0: must be >= 1 (seeds 1..=N)");
                return ExitCode::from(EXIT_BAD_INPUT);
            }
            if let Some(dir) = figure.parent().filter(|d| !d.as_os_str().is_empty())
                && let Err(e) = std::fs::create_dir_all(dir)
            {
                eprintln!("error: cannot create {}: {e}", dir.display());
                return ExitCode::from(EXIT_FAILURE);
            }
            let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
            eprintln!(
                "flying the paper maze under 0, 2, 5 and 10 mN, seeds 1..={n}, filtered and bare, on {cores} threads"
            );
            let runs = crate::disturbance_sweep::sweep(n, cores);
            let tallies = crate::disturbance_sweep::tally(&runs, n);
            emit(&crate::disturbance_sweep::table(&tallies, n));
            match crate::disturbance_sweep::figure(&tallies, &figure) {
                Ok(()) => {
                    emit(&format!("figure: {}\n", figure.display()));
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::from(EXIT_FAILURE)
                }
            }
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
                emit(&format!("{name:<24} {}\n", description(text)));
            }
            ExitCode::SUCCESS
        }
    }
}

/// A scenario file's leading comment (its description, over as many lines as it takes), as
/// one paragraph wrapped to 100 columns behind a 25-column name.
fn description(text: &str) -> String {
    let words: Vec<&str> = text
        .lines()
        .map(str::trim)
        .take_while(|l| l.starts_with("//"))
        .flat_map(|l| l.trim_start_matches('/').split_whitespace())
        .collect();
    let (indent, width) = (25, 100);
    let mut out = String::new();
    let mut col = indent;
    for w in words {
        if col > indent && col + 1 + w.len() > width {
            out.push('\n');
            out.push_str(&" ".repeat(indent));
            col = indent;
        } else if col > indent {
            out.push(' ');
            col += 1;
        }
        out.push_str(w);
        col += w.len();
    }
    out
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
    if !loaded.scenario.filter.enabled {
        eprintln!(
            "error: {}: the scenario's safety filter is off (`filter.enabled: false`): its filtered and bare runs would be the same run; set `filter: (enabled: true)` to compare them",
            loaded.origin
        );
        return ExitCode::from(EXIT_BAD_INPUT);
    }
    match crate::compare::compare(&loaded, seed, out, crate::signals::stop_requested()) {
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
            crate::signals::exit_code().map_or(ExitCode::SUCCESS, ExitCode::from)
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(EXIT_FAILURE)
        }
    }
}

/// The replay settings in `path`, or the fixture's.
fn replay_settings(
    path: Option<&std::path::Path>,
) -> Result<crate::replay::ReplaySettings, crate::replay::ReplayError> {
    use crate::replay;
    match path {
        Some(path) => std::fs::read_to_string(path)
            .map_err(|source| replay::ReplayError::Io { path: path.display().to_string(), source })
            .and_then(|text| replay::parse_settings(&text, &path.display().to_string())),
        None => replay::parse_settings(replay::FIXTURE_SETTINGS, "assets/filter/psf_replay.ron"),
    }
}

fn record_problems(
    manoeuvre: crate::problem_set::Manoeuvre,
    seed: u64,
    steps: usize,
    settings: Option<&std::path::Path>,
    out: &std::path::Path,
) -> ExitCode {
    use crate::problem_set;
    let recorded = replay_settings(settings).and_then(|s| problem_set::record(&s, manoeuvre, seed, steps));
    let (problems, summary) = match recorded {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    if let Err(e) = std::fs::write(out, problem_set::problems_csv(&problems)) {
        eprintln!("error: cannot write {}: {e}", out.display());
        return ExitCode::from(EXIT_FAILURE);
    }
    let [roll, pitch, yaw] = summary.max_angles;
    emit(&format!(
        "recorded {} problems to {}: the filter in the loop left {} steps uncertified; max |roll| {roll:.4}, |pitch| {pitch:.4}, |yaw| {yaw:.4} rad\n",
        problems.len(),
        out.display(),
        summary.uncertified,
    ));
    ExitCode::SUCCESS
}

fn replay_filter(
    problems: &std::path::Path,
    settings: Option<&std::path::Path>,
    out: Option<&std::path::Path>,
    plans: Option<&std::path::Path>,
) -> ExitCode {
    use crate::replay;
    let settings = replay_settings(settings);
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
    let outputs = [(out, replay::answers_csv as fn(&[replay::Answer]) -> String), (plans, replay::plans_csv)];
    for (path, csv) in outputs {
        if let Some(path) = path
            && let Err(e) = std::fs::write(path, csv(&answers))
        {
            eprintln!("error: cannot write {}: {e}", path.display());
            return ExitCode::from(EXIT_FAILURE);
        }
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

/// Loads a scenario file or built-in; on error prints it and returns the exit status.
pub(crate) fn load(arg: &str) -> Result<LoadedScenario, ExitCode> {
    LoadedScenario::from_arg(arg).map_err(|e| {
        eprintln!("error: {e}");
        ExitCode::from(EXIT_BAD_INPUT)
    })
}

/// Writes to stdout; a closed pipe (`safeflight plan .. | head`) is not an error, any other
/// failure (`> /dev/full`) is reported on stderr once and makes the command exit 1.
pub(crate) fn emit(text: &str) {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {}
        Err(e) => {
            if !STDOUT_FAILED.swap(true, Ordering::Relaxed) {
                eprintln!("error: cannot write to stdout: {e}");
            }
        }
    }
}
