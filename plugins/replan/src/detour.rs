//! Deadlock resolution by priority: the lower-priority drone of a blocked pair yields with a
//! detour goal. Pure: plain structs in, decisions out; [`crate::resolve_deadlocks`] is the
//! thin system around it.
//!
//! # The problem
//! Each drone `i` (priority = its index, lower first, the order its safety filter runs in) has
//! a position `p_i`, a velocity `v_i`, a collision radius `r_i` \[m\], a goal `g_i` and the
//! route it is flying (its planned path, or the segment to its reference). Two drones are
//! **blocked** when, at one step, the spheres' gap `|p_i - p_j| - r_i - r_j < near_gap_m`, the
//! drone `y` that would yield flies slower than `slow_mps` and is farther than `far_m` from
//! its goal, and the other drone `b` is **in its way**: ahead of it towards its goal,
//! `(p_b - p_y) . (g_y - p_y) > 0`, within `r_y + r_b + clear_m` of the segment `p_y g_y`.
//!
//! Who yields:
//! - `b` **parked** (its mission over, or holding in its goal region): `y` yields to it, whatever
//!   the priorities (a parked drone does not move again). A drone that flies a waypoint route
//!   yields only to a parked drone: among flying drones it keeps its line, as its route says.
//! - both flying: `b` also slower than `slow_mps`, one in the way of the other, and `y` the
//!   one of lower priority (`y > b`). The higher-priority drone never yields to a flying drone
//!   of lower priority, so among flying drones the relation "yields to" only points towards
//!   lower indices: it has no cycle, and two drones can never detour for each other forever.
//!   A chain (`c` yields to `b`, who yields to `a`) unwinds from `a`.
//!
//! A drone yields once it has been blocked for `blocked_for_s` without a break.
//!
//! # The detour
//! With `u` the horizontal unit vector from `p_y` to `p_b` and `n = z x u` beside it, the
//! candidates are `p_y + a u + s L n` (lateral `L` in [`LATERAL_M`], along `a` in [`ALONG_M`],
//! both sides `s = +-1`) and `p_y + a u + s H z` (up or down `H` in [`VERTICAL_M`]). A candidate
//! `D` is admissible when
//! 1. `D` and the straight flight `p_y D` are valid in `y`'s planning world (radius plus
//!    margin from every surface),
//! 2. `D` keeps `r_y + r_k + clear_m` from every other drone `k`,
//! 3. `D` keeps `r_y + r_b + clear_m` from `b`'s route, and, for a parked `b`, the segment
//!    `D g_y` keeps that much from `p_b` (the detour leads around it).
//!
//! The detour is the admissible candidate of least `|D - p_y| + |g_y - D|`, the first in the
//! fixed candidate order on a tie: the choice is a pure function of the step's states, so the
//! run is bit-identical for any thread count. No admissible candidate: no yield this step.
//!
//! # The return
//! `y` returns to its own goal when the detour is **reached** (within `reach_m`) and a parked
//! blocker is then behind it, when a flying blocker **has passed** (no longer in `y`'s way, or
//! parked) after at least `min_hold_s`, or after `timeout_s` (a blocker that does not move on).
//!
//! What it does not guarantee: the planner still knows only the walls, so a yielding drone's
//! new route can be blocked again (by a third drone, or the same one), and it yields again.
//! Safety is never at stake: every input still goes through the drones' safety filters.

use nalgebra::Vector3;
use safeflight_planner::PlanningWorld;

/// Lateral offsets of the detour candidates \[m\].
pub const LATERAL_M: [f64; 5] = [0.3, 0.45, 0.6, 0.8, 1.0];
/// Offsets along the line to the blocker \[m\] (negative: back, away from it).
pub const ALONG_M: [f64; 7] = [0.0, -0.25, 0.25, -0.5, 0.5, -0.75, -1.0];
/// Vertical offsets of the detour candidates \[m\].
pub const VERTICAL_M: [f64; 2] = [0.3, 0.45];

/// Settings of the deadlock resolution (see the module docs).
#[derive(bevy_ecs::prelude::Resource, Clone, Copy, Debug, PartialEq)]
pub struct YieldSettings {
    /// Whether blocked drones yield at all (`mission.resolve_deadlocks`).
    pub enabled: bool,
    /// Sphere gap below which two drones may block each other \[m\].
    pub near_gap_m: f64,
    /// Speed below which a drone is slow \[m/s\].
    pub slow_mps: f64,
    /// A drone closer than this to its goal never yields \[m\].
    pub far_m: f64,
    /// Time blocked without a break before a drone yields \[s\] (`mission.yield_after_s`).
    pub blocked_for_s: f64,
    /// Extra gap of a detour from the other drones and the blocker's route \[m\].
    pub clear_m: f64,
    /// Distance at which a detour is reached \[m\].
    pub reach_m: f64,
    /// Shortest yield before a passed blocker releases it \[s\].
    pub min_hold_s: f64,
    /// Longest yield \[s\].
    pub timeout_s: f64,
}

