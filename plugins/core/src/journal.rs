//! A run's journal: discrete events (collisions, goal reached, solver failures) in step order.

use bevy_ecs::prelude::Resource;

/// How serious an event is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Severity {
    /// Normal progress (goal reached, replanned).
    Info,
    /// Something a user should look at (a collision, a fallback).
    Warning,
    /// A failure.
    Error,
}

impl Severity {
    /// Lower-case name, as logged.
    pub fn as_str(self) -> &'static str {
        match self {
            Severity::Info => "info",
            Severity::Warning => "warning",
            Severity::Error => "error",
        }
    }
}

/// One event.
#[derive(Clone, Debug, PartialEq)]
pub struct JournalEntry {
    /// Step at which it happened.
    pub step: u64,
    /// Simulation time \[s\].
    pub time_s: f64,
    /// The drone it concerns, if any.
    pub drone: Option<String>,
    /// Its severity.
    pub severity: Severity,
    /// What happened.
    pub message: String,
}

/// Append-only list of the run's events. Sinks (the log) read it with their own cursor.
#[derive(Resource, Clone, Debug, Default)]
pub struct Journal {
    /// All events so far, in order.
    pub entries: Vec<JournalEntry>,
}

impl Journal {
    /// Appends an event.
    pub fn push(
        &mut self,
        step: u64,
        time_s: f64,
        drone: Option<&str>,
        severity: Severity,
        message: impl Into<String>,
    ) {
        self.entries.push(JournalEntry {
            step,
            time_s,
            drone: drone.map(str::to_owned),
            severity,
            message: message.into(),
        });
    }
}
