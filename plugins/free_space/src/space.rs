//! The scene: room and box obstacles, with exact distance and placement queries.

use crate::aabb::Aabb;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// An axis-aligned box obstacle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BoxObstacle {
    /// Name used in reports (e.g. `wall_a`).
    pub name: String,
    /// Box centre \[m\], world frame.
    pub center: [f64; 3],
    /// Half extents along x, y, z \[m\], all > 0.
    pub half_extents: [f64; 3],
}

impl BoxObstacle {
    /// A box named `name` with centre `center` \[m\] and half extents `half_extents` \[m\].
    pub fn new(name: impl Into<String>, center: [f64; 3], half_extents: [f64; 3]) -> Self {
        Self { name: name.into(), center, half_extents }
    }

    /// The box's corners.
    pub fn aabb(&self) -> Aabb {
        Aabb::from_center_half_extents(&Vector3::from(self.center), &Vector3::from(self.half_extents))
    }
}

/// The room: an axis-aligned box \[m\], world frame, z up; its floor, ceiling and sides are walls.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Room {
    /// Lower corner \[m\].
    pub min: [f64; 3],
    /// Upper corner \[m\].
    pub max: [f64; 3],
}

impl Room {
    /// The room's box.
    pub fn aabb(&self) -> Aabb {
        Aabb::new(Vector3::from(self.min), Vector3::from(self.max))
    }
}

/// One of the room's six walls.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct RoomFace {
    /// Axis 0, 1, 2 (x, y, z).
    pub axis: usize,
    /// Whether it is the face at `max[axis]`.
    pub upper: bool,
}

impl RoomFace {
    /// All six, in the plant's order (x min, x max, y min, y max, floor, ceiling).
    pub const ALL: [RoomFace; 6] = [
        RoomFace { axis: 0, upper: false },
        RoomFace { axis: 0, upper: true },
        RoomFace { axis: 1, upper: false },
        RoomFace { axis: 1, upper: true },
        RoomFace { axis: 2, upper: false },
        RoomFace { axis: 2, upper: true },
    ];

    /// The name reports use: `wall_x_min`, `wall_x_max`, `wall_y_min`, `wall_y_max`, `floor`,
    /// `ceiling`.
    pub fn name(self) -> &'static str {
        match (self.axis, self.upper) {
            (0, false) => "wall_x_min",
            (0, true) => "wall_x_max",
            (1, false) => "wall_y_min",
            (1, true) => "wall_y_max",
            (2, false) => "floor",
            _ => "ceiling",
        }
    }
}

/// A surface of the scene.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Surface {
    /// The obstacle with this index.
    Obstacle(usize),
    /// A wall of the room.
    Room(RoomFace),
}

/// Where a sphere conflicts with the scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Conflict {
    /// The surface it comes too close to.
    pub surface: Surface,
    /// Its name (an obstacle's, or a room face's).
    pub name: String,
    /// Distance from the sphere's centre to that surface \[m\] (0 inside an obstacle, negative
    /// outside the room).
    pub distance_m: f64,
    /// The distance it needs \[m\] (the sphere's radius).
    pub required_m: f64,
}

impl std::fmt::Display for Conflict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match (self.surface, self.distance_m <= 0.0) {
            (Surface::Room(_), true) => write!(f, "outside the room (beyond its wall `{}`)", self.name),
            (Surface::Obstacle(_), true) => write!(f, "inside obstacle `{}`", self.name),
            (surface, false) => {
                let what = if matches!(surface, Surface::Room(_)) { "the room's wall" } else { "obstacle" };
                write!(
                    f,
                    "{:.4} m from {what} `{}`, closer than the {:.4} m it needs",
                    self.distance_m, self.name, self.required_m
                )
            }
        }
    }
}

/// Invalid scene geometry.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeometryError {
    /// Room bounds not finite or `min >= max` on some axis.
    #[error("invalid room bounds: min {min:?} must be finite and below max {max:?}")]
    InvalidRoom {
        /// Room lower corner \[m\].
        min: [f64; 3],
        /// Room upper corner \[m\].
        max: [f64; 3],
    },
    /// An obstacle has a non-finite centre or a non-positive / non-finite half extent.
    #[error("invalid obstacle `{name}`: centre and half extents must be finite, extents > 0")]
    InvalidObstacle {
        /// Name of the obstacle.
        name: String,
    },
}

/// The room and its obstacles: the one description of free space of a run (see the crate docs).
///
/// Queries take the sphere radius they are about (the vehicle's, the filter's or the planner's):
/// the scene itself is the same for every drone.
///
/// ## Performance note
/// Queries scan the obstacles linearly with a per-axis reject first (a few ns per obstacle);
/// callers that ask many questions about one region first collect its candidates
/// ([`FreeSpace::candidates`]) and then ask about those only.
#[derive(Debug, Clone, PartialEq)]
pub struct FreeSpace {
    room: Room,
    obstacles: Vec<BoxObstacle>,
    boxes: Vec<Aabb>,
}

fn finite3(a: &[f64; 3]) -> bool {
    a.iter().all(|x| x.is_finite())
}

impl FreeSpace {
    /// The scene of `room` and `obstacles` (which may overlap each other and the walls).
    pub fn new(room: Room, obstacles: Vec<BoxObstacle>) -> Result<Self, GeometryError> {
        let room_ok = finite3(&room.min) && finite3(&room.max) && (0..3).all(|i| room.min[i] < room.max[i]);
        if !room_ok {
            return Err(GeometryError::InvalidRoom { min: room.min, max: room.max });
        }
        for o in &obstacles {
            let ok =
                finite3(&o.center) && finite3(&o.half_extents) && o.half_extents.iter().all(|&h| h > 0.0);
            if !ok {
                return Err(GeometryError::InvalidObstacle { name: o.name.clone() });
            }
        }
        let boxes = obstacles.iter().map(BoxObstacle::aabb).collect();
        Ok(Self { room, obstacles, boxes })
    }

