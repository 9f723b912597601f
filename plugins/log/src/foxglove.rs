//! Foxglove well-known messages (`foxglove.FrameTransform`, `foxglove.SceneUpdate`) as borrowed
//! serde structs, and the geometry that fills them.
//!
//! Every array field of an entity is emitted (empty when unused) so that strict readers parse
//! the messages without defaults.

use nalgebra::{UnitQuaternion, Vector3 as NaVector3};
use serde::{Serialize, Serializer};

/// `time`: seconds and nanoseconds since the (simulation) epoch.
#[derive(Serialize, Clone, Copy, Debug, PartialEq, Eq)]
pub struct Time {
    /// Whole seconds.
    pub sec: u32,
    /// Nanoseconds, 0..1e9.
    pub nsec: u32,
}

impl Time {
    /// Splits nanoseconds into `{sec, nsec}`.
    pub fn from_ns(ns: u64) -> Self {
        Self { sec: (ns / 1_000_000_000) as u32, nsec: (ns % 1_000_000_000) as u32 }
    }
}

/// `duration`.
#[derive(Serialize, Clone, Copy, Debug, Default)]
pub struct Duration {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds, 0..1e9.
    pub nsec: u32,
}

/// `foxglove.Vector3` (also used for `foxglove.Point3`, same fields).
#[derive(Serialize, Clone, Copy, Debug, Default)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

impl From<&NaVector3<f64>> for Vector3 {
    fn from(v: &NaVector3<f64>) -> Self {
        Self { x: v.x, y: v.y, z: v.z }
    }
}

/// `foxglove.Quaternion`.
#[derive(Serialize, Clone, Copy, Debug)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w (scalar part).
    pub w: f64,
}

impl Quaternion {
    /// The identity rotation.
    pub const IDENTITY: Self = Self { x: 0.0, y: 0.0, z: 0.0, w: 1.0 };

    /// The rotation `R = Rz(yaw) Ry(pitch) Rx(roll)` (ZYX Euler angles \[rad\], body to world).
    pub fn from_euler_zyx(roll: f64, pitch: f64, yaw: f64) -> Self {
        let q = UnitQuaternion::from_euler_angles(roll, pitch, yaw);
        Self { x: q.i, y: q.j, z: q.k, w: q.w }
    }
}

/// `foxglove.Pose`.
#[derive(Serialize, Clone, Copy, Debug)]
pub struct Pose {
    /// Position.
    pub position: Vector3,
    /// Orientation.
    pub orientation: Quaternion,
}

impl Pose {
    /// The identity pose.
    pub const IDENTITY: Self =
        Self { position: Vector3 { x: 0.0, y: 0.0, z: 0.0 }, orientation: Quaternion::IDENTITY };
}

/// `foxglove.Color`, components in 0..1.
#[derive(Serialize, Clone, Copy, Debug)]
pub struct Color {
    /// Red.
    pub r: f64,
    /// Green.
    pub g: f64,
    /// Blue.
    pub b: f64,
    /// Alpha (opacity).
    pub a: f64,
}

impl Color {
    /// From `[r, g, b, a]`.
    pub fn from_rgba(c: [f64; 4]) -> Self {
        Self { r: c[0], g: c[1], b: c[2], a: c[3] }
    }
}

/// `foxglove.FrameTransform`.
#[derive(Serialize, Debug)]
pub struct FrameTransform<'a> {
    /// Time of the transform.
    pub timestamp: Time,
    /// Parent frame (`world`).
    pub parent_frame_id: &'a str,
    /// Child frame (the drone's name).
    pub child_frame_id: &'a str,
    /// Position of the child's origin in the parent \[m\].
    pub translation: Vector3,
    /// Orientation of the child in the parent.
    pub rotation: Quaternion,
}

/// An always-empty JSON array, for the primitive lists an entity does not use.
#[derive(Clone, Copy, Debug, Default)]
pub struct EmptyArray;

impl Serialize for EmptyArray {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeSeq;
        s.serialize_seq(Some(0))?.end()
    }
}

/// `foxglove.KeyValuePair`.
#[derive(Serialize, Debug)]
pub struct KeyValuePair<'a> {
    /// Key.
    pub key: &'a str,
    /// Value.
    pub value: &'a str,
}

/// `foxglove.CubePrimitive`.
#[derive(Serialize, Debug)]
pub struct CubePrimitive {
    /// Centre and orientation.
    pub pose: Pose,
    /// Full size along each axis \[m\].
    pub size: Vector3,
    /// Colour.
    pub color: Color,
}

/// `foxglove.SpherePrimitive`: a sphere or ellipsoid.
#[derive(Serialize, Debug)]
pub struct SpherePrimitive {
    /// Centre and orientation.
    pub pose: Pose,
    /// Diameter along each axis \[m\].
    pub size: Vector3,
    /// Colour.
    pub color: Color,
}

