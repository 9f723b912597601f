//! JSON Schemas of every channel (`schema encoding = "jsonschema"`), fully inlined.
//!
//! The Foxglove well-known schemas (`foxglove.FrameTransform`, `foxglove.SceneUpdate`,
//! `foxglove.Log`) are the official ones, vendored unchanged in `plugins/log/schemas/foxglove/`
//! (MIT, Foxglove Technologies Inc; see the README there) and stored with their whitespace
//! removed. They have no `$ref` (Foxglove does not resolve them). The safeflight schemas describe
//! flat objects (plus a `timestamp`) so that plot tools find their fields; every field is
//! `required` and its description gives its unit and frame.

use safeflight_core::TelemetryValue;
use serde_json::{Map, Value, json};

/// Schema encoding of every channel.
pub const SCHEMA_ENCODING: &str = "jsonschema";
/// Message encoding of every channel.
pub const MESSAGE_ENCODING: &str = "json";

/// The official `foxglove.FrameTransform` schema, as vendored.
pub const FRAME_TRANSFORM_JSON: &str = include_str!("../schemas/foxglove/FrameTransform.json");
/// The official `foxglove.SceneUpdate` schema, as vendored.
pub const SCENE_UPDATE_JSON: &str = include_str!("../schemas/foxglove/SceneUpdate.json");
/// The official `foxglove.Log` schema, as vendored.
pub const LOG_JSON: &str = include_str!("../schemas/foxglove/Log.json");

/// Names of the well-known and safeflight schemas.
pub mod names {
    /// `/tf`.
    pub const FRAME_TRANSFORM: &str = "foxglove.FrameTransform";
    /// `/scene`.
    pub const SCENE_UPDATE: &str = "foxglove.SceneUpdate";
    /// `/events`.
    pub const LOG: &str = "foxglove.Log";
    /// `/<drone>/state`.
    pub const STATE: &str = "safeflight.State";
    /// `/<drone>/reference`.
    pub const REFERENCE: &str = "safeflight.Reference";
    /// `/<drone>/u_des`, `/<drone>/u_safe`.
    pub const MOTOR_THRUSTS: &str = "safeflight.MotorThrusts";
}

fn parse(text: &str) -> Value {
    serde_json::from_str(text).expect("a vendored schema is JSON (tested)")
}

/// `foxglove.FrameTransform`: a transform between two reference frames.
pub fn frame_transform() -> Value {
    parse(FRAME_TRANSFORM_JSON)
}

/// `foxglove.SceneUpdate`: entities to add or replace, and deletions.
pub fn scene_update() -> Value {
    parse(SCENE_UPDATE_JSON)
}

/// `foxglove.Log`: one log message (`/events`).
pub fn log() -> Value {
    parse(LOG_JSON)
}

/// `text` (JSON) without the whitespace between its tokens; strings and key order unchanged.
pub fn minify_json(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let (mut in_string, mut escaped) = (false, false);
    for c in text.chars() {
        if in_string {
            out.push(c);
            match c {
                _ if escaped => escaped = false,
                '\\' => escaped = true,
                '"' => in_string = false,
                _ => {}
            }
        } else if !c.is_whitespace() {
            in_string = c == '"';
            out.push(c);
        }
    }
    out
}

/// The `timestamp` of a safeflight message: simulation time since the run's start.
fn time() -> Value {
    json!({
        "type": "object",
        "title": "time",
        "description": "Simulation time of the sample since the start of the run",
        "properties": {
            "sec": { "type": "integer", "minimum": 0, "description": "Whole seconds [s]" },
            "nsec": { "type": "integer", "minimum": 0, "maximum": 999_999_999, "description": "Nanoseconds [ns], 0..1e9" }
        },
        "required": ["sec", "nsec"]
    })
}

/// An object schema whose every property is required, `timestamp` first.
fn flat_object(title: &str, description: &str, fields: Vec<(String, Value)>) -> Value {
    let mut properties = Map::new();
    let mut required = vec![Value::from("timestamp")];
    properties.insert("timestamp".into(), time());
    for (name, schema) in fields {
        required.push(Value::from(name.as_str()));
        properties.insert(name, schema);
    }
    json!({
        "title": title,
        "description": description,
        "type": "object",
        "properties": properties,
        "required": required
    })
}

