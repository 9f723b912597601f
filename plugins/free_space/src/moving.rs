//! Moving box obstacles: a box that translates along a scripted, periodic path.
//!
//! A [`MovingBox`] keeps its half extents and moves its centre along a [`Motion`]. Every motion
//! has a closed-form position and an exact swept hull: [`MovingBox::swept`] gives the smallest
//! axis-aligned box holding the box at every time of an interval (the whole path when the
//! interval is at least a period long, or unbounded). The filter constrains its plans with these
//! hulls (see `safeflight_filter`), the plant moves its kinematic bodies along
//! [`MovingBox::center_at`], and the log draws them there.
//!
//! The hulls are exact per axis: a piecewise-linear path reaches its extremes at the ends of
//! the interval or at a vertex inside it; a sinusoid `c + a sin(theta)` at the ends or at
//! `theta = pi/2 + k pi` inside it.

use crate::aabb::Aabb;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// An axis of the world frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Axis {
    /// x.
    X,
    /// y.
    Y,
    /// z (up).
    Z,
}

impl Axis {
    fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }
}

/// How a moving box's centre moves, from its `center` at `t = 0` (see each variant).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Motion {
    /// Constant velocity \[m/s\], reflected on each axis at the centre's limits `min`/`max` \[m\]
    /// (the `center` must lie within them): a box bouncing between two walls.
    Bounce {
        /// Velocity at `t = 0` \[m/s\].
        velocity_mps: [f64; 3],
        /// Lowest centre \[m\].
        min: [f64; 3],
        /// Highest centre \[m\].
        max: [f64; 3],
    },
    /// A closed loop at a constant speed: from `center` through the `waypoints` in order, back to
    /// `center`, and again.
    Loop {
        /// The corners of the loop after `center` \[m\] (at least one).
        waypoints: Vec<[f64; 3]>,
        /// Speed along the loop \[m/s\], > 0.
        speed_mps: f64,
    },
    /// A circle of `radius_m` around `center`, in the plane normal to `axis` (counter-clockwise
    /// seen from the axis's positive side), one turn per `period_s`, at angle `phase_rad` at
    /// `t = 0` (0: on the first of the plane's axes in x, y, z order).
    Circle {
        /// Radius \[m\], > 0.
        radius_m: f64,
        /// Time of one turn \[s\], > 0.
        period_s: f64,
        /// Normal of the circle's plane.
        axis: Axis,
        /// Angle at `t = 0` \[rad\].
        #[serde(default)]
        phase_rad: f64,
    },
    /// `center + amplitude sin(2 pi t / period_s + phase_rad)` per axis: a swinging bar, a door
    /// that slides open and shut.
    Sine {
        /// Amplitude per axis \[m\].
        amplitude_m: [f64; 3],
        /// Period \[s\], > 0.
        period_s: f64,
        /// Phase at `t = 0` \[rad\].
        #[serde(default)]
        phase_rad: f64,
    },
}

/// A box obstacle that moves (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MovingBox {
    /// Name used in reports (e.g. `door`).
    pub name: String,
    /// Centre at `t = 0` \[m\].
    pub center: [f64; 3],
    /// Half extents along x, y, z \[m\], all > 0.
    pub half_extents: [f64; 3],
    /// Its motion.
    pub motion: Motion,
}

/// What is wrong with a moving box's script.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MotionError {
    /// A number is not finite, an extent, speed, radius or period not positive.
    #[error("{field} must be {allowed}")]
    Invalid {
        /// The field, e.g. `motion.period_s`.
        field: &'static str,
        /// What is allowed.
        allowed: &'static str,
    },
}

fn finite3(a: &[f64; 3]) -> bool {
    a.iter().all(|v| v.is_finite())
}

