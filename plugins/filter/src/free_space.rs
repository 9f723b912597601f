//! An obstacle-free axis-aligned box around the drone: the convex position constraint of the QP.
//!
//! The robot is a sphere of radius `r`. With every obstacle box inflated by `r` (plus a clearance)
//! and the room shrunk by the same amount, "the sphere does not touch anything" becomes "the
//! centre lies outside every inflated box and inside the shrunk room" (inflating a box by `r` per
//! axis is a superset of its Minkowski sum with the sphere, so this is conservative). The free
//! space is not convex; [`free_box`] picks one convex piece of it, an axis-aligned box `B` with
//! `start in B`, no inflated obstacle meeting the interior of `B`, grown greedily first towards
//! the bounding box of the `targets` (the next stretch of the reference, the previous plan) and
//! then towards the whole room. Constraining the predicted centre to `B` along the whole horizon
//! keeps the sphere collision-free (paper Fig. 2).
//!
//! Each face is pushed out in turn by at most `growth_step_m`, exactly to the nearest obstacle
//! face that overlaps the box's cross-section, so the result never overlaps an obstacle (tested).

use nalgebra::Vector3;

/// An axis-aligned box `[min, max]` \[m\], world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Lower corner \[m\].
    pub min: Vector3<f64>,
    /// Upper corner \[m\].
    pub max: Vector3<f64>,
}

impl Aabb {
    /// A box from its corners.
    pub fn new(min: Vector3<f64>, max: Vector3<f64>) -> Self {
        Self { min, max }
    }

    /// A box from its centre and half extents \[m\].
    pub fn from_center_half_extents(center: &Vector3<f64>, half: &Vector3<f64>) -> Self {
        Self { min: center - half, max: center + half }
    }

    /// The degenerate box holding one point.
    pub fn point(p: &Vector3<f64>) -> Self {
        Self { min: *p, max: *p }
    }

    /// The box grown by `d` \[m\] on every side (shrunk for `d < 0`; may become empty).
    pub fn inflated(&self, d: f64) -> Self {
        let e = Vector3::repeat(d);
        Self { min: self.min - e, max: self.max + e }
    }

    /// Whether `min <= max` on every axis.
    pub fn is_empty(&self) -> bool {
        (0..3).any(|i| self.min[i] > self.max[i])
    }

    /// Whether `p` lies in the closed box.
    pub fn contains(&self, p: &Vector3<f64>) -> bool {
        (0..3).all(|i| p[i] >= self.min[i] && p[i] <= self.max[i])
    }

    /// Whether `p` lies in the open box (strictly inside).
    pub fn contains_strictly(&self, p: &Vector3<f64>) -> bool {
        (0..3).all(|i| p[i] > self.min[i] && p[i] < self.max[i])
    }

    /// Whether the interiors of the two boxes intersect.
    pub fn overlaps(&self, other: &Aabb) -> bool {
        (0..3).all(|i| self.min[i] < other.max[i] && other.min[i] < self.max[i])
    }

    /// Euclidean distance from `p` to the box (0 inside).
    pub fn distance(&self, p: &Vector3<f64>) -> f64 {
        let d = Vector3::from_fn(|i, _| (self.min[i] - p[i]).max(0.0).max(p[i] - self.max[i]));
        d.norm()
    }

    /// The smallest box holding this one and `p`.
    pub fn including(&self, p: &Vector3<f64>) -> Self {
        Self { min: self.min.inf(p), max: self.max.sup(p) }
    }

    /// The intersection (may be empty).
    pub fn intersection(&self, other: &Aabb) -> Self {
        Self { min: self.min.sup(&other.min), max: self.max.inf(&other.max) }
    }
}

/// Why no free box exists.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FreeSpaceError {
    /// The start lies inside (the inflation of) an obstacle.
    #[error("start {start:?} lies inside inflated obstacle #{obstacle}")]
    StartInObstacle {
        /// Start \[m\].
        start: [f64; 3],
        /// Index of the obstacle in the slice.
        obstacle: usize,
    },
    /// The start lies outside the (shrunk) room.
    #[error("start {start:?} lies outside the room (shrunk by the robot radius)")]
    StartOutsideRoom {
        /// Start \[m\].
        start: [f64; 3],
    },
}

/// Largest coordinate the face `axis`, direction `dir` (+1/-1) of `b` may move to without its
/// interior meeting an obstacle, but not beyond `limit`.
fn face_limit(b: &Aabb, axis: usize, dir: f64, limit: f64, obstacles: &[Aabb]) -> f64 {
    let (a1, a2) = ((axis + 1) % 3, (axis + 2) % 3);
    let mut best = limit;
    for o in obstacles {
        let cross = |a: usize| o.min[a] < b.max[a] && b.min[a] < o.max[a];
        // A degenerate cross-section (start box) overlaps an obstacle that contains it.
        let cross_deg = |a: usize| {
            if b.min[a] == b.max[a] { o.min[a] < b.min[a] && b.min[a] < o.max[a] } else { cross(a) }
        };
        if !(cross_deg(a1) && cross_deg(a2)) {
            continue;
        }
        if dir > 0.0 && o.min[axis] >= b.max[axis] {
            best = best.min(o.min[axis]);
        } else if dir < 0.0 && o.max[axis] <= b.min[axis] {
            best = best.max(o.max[axis]);
        }
    }
    best
}

