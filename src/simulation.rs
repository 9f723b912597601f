//! Running a scenario: the step loop, interruption, failures, and the log on every exit path.

use crate::app::{RunOptions, SetupError, build_app, step_count};
use crate::scenario::LoadedScenario;
use crate::summary::Summary;
use bevy_app::App;
use safeflight_core::{RunState, SimClock, SimStep};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
pub enum RunEnd {
    /// The scenario's duration elapsed.
    DurationElapsed,
    /// A system asked to stop (every drone finished, a collision with `StopRun`).
    Stopped(String),
    /// Interrupted by a stop signal (Ctrl-C, SIGTERM, SIGHUP).
    Interrupted,
    /// An internal failure (a non-finite state, a panic in a system).
    Failed(String),
}

impl RunEnd {
    /// A short description for the summary.
    pub fn describe(&self) -> String {
        match self {
            RunEnd::DurationElapsed => "duration elapsed".into(),
            RunEnd::Stopped(reason) => reason.clone(),
            RunEnd::Interrupted => "interrupted".into(),
            RunEnd::Failed(reason) => format!("failed: {reason}"),
        }
    }
}

/// Progress of a run, for a progress bar.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    /// Steps done.
    pub step: u64,
    /// Steps planned.
    pub total_steps: u64,
    /// Simulated time \[s\].
    pub sim_time_s: f64,
    /// Wall time since the start \[s\].
    pub wall_time_s: f64,
}

/// One run of a scenario.
pub struct Simulation {
    app: App,
    loaded: LoadedScenario,
    seed: u64,
    total_steps: u64,
    log_path: Option<PathBuf>,
}

impl Simulation {
    /// Builds the run.
    pub fn new(loaded: LoadedScenario, options: &RunOptions) -> Result<Self, SetupError> {
        use crate::scenario::ranges::{MAX_DURATION_S, MAX_STEPS};
        if let Some(d) = options.duration_s
            && !(d.is_finite()
                && d > 0.0
                && d <= MAX_DURATION_S
                && d * loaded.scenario.control_rate_hz <= MAX_STEPS)
        {
            return Err(SetupError::Option {
                option: "duration",
                value: d.to_string(),
                allowed: "must be in (0, 86400] s and at most 10^7 control steps",
            });
        }
        let app = build_app(&loaded, options)?;
        let s = &loaded.scenario;
        let total_steps = step_count(options.duration_s.unwrap_or(s.duration_s), s.control_rate_hz);
        let seed = options.seed.unwrap_or(s.seed);
        Ok(Self { app, seed, total_steps, log_path: options.log_path.clone(), loaded })
    }

    /// The app (for tests and tools).
    pub fn app(&self) -> &App {
        &self.app
    }

    /// The app, mutably.
    pub fn app_mut(&mut self) -> &mut App {
        &mut self.app
    }

    /// Steps planned for the run.
    pub fn total_steps(&self) -> u64 {
        self.total_steps
    }

    /// Runs one step.
    pub fn step(&mut self) {
        self.app.world_mut().run_schedule(SimStep);
    }

    /// Runs to the end: the duration, a stop request, an interruption or a failure (a write
    /// error of the log included). Calls
    /// `progress` at most every `progress_every` of wall time. Finishes the log whatever
    /// happens, and returns the summary.
    pub fn run(
        &mut self,
        interrupt: &AtomicBool,
        progress_every: Duration,
        progress: &mut dyn FnMut(Progress),
    ) -> Summary {
        let start = Instant::now();
        let mut last_report = start;
        let mut end = RunEnd::DurationElapsed;
        let total = self.total_steps;
        for step in 0..total {
            if interrupt.load(Ordering::Relaxed) {
                end = RunEnd::Interrupted;
                break;
            }
            let world = self.app.world_mut();
            if let Err(panic) = catch_unwind(AssertUnwindSafe(|| world.run_schedule(SimStep))) {
                let message = panic
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| panic.downcast_ref::<&str>().map(|s| (*s).to_owned()))
                    .unwrap_or_else(|| "unknown panic".into());
                end = RunEnd::Failed(format!("internal error at step {step}: {message}"));
                break;
            }
            let run = self.app.world().resource::<RunState>();
            if let Some(failure) = &run.failure {
                end = RunEnd::Failed(failure.clone());
                break;
            }
            if let Some(reason) = &run.stop {
                end = RunEnd::Stopped(reason.clone());
                break;
            }
            if self.log_failed() {
                // Nothing more would be recorded: the summary says why (`log: ... ERROR`).
                end = RunEnd::Failed(format!("the log could not be written (at step {step})"));
                break;
            }
            if last_report.elapsed() >= progress_every {
                last_report = Instant::now();
                progress(self.progress(start));
            }
        }
        progress(self.progress(start));
        let wall_time_s = start.elapsed().as_secs_f64();
        let log = safeflight_log::finish_log(self.app.world_mut());
        let (log_path, log_error) = match log {
            Ok(path) => (path.or_else(|| self.log_path.clone()), None),
            Err(e) => (self.log_path.clone(), Some(e.to_string())),
        };
        Summary::collect(self.app.world_mut(), &self.loaded, self.seed, end, wall_time_s, log_path, log_error)
    }

    /// Whether the run's log has met a write error (it may lag the failing write by a chunk).
    fn log_failed(&self) -> bool {
        self.app.world().get_resource::<safeflight_log::McapLog>().is_some_and(|l| l.recorder().has_failed())
    }

    fn progress(&self, start: Instant) -> Progress {
        let clock = self.app.world().resource::<SimClock>();
        Progress {
            step: clock.step,
            total_steps: self.total_steps,
            sim_time_s: clock.time_s(),
            wall_time_s: start.elapsed().as_secs_f64(),
        }
    }
}

impl Drop for Simulation {
    fn drop(&mut self) {
        // A run abandoned part-way still leaves an indexed log.
        let _ = safeflight_log::finish_log(self.app.world_mut());
    }
}
