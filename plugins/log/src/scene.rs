//! The scene drawn on `/scene`: the room's edges, the obstacles as boxes, the telemetry paths as
//! line strips, and each drone's body, start, goal and trail (see [`crate::drone_marks`]);
//! every entity with infinite lifetime and a stable id, in frame `world` except the bodies, which
//! are locked to their drone's frame. The moving obstacles are drawn on `/scene/moving`, where
//! they are at each logged step (see [`with_moving_update`]).

use crate::WORLD_FRAME;
use crate::drone_marks::{self, BodyPrimitives, DroneBody, GoalRegion};
use crate::foxglove::{
    Color, CubePrimitive, Duration, EmptyArray, KeyValuePair, LinePrimitive, LineType, Pose, Quaternion,
    SceneEntity, SceneUpdate, SpherePrimitive, Time, Vector3,
};
use nalgebra::Vector3 as NaVector3;
use safeflight_core::{Obstacle, PathKind, Room, TelemetryPath};

/// A path to draw and its entity id (`<drone>/<path name>`).
pub(crate) struct PathLine<'a> {
    pub id: &'a str,
    pub path: &'a TelemetryPath,
}

/// Entity ids of a drone's marks, formatted once: `<drone>/body`, `/start`, `/goal`, `/trail`.
pub(crate) struct MarkIds {
    pub body: String,
    pub start: String,
    pub goal: String,
    pub trail: String,
}

impl MarkIds {
    pub fn new(drone: &str) -> Self {
        let id = |mark: &str| format!("{drone}/{mark}");
        Self { body: id("body"), start: id("start"), goal: id("goal"), trail: id("trail") }
    }
}

/// What to draw of one drone.
pub(crate) struct DroneMarks<'a> {
    /// The drone's frame (its name).
    pub frame: &'a str,
    pub ids: &'a MarkIds,
    /// Colour of the drone.
    pub color: Color,
    pub start: Option<NaVector3<f64>>,
    pub goal: Option<GoalRegion>,
    pub body: Option<DroneBody>,
    /// Trail points \[m\], world frame, oldest first.
    pub trail: &'a [NaVector3<f64>],
}

/// An entity with no primitives.
fn blank_entity<'a>(timestamp: Time, frame_id: &'a str, id: &'a str) -> SceneEntity<'a> {
    SceneEntity {
        timestamp,
        frame_id,
        id,
        lifetime: Duration::default(),
        frame_locked: false,
        metadata: &[],
        arrows: &[],
        cubes: &[],
        spheres: &[],
        cylinders: &[],
        lines: &[],
        triangles: EmptyArray,
        texts: EmptyArray,
        models: EmptyArray,
    }
}

/// The primitives of one drone's marks (owned here, borrowed by the entities).
struct DronePrimitives<'a> {
    marks: &'a DroneMarks<'a>,
    body: Option<BodyPrimitives>,
    start: Option<[SpherePrimitive; 1]>,
    goal: Option<[SpherePrimitive; 1]>,
    trail: Vec<Vector3>,
}

impl<'a> DronePrimitives<'a> {
    fn new(marks: &'a DroneMarks<'a>) -> Self {
        Self {
            marks,
            body: marks.body.map(|b| BodyPrimitives::new(&b, marks.color)),
            start: marks.start.map(|p| [drone_marks::start_marker(&p, marks.color)]),
            goal: marks.goal.map(|g| [drone_marks::goal_marker(&g)]),
            trail: marks.trail.iter().map(Vector3::from).collect(),
        }
    }
}

