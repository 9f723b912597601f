//! How close each drone came to the other drones and to the scene: separation, clearance, near
//! misses and collisions by kind.
//!
//! # What is measured
//! Every drone `i` is its collision sphere: centre `p_i` \[m\] (world frame) and radius `r_i`
//! (the vehicle's `collision_radius_m`). At each control step `t_k`:
//!
//! - the **separation** of drone `i` is the smallest sphere gap to any other drone,
//!   `s_i = min_{j != i} ( |p_i - p_j| - r_i - r_j )` \[m\]: the room between the two spheres,
//!   0 when they touch, negative when they overlap ("never below the sum of the radii" is
//!   `s_i >= 0`); a drone alone has none;
//! - the **clearance** of drone `i` is the smallest gap between its sphere and the scene,
//!   `c_i = min( d_walls(p_i), d_boxes(p_i), d_moving(p_i, t_k) ) - r_i` \[m\], where
//!   `d_walls` is the signed distance to the nearest of the room's six faces (negative outside),
//!   `d_boxes` the Euclidean distance to the nearest static box and `d_moving` to the nearest
//!   moving box at its pose at `t_k` (both 0 inside a box, so `c_i = -r_i` there).
//!
//! Positions are the measured states of the step (the plant's state at `t_k`, before the
//! step's physics), and the moving boxes are taken at the same `t_k`. The minima are over these
//! samples: between two samples a pair closing at `v` \[m/s\] may come up to `v dt / 2` closer
//! than the smaller sample shows (4 mm at 0.4 m/s and 50 Hz); the collision records, which the
//! plant detects at every substep, are the exact account of contacts.
//!
//! A **near miss** is an episode in which a drone's separation (or its clearance) is below the
//! threshold [`ProximitySettings::near_miss_m`]: it begins at the step the gap goes below and ends
//! at the first step at or above it. Separation and clearance episodes are counted apart, each
//! over the drone's nearest neighbour whoever it is (a drone passing one neighbour and then
//! another without the gap rising above the threshold in between counts one episode). A
//! collision is also a near miss (its gap is below 0). A gap already below the threshold at its
//! first measurement (a drone started 3 cm above the floor) is where the drone was put, not an
//! approach: it opens no episode, and leaving and coming back below does.
//!
//! ## Performance note
//! The pairwise pass [`nearest_drones`] visits the `n (n - 1) / 2` pairs once (2016 for 64
//! drones, a subtraction and a norm each); the clearance scans the room's faces, the static boxes
//! (with the free space's per-axis reject) and the moving boxes per drone. The system keeps its
//! buffers between steps and copies names into the names' own buffers, so a step allocates nothing
//! once the buffers have grown.

use bevy_ecs::prelude::{Component, Resource};
use nalgebra::Vector3;
use safeflight_free_space::{Aabb, FreeSpace, Surface};

/// Near-miss threshold of the gaps, 0.05 m unless set.
pub const DEFAULT_NEAR_MISS_M: f64 = 0.05;

/// Settings of the proximity monitor.
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct ProximitySettings {
    /// A separation or clearance gap below this is a near miss \[m\] (default
    /// [`DEFAULT_NEAR_MISS_M`]; 0 counts only overlaps, a NaN nothing).
    pub near_miss_m: f64,
}

impl Default for ProximitySettings {
    fn default() -> Self {
        Self { near_miss_m: DEFAULT_NEAR_MISS_M }
    }
}

/// A drone's collision sphere at one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    /// Centre \[m\], world frame.
    pub center: Vector3<f64>,
    /// Radius \[m\].
    pub radius_m: f64,
}

impl Sphere {
    /// The gap between this sphere and `other` \[m\]: centre distance minus both radii.
    pub fn gap_to(&self, other: &Sphere) -> f64 {
        (self.center - other.center).norm() - self.radius_m - other.radius_m
    }
}

/// Another drone nearest to a drone.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Nearest {
    /// Its position in the slice of spheres.
    pub index: usize,
    /// The gap between the two spheres \[m\].
    pub gap_m: f64,
}

