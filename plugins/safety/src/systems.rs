//! The filter's system: read the drone, run the pure filter, write the command.

use crate::{FilterStats, SafetyFilter};
use bevy_ecs::prelude::*;
use nalgebra::Vector3;
use safeflight_core::{
    AppliedControl, DesiredControl, Drone, DroneThreads, Journal, MeasuredState, Obstacle, Reference, Room,
    Severity, SimClock, Telemetry, map_in_groups,
};
use safeflight_filter::{Aabb, FallbackKind, FilterRequest, FreeSpaceError, PredictiveFilter, free_box};
use safeflight_vehicle::{Input, State, StateExt};

/// How far a free-box face moves per growth round \[m\].
const GROWTH_STEP_M: f64 = 0.1;

/// What [`filter_controls`] keeps between steps: the obstacles as boxes sorted by name (rebuilt
/// only when an obstacle was added, changed or removed, not once a step) and reused buffers.
#[derive(Default)]
pub struct FilterBuffers {
    obstacles: Vec<Aabb>,
    jobs: Vec<Job>,
    points: Vec<Vector3<f64>>,
}

impl FilterBuffers {
    /// Brings the obstacle boxes up to date with `obstacles`.
    fn update_obstacles(&mut self, obstacles: &Query<Ref<Obstacle>>) {
        if obstacles.iter().len() == self.obstacles.len() && !obstacles.iter().any(|o| o.is_changed()) {
            return;
        }
        let mut named: Vec<(&str, Aabb)> = obstacles
            .iter()
            .map(|o| {
                let o = o.into_inner();
                (o.name.as_str(), Aabb::from_center_half_extents(&o.center, &o.half_extents))
            })
            .collect();
        named.sort_by(|a, b| a.0.cmp(b.0));
        self.obstacles.clear();
        self.obstacles.extend(named.into_iter().map(|(_, b)| b));
    }
}

/// One drone's filter problem of this step (the buffer of them is kept between steps).
pub struct Job {
    x: State,
    u_des: Input,
    x_ref: State,
    region: Aabb,
}

