//! Mission systems: references from routes, monitoring, the end of the run.

use crate::{AngleBounds, CollisionPolicy, FlightStats, RouteFollower};
use bevy_app::{App, Plugin};
use bevy_ecs::prelude::*;
use nalgebra::Vector3;
use safeflight_core::{
    Collisions, Drone, Journal, MeasuredState, MissionPhase, MissionStatus, Reference, RunState, Severity,
    SimClock, SimStep, SimSystems,
};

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
/// [`SimSystems::Monitor`]). Inserts default [`AngleBounds`] and [`CollisionPolicy`] unless the
/// app already has them.
pub struct MissionPlugin;

impl Plugin for MissionPlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<AngleBounds>()
            .init_resource::<CollisionPolicy>()
            .add_systems(SimStep, follow_missions.in_set(SimSystems::Reference))
            .add_systems(SimStep, (monitor_flights, finish_runs).chain().in_set(SimSystems::Monitor));
    }
}

/// Writes the reference of the current step (time `t_k`) from each waypoint route, then
/// advances the route to `t_k + dt`.
pub fn follow_missions(clock: Res<SimClock>, mut drones: Query<(&mut Mission, &mut Reference)>) {
    for (mut mission, mut reference) in &mut drones {
        if let Mission::Waypoints(route) = &mut *mission {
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

/// Ends the run once every drone is finished or stopped.
pub fn finish_runs(mut run: ResMut<RunState>, drones: Query<&MissionStatus>) {
    if !drones.is_empty() && drones.iter().all(MissionStatus::is_done) {
        run.request_stop("every drone finished");
    }
}
