//! The filter's system: read the drone, run the pure filter, write the command.

use crate::predictions::{BoxForecast, ForecastAudit, PlanTrack, Surroundings};
use crate::{DroneSeparation, FilterStats, ForecastMisses, SafetyFilter};
use bevy_ecs::prelude::*;
use nalgebra::Vector3;
use safeflight_core::{
    AppliedControl, DesiredControl, Drone, DroneThreads, Journal, MeasuredState, MissionPhase, MissionStatus,
    MovingObstacle, Obstacle, PathKind, Reference, Room, SceneFreeSpace, Severity, SimClock, Telemetry,
    Vehicle, map_in_groups,
};
use safeflight_filter::{
    Aabb, FallbackKind, FilterRequest, FilterStatus, FreeSpace, PredictiveFilter, StepCorridor,
};
use safeflight_vehicle::{Input, State, StateExt};
use std::sync::Arc;

/// Colour of the corridor's planes in the scene.
const CORRIDOR_RGBA: [f64; 4] = [0.2, 0.8, 0.4, 0.8];

/// Half side of the square drawn for a corridor plane \[m\].
const PLANE_MARK_HALF_M: f64 = 0.04;

/// What [`filter_controls`] keeps between steps: the free space derived from the [`Room`] and
/// the [`Obstacle`]s when the app has no [`SceneFreeSpace`] (rebuilt only when an obstacle was
/// added, changed or removed), and reused buffers.
#[derive(Default)]
pub struct FilterBuffers {
    derived: Option<Arc<FreeSpace>>,
    derived_from: usize,
    jobs: Vec<Job>,
    points: Vec<Vector3<f64>>,
    /// The moving boxes as predicted this step (by name).
    forecasts: Vec<BoxForecast>,
    /// Every filtered drone's plan track (by `Drone::index` order): this step's for the drones
    /// already filtered, the previous step's for the others.
    tracks: Vec<PlanTrack>,
    /// The scratch of [`filter_in_priority_order`].
    priority: Priority,
    /// How wrong the constant-velocity forecasts were.
    audit: ForecastAudit,
}

impl FilterBuffers {
    /// The free space of this step: the app's [`SceneFreeSpace`], else one derived from the
    /// room and the obstacle entities (sorted by name; a 2 km box when there is no room).
    fn free_space(
        &mut self,
        scene: Option<&SceneFreeSpace>,
        room: Option<&Room>,
        obstacles: &Query<Ref<Obstacle>>,
    ) -> Option<Arc<FreeSpace>> {
        if let Some(s) = scene {
            return Some(s.0.clone());
        }
        let stale = self.derived.is_none()
            || obstacles.iter().len() != self.derived_from
            || obstacles.iter().any(|o| o.is_changed());
        if stale {
            let fallback = Room { min: Vector3::repeat(-1e3), max: Vector3::repeat(1e3) };
            let mut named: Vec<&Obstacle> = obstacles.iter().map(|o| o.into_inner()).collect();
            named.sort_by(|a, b| a.name.cmp(&b.name));
            self.derived = SceneFreeSpace::from_parts(room.unwrap_or(&fallback), named).map(|s| s.0);
            self.derived_from = obstacles.iter().len();
        }
        self.derived.clone()
    }
}

/// One drone's filter problem of this step (the buffer of them is kept between steps).
pub struct Job {
    x: State,
    u_des: Input,
    x_ref: State,
    /// Whether the drone is stopped (frozen by the plant).
    stopped: bool,
}

/// Segments outlining the corridor planes of a few steps of the horizon (a quarter, a half,
/// three quarters, the end): for each plane a small square on its boundary, around the foot of
/// the step's nominal position.
fn corridor_marks(corridors: &[StepCorridor], out: &mut Vec<Vector3<f64>>) {
    out.clear();
    let t = corridors.len();
    for i in [t / 4, t / 2, 3 * t / 4, t].into_iter().filter(|&i| i >= 1) {
        let c = &corridors[i - 1];
        for h in &c.planes {
            let foot = c.center - h.normal * h.slack(&c.center);
            let u =
                h.normal.cross(&if h.normal.z.abs() < 0.9 { Vector3::z() } else { Vector3::x() }).normalize();
            let v = h.normal.cross(&u);
            let corners = [u + v, u - v, -u - v, -u + v].map(|d| foot + d * PLANE_MARK_HALF_M);
            for k in 0..4 {
                out.push(corners[k]);
                out.push(corners[(k + 1) % 4]);
            }
        }
    }
}

