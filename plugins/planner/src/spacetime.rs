//! Space-time checks: when would a timed trajectory's sphere first touch a moving box?
//!
//! ## Problem
//! A [`Trajectory`] started at simulation time `s` puts the drone at `p(t - s)`; a moving box
//! `j` is predicted to occupy `B_j(t)` (its script, or a constant-velocity forecast with a
//! growing error bound: [`BoxPrediction`]). For a sphere of radius `r` (the vehicle's radius
//! plus the planner's margin) and a window `[t_a, t_b]`, find the first time
//!
//! ```text
//! t* = min { t in [t_a, t_b] : dist(p(t - s), B_j(t)) < r for some j }.
//! ```
//!
//! With a time margin `m` the box is taken as `B_j([t - m, t + m])` instead (every place it is
//! within `m` of `t`): the drone may be up to `m` late or early on its trajectory.
//!
//! ## Method: conservative bisection, never sampled-and-hope
//! Over an interval `I = [t0, t1]` the drone is inside the Bernstein hull `H_p(I)` of its
//! positions ([`Trajectory::position_hull`]) and box `j` inside its swept hull `H_j(I)`
//! ([`BoxPrediction::swept`], exact for a script). If `dist(H_p(I), H_j(I)) >= r` for every
//! `j`, no time of `I` conflicts. Otherwise `I` is halved and the halves are checked in time
//! order; an interval shorter than `resolution_s` that still fails is reported as a conflict
//! at its start. So
//!
//! - a reported `None` is a proof: no time of the window conflicts (up to rounding);
//! - a reported time is never later than the true first conflict `t*`, and at most about
//!   `resolution_s` earlier than the first time the sphere comes within
//!   `r + (v_drone + v_box) resolution_s` of a box (both hulls shrink to their points).
//!
//! The window is first cut into pieces of at most [`SEED_INTERVAL_S`], so the bisection
//! starts from intervals on which the hulls are already tight.

use crate::Trajectory;
use nalgebra::Vector3;
use safeflight_free_space::{Aabb, MovingBox};

/// Longest interval the bisection starts from \[s\].
pub const SEED_INTERVAL_S: f64 = 0.25;
/// Longest bisection depth below a seed interval (a cap; `resolution_s` ends it first).
const MAX_DEPTH: u32 = 24;

/// What the planner knows of one moving box's future.
#[derive(Clone, Debug, PartialEq)]
pub enum BoxPrediction {
    /// Its script, known exactly: the swept hulls are exact.
    Script(MovingBox),
    /// Its velocity `velocity` observed at time `observed_at_s` at centre `center` held
    /// constant, the box grown by `0.5 accel_bound_mps2 tau^2` at a look-ahead `tau` (the same
    /// forecast as the safety filter's, made at `observed_at_s`).
    ConstantVelocity {
        /// The box's name.
        name: String,
        /// Half extents \[m\].
        half_extents: Vector3<f64>,
        /// When it was observed \[s\].
        observed_at_s: f64,
        /// Observed centre \[m\].
        center: Vector3<f64>,
        /// Observed velocity \[m/s\].
        velocity: Vector3<f64>,
        /// The acceleration bound of the error \[m/s^2\].
        accel_bound_mps2: f64,
    },
}

impl BoxPrediction {
    /// The box's name.
    pub fn name(&self) -> &str {
        match self {
            Self::Script(m) => &m.name,
            Self::ConstantVelocity { name, .. } => name,
        }
    }

    /// A box holding the predicted box at every time of `[t0_s, t1_s]` \[s\], simulation time.
    /// A constant-velocity forecast is only defined from its observation on: earlier times
    /// are taken as the observation time.
    pub fn swept(&self, t0_s: f64, t1_s: f64) -> Aabb {
        match self {
            Self::Script(m) => m.swept(t0_s, t1_s),
            Self::ConstantVelocity {
                half_extents,
                observed_at_s,
                center,
                velocity,
                accel_bound_mps2,
                ..
            } => {
                let (a, b) = ((t0_s - observed_at_s).max(0.0), (t1_s - observed_at_s).max(0.0));
                let error = 0.5 * accel_bound_mps2 * b * b;
                let hull = Aabb::point(&(center + velocity * a)).including(&(center + velocity * b));
                hull.grown(&half_extents.add_scalar(error))
            }
        }
    }
}

