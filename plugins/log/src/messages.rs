//! The safeflight messages: flat objects with a `timestamp`, built from the shared components,
//! and the journal's entries as `foxglove.Log` (see [`crate::schemas`] for their schemas).

use crate::foxglove::Time;
use safeflight_core::{JournalEntry, Reference, Severity, TelemetryValue};
use safeflight_vehicle::{Input, State, StateIndex};
use serde::{Serialize, Serializer, ser::SerializeMap};

/// `/<drone>/state`.
#[derive(Serialize, Debug)]
pub struct StateMsg {
    timestamp: Time,
    x: f64,
    y: f64,
    z: f64,
    vx: f64,
    vy: f64,
    vz: f64,
    roll: f64,
    pitch: f64,
    yaw: f64,
    p: f64,
    q: f64,
    r: f64,
}

impl StateMsg {
    /// From the 12-state `[p, v, roll, pitch, yaw, p, q, r]`.
    pub fn new(timestamp: Time, s: &State) -> Self {
        let (p, v, a, w) = (StateIndex::POS, StateIndex::VEL, StateIndex::ROLL, StateIndex::RATES);
        Self {
            timestamp,
            x: s[p],
            y: s[p + 1],
            z: s[p + 2],
            vx: s[v],
            vy: s[v + 1],
            vz: s[v + 2],
            roll: s[a],
            pitch: s[a + 1],
            yaw: s[a + 2],
            p: s[w],
            q: s[w + 1],
            r: s[w + 2],
        }
    }
}

/// `/<drone>/reference`.
#[derive(Serialize, Debug)]
pub struct ReferenceMsg {
    timestamp: Time,
    x: f64,
    y: f64,
    z: f64,
    vx: f64,
    vy: f64,
    vz: f64,
    yaw: f64,
}

impl ReferenceMsg {
    /// From the reference's position, velocity and yaw.
    pub fn new(timestamp: Time, r: &Reference) -> Self {
        let (p, v) = (&r.position, &r.velocity);
        Self { timestamp, x: p.x, y: p.y, z: p.z, vx: v.x, vy: v.y, vz: v.z, yaw: r.yaw }
    }
}

/// `/<drone>/u_des`, `/<drone>/u_safe`.
#[derive(Serialize, Debug)]
pub struct ThrustMsg {
    timestamp: Time,
    f1: f64,
    f2: f64,
    f3: f64,
    f4: f64,
    total: f64,
}

impl ThrustMsg {
    /// From the four motor thrusts \[N\].
    pub fn new(timestamp: Time, u: &Input) -> Self {
        Self { timestamp, f1: u[0], f2: u[1], f3: u[2], f4: u[3], total: u.sum() }
    }
}

/// `foxglove.Log` level of a journal severity (2 INFO, 3 WARNING, 4 ERROR).
pub fn log_level(severity: Severity) -> u8 {
    match severity {
        Severity::Info => 2,
        Severity::Warning => 3,
        Severity::Error => 4,
    }
}

/// Source of the entries of no drone (`name` of a `foxglove.Log`).
pub const RUN_LOG_NAME: &str = "safeflight";

/// `/events`: one journal entry as a `foxglove.Log`, stamped with the entry's simulation time;
/// `name` is its drone, or [`RUN_LOG_NAME`]; `file` and `line` are empty (no source location).
#[derive(Serialize, Debug)]
pub struct LogMsg<'a> {
    timestamp: Time,
    level: u8,
    message: &'a str,
    name: &'a str,
    file: &'static str,
    line: u32,
}

impl<'a> LogMsg<'a> {
    /// From a journal entry.
    pub fn new(e: &'a JournalEntry) -> Self {
        Self {
            timestamp: Time::from_ns(seconds_to_ns(e.time_s)),
            level: log_level(e.severity),
            message: &e.message,
            name: e.drone.as_deref().unwrap_or(RUN_LOG_NAME),
            file: "",
            line: 0,
        }
    }
}

/// Simulation seconds to whole nanoseconds (rounded; negative or non-finite times give 0).
pub fn seconds_to_ns(time_s: f64) -> u64 {
    let ns = (time_s * 1e9).round();
    if ns.is_finite() && ns > 0.0 { ns as u64 } else { 0 }
}

/// `/<drone>/<topic>`: a telemetry record, its fields in order after the `timestamp` (numbers,
/// booleans and names as JSON numbers, booleans and strings).
#[derive(Debug)]
pub struct RecordMsg<'a, V> {
    /// Time of the sample.
    pub timestamp: Time,
    /// Named values.
    pub fields: &'a [(&'static str, V)],
}

impl<V: Copy + Into<TelemetryValue>> Serialize for RecordMsg<'_, V> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut map = s.serialize_map(Some(self.fields.len() + 1))?;
        map.serialize_entry("timestamp", &self.timestamp)?;
        for (name, value) in self.fields {
            match (*value).into() {
                TelemetryValue::Number(x) => map.serialize_entry(name, &x)?,
                TelemetryValue::Flag(b) => map.serialize_entry(name, &b)?,
                TelemetryValue::Name(text) => map.serialize_entry(name, text)?,
            }
        }
        map.end()
    }
}