/// The journal's sentence for a fallback: "safety filter fell back to the backup plan (step 1)
/// because the QP was infeasible".
fn fallback_message(fallback: FallbackKind, status: FilterStatus) -> String {
    format!("safety filter fell back to {} because {}", fallback.describe(), status.describe())
}

/// Where the filter reads the free space from: the app's [`SceneFreeSpace`], or else the
/// [`Room`] and the [`Obstacle`] entities; and the [`MovingObstacle`]s.
#[derive(bevy_ecs::system::SystemParam)]
pub struct SceneParams<'w, 's> {
    scene: Option<Res<'w, SceneFreeSpace>>,
    room: Option<Res<'w, Room>>,
    obstacles: Query<'w, 's, Ref<'static, Obstacle>>,
    moving: Query<'w, 's, Ref<'static, MovingObstacle>>,
    separation: Option<Res<'w, DroneSeparation>>,
}

/// This step's forecasts of the moving boxes (sorted by name): observed where their script puts
/// them now, with the velocity of the last step. The scripts are copied only when a box was
/// added, changed or removed; otherwise only the observations are updated.
fn forecast_boxes(moving: &Query<Ref<MovingObstacle>>, now_s: f64, dt_s: f64, out: &mut Vec<BoxForecast>) {
    let observe = |m: &MovingObstacle| m.observed(now_s, dt_s);
    let same = moving.iter().len() == out.len()
        && !moving.iter().any(|m| m.is_changed())
        && out.windows(2).all(|w| w[0].script.name < w[1].script.name);
    if same {
        for m in moving {
            let found = out.binary_search_by(|f| f.script.name.as_str().cmp(&m.script.name));
            match found {
                Ok(k) if out[k].prediction == m.prediction => out[k].observed = observe(&m),
                _ => return forecast_boxes_anew(moving, observe, out),
            }
        }
        return;
    }
    forecast_boxes_anew(moving, observe, out);
}

/// [`forecast_boxes`] from scratch.
fn forecast_boxes_anew(
    moving: &Query<Ref<MovingObstacle>>,
    observe: impl Fn(&MovingObstacle) -> (Vector3<f64>, Vector3<f64>),
    out: &mut Vec<BoxForecast>,
) {
    out.clear();
    out.extend(moving.iter().map(|m| BoxForecast {
        script: m.script.clone(),
        prediction: m.prediction,
        observed: observe(&m),
    }));
    out.sort_by(|a, b| a.script.name.cmp(&b.script.name));
}

/// What [`filter_controls`] reads and writes of each drone.
type FilterQuery = (
    &'static Drone,
    &'static MeasuredState,
    &'static DesiredControl,
    Option<&'static Reference>,
    &'static mut SafetyFilter,
    &'static mut FilterStats,
    &'static mut AppliedControl,
    Option<&'static mut Telemetry>,
    Option<&'static MissionStatus>,
    Option<&'static Vehicle>,
);

/// One drone's [`FilterQuery`] item.
type FilterItem<'w> = bevy_ecs::query::QueryItem<'w, 'w, FilterQuery>;