impl Default for YieldSettings {
    fn default() -> Self {
        Self {
            enabled: true,
            near_gap_m: 0.25,
            slow_mps: 0.15,
            far_m: 0.3,
            blocked_for_s: 1.0,
            clear_m: 0.12,
            reach_m: 0.1,
            min_hold_s: 1.0,
            timeout_s: 8.0,
        }
    }
}

/// One drone at one step, as the resolution sees it.
#[derive(Clone, Copy, Debug)]
pub struct Agent<'a> {
    /// Position \[m\], world frame.
    pub position: Vector3<f64>,
    /// Velocity \[m/s\], world frame.
    pub velocity: Vector3<f64>,
    /// Collision radius \[m\].
    pub radius_m: f64,
    /// Its own goal \[m\] (a drone without a planned goal: where its reference is).
    pub goal: Vector3<f64>,
    /// The route it flies from here (its planned path; empty: the segment to `goal`).
    pub route: &'a [Vector3<f64>],
    /// Mission over, or holding in its goal region: it will not move on.
    pub parked: bool,
    /// It yields to parked drones only (it flies a waypoint route).
    pub parked_only: bool,
    /// It may yield (it plans its own way, flies, the resolution is on): with its planning world.
    pub world: Option<&'a PlanningWorld>,
}

/// A yield in progress.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Detour {
    /// The drone yielded to (its index in the agents).
    pub to: usize,
    /// The detour goal \[m\].
    pub point: Vector3<f64>,
    /// Where the yielding drone was blocked \[m\].
    pub from: Vector3<f64>,
    /// When the yield began \[s\].
    pub since_s: f64,
    /// Whether the blocker was parked.
    pub parked_blocker: bool,
}

/// A drone's yielding state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum YieldState {
    /// Flying to its own goal; blocked without a break since this time \[s\], if at all.
    #[default]
    Free,
    /// Blocked since this time \[s\].
    Blocked(f64),
    /// Flying to a detour.
    Yielding(Detour),
}

/// Why a yield ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Release {
    /// The detour around a parked drone was reached.
    Reached,
    /// The blocker has passed (or parked out of the way).
    Passed,
    /// The yield lasted `timeout_s`.
    Timeout,
}

impl Release {
    /// A short name (the log's and the journal's).
    pub fn name(self) -> &'static str {
        match self {
            Release::Reached => "detour reached",
            Release::Passed => "the blocker has passed",
            Release::Timeout => "timeout",
        }
    }
}

/// What changed for one drone at one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum YieldEvent {
    /// It yields to `detour.to`, flying to `detour.point`.
    Began(Detour),
    /// It returns to its own goal after `after_s` \[s\].
    Ended {
        /// The drone it had yielded to.
        to: usize,
        /// Length of the yield \[s\].
        after_s: f64,
        /// Why.
        why: Release,
    },
}

/// Distance from `p` to the segment `a b` \[m\].
fn to_segment(p: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let ab = b - a;
    let s =
        if ab.norm_squared() > 0.0 { ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0) } else { 0.0 };
    (p - (a + ab * s)).norm()
}

/// Distance from `p` to what remains of `agent`'s route \[m\]: from its position to the end of
/// the segment of its path nearest it, then the rest of the path (the segment to its goal
/// without a path; its position when parked).
fn to_route(p: &Vector3<f64>, agent: &Agent) -> f64 {
    if agent.parked {
        return (p - agent.position).norm();
    }
    let route = agent.route;
    if route.len() < 2 {
        return to_segment(p, &agent.position, &agent.goal);
    }
    let nearest = (0..route.len() - 1)
        .map(|k| (to_segment(&agent.position, &route[k], &route[k + 1]), k))
        .fold((f64::INFINITY, 0), |best, c| if c.0 < best.0 { c } else { best })
        .1;
    let mut d = to_segment(p, &agent.position, &route[nearest + 1]);
    for w in route[nearest + 1..].windows(2) {
        d = d.min(to_segment(p, &w[0], &w[1]));
    }
    d
}

/// Whether `b` is in `y`'s way (see the module docs).
fn in_way(y: &Agent, b: &Agent, settings: &YieldSettings) -> bool {
    let ahead = (b.position - y.position).dot(&(y.goal - y.position)) > 0.0;
    ahead && to_segment(&b.position, &y.position, &y.goal) < y.radius_m + b.radius_m + settings.clear_m
}

/// Whether `y` is blocked by `b` at this step and must yield to it (see the module docs).
pub fn must_yield(agents: &[Agent], y: usize, b: usize, settings: &YieldSettings) -> bool {
    let (ay, ab) = (&agents[y], &agents[b]);
    if y == b || ay.world.is_none() || ay.parked {
        return false;
    }
    let gap = (ay.position - ab.position).norm() - ay.radius_m - ab.radius_m;
    let slow = |a: &Agent| a.velocity.norm() < settings.slow_mps;
    if gap >= settings.near_gap_m || !slow(ay) || (ay.goal - ay.position).norm() <= settings.far_m {
        return false;
    }
    if ab.parked {
        return in_way(ay, ab, settings);
    }
    !ay.parked_only && y > b && slow(ab) && (in_way(ay, ab, settings) || in_way(ab, ay, settings))
}