/// `foxglove.CylinderPrimitive`: a cylinder whose flat faces are perpendicular to its z axis.
#[derive(Serialize, Debug)]
pub struct CylinderPrimitive {
    /// Centre and orientation.
    pub pose: Pose,
    /// Size of the bounding box \[m\].
    pub size: Vector3,
    /// Diameter of the bottom face over the box's (0..1).
    pub bottom_scale: f64,
    /// Diameter of the top face over the box's (0..1).
    pub top_scale: f64,
    /// Colour.
    pub color: Color,
}

/// `foxglove.ArrowPrimitive`: an arrow along +x of its pose.
#[derive(Serialize, Debug)]
pub struct ArrowPrimitive {
    /// Position of the tail and orientation (identity: along +x).
    pub pose: Pose,
    /// Length of the shaft \[m\].
    pub shaft_length: f64,
    /// Diameter of the shaft \[m\].
    pub shaft_diameter: f64,
    /// Length of the head \[m\].
    pub head_length: f64,
    /// Diameter of the head \[m\].
    pub head_diameter: f64,
    /// Colour.
    pub color: Color,
}

/// `foxglove.LineType`.
#[derive(Clone, Copy, Debug)]
pub enum LineType {
    /// 0-1, 1-2, ...
    LineStrip = 0,
    /// 0-1, 1-2, ..., n-0.
    LineLoop = 1,
    /// 0-1, 2-3, ...
    LineList = 2,
}

impl Serialize for LineType {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u8(*self as u8)
    }
}

/// `foxglove.LinePrimitive`.
#[derive(Serialize, Debug)]
pub struct LinePrimitive<'a> {
    /// How the points connect.
    #[serde(rename = "type")]
    pub kind: LineType,
    /// Origin of the points.
    pub pose: Pose,
    /// Thickness \[m\] (or pixels if `scale_invariant`).
    pub thickness: f64,
    /// Thickness in screen pixels.
    pub scale_invariant: bool,
    /// Points \[m\].
    pub points: &'a [Vector3],
    /// Colour of the whole line.
    pub color: Color,
    /// Per-point colours (unused: empty).
    pub colors: EmptyArray,
    /// Indices (unused: empty).
    pub indices: EmptyArray,
}

/// `foxglove.SceneEntity` with arrows, cubes, spheres, cylinders and lines (the other primitive
/// lists are empty).
#[derive(Serialize, Debug)]
pub struct SceneEntity<'a> {
    /// Time of the entity.
    pub timestamp: Time,
    /// Frame (`world`).
    pub frame_id: &'a str,
    /// Stable identifier: a later entity with the same id replaces it.
    pub id: &'a str,
    /// Zero: visible until replaced.
    pub lifetime: Duration,
    /// Follows `frame_id` when it moves.
    pub frame_locked: bool,
    /// Key-value pairs shown on selection.
    pub metadata: &'a [KeyValuePair<'a>],
    /// Arrows.
    pub arrows: &'a [ArrowPrimitive],
    /// Boxes.
    pub cubes: &'a [CubePrimitive],
    /// Spheres.
    pub spheres: &'a [SpherePrimitive],
    /// Cylinders.
    pub cylinders: &'a [CylinderPrimitive],
    /// Lines.
    pub lines: &'a [LinePrimitive<'a>],
    /// Unused.
    pub triangles: EmptyArray,
    /// Unused.
    pub texts: EmptyArray,
    /// Unused.
    pub models: EmptyArray,
}

/// `foxglove.SceneUpdate` without deletions.
#[derive(Serialize, Debug)]
pub struct SceneUpdate<'a> {
    /// No deletions: entities are replaced by id.
    pub deletions: EmptyArray,
    /// Entities to add or replace.
    pub entities: &'a [SceneEntity<'a>],
}

#[cfg(test)]
mod test {
    use super::*;
    use nalgebra::{Matrix3, Rotation3};

    #[test]
    fn quaternion_is_zyx() {
        let (phi, theta, psi) = (0.3, -0.2, 1.1);
        let rx = Rotation3::from_axis_angle(&NaVector3::x_axis(), phi);
        let ry = Rotation3::from_axis_angle(&NaVector3::y_axis(), theta);
        let rz = Rotation3::from_axis_angle(&NaVector3::z_axis(), psi);
        let expected: Matrix3<f64> = (rz * ry * rx).into_inner();
        let q = Quaternion::from_euler_zyx(phi, theta, psi);
        let uq = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q.w, q.x, q.y, q.z));
        let got = uq.to_rotation_matrix().into_inner();
        assert!((got - expected).abs().max() < 1e-12, "{got} vs {expected}");
    }

    #[test]
    fn time_splits_nanoseconds() {
        assert_eq!(Time::from_ns(2_020_000_000), Time { sec: 2, nsec: 20_000_000 });
    }
}