/// The first time a trajectory's sphere may touch a moving box.
#[derive(Clone, Debug, PartialEq)]
pub struct Conflict {
    /// Index of the box in the predictions passed.
    pub obstacle: usize,
    /// Simulation time of the conflict \[s\] (never later than the true first contact).
    pub time_s: f64,
    /// The drone's reference position then \[m\].
    pub position: Vector3<f64>,
}

/// Where and how finely to look.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpaceTimeQuery {
    /// Simulation time at which the trajectory starts \[s\].
    pub start_s: f64,
    /// The window to check, simulation time \[s\] (`from_s <= to_s`, both finite).
    pub from_s: f64,
    /// End of the window \[s\].
    pub to_s: f64,
    /// The sphere's radius \[m\] (vehicle radius plus planner margin).
    pub radius_m: f64,
    /// Shortest interval the bisection splits \[s\], > 0.
    pub resolution_s: f64,
    /// Slack in time \[s\], >= 0: the drone is taken as possibly this much early or late on its
    /// trajectory, i.e. at `p(t - s)` it must keep off every place the box is within
    /// `[t - time_margin_s, t + time_margin_s]` (a drone the filter slows down lags its
    /// reference).
    pub time_margin_s: f64,
}

/// Gap between two boxes (0 when they overlap) \[m\].
fn box_gap(a: &Aabb, b: &Aabb) -> f64 {
    let d = Vector3::from_fn(|i, _| (a.min[i] - b.max[i]).max(b.min[i] - a.max[i]).max(0.0));
    d.norm()
}

/// The first conflict of `trajectory` with `boxes` in the query's window (module docs), or
/// `None` when there is provably none.
pub fn first_conflict(
    trajectory: &Trajectory,
    boxes: &[BoxPrediction],
    q: &SpaceTimeQuery,
) -> Option<Conflict> {
    if boxes.is_empty() || q.to_s.partial_cmp(&q.from_s) != Some(std::cmp::Ordering::Greater) {
        return None;
    }
    let seeds = ((q.to_s - q.from_s) / SEED_INTERVAL_S).ceil().max(1.0) as usize;
    let h = (q.to_s - q.from_s) / seeds as f64;
    (0..seeds).find_map(|k| {
        let t0 = q.from_s + h * k as f64;
        let t1 = if k + 1 == seeds { q.to_s } else { t0 + h };
        bisect(trajectory, boxes, q, t0, t1, 0)
    })
}

/// The first conflict within `[t0, t1]`, depth-first in time order.
fn bisect(
    trajectory: &Trajectory,
    boxes: &[BoxPrediction],
    q: &SpaceTimeQuery,
    t0: f64,
    t1: f64,
    depth: u32,
) -> Option<Conflict> {
    let drone = trajectory.position_hull(t0 - q.start_s, t1 - q.start_s);
    let (a, b) = (t0 - q.time_margin_s, t1 + q.time_margin_s);
    let hit = boxes.iter().position(|x| box_gap(&drone, &x.swept(a, b)) < q.radius_m)?;
    if t1 - t0 <= q.resolution_s || depth >= MAX_DEPTH {
        let position = trajectory.sample(t0 - q.start_s).pos;
        return Some(Conflict { obstacle: hit, time_s: t0, position });
    }
    let mid = 0.5 * (t0 + t1);
    bisect(trajectory, boxes, q, t0, mid, depth + 1)
        .or_else(|| bisect(trajectory, boxes, q, mid, t1, depth + 1))
}

