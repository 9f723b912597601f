//! The planning world: a box-shaped room, named axis-aligned box obstacles and a sphere robot.
//!
//! All positions are in the world frame, z up, in metres. The robot is a sphere of radius
//! `robot_radius`; every test below uses the *inflation* `robot_radius + safety_margin`:
//! a position is admissible when the inflated sphere lies inside the room and touches no
//! obstacle (touching exactly is allowed).
//!
//! An edge of the planner's tree is a swept sphere (a capsule): with a handful of obstacles
//! its test is a linear scan of the boxes, an AABB overlap pre-filter, then the exact
//! segment-box distance in closed form (`segment_box_closer_than`); with many obstacles the
//! inflated box AABBs live in a parry [`Bvh`] that collects the candidates. Exact: no
//! sampling resolution. The room is convex, so a segment whose end points are inside
//! the shrunk room is entirely inside it.

use std::sync::atomic::{AtomicU64, Ordering};

use nalgebra::Vector3;
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::math::{Pose, Vector};
use parry3d_f64::partitioning::{Bvh, BvhBuildStrategy};
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::Cuboid;
pub use safeflight_free_space::{BoxObstacle, Room};
use safeflight_free_space::{Clearances, FreeSpace, segment_box_closer_than};

use crate::error::{InvalidReason, WorldError};

/// Room, obstacles and robot sphere, with a BVH built once for collision queries.
///
/// Collision queries take `&self`; the number of point and segment checks is counted in an
/// atomic counter ([`PlanningWorld::collision_checks`]) so the world stays `Sync`.
///
/// ## Performance note
/// A segment (capsule) check is a closed-form segment-box distance per candidate box: about
/// 50 ns in release on the paper maze (parry's GJK capsule-cuboid test took ~300 ns).
#[derive(Debug)]
pub struct PlanningWorld {
    room: Room,
    obstacles: Vec<BoxObstacle>,
    robot_radius: f64,
    safety_margin: f64,
    inflation: f64,
    lo: Vector,
    hi: Vector,
    cuboids: Vec<(Pose, Cuboid)>,
    /// Obstacle boxes (not inflated): lower and upper corners \[m\].
    boxes: Vec<(Vector, Vector)>,
    bvh: Bvh,
    checks: AtomicU64,
}

impl Clone for PlanningWorld {
    fn clone(&self) -> Self {
        // Rebuilding is cheap and keeps the BVH private; inputs were validated already.
        let w = Self::new(self.room, self.obstacles.clone(), self.robot_radius, self.safety_margin)
            .expect("validated world");
        w.checks.store(self.collision_checks(), Ordering::Relaxed);
        w
    }
}

/// Rounds of [`PlanningWorld::escape_from_margin`].
const ESCAPE_ROUNDS: usize = 8;

/// How far past the inflation a way out of the margin ends \[m\].
pub(crate) const ESCAPE_EXTRA_M: f64 = 2e-3;

/// Up to this many obstacles, segment checks scan the boxes linearly instead of the BVH.
const LINEAR_SCAN_MAX: usize = 16;

