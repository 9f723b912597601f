//! The replanning and trajectory-following systems.

use crate::spacetime::{self, Timing};
use crate::{PlannedFlight, ReplanSettings};
use bevy_ecs::prelude::*;
use safeflight_core::{
    Drone, DroneThreads, Journal, MeasuredState, MovingObstacle, Reference, Severity, SimClock, Telemetry,
    map_in_groups,
};
use safeflight_planner::{BoxPrediction, Conflict, Plan, StartState, Trajectory, plan_warm};
use std::time::Instant;

/// Colour of the planned path in the scene.
const PATH_RGBA: [f64; 4] = [0.1, 0.4, 1.0, 1.0];

/// Plans every `replan_every_steps` steps (from step 0 on) and whenever a drone's plan has
/// become invalid (no trajectory yet, or the drone is further than `max_tracking_error_m` from
/// its reference, or the straight line from the drone to its reference is blocked for the
/// vehicle's own radius: inside the planner's margin is not lost, the filter may hold it there).
///
/// A regular replan starts at the current reference, so the new trajectory continues the old
/// one in position, velocity and acceleration, and it is warm-started with the path being
/// flown (`plan_warm`), so it never returns a longer path than that one. A replan caused by a lost plan starts at the drone's measured
/// position and velocity. A failed replan keeps the previous trajectory and is journaled.
///
/// With moving boxes, a drone whose trajectory would meet one within the look-ahead also
/// replans (like a regular replan, from its reference), and every replan is checked in time
/// ([`crate::spacetime`]).
///
/// Each drone plans in its own world with its own RNG, so with [`DroneThreads`] > 1 the drones
/// that are due plan in parallel; the results are applied in query order, so a run is
/// identical whatever the thread count.
#[allow(clippy::too_many_arguments)] // a system's parameters
pub fn replan_paths(
    settings: Res<ReplanSettings>,
    clock: Res<SimClock>,
    threads: Option<Res<DroneThreads>>,
    mut journal: ResMut<Journal>,
    mut drones: Query<(&Drone, &MeasuredState, &Reference, &mut PlannedFlight, &mut Telemetry)>,
    mut starts: Local<Vec<Option<(StartState, bool)>>>,
    moving: Query<&MovingObstacle>,
    mut boxes: Local<Vec<BoxPrediction>>,
) {
    let now_s = clock.time_s();
    spacetime::predict_boxes(&moving, now_s, clock.dt_s, &mut boxes);
    let boxes: &[BoxPrediction] = &boxes;
    let st = &settings.spacetime;
    // Most steps replan nothing: decide first, reading only, into a reused buffer.
    starts.clear();
    starts.extend(drones.iter().map(|(_, x, reference, flight, _)| {
        replan_start(&settings, clock.step, x, reference, flight).or_else(|| {
            spacetime::conflict_due(st, clock.step, now_s, flight, boxes).then(|| {
                let r = reference;
                (StartState { pos: r.position, vel: r.velocity, acc: r.acceleration }, false)
            })
        })
    }));
    if starts.iter().all(Option::is_none) {
        return;
    }
    // The same query order as `iter` above.
    let mut items: Vec<_> = drones.iter_mut().collect();
    let mut jobs: Vec<(&mut PlannedFlight, StartState, bool)> = items
        .iter_mut()
        .zip(starts.iter())
        .filter_map(|(item, start)| start.map(|(s, lost)| (&mut *item.3, s, lost)))
        .collect();
    let results = map_in_groups(&mut jobs, threads.map_or(1, |t| t.0), |(flight, start, lost)| {
        flight.log.attempt_steps.push(clock.step);
        plan_flight(&settings, flight, start, *lost, now_s, boxes)
    });
    drop(jobs);
    let due =
        items.iter_mut().zip(&starts).filter_map(|(item, start)| start.map(|(s, lost)| (item, s, lost)));
    for (((drone, _, _, flight, telemetry), start, lost), (result, ms)) in due.zip(results) {
        let planned = Planned { start, lost, result, ms };
        apply_plan(&settings, &clock, &mut journal, drone, flight, telemetry, boxes, planned);
    }
}

/// Where `flight` replans from now, and whether because its plan was lost; `None` when no
/// replan is due.
fn replan_start(
    settings: &ReplanSettings,
    step: u64,
    measured: &MeasuredState,
    reference: &Reference,
    flight: &PlannedFlight,
) -> Option<(StartState, bool)> {
    let x = &measured.0;
    let here = x.fixed_rows::<3>(0).into_owned();
    let lost = flight.trajectory.is_none()
        || (here - reference.position).norm() > settings.max_tracking_error_m
        || !flight.world.is_segment_valid_radius(here, reference.position, flight.world.robot_radius());
    let due = step.is_multiple_of(settings.replan_every_steps.max(1));
    let arrived = (reference.position - flight.goal).norm() < 1e-9 && reference.velocity.norm() < 1e-9;
    // A drone that left its plan replans at once; otherwise every T steps, until it arrives.
    if !lost && (!due || arrived) {
        return None;
    }
    let start = if lost && flight.trajectory.is_some() {
        let v = x.fixed_rows::<3>(3).into_owned();
        let v = v * (flight.limits.v_max / v.norm().max(flight.limits.v_max));
        StartState::moving(here, v)
    } else if flight.trajectory.is_none() {
        StartState::at_rest(here)
    } else {
        StartState { pos: reference.position, vel: reference.velocity, acc: reference.acceleration }
    };
    Some((start, lost))
}