/// For every drone with a [`SafetyFilter`] (in `Drone::index` order): runs the filter in the
/// free space ([`SceneParams`]) on its [`MeasuredState`],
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
    scene: SceneParams,
    threads: Option<Res<DroneThreads>>,
    mut journal: Option<ResMut<Journal>>,
    mut missed: Option<ResMut<ForecastMisses>>,
    mut buffers: Local<FilterBuffers>,
    mut drones: Query<FilterQuery>,
) {
    let space = buffers
        .free_space(scene.scene.as_deref(), scene.room.as_deref(), &scene.obstacles)
        .unwrap_or_else(|| {
            // Invalid geometry (the scenario check refuses it): a room nothing fits in, so that every
            // drone falls back to its certified backup, counted, rather than flying unfiltered.
            if let Some(j) = journal.as_deref_mut() {
                let msg = String::from("filter: invalid room or obstacles; every drone falls back");
                j.push(clock.step, clock.time_s(), None, Severity::Error, msg);
            }
            let nothing = safeflight_filter::Room { min: [0.0; 3], max: [1e-9; 3] };
            Arc::new(FreeSpace::new(nothing, Vec::new()).expect("a valid tiny room"))
        });
    let (step, time_s, dt_s) = (clock.step, clock.time_s(), clock.dt_s);
    let FilterBuffers { jobs, points, forecasts, tracks, priority, audit, .. } = &mut *buffers;
    forecast_boxes(&scene.moving, time_s, dt_s, forecasts);
    let lag = drones.iter().next().map_or(1, |d| d.4.0.settings().horizon);
    for miss in audit.record(forecasts, lag, dt_s) {
        if let Some(j) = journal.as_deref_mut() {
            let msg = format!(
                "the constant-velocity forecast of `{}` missed by {:.3} m at {:.2} s ahead, more than the {:.3} m its acceleration bound allows: the filter's certificate does not hold for it",
                miss.name, miss.error_m, miss.ahead_s, miss.bound_m
            );
            j.push(step, time_s, None, Severity::Warning, msg);
        }
        if let Some(m) = missed.as_deref_mut() {
            m.0.push((time_s, miss));
        }
    }
    let mut items: Vec<_> = drones.iter_mut().collect();
    items.sort_by_key(|item| item.0.index);

    // 1. Each drone's problem: its state, command and reference.
    jobs.clear();
    for (_, measured, desired, reference, .., status, _) in &items {
        let x = measured.0;
        let x_ref = reference.map(|r| r.to_state()).unwrap_or(x);
        let stopped = status.is_some_and(|s| matches!(s.phase, MissionPhase::Stopped(_)));
        jobs.push(Job { x, u_des: desired.0, x_ref, stopped });
    }

    // 2. Solve. Drones kept apart: one after the other by priority, each against the others'
    // tracks (see `predictions`). Otherwise independent: contiguous groups on several threads.
    let separate = items.len() > 1 && scene.separation.is_none_or(|s| s.0);
    let outcomes = if separate {
        let threads = threads.map_or(1, |t| t.0);
        filter_in_priority_order(
            &mut items,
            jobs,
            tracks,
            priority,
            forecasts,
            (&space, time_s, dt_s),
            threads,
        )
    } else {
        let surroundings = Surroundings { now_s: time_s, dt_s, boxes: forecasts, drones: &[], me: 0 };
        let moving: Option<&dyn safeflight_filter::MovingObstacles> =
            if forecasts.is_empty() { None } else { Some(&surroundings) };
        let mut work: Vec<(&mut PredictiveFilter, &Job)> =
            items.iter_mut().map(|item| &mut *item.4.0).zip(jobs.iter()).collect();
        map_in_groups(&mut work, threads.map_or(1, |t| t.0), |(filter, job)| {
            filter.step(&FilterRequest {
                state: &job.x,
                u_des: &job.u_des,
                reference: &job.x_ref,
                free_space: &space,
                moving,
            })
        })
    };

    // 3. Apply in index order.
    for ((drone, _, _, _, filter, stats, applied, telemetry, ..), out) in items.iter_mut().zip(outcomes) {
        let previous = stats.last_status;
        applied.0 = out.u_safe;
        stats.record(&out);
        stats.moving_near_sum += filter.0.moving_near() as u64;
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
                fallback_message(out.fallback.expect("checked"), out.status),
            );
        }
        if let Some(tel) = telemetry {
            tel.set_record(
                "filter",
                step,
                &[
                    ("intervention_n", out.intervention_n.into()),
                    ("intervened", out.intervened.into()),
                    ("status", out.status.name().into()),
                    ("certified", out.status.is_certified().into()),
                    ("iterations", f64::from(out.iterations).into()),
                    ("qp_solves", (out.qp_solves as f64).into()),
                    ("active_set_steps", f64::from(out.active_set_steps).into()),
                    ("wall_solve_us", out.solve_time_us.into()),
                    ("fallback", out.fallback.map_or("None", FallbackKind::name).into()),
                ],
            );
            points.clear();
            points.extend(out.predicted.iter().map(|s| s.position()));
            tel.set_path("predicted_plan", step, points, [1.0, 0.4, 0.0, 1.0]);
            if out.qp_solved {
                corridor_marks(filter.0.corridors(), points);
                tel.set_lines("corridor", step, PathKind::Segments, points, CORRIDOR_RGBA);
            }
        }
    }
}

