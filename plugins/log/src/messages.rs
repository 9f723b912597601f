//! The safeflight messages: flat objects of numbers with a `timestamp`, built from the shared
//! components (see [`crate::schemas`] for their schemas).

use crate::foxglove::Time;
use safeflight_core::{JournalEntry, Reference};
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

/// `/<drone>/status`, `/events`.
#[derive(Serialize, Debug)]
pub struct EventMsg<'a> {
    timestamp: Time,
    step: u64,
    time_s: f64,
    severity: &'static str,
    message: &'a str,
}

impl<'a> EventMsg<'a> {
    /// From a journal entry, logged at `timestamp`.
    pub fn new(timestamp: Time, e: &'a JournalEntry) -> Self {
        Self { timestamp, step: e.step, time_s: e.time_s, severity: e.severity.as_str(), message: &e.message }
    }
}

/// `/<drone>/<topic>`: a telemetry record, its fields in order after the `timestamp`.
#[derive(Debug)]
pub struct RecordMsg<'a> {
    /// Time of the sample.
    pub timestamp: Time,
    /// Named values.
    pub fields: &'a [(&'static str, f64)],
}

impl Serialize for RecordMsg<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut map = s.serialize_map(Some(self.fields.len() + 1))?;
        map.serialize_entry("timestamp", &self.timestamp)?;
        for (name, value) in self.fields {
            map.serialize_entry(name, value)?;
        }
        map.end()
    }
}
