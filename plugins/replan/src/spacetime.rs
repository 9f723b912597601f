//! The replanner's view of time: trajectories are checked against the moving boxes at the
//! times the drone would be there ([`safeflight_planner::first_conflict`]), a trajectory that a
//! box will cross triggers a replan before it happens, and a replan that still meets a box
//! becomes a wait ([`safeflight_planner::plan_wait`]): it stops short of the conflict, where no
//! box comes for the look-ahead, and holds until a replan finds the way clear.
//!
//! What the replanner assumes: the boxes' predictions are those of the safety filter (the
//! script, or the constant-velocity forecast with its `0.5 a tau^2` bound, observed this step).
//! What it guarantees: an adopted trajectory is *clear* (provably no conflict in
//! `[now, now + lookahead_s]`, sphere of the planning world's inflation) or a *wait* (clear
//! until `lookahead_s` after it has stopped), unless no such trajectory exists, which is
//! journaled; the filter still certifies every input.

use crate::{PlannedFlight, ReplanSettings};
use bevy_ecs::prelude::Query;
use nalgebra::Vector3;
use safeflight_core::{Journal, MovingObstacle, ObstaclePrediction, Severity};
use safeflight_planner::{
    BoxPrediction, Conflict, Plan, SpaceTimeQuery, StartState, Trajectory, WaitPlan, WaitQuery,
    arc_length_at, earliest_clear_start, first_conflict, plan_detour, plan_wait,
};

/// How the replanner looks ahead in time.
#[derive(Clone, Debug, PartialEq)]
pub struct SpaceTimeSettings {
    /// Check trajectories against the moving boxes at all (default on).
    pub enabled: bool,
    /// How far ahead a trajectory is checked \[s\] (default 6): a conflict later than this is
    /// ignored until it comes within it. A wait must stay clear this long after it stops.
    pub lookahead_s: f64,
    /// Resolution of the check \[s\] (default 0.01; see `first_conflict`).
    pub resolution_s: f64,
    /// How early or late the drone may be on its trajectory \[s\] (default 0; the filter
    /// slows a drone down, and it lags its reference; see `SpaceTimeQuery::time_margin_s`).
    pub time_margin_s: f64,
    /// Spacing of the stop points a wait tries along the path \[m\] (default 0.05).
    pub wait_step_m: f64,
    /// A conflict found between regular replans triggers one at most every this many steps
    /// (default 5).
    pub min_steps_between: u64,
    /// Longest wait looked at when choosing between a wait and a detour \[s\] (default 30).
    pub max_wait_s: f64,
    /// Step of the release times tried \[s\] (default 0.1).
    pub release_step_s: f64,
}

impl Default for SpaceTimeSettings {
    fn default() -> Self {
        Self {
            enabled: true,
            lookahead_s: 6.0,
            resolution_s: 0.01,
            time_margin_s: 0.0,
            wait_step_m: 0.05,
            min_steps_between: 5,
            max_wait_s: 30.0,
            release_step_s: 0.1,
        }
    }
}

/// A drone holding short of a moving box.
#[derive(Clone, Debug, PartialEq)]
pub struct Waiting {
    /// The box it waits for.
    pub obstacle: String,
    /// When the wait was adopted \[s\].
    pub since_s: f64,
    /// Where it holds \[m\].
    pub stop: Vector3<f64>,
    /// When the rest of the path from the stop point is expected to be clear \[s\] (a replan
    /// is due then), if within `max_wait_s`.
    pub release_s: Option<f64>,
}

/// Per-drone space-time state.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SpaceTimeState {
    /// The wait being flown, if any.
    pub waiting: Option<Waiting>,
    /// A conflict that no replan could resolve was journaled (reset once one is resolved).
    pub unresolved: bool,
}

/// What a replan's trajectory does in time.
#[derive(Clone, Debug, PartialEq)]
pub enum Timing {
    /// No conflict within the look-ahead (or no moving boxes, or the check is off).
    Clear,
    /// The path met a box; the trajectory goes around everywhere the box is over the
    /// look-ahead (a new path, clear).
    Detour(Conflict),
    /// The path meets a box; the trajectory is a wait short of it, expected to be released
    /// at the time given \[s\] (if within `max_wait_s`).
    Wait(Conflict, Option<f64>),
    /// The path meets a box and no wait is clear: the trajectory is the plain one.
    Conflict(Conflict),
}

impl Timing {
    /// Its name, for telemetry.
    pub fn as_str(&self) -> &'static str {
        match self {
            Timing::Clear => "clear",
            Timing::Detour(_) => "detour",
            Timing::Wait(..) => "wait",
            Timing::Conflict(_) => "conflict",
        }
    }
}