/// The per-drone scratch of [`filter_in_priority_order`], kept between steps.
#[derive(Default)]
pub struct Priority {
    /// Each drone's [`PredictiveFilter::moving_region`] this step.
    regions: Vec<Aabb>,
    /// Each drone's [`PredictiveFilter::moving_reach_m`] \[m\].
    reach: Vec<f64>,
    /// Each drone's half size as the others see it: radius plus widest tube \[m\].
    extents: Vec<f64>,
    /// Each drone's level (see [`levels_by_reach`]).
    level: Vec<usize>,
}

/// Puts drone `i` one level after every earlier drone `j < i` it can interact with this step,
/// i.e. whose region comes within `reach[i] + extents[j]` of its own (L-infinity gap): the
/// levels of the one-by-one order, so that a level's drones can run in parallel.
///
/// ## Performance note
/// Every pair is tested: `n^2 / 2` box gaps, about 2,000 at 64 drones, a few microseconds a
/// step (the filters' own tests against their neighbours' tracks are look-ups, see
/// `PlanTrack::reach`).
fn levels_by_reach(regions: &[Aabb], reach: &[f64], extents: &[f64], level: &mut Vec<usize>) {
    level.clear();
    level.resize(regions.len(), 0);
    for i in 0..regions.len() {
        for j in 0..i {
            if regions[i].linf_gap_to_box(&regions[j]) < reach[i] + extents[j] {
                level[i] = level[i].max(level[j] + 1);
            }
        }
    }
}

/// The radius of a drone's collision sphere \[m\] (0 without a [`Vehicle`]).
fn radius_of(vehicle: Option<&Vehicle>) -> f64 {
    vehicle.map_or(0.0, |v| v.0.params.collision_radius_m)
}

