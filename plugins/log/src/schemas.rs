//! JSON Schemas of every channel (`schema encoding = "jsonschema"`), fully inlined.
//!
//! Foxglove does not resolve `$ref`, so each nested type is written out where it is used. The
//! Foxglove well-known schemas (`foxglove.FrameTransform`, `foxglove.SceneUpdate`) follow the
//! official definitions of the `foxglove/schemas` repository field for field; the safeflight
//! schemas describe flat objects of numbers (plus a `timestamp`) so that plot tools find them.

use serde_json::{Map, Value, json};

/// Schema encoding of every channel.
pub const SCHEMA_ENCODING: &str = "jsonschema";
/// Message encoding of every channel.
pub const MESSAGE_ENCODING: &str = "json";

/// Names of the well-known and safeflight schemas.
pub mod names {
    /// `/tf`.
    pub const FRAME_TRANSFORM: &str = "foxglove.FrameTransform";
    /// `/scene`.
    pub const SCENE_UPDATE: &str = "foxglove.SceneUpdate";
    /// `/<drone>/state`.
    pub const STATE: &str = "safeflight.State";
    /// `/<drone>/reference`.
    pub const REFERENCE: &str = "safeflight.Reference";
    /// `/<drone>/u_des`, `/<drone>/u_safe`.
    pub const MOTOR_THRUSTS: &str = "safeflight.MotorThrusts";
    /// `/<drone>/status`, `/events`.
    pub const EVENT: &str = "safeflight.Event";
}

fn time(description: &str) -> Value {
    json!({
        "type": "object",
        "title": "time",
        "properties": {
            "sec": { "type": "integer", "minimum": 0 },
            "nsec": { "type": "integer", "minimum": 0, "maximum": 999_999_999 }
        },
        "description": description
    })
}

fn duration(description: &str) -> Value {
    json!({
        "type": "object",
        "title": "duration",
        "properties": {
            "sec": { "type": "integer" },
            "nsec": { "type": "integer", "minimum": 0, "maximum": 999_999_999 }
        },
        "description": description
    })
}

fn number(description: &str) -> Value {
    json!({ "type": "number", "description": description })
}

fn boolean(description: &str) -> Value {
    json!({ "type": "boolean", "description": description })
}

fn string(description: &str) -> Value {
    json!({ "type": "string", "description": description })
}

fn object(title: &str, description: &str, properties: Value) -> Value {
    json!({ "title": title, "description": description, "type": "object", "properties": properties })
}

fn array(items: Value, description: &str) -> Value {
    json!({ "type": "array", "items": items, "description": description })
}

fn vector3(description: &str) -> Value {
    object(
        "foxglove.Vector3",
        description,
        json!({
            "x": number("x coordinate length"),
            "y": number("y coordinate length"),
            "z": number("z coordinate length")
        }),
    )
}

fn point3() -> Value {
    object(
        "foxglove.Point3",
        "A point representing a position in 3D space",
        json!({
            "x": number("x coordinate position"),
            "y": number("y coordinate position"),
            "z": number("z coordinate position")
        }),
    )
}

fn quaternion(description: &str) -> Value {
    object(
        "foxglove.Quaternion",
        description,
        json!({ "x": number("x value"), "y": number("y value"), "z": number("z value"), "w": number("w value") }),
    )
}

fn pose(description: &str) -> Value {
    object(
        "foxglove.Pose",
        description,
        json!({
            "position": vector3("Point denoting position in 3D space"),
            "orientation": quaternion("Quaternion denoting orientation in 3D space")
        }),
    )
}

fn color(description: &str) -> Value {
    object(
        "foxglove.Color",
        description,
        json!({
            "r": number("Red value between 0 and 1"),
            "g": number("Green value between 0 and 1"),
            "b": number("Blue value between 0 and 1"),
            "a": number("Alpha value between 0 and 1")
        }),
    )
}

fn indices(description: &str) -> Value {
    array(json!({ "type": "integer", "minimum": 0 }), description)
}

fn sized_primitive(title: &str, description: &str, pose_doc: &str, size_doc: &str, color_doc: &str) -> Value {
    object(
        title,
        description,
        json!({ "pose": pose(pose_doc), "size": vector3(size_doc), "color": color(color_doc) }),
    )
}