/// For each sphere, the other sphere with the smallest gap (`None` when it is alone); ties go to
/// the first in slice order. A gap that is not a number (a non-finite centre) never counts.
///
/// # Panics
/// If `nearest` is not as long as `spheres`.
///
/// ```
/// # use nalgebra::Vector3;
/// # use safeflight_mission::{Nearest, Sphere, nearest_drones};
/// let at = |x: f64| Sphere { center: Vector3::new(x, 0.0, 1.0), radius_m: 0.1 };
/// let mut nearest = [None; 3];
/// nearest_drones(&[at(0.0), at(1.0), at(3.0)], &mut nearest);
/// assert_eq!(nearest[0].map(|n| n.index), Some(1));
/// assert!((nearest[2].unwrap().gap_m - 1.8).abs() < 1e-12);
/// ```
pub fn nearest_drones(spheres: &[Sphere], nearest: &mut [Option<Nearest>]) {
    assert_eq!(spheres.len(), nearest.len(), "one output per sphere");
    nearest.fill(None);
    for i in 0..spheres.len() {
        for j in i + 1..spheres.len() {
            let gap_m = spheres[i].gap_to(&spheres[j]);
            for (a, b) in [(i, j), (j, i)] {
                if nearest[a].is_none_or(|n| gap_m < n.gap_m) && !gap_m.is_nan() {
                    nearest[a] = Some(Nearest { index: b, gap_m });
                }
            }
        }
    }
}

/// What of the scene is nearest to a drone.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Obstruction {
    /// A wall of the room or a static box of the free space.
    Surface(Surface),
    /// The moving box with this position in the slice of moving boxes.
    Moving(usize),
}

/// The part of the scene nearest to `sphere` and the gap to it \[m\] (see the module docs): the
/// room and static boxes of `space` (if any) and the `moving` boxes at the step's poses; ties go
/// to the room, then the static boxes, then the moving boxes in slice order. `None` when there is
/// nothing, or when the centre is not finite.
///
/// ```
/// # use nalgebra::Vector3;
/// # use safeflight_free_space::{Aabb, FreeSpace, Room, RoomFace, Surface};
/// # use safeflight_mission::{Obstruction, Sphere, nearest_obstacle};
/// let space = FreeSpace::new(Room { min: [0.0; 3], max: [4.0; 3] }, vec![]).unwrap();
/// let door = Aabb::new(Vector3::new(2.0, 0.0, 0.0), Vector3::new(2.5, 4.0, 4.0));
/// let drone = Sphere { center: Vector3::new(1.5, 2.0, 2.0), radius_m: 0.1 };
/// let (what, gap) = nearest_obstacle(&drone, Some(&space), &[door]).unwrap();
/// assert_eq!(what, Obstruction::Moving(0));
/// assert!((gap - 0.4).abs() < 1e-12);
/// ```
pub fn nearest_obstacle(
    sphere: &Sphere,
    space: Option<&FreeSpace>,
    moving: &[Aabb],
) -> Option<(Obstruction, f64)> {
    if !sphere.center.iter().all(|v| v.is_finite()) {
        return None;
    }
    let mut best = space.map(|s| {
        let (surface, d) = s.nearest_surface(&sphere.center);
        (Obstruction::Surface(surface), d)
    });
    for (k, b) in moving.iter().enumerate() {
        if best.is_none_or(|(_, d)| b.linf_gap(&sphere.center) < d) {
            let d = b.distance(&sphere.center);
            if best.is_none_or(|(_, e)| d < e) {
                best = Some((Obstruction::Moving(k), d));
            }
        }
    }
    best.map(|(what, d)| (what, d - sphere.radius_m))
}

/// What a drone collided with, by kind.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CollisionKind {
    /// Another drone.
    Drone,
    /// A wall, the floor, the ceiling or a static box.
    Static,
    /// A moving box.
    Moving,
}