pub(crate) fn to_glam(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

pub(crate) fn to_na(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

fn finite3(a: &[f64; 3]) -> bool {
    a.iter().all(|x| x.is_finite())
}

impl PlanningWorld {
    /// Builds the world.
    ///
    /// - `room`: the room box \[m\];
    /// - `obstacles`: axis-aligned boxes (may overlap each other and the room walls);
    /// - `robot_radius`: robot sphere radius \[m\], > 0 (0.07 for a Crazyflie 2.0);
    /// - `safety_margin`: extra clearance kept from every surface \[m\], >= 0.
    pub fn new(
        room: Room,
        obstacles: Vec<BoxObstacle>,
        robot_radius: f64,
        safety_margin: f64,
    ) -> Result<Self, WorldError> {
        let room_ok = finite3(&room.min) && finite3(&room.max) && (0..3).all(|i| room.min[i] < room.max[i]);
        if !room_ok {
            return Err(WorldError::InvalidRoom { min: room.min, max: room.max });
        }
        if !(robot_radius.is_finite()
            && robot_radius > 0.0
            && safety_margin.is_finite()
            && safety_margin >= 0.0)
        {
            return Err(WorldError::InvalidRobot { radius: robot_radius, margin: safety_margin });
        }
        for o in &obstacles {
            let ok =
                finite3(&o.center) && finite3(&o.half_extents) && o.half_extents.iter().all(|&h| h > 0.0);
            if !ok {
                return Err(WorldError::InvalidObstacle { name: o.name.clone() });
            }
        }
        let inflation = robot_radius + safety_margin;
        let cuboids: Vec<(Pose, Cuboid)> = obstacles
            .iter()
            .map(|o| {
                (
                    Pose::from_translation(Vector::from_array(o.center)),
                    Cuboid::new(Vector::from_array(o.half_extents)),
                )
            })
            .collect();
        let leaves: Vec<Aabb> = obstacles
            .iter()
            .map(|o| {
                let c = Vector::from_array(o.center);
                let h = Vector::from_array(o.half_extents) + Vector::splat(inflation);
                Aabb::new(c - h, c + h)
            })
            .collect();
        let bvh = Bvh::from_leaves(BvhBuildStrategy::default(), &leaves);
        let boxes = obstacles
            .iter()
            .map(|o| {
                let (c, h) = (Vector::from_array(o.center), Vector::from_array(o.half_extents));
                (c - h, c + h)
            })
            .collect();
        let lo = Vector::from_array(room.min) + Vector::splat(inflation);
        let hi = Vector::from_array(room.max) - Vector::splat(inflation);
        Ok(Self {
            room,
            obstacles,
            robot_radius,
            safety_margin,
            inflation,
            lo,
            hi,
            cuboids,
            boxes,
            bvh,
            checks: AtomicU64::new(0),
        })
    }

    /// The configuration space of one vehicle in `space`: its collision radius and the
    /// planner's margin from `clearances`.
    pub fn from_free_space(space: &FreeSpace, clearances: &Clearances) -> Result<Self, WorldError> {
        Self::new(
            *space.room(),
            space.obstacles().to_vec(),
            clearances.vehicle_radius_m,
            clearances.planner_margin_m,
        )
    }

    /// The room box \[m\].
    pub fn room(&self) -> Room {
        self.room
    }

    /// The obstacles, in construction order.
    pub fn obstacles(&self) -> &[BoxObstacle] {
        &self.obstacles
    }

    /// Robot sphere radius \[m\].
    pub fn robot_radius(&self) -> f64 {
        self.robot_radius
    }

    /// Safety margin \[m\].
    pub fn safety_margin(&self) -> f64 {
        self.safety_margin
    }

    /// Robot radius + safety margin \[m\]: the clearance every check enforces.
    pub fn inflation(&self) -> f64 {
        self.inflation
    }

    /// Room diagonal length \[m\].
    pub fn room_diagonal(&self) -> f64 {
        (Vector::from_array(self.room.max) - Vector::from_array(self.room.min)).length()
    }

    /// Lower and upper corners of the admissible box for the robot centre (room shrunk by
    /// the inflation) \[m\]. May be empty if the room is too small.
    pub fn free_box(&self) -> (Vector3<f64>, Vector3<f64>) {
        (to_na(self.lo), to_na(self.hi))
    }

    /// Number of point and segment checks run so far (all threads, all callers).
    pub fn collision_checks(&self) -> u64 {
        self.checks.load(Ordering::Relaxed)
    }

    /// Whether the robot centred at `p` \[m\] is admissible; the reason if not.
    ///
    /// Checks, in order: finiteness, the room shrunk by radius + margin (first failing axis),
    /// then the obstacles (first in construction order whose box is closer than the inflation).
    pub fn is_point_valid(&self, p: Vector3<f64>) -> Result<(), InvalidReason> {
        self.point_valid(to_glam(&p))
    }

    pub(crate) fn point_valid(&self, p: Vector) -> Result<(), InvalidReason> {
        self.checks.fetch_add(1, Ordering::Relaxed);
        if !p.is_finite() {
            return Err(InvalidReason::NotFinite);
        }
        for (i, axis) in ['x', 'y', 'z'].into_iter().enumerate() {
            if p[i] < self.lo[i] {
                return Err(InvalidReason::OutsideRoom {
                    axis,
                    value: p[i],
                    limit: self.lo[i],
                    above: false,
                });
            }
            if p[i] > self.hi[i] {
                return Err(InvalidReason::OutsideRoom { axis, value: p[i], limit: self.hi[i], above: true });
            }
        }
        let q = Aabb::new(p, p);
        let mut hit: Option<(usize, f64)> = None;
        for leaf in self.bvh.intersect_aabb(&q) {
            let i = leaf as usize;
            let (pose, cuboid) = &self.cuboids[i];
            let d = cuboid.distance_to_point(pose, p, true);
            // Keep the first obstacle in construction order: BVH order is not part of the API.
            if d < self.inflation && hit.is_none_or(|(j, _)| i < j) {
                hit = Some((i, d));
            }
        }
        match hit {
            None => Ok(()),
            Some((i, d)) => Err(InvalidReason::InObstacle {
                name: self.obstacles[i].name.clone(),
                distance: d,
                required: self.inflation,
            }),
        }
    }

    /// Whether the robot sphere swept from `a` to `b` \[m\] (a capsule of radius
    /// radius + margin) stays admissible. Exact: no sampling.
    pub fn is_segment_valid(&self, a: Vector3<f64>, b: Vector3<f64>) -> bool {
        self.segment_valid(to_glam(&a), to_glam(&b))
    }

    pub(crate) fn segment_valid(&self, a: Vector, b: Vector) -> bool {
        self.checks.fetch_add(1, Ordering::Relaxed);
        self.segment_valid_uncounted(a, b, self.inflation)
    }

    /// Capsule test with an explicit radius (used by the trajectory sweep).
    pub(crate) fn segment_valid_radius(&self, a: Vector, b: Vector, radius: f64) -> bool {
        self.checks.fetch_add(1, Ordering::Relaxed);
        self.segment_valid_uncounted(a, b, radius)
    }

    fn segment_valid_uncounted(&self, a: Vector, b: Vector, radius: f64) -> bool {
        if !(a.is_finite() && b.is_finite()) {
            return false;
        }
        let extra = Vector::splat(radius - self.inflation);
        let (lo, hi) = (self.lo + extra, self.hi - extra);
        let inside = |p: Vector| p.cmpge(lo).all() && p.cmple(hi).all();
        if !inside(a) || !inside(b) {
            return false;
        }
        // Few obstacles: a linear scan of the inflated AABBs beats the BVH traversal. Many:
        // the BVH collects the candidates (leaves inflated by `self.inflation`; the query box
        // is grown by the difference so a larger sweep radius still finds every candidate).
        let (qlo, qhi) = (a.min(b) - Vector::splat(radius), a.max(b) + Vector::splat(radius));
        let hit = |i: usize| {
            let (blo, bhi) = self.boxes[i];
            qlo.cmple(bhi).all()
                && qhi.cmpge(blo).all()
                && segment_box_closer_than(
                    a.to_array(),
                    b.to_array(),
                    blo.to_array(),
                    bhi.to_array(),
                    radius * radius,
                )
        };
        if self.boxes.len() <= LINEAR_SCAN_MAX {
            return !(0..self.boxes.len()).any(hit);
        }
        let grow = Vector::splat((radius - self.inflation).max(0.0));
        let q = Aabb::new(a.min(b) - grow, a.max(b) + grow);
        !self.bvh.intersect_aabb(&q).any(|leaf| hit(leaf as usize))
    }

    /// Whether the sphere of `radius` \[m\] swept from `a` to `b` \[m\] touches nothing (exact,
    /// as [`Self::is_segment_valid`], for another radius: e.g. the vehicle's own).
    pub fn is_segment_valid_radius(&self, a: Vector3<f64>, b: Vector3<f64>, radius: f64) -> bool {
        self.segment_valid_radius(to_glam(&a), to_glam(&b), radius)
    }

    /// Distance from the centre `p` \[m\] to the nearest surface (room face or obstacle box)
    /// \[m\]: 0 inside a box, negative outside the room.
    pub(crate) fn clearance(&self, p: Vector) -> f64 {
        let (rlo, rhi) = (Vector::from_array(self.room.min), Vector::from_array(self.room.max));
        let walls = (p - rlo).min(rhi - p).min_element();
        self.boxes.iter().fold(walls, |d, &(lo, hi)| d.min((lo - p).max(p - hi).max(Vector::ZERO).length()))
    }

    /// The way out of the planner's margin from a start `p` that lies inside it: `Ok(None)` if
    /// `p` is admissible already; otherwise points `p = e_0, .., e_k` with `e_k` admissible and
    /// every edge clear by `min(clearance(p), radius + margin)`, so the way out never comes
    /// closer to a surface than the start itself. A start within the vehicle's own radius of a
    /// surface (a collision) has no way out: its reason is the error.
    ///
    /// Each point moves away from its nearest surface until it clears the inflation by
    /// [`ESCAPE_EXTRA_M`] (a few rounds settle a corner between two surfaces).
    pub(crate) fn escape_from_margin(&self, p: Vector) -> Result<Option<Vec<Vector>>, InvalidReason> {
        let Err(reason) = self.point_valid(p) else { return Ok(None) };
        let d0 = self.clearance(p);
        if d0.is_nan() || d0 <= self.robot_radius {
            return Err(match reason {
                InvalidReason::InObstacle { name, distance, .. } => {
                    InvalidReason::InObstacle { name, distance, required: self.robot_radius }
                }
                other => other,
            });
        }
        let radius = d0.min(self.inflation) * (1.0 - 1e-9);
        let mut way = vec![p];
        let mut q = p;
        for _ in 0..ESCAPE_ROUNDS {
            let Some((c, away)) = self.nearest_surface(q) else { break };
            let next = q + away * (self.inflation - c).max(0.0) + away * ESCAPE_EXTRA_M;
            if !self.segment_valid_radius(q, next, radius) {
                break;
            }
            way.push(next);
            q = next;
            if self.point_valid(q).is_ok() {
                return Ok(Some(way));
            }
        }
        Err(reason)
    }

    /// Clearance of the centre `p` \[m\] (distance to the nearest obstacle box or room face) and
    /// the unit direction away from that surface; `None` inside a box or outside the room.
    pub(crate) fn nearest_surface(&self, p: Vector) -> Option<(f64, Vector)> {
        let (rlo, rhi) = (Vector::from_array(self.room.min), Vector::from_array(self.room.max));
        let mut best: Option<(f64, Vector)> = None;
        let mut consider = |d: f64, dir: Vector| {
            if best.is_none_or(|(b, _)| d < b) {
                best = Some((d, dir));
            }
        };
        for j in 0..3 {
            let mut e = Vector::ZERO;
            e[j] = 1.0;
            consider(p[j] - rlo[j], e);
            consider(rhi[j] - p[j], -e);
        }
        for &(lo, hi) in &self.boxes {
            let q = p.clamp(lo, hi);
            let d = (p - q).length();
            if d <= 0.0 {
                return None;
            }
            consider(d, (p - q) / d);
        }
        best.filter(|(d, _)| *d > 0.0)
    }

    /// Distance from `p` \[m\] to the nearest obstacle box surface \[m\] (0 inside a box,
    /// `f64::INFINITY` without obstacles). Room walls are not obstacles here; see
    /// [`PlanningWorld::distance_to_walls`]. Not counted as a collision check.
    pub fn distance_to_obstacles(&self, p: Vector3<f64>) -> f64 {
        let p = to_glam(&p);
        self.cuboids.iter().map(|(pose, c)| c.distance_to_point(pose, p, true)).fold(f64::INFINITY, f64::min)
    }

    /// Signed distance from `p` \[m\] to the nearest room face \[m\] (negative outside the room).
    pub fn distance_to_walls(&self, p: Vector3<f64>) -> f64 {
        (0..3).map(|i| (p[i] - self.room.min[i]).min(self.room.max[i] - p[i])).fold(f64::INFINITY, f64::min)
    }
}