/// Runs the filters of drones kept apart (see `predictions`): as if one after the other in
/// `Drone::index` order, each against the others' tracks. Drones whose regions cannot interact
/// this step ([`PredictiveFilter::moving_region`] grown by the reach) do not wait for each
/// other: the drones are put in levels (a drone one level after every earlier drone it can
/// interact with) and each level runs on `threads` threads; a drone never sees a track of a
/// drone it cannot interact with, so the results are those of the one-by-one order for any
/// thread count. A drone that certifies a plan publishes it as its track; one that falls back
/// keeps following its last certified plan, which stays its track.
#[allow(clippy::type_complexity)]
fn filter_in_priority_order(
    items: &mut [FilterItem<'_>],
    jobs: &[Job],
    tracks: &mut Vec<PlanTrack>,
    priority: &mut Priority,
    forecasts: &[BoxForecast],
    (space, time_s, dt_s): (&FreeSpace, f64, f64),
    threads: usize,
) -> Vec<safeflight_filter::FilterOutcome> {
    let n = items.len();
    let extent = |item: &FilterItem<'_>| radius_of(item.9) + item.4.0.widest_position_tube_m();
    if tracks.len() != n {
        tracks.clear();
        for (item, job) in items.iter().zip(jobs) {
            let e = if job.stopped { radius_of(item.9) } else { extent(item) };
            tracks.push(PlanTrack::hold(job.x.position(), Vector3::repeat(e)));
        }
    }
    for (k, job) in jobs.iter().enumerate() {
        if job.stopped {
            tracks[k].set_hold(job.x.position(), Vector3::repeat(radius_of(items[k].9)));
        }
    }
    let Priority { regions, reach, extents, level } = priority;
    regions.clear();
    regions.extend(items.iter().zip(jobs).map(|(item, job)| item.4.0.moving_region(&job.x)));
    reach.clear();
    reach.extend(items.iter().map(|item| item.4.0.moving_reach_m()));
    extents.clear();
    extents.extend(items.iter().map(extent));
    levels_by_reach(regions, reach, extents, level);
    let mut outcomes: Vec<Option<safeflight_filter::FilterOutcome>> = (0..n).map(|_| None).collect();
    for l in 0..=level.iter().copied().max().unwrap_or(0) {
        let snapshot: &[PlanTrack] = tracks;
        let mut work: Vec<(usize, &mut PredictiveFilter, &Job)> = items
            .iter_mut()
            .enumerate()
            .filter(|(k, _)| level[*k] == l)
            .map(|(k, item)| (k, &mut *item.4.0, &jobs[k]))
            .collect();
        let solved = map_in_groups(&mut work, threads, |(me, filter, job)| {
            let surroundings =
                Surroundings { now_s: time_s, dt_s, boxes: forecasts, drones: snapshot, me: *me };
            let out = filter.step(&FilterRequest {
                state: &job.x,
                u_des: &job.u_des,
                reference: &job.x_ref,
                free_space: space,
                moving: Some(&surroundings),
            });
            (*me, out)
        });
        drop(work);
        for (me, out) in solved {
            if out.fallback.is_none() && !jobs[me].stopped && !out.predicted.is_empty() {
                let e = extents[me] - items[me].4.0.widest_position_tube_m();
                let tube = items[me].4.0.position_tube();
                let steps = out.predicted.iter().zip(tube).map(|(s, t)| (s.position(), t.add_scalar(e)));
                tracks[me].set(steps);
            }
            outcomes[me] = Some(out);
        }
    }
    // Next step, every track is one step older.
    for t in tracks.iter_mut() {
        t.advance();
    }
    outcomes.into_iter().map(|o| o.expect("every drone is in a level")).collect()
}

#[cfg(test)]
mod test {
    use super::*;
    use bevy_ecs::system::RunSystemOnce;
    use safeflight_core::TelemetryValue;
    use safeflight_core::Vehicle;
    use safeflight_filter::{FilterSettings, PredictiveFilter};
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
        let value = |name: &str| rec.fields.iter().find(|(n, _)| *n == name).unwrap().1;
        let field = |name: &str| value(name).as_f64().unwrap();
        assert!(field("intervention_n") > 1e-3);
        assert_eq!(value("intervened"), TelemetryValue::Flag(true));
        assert_eq!(value("status"), TelemetryValue::Name("SolvedByActiveSet"));
        assert_eq!(value("certified"), TelemetryValue::Flag(true));
        assert_eq!(field("iterations"), 0.0, "the active-set method needs no Clarabel iteration");
        assert!(field("qp_solves") >= 1.0);
        assert!(field("active_set_steps") >= 1.0, "a cold start adds at least the violated row");
        assert!(field("wall_solve_us") > 0.0);
        assert_eq!(value("fallback"), TelemetryValue::Name("None"));
        let (_, path) = tel.paths.iter().find(|(n, _)| *n == "predicted_plan").unwrap();
        // The horizon and the braking tail after it.
        let settings = safeflight_filter::FilterSettings::default();
        assert_eq!(path.points.len(), settings.horizon + settings.tail_steps() + 1);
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
        let message = &journal.entries[0].message;
        assert!(
            message.starts_with("safety filter fell back to a hover hold with no certified plan"),
            "{message}"
        );
        assert!(!message.contains('{') && !message.contains("NoCertifiedPlan"), "{message}");
    }
}