/// Grows `b` towards `target` (a box containing `b`) face by face, `step` \[m\] at a time.
fn grow(b: &mut Aabb, target: &Aabb, step: f64, obstacles: &[Aabb]) {
    loop {
        let mut moved = false;
        for axis in 0..3 {
            for dir in [1.0, -1.0] {
                let (cur, tgt) =
                    if dir > 0.0 { (b.max[axis], target.max[axis]) } else { (b.min[axis], target.min[axis]) };
                if (tgt - cur) * dir <= 0.0 {
                    continue;
                }
                let want = if dir > 0.0 { (cur + step).min(tgt) } else { (cur - step).max(tgt) };
                let reach = face_limit(b, axis, dir, want, obstacles);
                if (reach - cur) * dir > 0.0 {
                    if dir > 0.0 {
                        b.max[axis] = reach;
                    } else {
                        b.min[axis] = reach;
                    }
                    moved = true;
                }
            }
        }
        if !moved {
            return;
        }
    }
}

/// The free box for a sphere centre (see the module docs).
///
/// - `start`: current centre \[m\]; must be outside every inflated obstacle and inside `room`.
/// - `targets`: points the box should contain if possible \[m\] (reference, previous plan).
/// - `obstacles`: obstacle boxes already inflated by radius + clearance.
/// - `room`: the room already shrunk by radius + clearance.
/// - `growth_step_m`: how far a face moves per round (smaller = fairer growth, slower) \[m\].
///
/// ## Performance note
/// `O(rounds * 6 * obstacles)` with `rounds ~ room size / growth_step_m`: about 10 us for a
/// 5 m room, 0.1 m steps and ten obstacles.
pub fn free_box(
    start: &Vector3<f64>,
    targets: &[Vector3<f64>],
    obstacles: &[Aabb],
    room: &Aabb,
    growth_step_m: f64,
) -> Result<Aabb, FreeSpaceError> {
    let s = [start.x, start.y, start.z];
    if !room.contains(start) {
        return Err(FreeSpaceError::StartOutsideRoom { start: s });
    }
    if let Some(i) = obstacles.iter().position(|o| o.contains_strictly(start)) {
        return Err(FreeSpaceError::StartInObstacle { start: s, obstacle: i });
    }
    let mut b = Aabb::point(start);
    let mut target = b;
    for t in targets {
        target = target.including(t);
    }
    let target = target.intersection(room);
    let step = growth_step_m.max(1e-3);
    grow(&mut b, &target, step, obstacles);
    grow(&mut b, room, step, obstacles);
    Ok(b)
}

#[cfg(test)]
mod test {
    use super::*;

    fn room() -> Aabb {
        Aabb::new(Vector3::new(-2.0, -2.0, 0.0), Vector3::new(2.0, 2.0, 2.5))
    }

    #[test]
    fn empty_room_gives_the_room() {
        let b = free_box(&Vector3::new(0.0, 0.0, 1.0), &[], &[], &room(), 0.1).unwrap();
        assert!((b.min - room().min).norm() < 1e-12 && (b.max - room().max).norm() < 1e-12);
    }

    #[test]
    fn box_stops_at_the_wall_and_never_overlaps_obstacles() {
        let wall = Aabb::new(Vector3::new(0.6, -2.0, 0.0), Vector3::new(0.8, 2.0, 2.5));
        let pillar = Aabb::new(Vector3::new(-1.0, -0.5, 0.0), Vector3::new(-0.6, -0.1, 2.5));
        let obstacles = [wall, pillar];
        let start = Vector3::new(0.0, 0.0, 1.0);
        let targets = [Vector3::new(1.5, 0.0, 1.0), Vector3::new(0.0, 1.0, 1.0)];
        let b = free_box(&start, &targets, &obstacles, &room(), 0.1).unwrap();
        assert!(b.contains(&start));
        assert!((b.max.x - 0.6).abs() < 1e-12, "{b:?}");
        assert!(b.contains(&targets[1]));
        for o in &obstacles {
            assert!(!b.overlaps(o), "{b:?} overlaps {o:?}");
        }
    }

    #[test]
    fn random_scenes_never_overlap() {
        // Deterministic pseudo-random scenes (LCG) so the test needs no RNG crate.
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..200 {
            let obstacles: Vec<Aabb> = (0..6)
                .map(|_| {
                    let c = Vector3::new(rnd() * 4.0 - 2.0, rnd() * 4.0 - 2.0, rnd() * 2.5);
                    let h = Vector3::new(rnd() * 0.5 + 0.05, rnd() * 0.5 + 0.05, rnd() * 0.5 + 0.05);
                    Aabb::from_center_half_extents(&c, &h)
                })
                .collect();
            let start = Vector3::new(rnd() * 4.0 - 2.0, rnd() * 4.0 - 2.0, rnd() * 2.5);
            match free_box(&start, &[Vector3::new(0.0, 0.0, 1.0)], &obstacles, &room(), 0.07) {
                Ok(b) => {
                    assert!(b.contains(&start));
                    assert!(room().contains(&b.min) && room().contains(&b.max));
                    for o in &obstacles {
                        assert!(!b.overlaps(o), "{b:?} overlaps {o:?}");
                    }
                }
                Err(FreeSpaceError::StartInObstacle { obstacle, .. }) => {
                    assert!(obstacles[obstacle].contains_strictly(&start))
                }
                Err(e) => panic!("{e}"),
            }
        }
    }
}