/// A trajectory that stops short of a conflict and holds there.
#[derive(Clone, Debug, PartialEq)]
pub struct WaitPlan {
    /// The path to the stop point \[m\] (a prefix of the path given, cut at the stop point).
    pub path: Vec<Vector3<f64>>,
    /// The trajectory to the stop point; it holds there after its end.
    pub trajectory: Trajectory,
    /// Where it holds \[m\].
    pub stop: Vector3<f64>,
    /// The rest of the path after the stop point \[m\] (the stop point first).
    pub rest: Vec<Vector3<f64>>,
}

/// Where a wait may stop and for how long it must stay clear.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WaitQuery {
    /// The checks: the trajectory's start, the radius and the resolution (`from_s` is the
    /// time the checks start; `to_s` is ignored: see `hold_s`).
    pub check: SpaceTimeQuery,
    /// The stop point must stay clear this long after the trajectory's end \[s\].
    pub hold_s: f64,
    /// Spacing of the stop points tried along the path \[m\], > 0.
    pub step_m: f64,
    /// Arc length along the path (from `start.pos`) from which the stop points are tried,
    /// backwards \[m\] (the conflict's place: see [`arc_length_at`]).
    pub before_m: f64,
}

/// The polyline from `from` through `path` (repeated points dropped).
fn polyline(from: Vector3<f64>, path: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
    let mut w = vec![from];
    for p in path {
        if (p - w[w.len() - 1]).norm() > 1e-9 {
            w.push(*p);
        }
    }
    w
}

/// Arc length \[m\] along the polyline from `from` through `path` of its point nearest `p`.
pub fn arc_length_at(from: Vector3<f64>, path: &[Vector3<f64>], p: &Vector3<f64>) -> f64 {
    let w = polyline(from, path);
    let (mut best, mut at, mut s) = (f64::INFINITY, 0.0, 0.0);
    for e in w.windows(2) {
        let d = e[1] - e[0];
        let l = d.norm();
        let x = ((p - e[0]).dot(&d) / (l * l)).clamp(0.0, 1.0);
        let gap = (e[0] + d * x - p).norm();
        if gap < best {
            (best, at) = (gap, s + x * l);
        }
        s += l;
    }
    at
}

/// The polyline from `from` through `path` from arc length `s` \[m\] on.
fn suffix(from: Vector3<f64>, path: &[Vector3<f64>], s: f64) -> Vec<Vector3<f64>> {
    let w = polyline(from, path);
    let mut left = s.max(0.0);
    for (i, e) in w.windows(2).enumerate() {
        let l = (e[1] - e[0]).norm();
        if left < l {
            let mut out = vec![e[0] + (e[1] - e[0]) * (left / l)];
            out.extend_from_slice(&w[i + 1..]);
            return out;
        }
        left -= l;
    }
    vec![w[w.len() - 1]]
}

/// The polyline from `from` through `path` cut at arc length `s` \[m\].
fn prefix(from: Vector3<f64>, path: &[Vector3<f64>], s: f64) -> Vec<Vector3<f64>> {
    let w = polyline(from, path);
    let mut out = vec![w[0]];
    let mut left = s.max(0.0);
    for e in w.windows(2) {
        let l = (e[1] - e[0]).norm();
        if left <= l {
            if left > 1e-9 {
                out.push(e[0] + (e[1] - e[0]) * (left / l));
            }
            return out;
        }
        out.push(e[1]);
        left -= l;
    }
    out
}