fn arrow_primitive() -> Value {
    object(
        "foxglove.ArrowPrimitive",
        "A primitive representing an arrow",
        json!({
            "pose": pose("Position of the arrow's tail and orientation of the arrow. Identity orientation means the arrow points in the +x direction."),
            "shaft_length": number("Length of the arrow shaft"),
            "shaft_diameter": number("Diameter of the arrow shaft"),
            "head_length": number("Length of the arrow head"),
            "head_diameter": number("Diameter of the arrow head"),
            "color": color("Color of the arrow")
        }),
    )
}

fn cylinder_primitive() -> Value {
    object(
        "foxglove.CylinderPrimitive",
        "A primitive representing a cylinder, elliptic cylinder, or truncated cone",
        json!({
            "pose": pose("Position of the center of the cylinder and orientation of the cylinder. The flat face(s) are perpendicular to the z-axis."),
            "size": vector3("Size of the cylinder's bounding box"),
            "bottom_scale": number("0-1, ratio of the diameter of the cylinder's bottom face (min z) to the bottom of the bounding box"),
            "top_scale": number("0-1, ratio of the diameter of the cylinder's top face (max z) to the top of the bounding box"),
            "color": color("Color of the cylinder")
        }),
    )
}

fn line_primitive() -> Value {
    object(
        "foxglove.LinePrimitive",
        "A primitive representing a series of points connected by lines",
        json!({
            "type": {
                "title": "foxglove.LineType",
                "description": "Drawing primitive to use for lines",
                "oneOf": [
                    { "title": "LINE_STRIP", "const": 0, "description": "Connected line segments: 0-1, 1-2, ..., (n-1)-n" },
                    { "title": "LINE_LOOP", "const": 1, "description": "Closed polygon: 0-1, 1-2, ..., (n-1)-n, n-0" },
                    { "title": "LINE_LIST", "const": 2, "description": "Individual line segments: 0-1, 2-3, 4-5, ..." }
                ]
            },
            "pose": pose("Origin of lines relative to reference frame"),
            "thickness": number("Line thickness"),
            "scale_invariant": boolean("Indicates whether `thickness` is a fixed size in screen pixels (true), or specified in world coordinates and scales with distance from the camera (false)"),
            "points": array(point3(), "Points along the line"),
            "color": color("Solid color to use for the whole line. One of `color` or `colors` must be provided."),
            "colors": array(color("A color in RGBA format"), "Per-point colors (if specified, must have the same length as `points`). One of `color` or `colors` must be provided."),
            "indices": indices("Indices into the `points` and `colors` attribute arrays, which can be used to avoid duplicating attribute data.")
        }),
    )
}

fn triangle_list_primitive() -> Value {
    object(
        "foxglove.TriangleListPrimitive",
        "A primitive representing a set of triangles or a surface tiled by triangles",
        json!({
            "pose": pose("Origin of triangles relative to reference frame"),
            "points": array(point3(), "Vertices to use for triangles, interpreted as a list of triples (0-1-2, 3-4-5, ...)"),
            "color": color("Solid color to use for the whole shape. One of `color` or `colors` must be provided."),
            "colors": array(color("A color in RGBA format"), "Per-vertex colors (if specified, must have the same length as `points`). One of `color` or `colors` must be provided."),
            "indices": indices("Indices into the `points` and `colors` attribute arrays, which can be used to avoid duplicating attribute data.")
        }),
    )
}

fn text_primitive() -> Value {
    object(
        "foxglove.TextPrimitive",
        "A primitive representing a text label",
        json!({
            "pose": pose("Position of the center of the text box and orientation of the text. Identity orientation means the text is oriented in the xy-plane and flows from -x to +x."),
            "billboard": boolean("Whether the text should respect `pose.orientation` (false) or always face the camera (true)"),
            "font_size": number("Font size (height of one line of text)"),
            "scale_invariant": boolean("Indicates whether `font_size` is a fixed size in screen pixels (true), or specified in world coordinates and scales with distance from the camera (false)"),
            "color": color("Color of the text"),
            "text": string("Text")
        }),
    )
}

fn model_primitive() -> Value {
    object(
        "foxglove.ModelPrimitive",
        "A primitive representing a 3D model file loaded from an external URL or embedded data",
        json!({
            "pose": pose("Origin of model relative to reference frame"),
            "scale": vector3("Scale factor to apply to the model along each axis"),
            "color": color("Solid color to use for the whole model if `override_color` is true."),
            "override_color": boolean("Whether to use the color specified in `color` instead of any materials embedded in the original model."),
            "url": string("URL pointing to model file. One of `url` or `data` should be provided."),
            "media_type": string("Media type of embedded model (e.g. `model/gltf-binary`). Required if `data` is provided instead of `url`."),
            "data": { "type": "string", "contentEncoding": "base64", "description": "Embedded model. One of `url` or `data` should be provided." }
        }),
    )
}