/// The detour of `y` around `b` (see the module docs), if any candidate is admissible.
pub fn choose_detour(agents: &[Agent], y: usize, b: usize, settings: &YieldSettings) -> Option<Vector3<f64>> {
    let (ay, ab) = (&agents[y], &agents[b]);
    let world = ay.world?;
    let mut u = ab.position - ay.position;
    u.z = 0.0;
    let u = if u.norm() > 1e-6 { u / u.norm() } else { Vector3::x() };
    let n = Vector3::new(-u.y, u.x, 0.0);
    let z = Vector3::z();
    let offsets = LATERAL_M.iter().map(|&l| (n, l)).chain(VERTICAL_M.iter().map(|&h| (z, h)));
    let mut best: Option<(f64, Vector3<f64>)> = None;
    for (dir, len) in offsets {
        for a in ALONG_M {
            for s in [1.0, -1.0] {
                let corner = ay.position + u * a;
                let d = corner + dir * (s * len);
                let cost = (d - ay.position).norm() + (ay.goal - d).norm();
                if best.is_some_and(|(c, _)| c <= cost)
                    || !admissible(agents, y, b, world, &d, settings)
                    || !reachable(world, &ay.position, &corner, &d)
                {
                    continue;
                }
                best = Some((cost, d));
            }
        }
    }
    best.map(|(_, d)| d)
}

/// Conditions 1-3 of the module docs for the candidate `d`.
fn admissible(
    agents: &[Agent],
    y: usize,
    b: usize,
    world: &PlanningWorld,
    d: &Vector3<f64>,
    settings: &YieldSettings,
) -> bool {
    let (ay, ab) = (&agents[y], &agents[b]);
    let apart = ay.radius_m + ab.radius_m + settings.clear_m;
    let off_others = agents
        .iter()
        .enumerate()
        .all(|(k, a)| k == y || (d - a.position).norm() >= ay.radius_m + a.radius_m + settings.clear_m);
    off_others
        && to_route(d, ab) >= apart
        && (!ab.parked || to_segment(&ab.position, d, &ay.goal) >= apart)
        && world.is_point_valid(*d).is_ok()
}

/// Whether `d` \[m\] can be flown to from `p` straight, or back (or forward) along the line to
/// the blocker to `corner` and then sideways: both legs valid in the planning world.
fn reachable(world: &PlanningWorld, p: &Vector3<f64>, corner: &Vector3<f64>, d: &Vector3<f64>) -> bool {
    world.is_segment_valid(*p, *d)
        || (world.is_segment_valid(*p, *corner) && world.is_segment_valid(*corner, *d))
}

/// Whether the yield `detour` of `y` ends at `now_s` \[s\], and why.
pub fn release(
    agents: &[Agent],
    y: usize,
    detour: &Detour,
    now_s: f64,
    settings: &YieldSettings,
) -> Option<Release> {
    let (ay, ab) = (&agents[y], &agents[detour.to]);
    let held_s = now_s - detour.since_s;
    if detour.parked_blocker {
        if (ay.position - detour.point).norm() <= settings.reach_m {
            return Some(Release::Reached);
        }
    } else if held_s >= settings.min_hold_s
        && (ab.parked || to_route(&detour.from, ab) >= ay.radius_m + ab.radius_m + settings.clear_m)
    {
        return Some(Release::Passed);
    }
    (held_s >= settings.timeout_s).then_some(Release::Timeout)
}

/// Advances every drone's state by one step at `now_s` \[s\], in priority order; `agents[i]`
/// and `states[i]` are drone `i`'s (the agents' own goals, not their detours). Returns the
/// changes, in the same order.
pub fn step_yields(
    agents: &[Agent],
    states: &mut [YieldState],
    now_s: f64,
    settings: &YieldSettings,
) -> Vec<(usize, YieldEvent)> {
    let mut events = Vec::new();
    for y in 0..agents.len() {
        match states[y] {
            YieldState::Yielding(detour) => {
                if let Some(why) = release(agents, y, &detour, now_s, settings) {
                    states[y] = YieldState::Free;
                    events
                        .push((y, YieldEvent::Ended { to: detour.to, after_s: now_s - detour.since_s, why }));
                }
            }
            YieldState::Free | YieldState::Blocked(_) => {
                let blocker =
                    (0..agents.len()).find(|&b| settings.enabled && must_yield(agents, y, b, settings));
                let Some(b) = blocker else {
                    states[y] = YieldState::Free;
                    continue;
                };
                let since = match states[y] {
                    YieldState::Blocked(since) => since,
                    _ => now_s,
                };
                states[y] = YieldState::Blocked(since);
                if now_s - since + 1e-9 < settings.blocked_for_s {
                    continue;
                }
                if let Some(point) = choose_detour(agents, y, b, settings) {
                    let parked_blocker = agents[b].parked;
                    let from = agents[y].position;
                    let detour = Detour { to: b, point, from, since_s: now_s, parked_blocker };
                    states[y] = YieldState::Yielding(detour);
                    events.push((y, YieldEvent::Began(detour)));
                }
            }
        }
    }
    events
}

#[cfg(test)]
mod test;
