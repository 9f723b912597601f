//! The replanning and trajectory-following systems.

use crate::{PlannedFlight, ReplanSettings};
use bevy_ecs::prelude::*;
use safeflight_core::{Drone, Journal, MeasuredState, Reference, Severity, SimClock, Telemetry};
use safeflight_planner::{StartState, Trajectory, plan_warm};
use std::time::Instant;

/// Colour of the planned path in the scene.
const PATH_RGBA: [f64; 4] = [0.1, 0.4, 1.0, 1.0];

/// Plans every `replan_every_steps` steps (from step 0 on) and whenever a drone's plan has
/// become invalid (no trajectory yet, or the drone is further than `max_tracking_error_m` from
/// its reference, or the straight line from the drone to its reference is blocked).
///
/// A regular replan starts at the current reference, so the new trajectory continues the old
/// one in position, velocity and acceleration, and it is warm-started with the path being
/// flown (`plan_warm`), so it never returns a longer path than that one. A replan caused by a lost plan starts at the drone's measured
/// position and velocity. A failed replan keeps the previous trajectory and is journaled.
pub fn replan_paths(
    settings: Res<ReplanSettings>,
    clock: Res<SimClock>,
    mut journal: ResMut<Journal>,
    mut drones: Query<(&Drone, &MeasuredState, &Reference, &mut PlannedFlight, &mut Telemetry)>,
) {
    let t = clock.time_s();
    for (drone, x, reference, mut flight, mut telemetry) in &mut drones {
        let flight = &mut *flight;
        let here = x.0.fixed_rows::<3>(0).into_owned();
        let lost = flight.trajectory.is_none()
            || (here - reference.position).norm() > settings.max_tracking_error_m
            || !flight.world.is_segment_valid(here, reference.position);
        let due = clock.step.is_multiple_of(settings.replan_every_steps.max(1));
        let arrived = (reference.position - flight.goal).norm() < 1e-9 && reference.velocity.norm() < 1e-9;
        // A drone that left its plan replans at once; otherwise every T steps, until it arrives.
        if !lost && (!due || arrived) {
            continue;
        }
        let start = if lost && flight.trajectory.is_some() {
            let v = x.0.fixed_rows::<3>(3).into_owned();
            let v = v * (flight.limits.v_max / v.norm().max(flight.limits.v_max));
            StartState::moving(here, v)
        } else if flight.trajectory.is_none() {
            StartState::at_rest(here)
        } else {
            StartState { pos: reference.position, vel: reference.velocity, acc: reference.acceleration }
        };
        let started = Instant::now();
        flight.log.attempt_steps.push(clock.step);
        // Warm start: the path being flown seeds the search (it bounds the informed sampling
        // and is returned if nothing shorter is found). A drone that left its plan starts cold.
        let (previous, budget): (&[_], _) = if lost || flight.path.is_empty() {
            (&[], &settings.planner)
        } else {
            (&flight.path, &settings.warm_planner)
        };
        let outcome = plan_warm(&flight.world, start.pos, flight.goal, budget, previous, &mut flight.rng);
        let result = outcome.map_err(|e| e.to_string()).and_then(|p| {
            Trajectory::new(&flight.world, &p.path, &start, &flight.limits)
                .map(|tr| (p, tr))
                .map_err(|e| e.to_string())
        });
        let ms = started.elapsed().as_secs_f64() * 1e3;
        flight.log.plan_ms.push(ms);
        match result {
            Ok((found, trajectory)) => {
                flight.log.replans += 1;
                let better = flight.trajectory.is_none()
                    || lost
                    || found.cost < flight.remaining_length(&start.pos) * (1.0 - settings.min_improvement);
                telemetry.set_record(
                    "planner",
                    clock.step,
                    &[
                        ("found", 1.0),
                        ("cost_m", found.cost),
                        ("iterations", found.stats.iterations as f64),
                        ("tree_size", found.stats.tree_size as f64),
                        ("collision_checks", found.stats.collision_checks as f64),
                        ("wall_plan_ms", ms),
                        ("trajectory_s", trajectory.duration()),
                        ("adopted", f64::from(u8::from(better))),
                    ],
                );
                if better {
                    flight.log.adopted += 1;
                    flight.log.last_cost_m = found.cost;
                    telemetry.set_path("planned_path", clock.step, &found.path, PATH_RGBA);
                    flight.path = found.path;
                    flight.trajectory = Some((trajectory, t));
                }
            }
            Err(reason) => {
                flight.log.failures += 1;
                telemetry.set_record("planner", clock.step, &[("found", 0.0), ("wall_plan_ms", ms)]);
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
