//! Per-drone telemetry that plugins publish for sinks (the log) without knowing them.
//!
//! A plugin (the planner, the safety filter) writes named records of numbers and named
//! polylines into a drone's [`Telemetry`]; the log plugin writes each record that was updated in
//! the current step to the channel `/<drone>/<topic>` and each polyline as a line in `/scene`.

use bevy_ecs::prelude::Component;
use nalgebra::Vector3;

/// One value of a record: a number (with its unit in the field's name or docs), a flag, or the
/// name of a state (an enum variant, e.g. the filter's `"SolvedByActiveSet"`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TelemetryValue {
    /// A number (logged as a JSON number).
    Number(f64),
    /// A yes/no flag (logged as a JSON boolean).
    Flag(bool),
    /// A name from a fixed set (logged as a JSON string).
    Name(&'static str),
}

impl TelemetryValue {
    /// The number, the flag as 0 or 1, or `None` for a name.
    pub fn as_f64(self) -> Option<f64> {
        match self {
            TelemetryValue::Number(x) => Some(x),
            TelemetryValue::Flag(b) => Some(f64::from(u8::from(b))),
            TelemetryValue::Name(_) => None,
        }
    }
}

impl From<f64> for TelemetryValue {
    fn from(x: f64) -> Self {
        TelemetryValue::Number(x)
    }
}

impl From<bool> for TelemetryValue {
    fn from(b: bool) -> Self {
        TelemetryValue::Flag(b)
    }
}

impl From<&'static str> for TelemetryValue {
    fn from(name: &'static str) -> Self {
        TelemetryValue::Name(name)
    }
}

/// One record: the values a plugin reported at one step.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TelemetryRecord {
    /// Step at which the record was last written.
    pub step: u64,
    /// Named values, in a fixed order (the order and the kinds of the values define the log's
    /// schema).
    pub fields: Vec<(&'static str, TelemetryValue)>,
}

/// How the points of a [`TelemetryPath`] are joined.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PathKind {
    /// One polyline through all the points.
    #[default]
    Strip,
    /// Separate segments: points `2k` and `2k + 1`.
    Segments,
}

/// A named polyline in the world frame (a planned path, a predicted plan), or a set of segments
/// (a corridor's outline).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TelemetryPath {
    /// Step at which the path was last written.
    pub step: u64,
    /// Points \[m\], world frame.
    pub points: Vec<Vector3<f64>>,
    /// How the points are joined.
    pub kind: PathKind,
    /// Colour `[r, g, b, a]` in 0..1.
    pub rgba: [f64; 4],
}

/// A drone's published telemetry, keyed by topic (kept in insertion order: deterministic).
#[derive(Component, Clone, Debug, Default)]
pub struct Telemetry {
    /// Numeric records by topic, e.g. `("filter", ..)`.
    pub records: Vec<(&'static str, TelemetryRecord)>,
    /// Polylines by name, e.g. `("planned_path", ..)`.
    pub paths: Vec<(&'static str, TelemetryPath)>,
}

impl Telemetry {
    /// Writes (or overwrites) the record of `topic` at `step`. Reuses the allocation.
    ///
    /// ```
    /// # use safeflight_core::{Telemetry, TelemetryValue};
    /// let mut t = Telemetry::default();
    /// t.set_record("filter", 3, &[("intervention_n", 0.1.into()), ("intervened", true.into())]);
    /// assert_eq!(t.records[0].1.fields[1].1, TelemetryValue::Flag(true));
    /// ```
    pub fn set_record(&mut self, topic: &'static str, step: u64, fields: &[(&'static str, TelemetryValue)]) {
        let record = match self.records.iter_mut().find(|(t, _)| *t == topic) {
            Some((_, r)) => r,
            None => {
                self.records.push((topic, TelemetryRecord::default()));
                &mut self.records.last_mut().expect("just pushed").1
            }
        };
        record.step = step;
        record.fields.clear();
        record.fields.extend_from_slice(fields);
    }

    /// Writes (or overwrites) the polyline `name` at `step`.
    pub fn set_path(&mut self, name: &'static str, step: u64, points: &[Vector3<f64>], rgba: [f64; 4]) {
        self.set_lines(name, step, PathKind::Strip, points, rgba);
    }

    /// Writes (or overwrites) the path `name` at `step`, joined as `kind`.
    pub fn set_lines(
        &mut self,
        name: &'static str,
        step: u64,
        kind: PathKind,
        points: &[Vector3<f64>],
        rgba: [f64; 4],
    ) {
        let path = match self.paths.iter_mut().find(|(n, _)| *n == name) {
            Some((_, p)) => p,
            None => {
                self.paths.push((name, TelemetryPath::default()));
                &mut self.paths.last_mut().expect("just pushed").1
            }
        };
        path.step = step;
        path.kind = kind;
        path.rgba = rgba;
        path.points.clear();
        path.points.extend_from_slice(points);
    }
}