/// A flat object with a `timestamp` and the given numeric fields `(name, description with unit)`.
pub fn numeric(title: &str, description: &str, fields: &[(&str, &str)]) -> Value {
    let fields = fields
        .iter()
        .map(|(name, doc)| ((*name).to_owned(), json!({ "type": "number", "description": doc })))
        .collect();
    flat_object(title, description, fields)
}

/// `/<drone>/state`: the 12-state.
pub fn state() -> Value {
    numeric(
        names::STATE,
        "Measured 12-state of a drone: world-frame position and velocity, ZYX Euler angles, body rates",
        &[
            ("x", "Position x [m], world frame"),
            ("y", "Position y [m], world frame"),
            ("z", "Position z [m], world frame (up)"),
            ("vx", "Velocity x [m/s], world frame"),
            ("vy", "Velocity y [m/s], world frame"),
            ("vz", "Velocity z [m/s], world frame"),
            ("roll", "Roll phi [rad], ZYX Euler angle, body to world"),
            ("pitch", "Pitch theta [rad], ZYX Euler angle, body to world"),
            ("yaw", "Yaw psi [rad], ZYX Euler angle, body to world"),
            ("p", "Body rate p [rad/s], about body x"),
            ("q", "Body rate q [rad/s], about body y"),
            ("r", "Body rate r [rad/s], about body z"),
        ],
    )
}

/// `/<drone>/reference`: what the controller tracks.
pub fn reference() -> Value {
    numeric(
        names::REFERENCE,
        "Reference tracked by the controller, world frame",
        &[
            ("x", "Position x [m], world frame"),
            ("y", "Position y [m], world frame"),
            ("z", "Position z [m], world frame (up)"),
            ("vx", "Velocity x [m/s], world frame"),
            ("vy", "Velocity y [m/s], world frame"),
            ("vz", "Velocity z [m/s], world frame"),
            ("yaw", "Yaw [rad]"),
        ],
    )
}

/// `/<drone>/u_des`, `/<drone>/u_safe`: the four motor thrusts.
pub fn motor_thrusts() -> Value {
    numeric(
        names::MOTOR_THRUSTS,
        "Motor thrusts along body +z",
        &[
            ("f1", "Motor 1 thrust [N], body +z"),
            ("f2", "Motor 2 thrust [N], body +z"),
            ("f3", "Motor 3 thrust [N], body +z"),
            ("f4", "Motor 4 thrust [N], body +z"),
            ("total", "Sum of the four thrusts [N], body +z"),
        ],
    )
}

/// The unit a telemetry field's name ends with (`cost_m` -> `m`), if any.
fn unit_of(field: &str) -> Option<&'static str> {
    let units = [
        ("_us", "us"),
        ("_ms", "ms"),
        ("_mps", "m/s"),
        ("_m", "m"),
        ("_n", "N"),
        ("_s", "s"),
        ("_rad", "rad"),
    ];
    units.iter().find(|(suffix, _)| field.ends_with(suffix)).map(|(_, unit)| *unit)
}

/// The schema of one telemetry field of the kind of `value`.
fn telemetry_field(field: &str, value: TelemetryValue) -> Value {
    match value {
        TelemetryValue::Number(_) => {
            let description = match unit_of(field) {
                Some(unit) => format!("[{unit}] (the unit is the suffix of the field's name)"),
                None => "A count or a dimensionless number".to_owned(),
            };
            json!({ "type": "number", "description": description })
        }
        TelemetryValue::Flag(_) => json!({ "type": "boolean", "description": "Yes or no" }),
        TelemetryValue::Name(_) => {
            json!({ "type": "string", "description": "Name of a state (an enum variant of the publisher)" })
        }
    }
}

/// `/<drone>/<topic>` of a telemetry record: its fields, each a number, a boolean or a name.
pub fn telemetry(topic: &str, fields: &[(&str, TelemetryValue)]) -> Value {
    let fields =
        fields.iter().map(|(name, value)| ((*name).to_owned(), telemetry_field(name, *value))).collect();
    flat_object(&format!("safeflight.telemetry.{topic}"), "Telemetry record published by a plugin", fields)
}

/// Serialises a schema to the bytes stored in the MCAP schema record.
pub fn to_bytes(schema: &Value) -> Vec<u8> {
    serde_json::to_vec(schema).expect("a serde_json::Value always serialises")
}

#[cfg(test)]
mod test;