fn scene_entity() -> Value {
    let key_value = object(
        "foxglove.KeyValuePair",
        "A key with its associated value",
        json!({ "key": string("Key"), "value": string("Value") }),
    );
    object(
        "foxglove.SceneEntity",
        "A visual element in a 3D scene. An entity may be composed of multiple primitives which all share the same frame of reference.",
        json!({
            "timestamp": time("Timestamp of the entity"),
            "frame_id": string("Frame of reference"),
            "id": string("Identifier for the entity. A entity will replace any prior entity on the same topic with the same `id`."),
            "lifetime": duration("Length of time (relative to `timestamp`) after which the entity should be automatically removed. Zero value indicates the entity should remain visible until it is replaced or deleted."),
            "frame_locked": boolean("Whether the entity should keep its location in the fixed frame (false) or follow the frame specified in `frame_id` as it moves relative to the fixed frame (true)"),
            "metadata": array(key_value, "Additional user-provided metadata associated with the entity. Keys must be unique."),
            "arrows": array(arrow_primitive(), "Arrow primitives"),
            "cubes": array(sized_primitive("foxglove.CubePrimitive", "A primitive representing a cube or rectangular prism", "Position of the center of the cube and orientation of the cube", "Size of the cube along each axis", "Color of the cube"), "Cube primitives"),
            "spheres": array(sized_primitive("foxglove.SpherePrimitive", "A primitive representing a sphere or ellipsoid", "Position of the center of the sphere and orientation of the sphere", "Size (diameter) of the sphere along each axis", "Color of the sphere"), "Sphere primitives"),
            "cylinders": array(cylinder_primitive(), "Cylinder primitives"),
            "lines": array(line_primitive(), "Line primitives"),
            "triangles": array(triangle_list_primitive(), "Triangle list primitives"),
            "texts": array(text_primitive(), "Text primitives"),
            "models": array(model_primitive(), "Model primitives")
        }),
    )
}

fn scene_entity_deletion() -> Value {
    object(
        "foxglove.SceneEntityDeletion",
        "Command to remove previously published entities",
        json!({
            "timestamp": time("Timestamp of the deletion. Only matching entities earlier than this timestamp will be deleted."),
            "type": {
                "title": "foxglove.SceneEntityDeletionType",
                "description": "Type of deletion action to perform",
                "oneOf": [
                    { "title": "MATCHING_ID", "const": 0, "description": "Delete the existing entity on the same topic that has the provided `id`" },
                    { "title": "ALL", "const": 1, "description": "Delete all existing entities on the same topic" }
                ]
            },
            "id": string("Identifier which must match if `type` is `MATCHING_ID`.")
        }),
    )
}

/// `foxglove.FrameTransform`: a transform between two reference frames.
pub fn frame_transform() -> Value {
    object(
        names::FRAME_TRANSFORM,
        "A transform between two reference frames in 3D space",
        json!({
            "timestamp": time("Timestamp of transform"),
            "parent_frame_id": string("Name of the parent frame"),
            "child_frame_id": string("Name of the child frame"),
            "translation": vector3("Translation component of the transform"),
            "rotation": quaternion("Rotation component of the transform")
        }),
    )
}

/// `foxglove.SceneUpdate`: entities to add or replace, and deletions.
pub fn scene_update() -> Value {
    object(
        names::SCENE_UPDATE,
        "An update to the entities displayed in a 3D scene",
        json!({
            "deletions": array(scene_entity_deletion(), "Scene entities to delete"),
            "entities": array(scene_entity(), "Scene entities to add or replace")
        }),
    )
}

/// A flat object with a `timestamp` and the given numeric fields `(name, description)`.
pub fn numeric(title: &str, description: &str, fields: &[(&str, &str)]) -> Value {
    let mut properties = Map::new();
    properties.insert("timestamp".into(), time("Simulation time of the sample"));
    for (name, doc) in fields {
        properties.insert((*name).into(), number(doc));
    }
    object(title, description, Value::Object(properties))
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
            ("roll", "Roll phi [rad]"),
            ("pitch", "Pitch theta [rad]"),
            ("yaw", "Yaw psi [rad]"),
            ("p", "Body rate p [rad/s]"),
            ("q", "Body rate q [rad/s]"),
            ("r", "Body rate r [rad/s]"),
        ],
    )
}