/// Why a replan failed: the kind of failure (for counting) and its message.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplanFailure {
    /// `PlanError::kind` or `TrajectoryError::kind`.
    pub kind: &'static str,
    /// The whole message.
    pub message: String,
}

/// A replan's result and its wall time \[ms\]: the path, its trajectory, what it does in time
/// and the conflict of the trajectory being flown; or why there is none.
type PlanResult = (Result<(Plan, Trajectory, Timing, Option<Conflict>), ReplanFailure>, f64);

/// A replan to apply: where it started, whether the plan was lost, its result.
struct Planned {
    start: StartState,
    lost: bool,
    result: Result<(Plan, Trajectory, Timing, Option<Conflict>), ReplanFailure>,
    ms: f64,
}

/// Plans `flight` from `start` (pure but for the flight's RNG and log).
fn plan_flight(
    settings: &ReplanSettings,
    flight: &mut PlannedFlight,
    start: &StartState,
    lost: bool,
    now_s: f64,
    boxes: &[BoxPrediction],
) -> PlanResult {
    let started = Instant::now();
    // Warm start: the path being flown seeds the search (it bounds the informed sampling
    // and is returned if nothing shorter is found). A drone that left its plan starts cold.
    let (previous, budget): (&[_], _) = if lost || flight.path.is_empty() {
        (&[], &settings.planner)
    } else {
        (&flight.path, &settings.warm_planner)
    };
    let outcome = plan_warm(&flight.world, start.pos, flight.goal, budget, previous, &mut flight.rng);
    let result = match outcome {
        Err(e) => Err(ReplanFailure { kind: e.kind(), message: e.to_string() }),
        Ok(p) => match Trajectory::new(&flight.world, &p.path, start, &flight.limits) {
            Err(e) => Err(ReplanFailure { kind: e.kind(), message: e.to_string() }),
            Ok(tr) => {
                let current = spacetime::current_conflict(&settings.spacetime, flight, now_s, boxes);
                let (p, tr, timing) = spacetime::resolve(settings, flight, p, start, now_s, boxes, tr);
                Ok((p, tr, timing, current))
            }
        },
    };
    let ms = started.elapsed().as_secs_f64() * 1e3;
    flight.log.plan_ms.push(ms);
    (result, ms)
}

/// Adopts a replan's result if it is better, records it and journals a failure.
#[allow(clippy::too_many_arguments)]
fn apply_plan(
    settings: &ReplanSettings,
    clock: &SimClock,
    journal: &mut Journal,
    drone: &Drone,
    flight: &mut PlannedFlight,
    telemetry: &mut Telemetry,
    boxes: &[BoxPrediction],
    planned: Planned,
) {
    let t = clock.time_s();
    let Planned { start, lost, result, ms } = planned;
    match result {
        Ok((found, trajectory, timing, current)) => {
            flight.log.replans += 1;
            let plain = flight.trajectory.is_none()
                || lost
                || found.cost < flight.remaining_length(&start.pos) * (1.0 - settings.min_improvement);
            let better = spacetime::adopt(&timing, plain, flight, current.as_ref(), lost);
            let conflict_in_s = match (&timing, &current) {
                (Timing::Wait(c, _) | Timing::Conflict(c) | Timing::Detour(c), _)
                | (Timing::Clear, Some(c)) => c.time_s - t,
                (Timing::Clear, None) => -1.0,
            };
            telemetry.set_record(
                "planner",
                clock.step,
                &[
                    ("found", true.into()),
                    ("cost_m", found.cost.into()),
                    ("iterations", (found.stats.iterations as f64).into()),
                    ("tree_size", (found.stats.tree_size as f64).into()),
                    ("collision_checks", (found.stats.collision_checks as f64).into()),
                    ("wall_plan_ms", ms.into()),
                    ("trajectory_s", trajectory.duration().into()),
                    ("adopted", better.into()),
                    ("timing", timing.as_str().into()),
                    ("conflict_in_s", conflict_in_s.into()),
                ],
            );
            if better {
                flight.log.adopted += 1;
                flight.log.last_cost_m = found.cost;
                telemetry.set_path("planned_path", clock.step, &found.path, PATH_RGBA);
                flight.path = found.path;
                flight.trajectory = Some((trajectory, t));
            }
            spacetime::record(
                journal,
                clock.step,
                t,
                &drone.name,
                flight,
                boxes,
                &timing,
                current.as_ref(),
                better,
            );
        }
        Err(failure) => {
            flight.log.failures += 1;
            *flight.log.failure_reasons.entry(failure.kind).or_default() += 1;
            let reason = failure.message;
            telemetry.set_record(
                "planner",
                clock.step,
                &[("found", false.into()), ("wall_plan_ms", ms.into())],
            );
            let kept = if flight.trajectory.is_some() {
                "keeping the previous trajectory"
            } else {
                "no trajectory yet: hovering"
            };
            journal.push(
                clock.step,
                t,
                Some(&drone.name),
                Severity::Warning,
                format!("replan failed: {reason}; {kept}"),
            );
        }
    }
}

/// Samples each drone's trajectory at the current time into its reference. A drone without a
/// trajectory keeps its reference (it hovers where it started).
pub fn follow_trajectories(clock: Res<SimClock>, mut drones: Query<(&PlannedFlight, &mut Reference)>) {
    let t = clock.time_s();
    for (flight, mut reference) in &mut drones {
        if let Some((trajectory, t0)) = &flight.trajectory {
            let s = trajectory.sample(t - t0);
            *reference = Reference { position: s.pos, velocity: s.vel, acceleration: s.acc, yaw: s.yaw };
        }
    }
}