/// Builds the update (entity `room`, then `obstacle/<name>` in the given order, then the paths,
/// then each drone's body, start, goal and trail) and hands it to `f`. The entities borrow
/// buffers that live only for this call.
pub(crate) fn with_scene_update<R>(
    time_ns: u64,
    room: Option<&Room>,
    obstacles: &[&Obstacle],
    paths: &[PathLine<'_>],
    drones: &[DroneMarks<'_>],
    f: impl FnOnce(&SceneUpdate<'_>) -> R,
) -> R {
    let timestamp = Time::from_ns(time_ns);
    let room_points = room.filter(|r| room_is_drawable(r)).map(|r| box_edges(&r.min, &r.max));
    let room_line = room_points.as_deref().map(room_lines);
    let cubes: Vec<CubePrimitive> = obstacles.iter().map(|o| obstacle_cube(o)).collect();
    let obstacle_ids: Vec<String> = obstacles.iter().map(|o| format!("obstacle/{}", o.name)).collect();
    let obstacle_meta: Vec<[KeyValuePair; 1]> =
        obstacles.iter().map(|o| [KeyValuePair { key: "name", value: &o.name }]).collect();
    let path_points: Vec<Vec<Vector3>> =
        paths.iter().map(|p| p.path.points.iter().map(Vector3::from).collect()).collect();
    let path_lines: Vec<LinePrimitive> = paths
        .iter()
        .zip(&path_points)
        .map(|(p, points)| LinePrimitive {
            kind: match p.path.kind {
                PathKind::Strip => LineType::LineStrip,
                PathKind::Segments => LineType::LineList,
            },
            pose: Pose::IDENTITY,
            thickness: if p.path.kind == PathKind::Segments { 0.005 } else { 0.02 },
            scale_invariant: false,
            points,
            color: Color::from_rgba(p.path.rgba),
            colors: EmptyArray,
            indices: EmptyArray,
        })
        .collect();
    let prims: Vec<DronePrimitives> = drones.iter().map(DronePrimitives::new).collect();
    let trail_lines: Vec<[LinePrimitive; 1]> =
        prims.iter().map(|p| [drone_marks::trail_line(&p.trail, p.marks.color)]).collect();
    let entity = |id| blank_entity(timestamp, WORLD_FRAME, id);
    let mut entities = Vec::with_capacity(1 + obstacles.len() + paths.len() + 4 * drones.len());
    if let Some(line) = &room_line {
        entities.push(SceneEntity { lines: std::slice::from_ref(line), ..entity("room") });
    }
    for ((cube, id), meta) in cubes.iter().zip(&obstacle_ids).zip(&obstacle_meta) {
        entities.push(SceneEntity { metadata: meta, cubes: std::slice::from_ref(cube), ..entity(id) });
    }
    for (p, line) in paths.iter().zip(&path_lines) {
        entities.push(SceneEntity { lines: std::slice::from_ref(line), ..entity(p.id) });
    }
    for (p, trail) in prims.iter().zip(&trail_lines) {
        let ids = p.marks.ids;
        if let Some(b) = &p.body {
            entities.push(SceneEntity {
                frame_locked: true,
                arrows: &b.heading,
                spheres: &b.hull,
                cylinders: &b.arms,
                ..blank_entity(timestamp, p.marks.frame, &ids.body)
            });
        }
        if let Some(start) = &p.start {
            entities.push(SceneEntity { spheres: start, ..entity(&ids.start) });
        }
        if let Some(goal) = &p.goal {
            entities.push(SceneEntity { spheres: goal, ..entity(&ids.goal) });
        }
        if !p.trail.is_empty() {
            entities.push(SceneEntity { lines: trail, ..entity(&ids.trail) });
        }
    }
    f(&SceneUpdate { deletions: EmptyArray, entities: &entities })
}

/// A moving obstacle where it is at one time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MovingBoxPose<'a> {
    /// Its name (entity `moving/<name>`).
    pub name: &'a str,
    /// Centre \[m\], world frame.
    pub center: NaVector3<f64>,
    /// Half extents \[m\].
    pub half_extents: NaVector3<f64>,
}

/// Colour of the moving obstacles: translucent orange, apart from the static ones' brick red.
const MOVING_COLOR: Color = Color { r: 1.0, g: 0.6, b: 0.0, a: 0.6 };

/// Builds the `/scene/moving` update of `boxes` (entity `moving/<name>` each: one cube in frame
/// `world`, infinite lifetime, replaced by the next update) and hands it to `f`.
pub(crate) fn with_moving_update<R>(
    time_ns: u64,
    boxes: &[MovingBoxPose<'_>],
    f: impl FnOnce(&SceneUpdate<'_>) -> R,
) -> R {
    let timestamp = Time::from_ns(time_ns);
    let cubes: Vec<CubePrimitive> = boxes
        .iter()
        .map(|b| CubePrimitive {
            pose: Pose { position: (&b.center).into(), orientation: Quaternion::IDENTITY },
            size: (&(2.0 * b.half_extents)).into(),
            color: MOVING_COLOR,
        })
        .collect();
    let ids: Vec<String> = boxes.iter().map(|b| format!("moving/{}", b.name)).collect();
    let meta: Vec<[KeyValuePair; 1]> =
        boxes.iter().map(|b| [KeyValuePair { key: "name", value: b.name }]).collect();
    let entities: Vec<SceneEntity> = cubes
        .iter()
        .zip(&ids)
        .zip(&meta)
        .map(|((cube, id), meta)| SceneEntity {
            metadata: meta,
            cubes: std::slice::from_ref(cube),
            ..blank_entity(timestamp, WORLD_FRAME, id)
        })
        .collect();
    f(&SceneUpdate { deletions: EmptyArray, entities: &entities })
}

/// The 12 edges of an axis-aligned box as a `LINE_LIST` (24 points).
fn box_edges(min: &NaVector3<f64>, max: &NaVector3<f64>) -> Vec<Vector3> {
    let corner = |i: usize| Vector3 {
        x: if i & 1 == 0 { min.x } else { max.x },
        y: if i & 2 == 0 { min.y } else { max.y },
        z: if i & 4 == 0 { min.z } else { max.z },
    };
    let mut points = Vec::with_capacity(24);
    for i in 0..8 {
        for bit in [1, 2, 4] {
            if i & bit == 0 {
                points.push(corner(i));
                points.push(corner(i | bit));
            }
        }
    }
    points
}

/// The room's edges as a line primitive over `points` (from [`box_edges`]).
fn room_lines(points: &[Vector3]) -> LinePrimitive<'_> {
    LinePrimitive {
        kind: LineType::LineList,
        pose: Pose::IDENTITY,
        thickness: 0.02,
        scale_invariant: false,
        points,
        color: Color { r: 0.8, g: 0.8, b: 0.8, a: 1.0 },
        colors: EmptyArray,
        indices: EmptyArray,
    }
}

/// An obstacle as a semi-transparent cube of full size `2 * half_extents`.
fn obstacle_cube(o: &Obstacle) -> CubePrimitive {
    CubePrimitive {
        pose: Pose { position: (&o.center).into(), orientation: Quaternion::IDENTITY },
        size: (&(2.0 * o.half_extents)).into(),
        color: Color { r: 0.85, g: 0.35, b: 0.2, a: 0.5 },
    }
}

/// Whether the room is worth drawing (finite, non-empty).
fn room_is_drawable(room: &Room) -> bool {
    (0..3).all(|i| room.min[i].is_finite() && room.max[i].is_finite() && room.min[i] < room.max[i])
}

#[cfg(test)]
mod test {
    use super::*;

    #[test]
    fn box_has_twelve_unit_edges() {
        let pts = box_edges(&NaVector3::zeros(), &NaVector3::new(1.0, 2.0, 3.0));
        assert_eq!(pts.len(), 24);
        let mut lengths: Vec<f64> = pts
            .chunks(2)
            .map(|s| {
                ((s[0].x - s[1].x).powi(2) + (s[0].y - s[1].y).powi(2) + (s[0].z - s[1].z).powi(2)).sqrt()
            })
            .collect();
        lengths.sort_by(f64::total_cmp);
        assert_eq!(lengths, [1.0, 1.0, 1.0, 1.0, 2.0, 2.0, 2.0, 2.0, 3.0, 3.0, 3.0, 3.0]);
    }
}