/// `/<drone>/reference`: what the controller tracks.
pub fn reference() -> Value {
    numeric(
        names::REFERENCE,
        "Reference tracked by the controller, world frame",
        &[
            ("x", "Position x [m]"),
            ("y", "Position y [m]"),
            ("z", "Position z [m]"),
            ("vx", "Velocity x [m/s]"),
            ("vy", "Velocity y [m/s]"),
            ("vz", "Velocity z [m/s]"),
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
            ("f1", "Motor 1 thrust [N]"),
            ("f2", "Motor 2 thrust [N]"),
            ("f3", "Motor 3 thrust [N]"),
            ("f4", "Motor 4 thrust [N]"),
            ("total", "Sum of the four thrusts [N]"),
        ],
    )
}

/// `/<drone>/status`, `/events`: one journal entry.
pub fn event() -> Value {
    object(
        names::EVENT,
        "A discrete event of the run (collision, goal reached, solver failure)",
        json!({
            "timestamp": time("Simulation time at which the event was logged"),
            "step": { "type": "integer", "minimum": 0, "description": "Step at which it happened" },
            "time_s": number("Simulation time at which it happened [s]"),
            "severity": { "type": "string", "enum": ["info", "warning", "error"], "description": "Severity" },
            "message": string("What happened")
        }),
    )
}

/// `/<drone>/<topic>` of a telemetry record: its field names, all numbers.
pub fn telemetry(topic: &str, fields: &[&str]) -> Value {
    let docs: Vec<(&str, &str)> = fields.iter().map(|f| (*f, "")).collect();
    let mut schema =
        numeric(&format!("safeflight.telemetry.{topic}"), "Telemetry record published by a plugin", &docs);
    // The telemetry fields carry no description: drop the empty strings.
    if let Some(props) = schema.get_mut("properties").and_then(Value::as_object_mut) {
        for (name, prop) in props.iter_mut() {
            if name != "timestamp" {
                *prop = json!({ "type": "number" });
            }
        }
    }
    schema
}

/// Serialises a schema to the bytes stored in the MCAP schema record.
pub fn to_bytes(schema: &Value) -> Vec<u8> {
    serde_json::to_vec(schema).expect("a serde_json::Value always serialises")
}

#[cfg(test)]
mod test {
    use super::*;

    fn has_ref(v: &Value) -> bool {
        match v {
            Value::Object(m) => m.contains_key("$ref") || m.values().any(has_ref),
            Value::Array(a) => a.iter().any(has_ref),
            _ => false,
        }
    }

    fn keys(v: &Value) -> Vec<&str> {
        let mut k: Vec<&str> = v["properties"].as_object().unwrap().keys().map(String::as_str).collect();
        k.sort();
        k
    }

    #[test]
    fn no_schema_uses_ref() {
        for s in [
            frame_transform(),
            scene_update(),
            state(),
            reference(),
            motor_thrusts(),
            event(),
            telemetry("t", &["a"]),
        ] {
            assert!(!has_ref(&s), "{s}");
        }
    }

    #[test]
    fn scene_entity_has_the_official_fields() {
        let entity = &scene_update()["properties"]["entities"]["items"];
        assert_eq!(
            keys(entity),
            [
                "arrows",
                "cubes",
                "cylinders",
                "frame_id",
                "frame_locked",
                "id",
                "lifetime",
                "lines",
                "metadata",
                "models",
                "spheres",
                "texts",
                "timestamp",
                "triangles"
            ]
        );
        let line = &entity["properties"]["lines"]["items"];
        assert_eq!(
            keys(line),
            ["color", "colors", "indices", "points", "pose", "scale_invariant", "thickness", "type"]
        );
        let cube = &entity["properties"]["cubes"]["items"];
        assert_eq!(keys(cube), ["color", "pose", "size"]);
        assert_eq!(
            keys(&frame_transform()),
            ["child_frame_id", "parent_frame_id", "rotation", "timestamp", "translation"]
        );
    }

    #[test]
    fn telemetry_schema_lists_the_fields() {
        let s = telemetry("filter", &["slack", "active"]);
        assert_eq!(keys(&s), ["active", "slack", "timestamp"]);
        assert_eq!(s["title"], "safeflight.telemetry.filter");
    }
}