/// This step's predictions of the moving boxes, sorted by name: the script, or the
/// constant-velocity forecast observed now with the last step's velocity (as the filter's).
pub fn predict_boxes(moving: &Query<&MovingObstacle>, now_s: f64, dt_s: f64, out: &mut Vec<BoxPrediction>) {
    out.clear();
    out.extend(moving.iter().map(|m| match m.prediction {
        ObstaclePrediction::Script => BoxPrediction::Script(m.script.clone()),
        ObstaclePrediction::ConstantVelocity { accel_bound_mps2 } => {
            let (center, velocity) = m.observed(now_s, dt_s);
            BoxPrediction::ConstantVelocity {
                name: m.script.name.clone(),
                half_extents: Vector3::from(m.script.half_extents),
                observed_at_s: now_s,
                center,
                velocity,
                accel_bound_mps2,
            }
        }
    }));
    out.sort_by(|a, b| a.name().cmp(b.name()));
}

fn query(settings: &SpaceTimeSettings, flight: &PlannedFlight, start_s: f64, now_s: f64) -> SpaceTimeQuery {
    SpaceTimeQuery {
        start_s,
        from_s: now_s,
        to_s: now_s + settings.lookahead_s,
        radius_m: flight.world.inflation(),
        resolution_s: settings.resolution_s,
        time_margin_s: settings.time_margin_s,
    }
}

/// The first conflict of `trajectory` (started at `start_s`) within the look-ahead from now.
pub fn conflict_of(
    settings: &SpaceTimeSettings,
    flight: &PlannedFlight,
    trajectory: &Trajectory,
    start_s: f64,
    now_s: f64,
    boxes: &[BoxPrediction],
) -> Option<Conflict> {
    if !settings.enabled || boxes.is_empty() {
        return None;
    }
    first_conflict(trajectory, boxes, &query(settings, flight, start_s, now_s))
}

/// The first conflict of the trajectory being flown within the look-ahead.
pub fn current_conflict(
    settings: &SpaceTimeSettings,
    flight: &PlannedFlight,
    now_s: f64,
    boxes: &[BoxPrediction],
) -> Option<Conflict> {
    let (trajectory, t0) = flight.trajectory.as_ref()?;
    conflict_of(settings, flight, trajectory, *t0, now_s, boxes)
}

/// Whether a conflict of the trajectory being flown, or the release time of its wait, asks
/// for a replan now (at most every `min_steps_between` steps after the last attempt).
pub fn conflict_due(
    settings: &SpaceTimeSettings,
    step: u64,
    now_s: f64,
    flight: &PlannedFlight,
    boxes: &[BoxPrediction],
) -> bool {
    let recent = flight.log.attempt_steps.last().is_some_and(|&s| step < s + settings.min_steps_between);
    let released = flight.spacetime.waiting.as_ref().and_then(|w| w.release_s).is_some_and(|r| r <= now_s);
    !recent && (released || current_conflict(settings, flight, now_s, boxes).is_some())
}

/// When the rest of `wait`'s path can start from its stop point clear of the boxes, and when
/// it would then arrive \[s\].
fn release_of(
    settings: &SpaceTimeSettings,
    flight: &PlannedFlight,
    wait: &WaitPlan,
    now_s: f64,
    boxes: &[BoxPrediction],
) -> Option<(f64, f64)> {
    let rest =
        Trajectory::new(&flight.world, &wait.rest, &StartState::at_rest(wait.stop), &flight.limits).ok()?;
    let earliest = now_s + wait.trajectory.duration();
    let q = SpaceTimeQuery {
        from_s: earliest,
        to_s: earliest + settings.lookahead_s,
        ..query(settings, flight, 0.0, 0.0)
    };
    let release =
        earliest_clear_start(&rest, boxes, &q, earliest + settings.max_wait_s, settings.release_step_s)?;
    Some((release, release + rest.duration()))
}

/// Checks a replan's path and trajectory (from `start` at `now_s`) in time; one that meets a
/// box is replaced by a detour around everywhere the box is over the look-ahead (a cold plan,
/// with the box's swept hull as a static obstacle) if one is clear, else by a wait short of
/// the conflict if one is clear.
pub fn resolve(
    replan: &ReplanSettings,
    flight: &mut PlannedFlight,
    plan: Plan,
    start: &StartState,
    now_s: f64,
    boxes: &[BoxPrediction],
    trajectory: Trajectory,
) -> (Plan, Trajectory, Timing) {
    let settings = &replan.spacetime;
    let Some(conflict) = conflict_of(settings, flight, &trajectory, now_s, now_s, boxes) else {
        return (plan, trajectory, Timing::Clear);
    };
    let check = query(settings, flight, now_s, now_s);
    let window = (now_s, now_s + settings.lookahead_s);
    let f = &mut *flight;
    let detour = plan_detour(
        &f.world,
        start,
        f.goal,
        &replan.planner,
        &f.limits,
        boxes,
        &conflict,
        window,
        &check,
        &mut f.rng,
    );
    let path = &plan.path;
    let q = WaitQuery {
        check: query(settings, flight, now_s, now_s),
        hold_s: settings.lookahead_s,
        step_m: settings.wait_step_m,
        before_m: arc_length_at(start.pos, path, &conflict.position),
    };
    let wait = plan_wait(&flight.world, path, start, &flight.limits, boxes, &q);
    let release = wait.as_ref().and_then(|w| release_of(settings, flight, w, now_s, boxes));
    // The detour if it arrives no later than the wait is expected to.
    let detour_first = match (&detour, release) {
        (Some((_, d)), Some((_, eta))) => now_s + d.duration() <= eta,
        (Some(_), None) => true,
        (None, _) => false,
    };
    match (detour, wait) {
        (Some((found, trajectory)), _) if detour_first => (found, trajectory, Timing::Detour(conflict)),
        (_, Some(wait)) => (plan, wait.trajectory, Timing::Wait(conflict, release.map(|r| r.0))),
        (_, None) => (plan, trajectory, Timing::Conflict(conflict)),
    }
}

