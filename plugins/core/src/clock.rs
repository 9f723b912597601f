//! Simulation time: a step counter, never the wall clock.

use bevy_ecs::prelude::Resource;

/// The simulation clock. `step` counts completed control steps; time is `step * dt_s`.
#[derive(Resource, Clone, Debug, PartialEq)]
pub struct SimClock {
    /// Index of the current step (0 during the first step).
    pub step: u64,
    /// Control period \[s\] (0.02 at 50 Hz).
    pub dt_s: f64,
}

impl SimClock {
    /// A clock at step 0 with control period `dt_s` \[s\].
    pub fn new(dt_s: f64) -> Self {
        Self { step: 0, dt_s }
    }

    /// Simulation time at the start of the current step \[s\].
    pub fn time_s(&self) -> f64 {
        self.step as f64 * self.dt_s
    }

    /// Simulation time at the start of the current step \[ns\], the log's time stamp.
    pub fn time_ns(&self) -> u64 {
        (self.step as f64 * self.dt_s * 1e9).round() as u64
    }
}

/// Whether the run should end after the current step, and why.
#[derive(Resource, Clone, Debug, Default, PartialEq)]
pub struct RunState {
    /// Set by any system that ends the run early (a collision with the `StopRun` policy, a
    /// non-finite state, every drone finished). The runner stops after the step that set it.
    pub stop: Option<String>,
    /// An internal failure (for example a non-finite state): the run ends with an error.
    pub failure: Option<String>,
}

impl RunState {
    /// Asks the runner to end after this step; the first reason given is kept.
    pub fn request_stop(&mut self, reason: impl Into<String>) {
        if self.stop.is_none() {
            self.stop = Some(reason.into());
        }
    }

    /// Records an internal failure and ends the run after this step.
    pub fn fail(&mut self, reason: impl Into<String>) {
        let reason = reason.into();
        if self.failure.is_none() {
            self.failure = Some(reason.clone());
        }
        self.request_stop(reason);
    }
}
