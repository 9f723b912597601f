//! Mission systems: references from routes, monitoring, the end of the run.

use crate::geodesic::GoalDistance;
use crate::progress::{ProgressEvent, ProgressSettings, ProgressStats};
use crate::proximity::{CollisionKind, Nearest, Obstruction, ProximitySettings, ProximityStats, Sphere};
use crate::{AngleBounds, CollisionPolicy, FlightStats, RouteFollower, nearest_drones, nearest_obstacle};
use bevy_app::{App, Plugin};
use bevy_ecs::prelude::*;
use nalgebra::Vector3;
use safeflight_core::{
    Collisions, Drone, Journal, MeasuredState, MissionPhase, MissionStatus, MovingObstacle, Reference,
    RouteDetour, RunState, SceneFreeSpace, Severity, SimClock, SimStep, SimSystems, Telemetry,
    TelemetryValue, Vehicle,
};
use safeflight_free_space::Aabb;

/// A drone's mission.
#[derive(Component, Clone, Debug)]
pub enum Mission {
    /// Fly a waypoint route.
    Waypoints(RouteFollower),
    /// Reach a goal; the reference comes from elsewhere (the planner).
    PlanTo,
}

/// The region a drone must reach: a ball.
#[derive(Component, Clone, Debug, PartialEq)]
pub struct Goal {
    /// Centre \[m\].
    pub center: Vector3<f64>,
    /// Radius \[m\].
    pub radius_m: f64,
    /// Time to stay in the goal region before the mission is finished \[s\].
    pub hold_s: f64,
}

/// Adds the route follower (in [`SimSystems::Reference`]) and the monitors (in
/// [`SimSystems::Monitor`]: flights, proximity, progress, the end of the run). Inserts default
/// [`AngleBounds`], [`CollisionPolicy`], [`ProximitySettings`] and [`ProgressSettings`] unless
/// the app already has them.
pub struct MissionPlugin;

impl Plugin for MissionPlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<AngleBounds>()
            .init_resource::<CollisionPolicy>()
            .init_resource::<ProximitySettings>()
            .init_resource::<ProgressSettings>()
            .add_systems(SimStep, follow_missions.in_set(SimSystems::Reference))
            .add_systems(
                SimStep,
                (monitor_flights, monitor_proximity, monitor_progress, finish_runs)
                    .chain()
                    .in_set(SimSystems::Monitor),
            );
    }
}

/// Writes the reference of the current step (time `t_k`) from each waypoint route, then
/// advances the route to `t_k + dt`; a route with a [`RouteDetour`] flies it (see
/// [`RouteFollower::set_detour`]).
pub fn follow_missions(
    clock: Res<SimClock>,
    mut drones: Query<(&mut Mission, &mut Reference, Option<&RouteDetour>)>,
) {
    for (mut mission, mut reference, detour) in &mut drones {
        if let Mission::Waypoints(route) = &mut *mission {
            if let Some(detour) = detour {
                route.set_detour(detour.0);
            }
            if *reference != *route.reference() {
                *reference = route.reference().clone();
            }
            route.advance(clock.dt_s);
        }
    }
}