/// Whether a replan's result replaces the trajectory being flown: `plain` is the rule without
/// time (shorter, or the plan was lost); a clear trajectory also replaces a conflicting one or
/// a wait, a wait replaces only a conflicting one, a conflicting one never replaces a clear one.
pub fn adopt(
    timing: &Timing,
    plain: bool,
    flight: &PlannedFlight,
    current: Option<&Conflict>,
    lost: bool,
) -> bool {
    let first = flight.trajectory.is_none();
    match timing {
        Timing::Clear => plain || current.is_some() || flight.spacetime.waiting.is_some(),
        Timing::Detour(_) => {
            plain || first || lost || current.is_some() || flight.spacetime.waiting.is_some()
        }
        Timing::Wait(..) => first || lost || current.is_some(),
        Timing::Conflict(_) => plain && (first || lost || current.is_some()),
    }
}

/// Records what a replan did in time (counts, the wait state) and journals the changes:
/// a wait begins or ends, a conflict avoided, a conflict no replan resolves.
#[allow(clippy::too_many_arguments)]
pub fn record(
    journal: &mut Journal,
    step: u64,
    now_s: f64,
    drone: &str,
    flight: &mut PlannedFlight,
    boxes: &[BoxPrediction],
    timing: &Timing,
    current: Option<&Conflict>,
    adopted: bool,
) {
    let name = |c: &Conflict| boxes.get(c.obstacle).map_or("?", |b| b.name()).to_owned();
    let mut say = |severity, message: String| journal.push(step, now_s, Some(drone), severity, message);
    if current.is_some() {
        flight.log.spacetime_conflicts += 1;
    }
    if !adopted {
        if let (Some(c), false) = (current, flight.spacetime.unresolved) {
            flight.spacetime.unresolved = true;
            say(
                Severity::Warning,
                format!(
                    "trajectory meets `{}` in {:.1} s and no replan is clear of it: keeping it (the filter holds the drone)",
                    name(c),
                    c.time_s - now_s
                ),
            );
        }
        return;
    }
    let was_unresolved = std::mem::take(&mut flight.spacetime.unresolved);
    let waited = |w: &Waiting| format!("waited {:.1} s for `{}`", now_s - w.since_s, w.obstacle);
    match timing {
        Timing::Clear => {
            if let Some(w) = flight.spacetime.waiting.take() {
                flight.log.wait_s += now_s - w.since_s;
                say(Severity::Info, format!("{}; the way is clear, continuing", waited(&w)));
            } else if let Some(c) = current {
                flight.log.avoided += 1;
                say(
                    Severity::Info,
                    format!("replanned around `{}`: conflict in {:.1} s", name(c), c.time_s - now_s),
                );
            }
        }
        Timing::Detour(c) => {
            if let Some(w) = flight.spacetime.waiting.take() {
                flight.log.wait_s += now_s - w.since_s;
            }
            flight.log.avoided += 1;
            say(
                Severity::Info,
                format!("detour around `{}`: the path met it in {:.1} s", name(c), c.time_s - now_s),
            );
        }
        Timing::Wait(c, release_s) => {
            let stop = flight.trajectory.as_ref().map_or(c.position, |(t, _)| t.sample(f64::INFINITY).pos);
            let obstacle = name(c);
            match &mut flight.spacetime.waiting {
                Some(w) => {
                    w.stop = stop;
                    w.release_s = *release_s;
                }
                None => {
                    flight.log.waits += 1;
                    let until = release_s.map_or(String::new(), |r| format!(" until about {r:.1} s"));
                    say(
                        Severity::Info,
                        format!(
                            "waits for `{obstacle}`: the path meets it in {:.1} s; holding at ({:.2}, {:.2}, {:.2}){until}",
                            c.time_s - now_s,
                            stop.x,
                            stop.y,
                            stop.z
                        ),
                    );
                    let release_s = *release_s;
                    flight.spacetime.waiting = Some(Waiting { obstacle, since_s: now_s, stop, release_s });
                }
            }
        }
        Timing::Conflict(c) => {
            if let Some(w) = flight.spacetime.waiting.take() {
                flight.log.wait_s += now_s - w.since_s;
            }
            flight.spacetime.unresolved = true;
            if was_unresolved {
                return;
            }
            say(
                Severity::Warning,
                format!(
                    "the new trajectory meets `{}` in {:.1} s and no wait short of it is clear (the filter holds the drone)",
                    name(c),
                    c.time_s - now_s
                ),
            );
        }
    }
}