    /// The room.
    pub fn room(&self) -> &Room {
        &self.room
    }

    /// The obstacles, in scenario order.
    pub fn obstacles(&self) -> &[BoxObstacle] {
        &self.obstacles
    }

    /// The obstacles' boxes, in scenario order.
    pub fn boxes(&self) -> &[Aabb] {
        &self.boxes
    }

    /// The name of a surface.
    pub fn surface_name(&self, s: Surface) -> &str {
        match s {
            Surface::Obstacle(i) => &self.obstacles[i].name,
            Surface::Room(f) => f.name(),
        }
    }

    /// Signed distance from `p` to a room face \[m\] (negative outside the room).
    pub fn room_face_distance(&self, p: &Vector3<f64>, face: RoomFace) -> f64 {
        let a = face.axis;
        if face.upper { self.room.max[a] - p[a] } else { p[a] - self.room.min[a] }
    }

    /// The surface nearest to the centre `p` and its distance \[m\]: the nearest room face
    /// (signed, negative outside) or obstacle (0 inside it); ties go to the room, then to the
    /// first obstacle in scenario order.
    pub fn nearest_surface(&self, p: &Vector3<f64>) -> (Surface, f64) {
        let mut best = (Surface::Room(RoomFace::ALL[0]), f64::INFINITY);
        for face in RoomFace::ALL {
            let d = self.room_face_distance(p, face);
            if d < best.1 {
                best = (Surface::Room(face), d);
            }
        }
        for (i, b) in self.boxes.iter().enumerate() {
            if b.linf_gap(p) < best.1 {
                let d = b.distance(p);
                if d < best.1 {
                    best = (Surface::Obstacle(i), d);
                }
            }
        }
        best
    }

    /// Where a sphere of `radius` \[m\] centred at `p` conflicts with the scene: the first room
    /// face it crosses, else the nearest obstacle it touches (touching exactly is allowed);
    /// `None` if it is free. A non-finite `p` conflicts with the floor.
    pub fn sphere_conflict(&self, p: &Vector3<f64>, radius: f64) -> Option<Conflict> {
        let conflict = |s: Surface, d: f64| Conflict {
            surface: s,
            name: self.surface_name(s).to_owned(),
            distance_m: d,
            required_m: radius,
        };
        if !p.iter().all(|v| v.is_finite()) {
            return Some(conflict(Surface::Room(RoomFace::ALL[4]), f64::NEG_INFINITY));
        }
        for face in RoomFace::ALL {
            let d = self.room_face_distance(p, face);
            if d < radius {
                return Some(conflict(Surface::Room(face), d));
            }
        }
        let mut hit: Option<(usize, f64)> = None;
        for (i, b) in self.boxes.iter().enumerate() {
            if b.linf_gap(p) < radius {
                let d = b.distance(p);
                if d < radius && hit.is_none_or(|(_, e)| d < e) {
                    hit = Some((i, d));
                }
            }
        }
        hit.map(|(i, d)| conflict(Surface::Obstacle(i), d))
    }

    /// Distance from the sphere of `radius` at `p` to the scene \[m\]: the nearest surface's
    /// distance minus `radius` (negative when it touches or crosses something).
    pub fn sphere_gap(&self, p: &Vector3<f64>, radius: f64) -> f64 {
        self.nearest_surface(p).1 - radius
    }

    /// Writes into `out` the indices of the obstacles whose box comes within the Chebyshev
    /// distance `reach` \[m\] of `region` (in scenario order): every obstacle that a sphere of
    /// radius `<= reach` centred in `region` can touch.
    pub fn candidates(&self, region: &Aabb, reach: f64, out: &mut Vec<u32>) {
        out.clear();
        out.extend(
            self.boxes
                .iter()
                .enumerate()
                .filter(|(_, b)| b.linf_gap_to_box(region) < reach)
                .map(|(i, _)| i as u32),
        );
    }

    /// Whether a sphere of `radius` centred anywhere in the box `p ± tube` touches none of the
    /// obstacles `candidates` (room walls are not checked here).
    ///
    /// Exact and sound: the distance to a convex box is a convex function of the centre with
    /// gradient `n = (p - q) / |p - q|` at `p` (`q` the closest point), so
    /// `dist(p + e) >= dist(p) + n'e >= dist(p) - sum_c |n_c| tube_c` for every `|e_c| <= tube_c`.
    pub fn sphere_clear_in_box(
        &self,
        p: &Vector3<f64>,
        tube: &Vector3<f64>,
        radius: f64,
        candidates: &[u32],
    ) -> bool {
        candidates.iter().all(|&i| sphere_clear_of_box(&self.boxes[i as usize], p, tube, radius))
    }
}

/// Whether a sphere of `radius` centred anywhere in the box `p ± tube` keeps off the box `b`
/// (see [`FreeSpace::sphere_clear_in_box`] for why the test is exact and sound).
pub fn sphere_clear_of_box(b: &Aabb, p: &Vector3<f64>, tube: &Vector3<f64>, radius: f64) -> bool {
    let g = b.gaps(p);
    if g.max() >= radius + tube.max() {
        return true;
    }
    let d = g.norm();
    d > 0.0 && d - (g.component_mul(tube)).sum() / d >= radius
}