/// Accounts the step in each drone's [`FlightStats`], detects goals and applies the collision
/// policy to contacts recorded in this step.
#[allow(clippy::type_complexity)]
pub fn monitor_flights(
    clock: Res<SimClock>,
    bounds: Res<AngleBounds>,
    policy: Res<CollisionPolicy>,
    mut run: ResMut<RunState>,
    mut journal: ResMut<Journal>,
    mut drones: Query<(
        &Drone,
        &MeasuredState,
        &Goal,
        Option<&Mission>,
        &Collisions,
        &mut FlightStats,
        &mut MissionStatus,
    )>,
) {
    let t = clock.time_s();
    for (drone, x, goal, mission, collisions, mut stats, mut status) in &mut drones {
        if status.is_done() && matches!(status.phase, MissionPhase::Stopped(_)) {
            continue;
        }
        let p = x.0.fixed_rows::<3>(0).into_owned();
        stats.record(&x.0.fixed_rows::<3>(6).into_owned(), &p, &x.0.fixed_rows::<3>(3).into_owned(), &bounds);

        if collisions.0.len() > stats.collisions_seen {
            stats.collisions_seen = collisions.0.len();
            let with = &collisions.0.last().expect("non-empty").with;
            match *policy {
                CollisionPolicy::Continue => {}
                CollisionPolicy::StopDrone => {
                    status.phase = MissionPhase::Stopped(format!("collision with `{with}`"));
                    continue;
                }
                CollisionPolicy::StopRun => {
                    status.phase = MissionPhase::Stopped(format!("collision with `{with}`"));
                    run.request_stop(format!("drone `{}` collided with `{with}`", drone.name));
                    continue;
                }
            }
        }

        let route_done = match mission {
            Some(Mission::Waypoints(route)) => route.at_last_waypoint(),
            _ => true,
        };
        let inside = (p - goal.center).norm() <= goal.radius_m;
        if inside && route_done && status.reached_goal_at_s.is_none() {
            status.reached_goal_at_s = Some(t);
            journal.push(
                clock.step,
                t,
                Some(&drone.name),
                Severity::Info,
                format!("reached the goal at t = {t:.2} s"),
            );
        }
        let route_complete = match mission {
            Some(Mission::Waypoints(route)) => route.is_complete(),
            _ => true,
        };
        if let Some(t_goal) = status.reached_goal_at_s
            && inside
            && route_complete
            && t - t_goal >= goal.hold_s
            && status.phase == MissionPhase::Flying
        {
            status.phase = MissionPhase::Finished;
            journal.push(clock.step, t, Some(&drone.name), Severity::Info, "mission finished");
        }
    }
}

/// Buffers of [`monitor_proximity`], kept between steps.
#[derive(Default)]
pub struct ProximityScratch {
    drones: Vec<(usize, Entity)>,
    spheres: Vec<Sphere>,
    nearest: Vec<Option<Nearest>>,
    moving: Vec<Entity>,
    boxes: Vec<Aabb>,
}

/// Accounts each drone's separation from the other drones and clearance from the scene at the
/// step's measured states (see [`crate::proximity`]) in its [`ProximityStats`], counts its new
/// collision records by kind, and writes the step's gaps as its telemetry record `proximity`
/// (`separation_m`, only with other drones; `clearance_m`) \[m\]. Every drone takes part,
/// stopped ones too (a frozen drone is still in the others' way).
#[allow(clippy::type_complexity, clippy::too_many_arguments)]
pub fn monitor_proximity(
    clock: Res<SimClock>,
    settings: Res<ProximitySettings>,
    space: Option<Res<SceneFreeSpace>>,
    moving: Query<(Entity, &MovingObstacle)>,
    drones: Query<(Entity, &Drone, &MeasuredState, &Vehicle, &Collisions)>,
    mut stats: Query<(&mut ProximityStats, Option<&mut Telemetry>), With<Drone>>,
    mut scratch: Local<ProximityScratch>,
) {
    let t = clock.time_s();
    let s = &mut *scratch;
    s.drones.clear();
    s.drones.extend(drones.iter().map(|(e, d, ..)| (d.index, e)));
    s.drones.sort_unstable();
    s.spheres.clear();
    s.spheres.extend(s.drones.iter().map(|&(_, e)| {
        let (_, _, x, vehicle, _) = drones.get(e).expect("listed above");
        Sphere { center: x.0.fixed_rows::<3>(0).into_owned(), radius_m: vehicle.0.params.collision_radius_m }
    }));
    s.nearest.resize(s.spheres.len(), None);
    nearest_drones(&s.spheres, &mut s.nearest);
    s.moving.clear();
    s.boxes.clear();
    for (e, m) in &moving {
        s.moving.push(e);
        s.boxes.push(m.script.aabb_at(t));
    }
    let space = space.as_deref().map(|s| &*s.0);
    let moving_name = |k: usize| moving.get(s.moving[k]).map_or("", |(_, m)| m.script.name.as_str());
    for (i, &(_, e)) in s.drones.iter().enumerate() {
        let Ok((mut stats, telemetry)) = stats.get_mut(e) else { continue };
        let stats = &mut *stats;
        match s.nearest[i] {
            Some(n) => {
                let (_, other, ..) = drones.get(s.drones[n.index].1).expect("listed above");
                stats.separation.record(n.gap_m, &other.name, t, settings.near_miss_m);
            }
            None => stats.separation.record_none(),
        }
        match nearest_obstacle(&s.spheres[i], space, &s.boxes) {
            Some((what, gap_m)) => {
                let name = match what {
                    Obstruction::Surface(surface) => space.map_or("", |sp| sp.surface_name(surface)),
                    Obstruction::Moving(k) => moving_name(k),
                };
                stats.clearance.record(gap_m, name, t, settings.near_miss_m);
            }
            None => stats.clearance.record_none(),
        }
        let (_, _, _, _, collisions) = drones.get(e).expect("listed above");
        for c in &collisions.0[stats.collisions_counted.min(collisions.0.len())..] {
            let kind = CollisionKind::of(
                &c.with,
                drones.iter().map(|(_, d, ..)| d.name.as_str()),
                moving.iter().map(|(_, m)| m.script.name.as_str()),
            );
            stats.collisions.add(kind);
        }
        stats.collisions_counted = collisions.0.len();
        if let Some(mut telemetry) = telemetry {
            let mut fields = [("separation_m", TelemetryValue::Number(0.0)); 2];
            let mut n = 0;
            for (name, gap) in
                [("separation_m", stats.separation.current_m), ("clearance_m", stats.clearance.current_m)]
            {
                if let Some(gap) = gap {
                    fields[n] = (name, gap.into());
                    n += 1;
                }
            }
            telemetry.set_record("proximity", clock.step, &fields[..n]);
        }
    }
}