/// For every drone with a [`SafetyFilter`] (in `Drone::index` order): computes the free box around
/// it from the [`Obstacle`]s and the [`Room`], runs the filter on its [`MeasuredState`],
/// [`DesiredControl`] and [`Reference`], writes [`AppliedControl`] (u_safe), updates
/// [`FilterStats`], publishes the `filter` record and the `predicted_plan` path into its
/// [`Telemetry`] and journals fallbacks (on each change of status). With [`DroneThreads`] > 1
/// the filters of different drones run in parallel, with identical results.
///
/// The step time in the outcome is wall-clock; it is recorded, never used in a decision, so runs
/// stay deterministic.
#[allow(clippy::type_complexity)]
pub fn filter_controls(
    clock: Res<SimClock>,
    room: Option<Res<Room>>,
    threads: Option<Res<DroneThreads>>,
    mut journal: Option<ResMut<Journal>>,
    obstacles: Query<Ref<Obstacle>>,
    mut buffers: Local<FilterBuffers>,
    mut drones: Query<(
        &Drone,
        &MeasuredState,
        &DesiredControl,
        Option<&Reference>,
        &mut SafetyFilter,
        &mut FilterStats,
        &mut AppliedControl,
        Option<&mut Telemetry>,
    )>,
) {
    let room_box = match &room {
        Some(r) => Aabb::new(r.min, r.max),
        None => Aabb::new(Vector3::repeat(-1e3), Vector3::repeat(1e3)),
    };
    buffers.update_obstacles(&obstacles);
    let FilterBuffers { obstacles: obstacle_boxes, jobs, points } = &mut *buffers;
    let mut items: Vec<_> = drones.iter_mut().collect();
    items.sort_by_key(|item| item.0.index);
    let (step, time_s) = (clock.step, clock.time_s());

    // 1. Each drone's problem: its state, command, reference and free box.
    jobs.clear();
    for (drone, measured, desired, reference, filter, ..) in &items {
        let x = measured.0;
        let (room_c, obstacles_c) = filter.0.centre_region(&room_box, obstacle_boxes);
        let mut targets = filter.0.plan_positions();
        let x_ref = reference.map(|r| r.to_state()).unwrap_or(x);
        targets.push(x_ref.position());
        let position = x.position();
        let region = match free_box(&position, &targets, &obstacles_c, &room_c, GROWTH_STEP_M) {
            Ok(b) => b,
            Err(e) => {
                if let Some(j) = journal.as_deref_mut() {
                    let what = match e {
                        FreeSpaceError::StartInObstacle { .. } => "inside an inflated obstacle",
                        FreeSpaceError::StartOutsideRoom { .. } => "outside the shrunk room",
                    };
                    j.push(
                        step,
                        time_s,
                        Some(&drone.name),
                        Severity::Warning,
                        format!("filter: drone {what}: {e}"),
                    );
                }
                Aabb::point(&position)
            }
        };
        jobs.push(Job { x, u_des: desired.0, x_ref, region });
    }

    // 2. Solve: independent per drone, so contiguous groups may run on several threads.
    let mut work: Vec<(&mut PredictiveFilter, &Job)> =
        items.iter_mut().map(|item| &mut *item.4.0).zip(jobs.iter()).collect();
    let outcomes = map_in_groups(&mut work, threads.map_or(1, |t| t.0), |(filter, job)| {
        filter.step(&FilterRequest {
            state: &job.x,
            u_des: &job.u_des,
            reference: &job.x_ref,
            free_region: &job.region,
        })
    });
    drop(work);

    // 3. Apply in index order.
    for ((drone, _, _, _, _, stats, applied, telemetry), out) in items.iter_mut().zip(outcomes) {
        let previous = stats.last_status;
        applied.0 = out.u_safe;
        stats.record(&out);
        if let Some(j) = journal.as_deref_mut()
            && out.fallback.is_some()
            && previous != Some((out.status, out.fallback))
        {
            let severity = if out.fallback == Some(FallbackKind::NoCertifiedPlan) {
                Severity::Error
            } else {
                Severity::Warning
            };
            j.push(
                step,
                time_s,
                Some(&drone.name),
                severity,
                format!("safety filter fallback {:?} after {:?}", out.fallback.expect("checked"), out.status),
            );
        }
        if let Some(tel) = telemetry {
            tel.set_record(
                "filter",
                step,
                &[
                    ("intervention_n", out.intervention_n),
                    ("status", f64::from(out.status.code())),
                    ("iterations", f64::from(out.iterations)),
                    ("qp_solves", out.qp_solves as f64),
                    ("active_set_steps", f64::from(out.active_set_steps)),
                    ("wall_solve_us", out.solve_time_us),
                    ("fallback", f64::from(out.fallback.map_or(0, |f| f.code()))),
                ],
            );
            points.clear();
            points.extend(out.predicted.iter().map(|s| s.position()));
            tel.set_path("predicted_plan", step, points, [1.0, 0.4, 0.0, 1.0]);
        }
    }
}

#[cfg(test)]
mod test {
    use super::*;
    use bevy_ecs::system::RunSystemOnce;
    use safeflight_core::Vehicle;
    use safeflight_filter::{FilterSettings, FilterStatus, PredictiveFilter};
    use safeflight_vehicle::{Input, QuadrotorModel, State, VehicleParams};
    use std::sync::Arc;