fn positive(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

/// `[lo, hi]` of `sin` over the angles `[a, b]` (`a <= b`).
fn sin_range(a: f64, b: f64) -> (f64, f64) {
    if b - a >= TAU || !(b - a).is_finite() {
        return (-1.0, 1.0);
    }
    let (sa, sb) = (a.sin(), b.sin());
    let (mut lo, mut hi) = (sa.min(sb), sa.max(sb));
    // Extremes at theta = pi/2 + k pi inside (a, b): the first at or after a.
    let mut k = ((a - FRAC_PI_2) / PI).ceil();
    while FRAC_PI_2 + k * PI <= b {
        if (k as i64).rem_euclid(2) == 0 {
            hi = 1.0;
        } else {
            lo = -1.0;
        }
        k += 1.0;
    }
    (lo, hi)
}

/// Position on `[lo, hi]` of a point reflected at both ends, `u` the unreflected offset from
/// `lo` \[m\].
fn reflect(u: f64, width: f64) -> f64 {
    if width <= 0.0 {
        return 0.0;
    }
    let m = u.rem_euclid(2.0 * width);
    if m <= width { m } else { 2.0 * width - m }
}

impl MovingBox {
    /// Checks the numbers (finite, extents, speeds, radii and periods positive, a bounce's
    /// centre within its limits).
    pub fn validate(&self) -> Result<(), MotionError> {
        let bad = |field, allowed| Err(MotionError::Invalid { field, allowed });
        if !finite3(&self.center) {
            return bad("center", "finite");
        }
        if !self.half_extents.iter().all(|&h| positive(h)) {
            return bad("half_extents", "finite and > 0");
        }
        match &self.motion {
            Motion::Bounce { velocity_mps, min, max } => {
                if !finite3(velocity_mps) {
                    return bad("motion.velocity_mps", "finite");
                }
                if !finite3(min) || !finite3(max) || (0..3).any(|a| min[a] > max[a]) {
                    return bad("motion.min / motion.max", "finite, min <= max on each axis");
                }
                if (0..3).any(|a| self.center[a] < min[a] || self.center[a] > max[a]) {
                    return bad("center", "within motion.min and motion.max");
                }
            }
            Motion::Loop { waypoints, speed_mps } => {
                if waypoints.is_empty() || !waypoints.iter().all(finite3) {
                    return bad("motion.waypoints", "at least one, finite");
                }
                if !positive(*speed_mps) {
                    return bad("motion.speed_mps", "finite and > 0");
                }
            }
            Motion::Circle { radius_m, period_s, phase_rad, .. } => {
                if !positive(*radius_m) {
                    return bad("motion.radius_m", "finite and > 0");
                }
                if !positive(*period_s) {
                    return bad("motion.period_s", "finite and > 0");
                }
                if !phase_rad.is_finite() {
                    return bad("motion.phase_rad", "finite");
                }
            }
            Motion::Sine { amplitude_m, period_s, phase_rad } => {
                if !finite3(amplitude_m) {
                    return bad("motion.amplitude_m", "finite");
                }
                if !positive(*period_s) {
                    return bad("motion.period_s", "finite and > 0");
                }
                if !phase_rad.is_finite() {
                    return bad("motion.phase_rad", "finite");
                }
            }
        }
        Ok(())
    }

    /// The loop's corners, `center` first.
    fn loop_corners(&self, waypoints: &[[f64; 3]]) -> Vec<Vector3<f64>> {
        std::iter::once(self.center).chain(waypoints.iter().copied()).map(Vector3::from).collect()
    }

    /// The loop's length \[m\].
    fn loop_length(corners: &[Vector3<f64>]) -> f64 {
        (0..corners.len()).map(|i| (corners[(i + 1) % corners.len()] - corners[i]).norm()).sum()
    }

    /// The time in which the box sweeps its whole path \[s\]: the motion's period (a bounce's
    /// longest per-axis period; 0 for a bounce that never moves).
    pub fn sweep_period_s(&self) -> f64 {
        match &self.motion {
            Motion::Bounce { velocity_mps, min, max } => (0..3)
                .filter(|&a| velocity_mps[a] != 0.0 && max[a] > min[a])
                .map(|a| 2.0 * (max[a] - min[a]) / velocity_mps[a].abs())
                .fold(0.0, f64::max),
            Motion::Loop { waypoints, speed_mps } => {
                Self::loop_length(&self.loop_corners(waypoints)) / speed_mps
            }
            Motion::Circle { period_s, .. } | Motion::Sine { period_s, .. } => *period_s,
        }
    }

    /// The highest speed of the centre \[m/s\].
    pub fn max_speed_mps(&self) -> f64 {
        match &self.motion {
            Motion::Bounce { velocity_mps, .. } => Vector3::from(*velocity_mps).norm(),
            Motion::Loop { speed_mps, .. } => *speed_mps,
            Motion::Circle { radius_m, period_s, .. } => radius_m * TAU / period_s,
            Motion::Sine { amplitude_m, period_s, .. } => Vector3::from(*amplitude_m).norm() * TAU / period_s,
        }
    }

    /// The centre at time `t_s` \[m\].
    pub fn center_at(&self, t_s: f64) -> Vector3<f64> {
        let c = Vector3::from(self.center);
        match &self.motion {
            Motion::Bounce { velocity_mps, min, max } => Vector3::from_fn(|a, _| {
                let w = max[a] - min[a];
                min[a] + reflect(c[a] - min[a] + velocity_mps[a] * t_s, w)
            }),
            Motion::Loop { waypoints, speed_mps } => {
                let corners = self.loop_corners(waypoints);
                let length = Self::loop_length(&corners);
                if length <= 0.0 {
                    return c;
                }
                let mut s = (speed_mps * t_s).rem_euclid(length);
                for i in 0..corners.len() {
                    let (p, q) = (corners[i], corners[(i + 1) % corners.len()]);
                    let l = (q - p).norm();
                    if s <= l && l > 0.0 {
                        return p + (q - p) * (s / l);
                    }
                    s -= l;
                }
                c
            }
            Motion::Circle { radius_m, period_s, axis, phase_rad } => {
                let theta = TAU * t_s / period_s + phase_rad;
                let (u, v) = plane_axes(*axis);
                let mut p = c;
                p[u] += radius_m * theta.cos();
                p[v] += radius_m * theta.sin();
                p
            }
            Motion::Sine { amplitude_m, period_s, phase_rad } => {
                let s = (TAU * t_s / period_s + phase_rad).sin();
                c + Vector3::from(*amplitude_m) * s
            }
        }
    }

    /// The velocity of the centre at time `t_s` \[m/s\] (one-sided at a bounce or a corner).
    pub fn velocity_at(&self, t_s: f64) -> Vector3<f64> {
        let h = 1e-6;
        (self.center_at(t_s + h) - self.center_at(t_s)) / h
    }

    /// The box at time `t_s`.
    pub fn aabb_at(&self, t_s: f64) -> Aabb {
        Aabb::from_center_half_extents(&self.center_at(t_s), &Vector3::from(self.half_extents))
    }

    /// The smallest axis-aligned box holding the box at every time of `[t0_s, t1_s]`
    /// (`t1_s = inf`: from `t0_s` on, i.e. the whole path). Exact (see the module docs).
    pub fn swept(&self, t0_s: f64, t1_s: f64) -> Aabb {
        let (a, b) = (t0_s.min(t1_s), t0_s.max(t1_s));
        let hull = self.center_hull(a, b);
        hull.grown(&Vector3::from(self.half_extents))
    }

    /// The hull of the centre over `[a, b]`.
    fn center_hull(&self, a: f64, b: f64) -> Aabb {
        let (pa, pb) = (self.center_at(a), if b.is_finite() { self.center_at(b) } else { self.center_at(a) });
        let mut hull = Aabb::point(&pa).including(&pb);
        let c = Vector3::from(self.center);
        match &self.motion {
            Motion::Bounce { velocity_mps, min, max } => {
                for ax in 0..3 {
                    let (v, w) = (velocity_mps[ax], max[ax] - min[ax]);
                    if v == 0.0 || w <= 0.0 {
                        continue;
                    }
                    // Unreflected offsets at a and b; a turn at each multiple of w between them.
                    let (ua, ub) = (c[ax] - min[ax] + v * a, c[ax] - min[ax] + v * b);
                    let (lo, hi) = (ua.min(ub), ua.max(ub));
                    if !(hi - lo).is_finite() || hi - lo >= 2.0 * w {
                        hull.min[ax] = min[ax];
                        hull.max[ax] = max[ax];
                        continue;
                    }
                    let mut k = (lo / w).ceil();
                    while k * w <= hi {
                        if (k as i64).rem_euclid(2) == 0 {
                            hull.min[ax] = min[ax];
                        } else {
                            hull.max[ax] = max[ax];
                        }
                        k += 1.0;
                    }
                }
            }
            Motion::Loop { waypoints, speed_mps } => {
                let corners = self.loop_corners(waypoints);
                let length = Self::loop_length(&corners);
                let period = length / speed_mps;
                if length <= 0.0 {
                    return hull;
                }
                if !(b - a).is_finite() || b - a >= period {
                    return corners.iter().fold(hull, |h, p| h.including(p));
                }
                // Arrival time (within a period) of each corner.
                let mut arrival = 0.0;
                for i in 0..corners.len() {
                    let t = arrival;
                    // The first arrival at or after a.
                    let first = t + ((a - t) / period).ceil() * period;
                    if first <= b {
                        hull = hull.including(&corners[i]);
                    }
                    arrival += (corners[(i + 1) % corners.len()] - corners[i]).norm() / speed_mps;
                }
            }
            Motion::Circle { radius_m, period_s, axis, phase_rad } => {
                let w = TAU / period_s;
                let (ta, tb) =
                    (w * a + phase_rad, if b.is_finite() { w * b + phase_rad } else { f64::INFINITY });
                let (u, v) = plane_axes(*axis);
                // cos(theta) = sin(theta + pi/2).
                let (clo, chi) = sin_range(ta + FRAC_PI_2, tb + FRAC_PI_2);
                let (slo, shi) = sin_range(ta, tb);
                hull.min[u] = c[u] + radius_m * clo;
                hull.max[u] = c[u] + radius_m * chi;
                hull.min[v] = c[v] + radius_m * slo;
                hull.max[v] = c[v] + radius_m * shi;
            }
            Motion::Sine { amplitude_m, period_s, phase_rad } => {
                let w = TAU / period_s;
                let (ta, tb) =
                    (w * a + phase_rad, if b.is_finite() { w * b + phase_rad } else { f64::INFINITY });
                let (lo, hi) = sin_range(ta, tb);
                for ax in 0..3 {
                    let (e1, e2) = (c[ax] + amplitude_m[ax] * lo, c[ax] + amplitude_m[ax] * hi);
                    hull.min[ax] = e1.min(e2);
                    hull.max[ax] = e1.max(e2);
                }
            }
        }
        hull
    }
}

/// The two axes spanning the plane normal to `axis`, in x, y, z order.
fn plane_axes(axis: Axis) -> (usize, usize) {
    match axis.index() {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn boxed(motion: Motion) -> MovingBox {
        MovingBox { name: "m".into(), center: [0.5, 0.2, 1.0], half_extents: [0.1, 0.2, 0.3], motion }
    }

    fn motions() -> Vec<MovingBox> {
        vec![
            boxed(Motion::Bounce {
                velocity_mps: [0.3, -0.2, 0.0],
                min: [0.0, -0.5, 1.0],
                max: [1.0, 0.5, 1.0],
            }),
            boxed(Motion::Loop { waypoints: vec![[1.0, 0.2, 1.0], [1.0, 1.0, 1.5]], speed_mps: 0.4 }),
            boxed(Motion::Circle { radius_m: 0.3, period_s: 4.0, axis: Axis::Z, phase_rad: 0.7 }),
            boxed(Motion::Circle { radius_m: 0.3, period_s: 3.0, axis: Axis::X, phase_rad: -2.0 }),
            boxed(Motion::Sine { amplitude_m: [0.0, 0.4, -0.1], period_s: 5.0, phase_rad: 1.0 }),
        ]
    }

    /// The swept hull holds every sampled pose and is tight: each face is reached by a sample
    /// (to within the samples' spacing times the speed).
    #[test]
    fn swept_hull_is_exact() {
        for m in motions() {
            m.validate().unwrap();
            let v = m.max_speed_mps();
            for (a, b) in [(0.0, 0.04), (1.3, 1.9), (2.0, 7.5), (0.3, 30.0), (-1.0, 0.5)] {
                let hull = m.swept(a, b);
                let n = 4000;
                let mut seen = Aabb::point(&m.center_at(a));
                for k in 0..=n {
                    let t = a + (b - a) * k as f64 / n as f64;
                    let bx = m.aabb_at(t);
                    assert!(hull.inflated(1e-12).contains(&bx.min) && hull.inflated(1e-12).contains(&bx.max));
                    seen = seen.including(&bx.min).including(&bx.max);
                }
                let slack = v * (b - a) / n as f64 + 1e-9;
                for ax in 0..3 {
                    assert!(seen.min[ax] - hull.min[ax] <= slack, "{:?} [{a}, {b}] axis {ax}", m.motion);
                    assert!(hull.max[ax] - seen.max[ax] <= slack, "{:?} [{a}, {b}] axis {ax}", m.motion);
                }
            }
            let all = m.swept(0.0, f64::INFINITY);
            let period = m.swept(0.0, m.sweep_period_s());
            assert!((all.min - period.min).norm() < 1e-9 && (all.max - period.max).norm() < 1e-9);
        }
    }

    #[test]
    fn paths_are_continuous_and_within_the_speed() {
        for m in motions() {
            let v = m.max_speed_mps();
            let dt = 1e-3;
            for k in 0..20_000 {
                let t = k as f64 * dt;
                let step = (m.center_at(t + dt) - m.center_at(t)).norm();
                assert!(step <= v * dt * (1.0 + 1e-9) + 1e-12, "{:?} at {t}", m.motion);
            }
            if !matches!(m.motion, Motion::Bounce { .. }) {
                assert!((m.center_at(m.sweep_period_s()) - m.center_at(0.0)).norm() < 1e-9);
            }
        }
    }

    #[test]
    fn invalid_scripts_are_named() {
        let mut m = boxed(Motion::Sine { amplitude_m: [0.1, 0.0, 0.0], period_s: 0.0, phase_rad: 0.0 });
        assert_eq!(
            m.validate(),
            Err(MotionError::Invalid { field: "motion.period_s", allowed: "finite and > 0" })
        );
        m.motion = Motion::Bounce { velocity_mps: [0.1, 0.0, 0.0], min: [0.0; 3], max: [0.2; 3] };
        assert!(m.validate().is_err(), "centre outside the bounce's limits");
        m.motion = Motion::Loop { waypoints: vec![], speed_mps: 1.0 };
        assert!(m.validate().is_err());
    }
}