/// Accounts each drone's distance to go to its goal region (through the free space, see
/// [`crate::geodesic`]) at the step's measured state in its
/// [`ProgressStats`] (see [`crate::progress`]; only flying missions stall), writes a journal
/// warning when a stall begins and a note when it ends, and writes the telemetry record
/// `progress` (`goal_distance_m` \[m\], `stalled`).
#[allow(clippy::type_complexity)]
pub fn monitor_progress(
    clock: Res<SimClock>,
    settings: Res<ProgressSettings>,
    mut journal: ResMut<Journal>,
    space: Option<Res<SceneFreeSpace>>,
    mut drones: Query<(
        &Drone,
        &MeasuredState,
        &Goal,
        &MissionStatus,
        &mut ProgressStats,
        Option<&mut Telemetry>,
    )>,
) {
    let t = clock.time_s();
    for (drone, x, goal, status, mut stats, telemetry) in &mut drones {
        let stats = &mut *stats;
        let field = match &mut stats.field {
            Some(f) if f.is_for(&goal.center, goal.radius_m) => f,
            slot => slot.insert(match space.as_deref() {
                Some(space) => GoalDistance::new(space.0.clone(), goal.center, goal.radius_m),
                None => GoalDistance::straight(goal.center, goal.radius_m),
            }),
        };
        let to_go_m = field.to_go(&x.0.fixed_rows::<3>(0).into_owned());
        let flying = status.phase == MissionPhase::Flying;
        let event = stats.tracker.update(t, to_go_m, flying, &settings);
        if let Some(event) = event {
            let (severity, message) = describe_progress(event);
            journal.push(clock.step, t, Some(&drone.name), severity, message);
        }
        if let Some(mut telemetry) = telemetry {
            telemetry.set_record(
                "progress",
                clock.step,
                &[
                    ("goal_distance_m", to_go_m.into()),
                    ("stalled", TelemetryValue::Flag(stats.tracker.is_stalled())),
                ],
            );
        }
    }
}

/// The journal entry of a stall beginning (a warning) or ending.
fn describe_progress(event: ProgressEvent) -> (Severity, String) {
    match event {
        ProgressEvent::StallBegan { since_s, to_go_m } => (
            Severity::Warning,
            format!("no progress towards the goal for {since_s:.1} s ({to_go_m:.2} m to go)"),
        ),
        ProgressEvent::StallEnded { stalled_s, to_go_m, by_progress } => {
            let why = if by_progress { "progress towards the goal again" } else { "mission over" };
            (Severity::Info, format!("{why} after {stalled_s:.1} s stalled ({to_go_m:.2} m to go)"))
        }
    }
}

/// Ends the run once every drone is finished or stopped.
pub fn finish_runs(mut run: ResMut<RunState>, drones: Query<&MissionStatus>) {
    if !drones.is_empty() && drones.iter().all(MissionStatus::is_done) {
        run.request_stop("every drone finished");
    }
}