    fn world_with_two_drones(pitch: f64) -> (World, Entity, Entity, Input) {
        let model = Arc::new(QuadrotorModel::new(VehicleParams::crazyflie2()));
        let mut world = World::new();
        world.insert_resource(SimClock::new(0.02));
        world.insert_resource(Journal::default());
        world.insert_resource(Room { min: Vector3::new(-2.0, -2.0, 0.0), max: Vector3::new(2.0, 2.0, 2.5) });
        world.spawn(Obstacle {
            name: "wall".into(),
            center: Vector3::new(1.0, 0.0, 1.0),
            half_extents: Vector3::new(0.1, 2.0, 1.25),
        });
        let mut x = State::zeros();
        x[2] = 1.0;
        x[7] = pitch;
        // Full thrust on motors 2 and 3: a violent pitch command.
        let u_des = model.hover_input() + Input::new(-0.03, 0.08, 0.08, -0.03);
        let filter = PredictiveFilter::new(model.clone(), FilterSettings::default()).unwrap();
        let filtered = world
            .spawn((
                Drone { name: "a".into(), index: 0 },
                Vehicle(model.clone()),
                MeasuredState(x),
                DesiredControl(u_des),
                Reference::hover(Vector3::new(0.0, 0.0, 1.0), 0.0),
                AppliedControl(u_des),
                SafetyFilter::new(filter),
                FilterStats::new(50.0),
                Telemetry::default(),
            ))
            .id();
        let bare = world
            .spawn((
                Drone { name: "b".into(), index: 1 },
                Vehicle(model.clone()),
                MeasuredState(x),
                DesiredControl(u_des),
                AppliedControl(u_des),
            ))
            .id();
        (world, filtered, bare, u_des)
    }

    #[test]
    fn filters_only_drones_with_the_component_and_publishes_telemetry() {
        let (mut world, filtered, bare, u_des) = world_with_two_drones(0.0);
        world.run_system_once(filter_controls).unwrap();
        let applied = world.get::<AppliedControl>(filtered).unwrap().0;
        assert!((applied - u_des).norm() > 1e-3, "the violent command must be filtered");
        assert_eq!(world.get::<AppliedControl>(bare).unwrap().0, u_des);
        let stats = world.get::<FilterStats>(filtered).unwrap();
        assert_eq!((stats.steps, stats.interventions, stats.fallbacks), (1, 1, 0));
        let tel = world.get::<Telemetry>(filtered).unwrap();
        let (_, rec) = tel.records.iter().find(|(t, _)| *t == "filter").unwrap();
        let field = |name: &str| rec.fields.iter().find(|(n, _)| *n == name).unwrap().1;
        assert!(field("intervention_n") > 1e-3);
        assert_eq!(field("status"), f64::from(FilterStatus::SolvedByActiveSet.code()));
        assert_eq!(field("iterations"), 0.0, "the active-set method needs no Clarabel iteration");
        assert!(field("qp_solves") >= 1.0);
        assert!(field("active_set_steps") >= 1.0, "a cold start adds at least the violated row");
        assert!(field("wall_solve_us") > 0.0);
        assert_eq!(field("fallback"), 0.0);
        let (_, path) = tel.paths.iter().find(|(n, _)| *n == "predicted_plan").unwrap();
        assert_eq!(path.points.len(), 21);
        assert!(world.resource::<Journal>().entries.is_empty());
    }

    #[test]
    fn a_failure_is_journaled_and_u_des_is_not_applied() {
        let (mut world, filtered, _, u_des) = world_with_two_drones(0.3);
        world.run_system_once(filter_controls).unwrap();
        world.run_system_once(filter_controls).unwrap();
        let applied = world.get::<AppliedControl>(filtered).unwrap().0;
        assert!((applied - u_des).norm() > 1e-3);
        let stats = world.get::<FilterStats>(filtered).unwrap();
        assert_eq!((stats.fallbacks, stats.uncertified_steps), (2, 2));
        let journal = world.resource::<Journal>();
        // One entry for the transition into the fallback, not one per step.
        assert_eq!(journal.entries.len(), 1);
        assert_eq!(journal.entries[0].severity, Severity::Error);
        assert_eq!(journal.entries[0].drone.as_deref(), Some("a"));
    }
}