impl CollisionKind {
    /// The kind of the thing named `with` in a collision record: a drone if it is one of
    /// `drones`' names, else a moving box if one of `moving`'s, else a static surface.
    pub fn of<'a>(
        with: &str,
        mut drones: impl Iterator<Item = &'a str>,
        mut moving: impl Iterator<Item = &'a str>,
    ) -> Self {
        if drones.any(|d| d == with) {
            CollisionKind::Drone
        } else if moving.any(|m| m == with) {
            CollisionKind::Moving
        } else {
            CollisionKind::Static
        }
    }
}

/// Collisions counted by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CollisionCounts {
    /// With another drone.
    pub drone: u64,
    /// With a wall, the floor, the ceiling or a static box.
    pub static_obstacle: u64,
    /// With a moving box.
    pub moving_obstacle: u64,
}

impl CollisionCounts {
    /// Counts one collision of `kind`.
    pub fn add(&mut self, kind: CollisionKind) {
        match kind {
            CollisionKind::Drone => self.drone += 1,
            CollisionKind::Static => self.static_obstacle += 1,
            CollisionKind::Moving => self.moving_obstacle += 1,
        }
    }
}

/// The smallest gap seen, what it was to and when.
#[derive(Clone, Debug, PartialEq)]
pub struct ClosestApproach {
    /// The gap \[m\] (see the module docs).
    pub gap_m: f64,
    /// Name of the drone or surface it was to.
    pub with: String,
    /// Simulation time of the step \[s\].
    pub time_s: f64,
}

/// One gap followed over a run: its latest value, its minimum and its near-miss episodes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GapTrack {
    /// The gap at the latest step \[m\]; `None` before the first or when there was nothing to
    /// measure.
    pub current_m: Option<f64>,
    /// The smallest gap of the run.
    pub min: Option<ClosestApproach>,
    /// Near-miss episodes begun.
    pub near_misses: u64,
    below: bool,
    measured: bool,
}

impl GapTrack {
    /// Accounts the gap `gap_m` \[m\] to `with` at `time_s` \[s\], against the near-miss
    /// threshold `near_miss_m` \[m\]. Reuses the name's allocation.
    pub fn record(&mut self, gap_m: f64, with: &str, time_s: f64, near_miss_m: f64) {
        self.current_m = Some(gap_m);
        match &mut self.min {
            Some(m) if gap_m < m.gap_m => {
                m.gap_m = gap_m;
                m.with.clear();
                m.with.push_str(with);
                m.time_s = time_s;
            }
            Some(_) => {}
            None => self.min = Some(ClosestApproach { gap_m, with: with.to_owned(), time_s }),
        }
        let below = gap_m < near_miss_m;
        // Below at the first measurement is where the drone was put, not an approach.
        if below && !self.below && self.measured {
            self.near_misses += 1;
        }
        self.below = below;
        self.measured = true;
    }

    /// A step with nothing to measure (no other drone): ends an episode.
    pub fn record_none(&mut self) {
        self.current_m = None;
        self.below = false;
    }

    /// Whether the gap is below the threshold (within an episode).
    pub fn in_near_miss(&self) -> bool {
        self.below
    }
}

/// How close a drone came to the others and to the scene over the run (see the module docs).
/// Every drone with [`crate::FlightStats`] has one; [`crate::monitor_proximity`] fills it.
#[derive(Component, Clone, Debug, Default, PartialEq)]
pub struct ProximityStats {
    /// Separation from the nearest other drone.
    pub separation: GapTrack,
    /// Clearance from the nearest wall, static box or moving box.
    pub clearance: GapTrack,
    /// Collisions by kind.
    pub collisions: CollisionCounts,
    /// Collision records already counted.
    pub collisions_counted: usize,
}

impl ProximityStats {
    /// Near-miss episodes of both gaps.
    pub fn near_misses(&self) -> u64 {
        self.separation.near_misses + self.clearance.near_misses
    }
}

#[cfg(test)]
mod test;