/// The furthest stop point along `path` at or before `q.before_m`, tried every `q.step_m`
/// back to the start, whose trajectory from `start` (stopping there and holding) is provably
/// clear of `boxes` from `q.check.from_s` until `q.hold_s` after its end ([`first_conflict`]),
/// and is valid in `world`; `None` when no such point exists.
pub fn plan_wait(
    world: &crate::PlanningWorld,
    path: &[Vector3<f64>],
    start: &crate::StartState,
    limits: &crate::TrajectorySettings,
    boxes: &[BoxPrediction],
    q: &WaitQuery,
) -> Option<WaitPlan> {
    if !(q.step_m > 0.0 && q.before_m.is_finite()) {
        return None;
    }
    let count = (q.before_m.max(0.0) / q.step_m).floor() as usize;
    (0..=count + 1).find_map(|k| {
        let s = (q.before_m - q.step_m * k as f64).max(0.0);
        let cut = prefix(start.pos, path, s);
        let trajectory = Trajectory::new(world, &cut, start, limits).ok()?;
        let check = SpaceTimeQuery { to_s: q.check.start_s + trajectory.duration() + q.hold_s, ..q.check };
        if first_conflict(&trajectory, boxes, &check).is_some() {
            return None;
        }
        let stop = trajectory.sample(f64::INFINITY).pos;
        let mut rest = suffix(start.pos, path, s);
        rest[0] = stop;
        Some(WaitPlan { path: cut, trajectory, stop, rest })
    })
}

/// A way around a conflict: a plan from `start` to `goal` in `world` with the box's swept hull
/// over `window` (simulation time \[s\]) added as a static obstacle, whose trajectory is
/// provably clear of every box over `q`'s window; `None` when the start or the goal is inside
/// that hull, no path is found in the budget, or its trajectory still meets a box.
#[allow(clippy::too_many_arguments)]
pub fn plan_detour<R: rand::Rng + ?Sized>(
    world: &crate::PlanningWorld,
    start: &crate::StartState,
    goal: Vector3<f64>,
    settings: &crate::PlannerSettings,
    limits: &crate::TrajectorySettings,
    boxes: &[BoxPrediction],
    conflict: &Conflict,
    window: (f64, f64),
    q: &SpaceTimeQuery,
    rng: &mut R,
) -> Option<(crate::Plan, Trajectory)> {
    let b = boxes.get(conflict.obstacle)?;
    let hull = b.swept(window.0, window.1);
    let (center, half) = ((hull.min + hull.max) * 0.5, (hull.max - hull.min) * 0.5);
    if !(center.iter().chain(half.iter()).all(|v| v.is_finite()) && half.min() > 0.0) {
        return None;
    }
    let mut obstacles = world.obstacles().to_vec();
    obstacles.push(crate::BoxObstacle::new(format!("{} (swept)", b.name()), center.into(), half.into()));
    let grown =
        crate::PlanningWorld::new(world.room(), obstacles, world.robot_radius(), world.safety_margin())
            .ok()?;
    if grown.is_point_valid(start.pos).is_err() || grown.is_point_valid(goal).is_err() {
        return None;
    }
    let found = crate::plan(&grown, start.pos, goal, settings, rng).ok()?;
    let trajectory = Trajectory::new(&grown, &found.path, start, limits).ok()?;
    first_conflict(&trajectory, boxes, q).is_none().then_some((found, trajectory))
}

/// The earliest start time, from `q.from_s` on in steps of `step_s` up to `latest_s` \[s\], at
/// which `trajectory` started then is provably clear of `boxes` over the look-ahead
/// `q.to_s - q.from_s` after its start (`q.start_s` is ignored); `None` if there is none.
/// A wait's release: the continuation from its stop point, started at each time.
pub fn earliest_clear_start(
    trajectory: &Trajectory,
    boxes: &[BoxPrediction],
    q: &SpaceTimeQuery,
    latest_s: f64,
    step_s: f64,
) -> Option<f64> {
    let ahead = q.to_s - q.from_s;
    if !(step_s > 0.0 && ahead >= 0.0 && latest_s.is_finite()) {
        return None;
    }
    let count = ((latest_s - q.from_s) / step_s).floor().max(0.0) as usize;
    (0..=count).map(|k| q.from_s + step_s * k as f64).find(|&t| {
        let at = SpaceTimeQuery { start_s: t, from_s: t, to_s: t + ahead, ..*q };
        first_conflict(trajectory, boxes, &at).is_none()
    })
}
