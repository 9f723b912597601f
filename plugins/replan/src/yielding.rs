//! The deadlock-resolution system: reads every drone, runs [`crate::detour::step_yields`],
//! and switches the goal of each drone that yields or returns.

use crate::PlannedFlight;
use crate::detour::{Agent, Release, YieldEvent, YieldSettings, YieldState, step_yields};
use bevy_ecs::prelude::*;
use nalgebra::Vector3;
use safeflight_core::{
    Drone, Journal, MeasuredState, MissionStatus, Reference, RouteDetour, Severity, SimClock, Telemetry,
    Vehicle,
};
use safeflight_planner::PlanningWorld;
use std::sync::Arc;

/// A planning drone's yields: its state, its own goal while it flies a detour, and counts for
/// the summary. [`resolve_deadlocks`] is its only writer.
#[derive(Component, Clone, Debug, PartialEq)]
pub struct Yielding {
    /// The drone's own goal \[m\] (the [`PlannedFlight::goal`] while it is not yielding).
    pub own_goal: Vector3<f64>,
    /// The state at the latest step.
    pub state: YieldState,
    /// Yields begun (each with one detour).
    pub yields: u64,
    /// Time spent yielding \[s\] (an open yield up to the latest step).
    pub yield_s: f64,
    /// Yields ended, by reason: detour reached, blocker passed, timeout.
    pub ended: [u64; 3],
}

impl Yielding {
    /// A drone flying to `own_goal` \[m\] that has not yielded yet.
    pub fn new(own_goal: Vector3<f64>) -> Self {
        Self { own_goal, state: YieldState::Free, yields: 0, yield_s: 0.0, ended: [0; 3] }
    }

    /// Whether it is yielding at the latest step.
    pub fn is_yielding(&self) -> bool {
        matches!(self.state, YieldState::Yielding(_))
    }
}

/// What a drone flying a waypoint route needs to yield to a parked drone on its line: its
/// configuration space, to choose the detour in (see [`crate::detour`]). With a [`Yielding`]
/// and a [`RouteDetour`], which [`resolve_deadlocks`] sets while it yields.
#[derive(Component, Clone, Debug)]
pub struct RouteWorld(pub Arc<PlanningWorld>);

/// Points `flight` at `goal`: the next replan (this step, [`crate::replan_paths`] runs
/// after this system) plans there cold from where the drone is, and is adopted.
fn retarget(flight: &mut PlannedFlight, goal: Vector3<f64>) {
    flight.goal = goal;
    flight.path.clear();
    flight.trajectory = None;
}

/// How a yielding drone flies: its planner, or its waypoint route.
enum Flier<'a> {
    Planned(&'a mut PlannedFlight),
    Route(&'a PlanningWorld, &'a mut RouteDetour),
}

impl Flier<'_> {
    /// The goal flown to now (the detour while yielding) \[m\], for the telemetry.
    fn goal(&self, reference: &Reference) -> Vector3<f64> {
        match self {
            Flier::Planned(flight) => flight.goal,
            Flier::Route(_, detour) => detour.0.unwrap_or(reference.position),
        }
    }

    /// Flies to `goal` (a detour or, after one, its own goal).
    fn fly_to(&mut self, goal: Vector3<f64>, detour: bool) {
        match self {
            Flier::Planned(flight) => retarget(flight, goal),
            Flier::Route(_, route) => route.0 = detour.then_some(goal),
        }
    }
}

/// Every step, in the drones' priority order ([`Drone::index`]): a blocked drone that has
/// waited long enough yields with a detour, a yielding drone whose blocker has passed returns
/// to its own goal (see [`crate::detour`]). A planning drone's detour is its planner's goal; a
/// waypoint route's (a drone with a [`RouteWorld`], which yields to parked drones only) is its
/// [`RouteDetour`], and its own goal is where its route's reference is. Journals each change
/// and writes the telemetry record `yield` (`yielding`, `to`: the blocker's index or -1,
/// `goal_x`, `goal_y`, `goal_z`: the goal flown to now, the detour while yielding \[m\]) of
/// every drone with a [`Yielding`].
#[allow(clippy::type_complexity)]
pub fn resolve_deadlocks(
    settings: Res<YieldSettings>,
    clock: Res<SimClock>,
    mut journal: ResMut<Journal>,
    mut drones: Query<(
        &Drone,
        &MeasuredState,
        &Vehicle,
        &MissionStatus,
        &Reference,
        (Option<&mut PlannedFlight>, Option<&RouteWorld>, Option<&mut RouteDetour>),
        Option<&mut Yielding>,
        Option<&mut Telemetry>,
    )>,
) {
    let t = clock.time_s();
    let mut items: Vec<_> = drones
        .iter_mut()
        .map(|(drone, x, vehicle, status, reference, (flight, route, detour), yielding, telemetry)| {
            let flier = match (flight, route, detour) {
                (Some(flight), _, _) => Some(Flier::Planned(flight.into_inner())),
                (None, Some(route), Some(detour)) => Some(Flier::Route(&route.0, detour.into_inner())),
                _ => None,
            };
            (drone, x, vehicle, status, reference, flier, yielding, telemetry)
        })
        .collect();
    items.sort_by_key(|item| item.0.index);
    let events = {
        let agents: Vec<Agent> = items
            .iter()
            .map(|(_, x, vehicle, status, reference, flier, yielding, _)| {
                let parked = status.is_done() || status.reached_goal_at_s.is_some();
                let yielding = yielding.as_deref();
                let (goal, route, world, parked_only) = match (flier, yielding) {
                    (Some(Flier::Planned(f)), Some(y)) => {
                        (y.own_goal, f.path.as_slice(), Some(&*f.world), false)
                    }
                    (Some(Flier::Route(world, _)), Some(y)) => {
                        let goal = if y.is_yielding() { y.own_goal } else { reference.position };
                        (goal, &[][..], Some(*world), true)
                    }
                    _ => (reference.position, &[][..], None, false),
                };
                Agent {
                    position: x.0.fixed_rows::<3>(0).into_owned(),
                    velocity: x.0.fixed_rows::<3>(3).into_owned(),
                    radius_m: vehicle.0.params.collision_radius_m,
                    goal,
                    route,
                    parked,
                    parked_only,
                    world: world.filter(|_| !parked),
                }
            })
            .collect();
        let mut states: Vec<YieldState> =
            items.iter().map(|item| item.6.as_deref().map_or(YieldState::Free, |y| y.state)).collect();
        let events = step_yields(&agents, &mut states, t, &settings);
        let goals: Vec<Vector3<f64>> = agents.iter().map(|a| a.goal).collect();
        drop(agents);
        for ((item, state), goal) in items.iter_mut().zip(states).zip(goals) {
            if let Some(yielding) = item.6.as_deref_mut() {
                // A route's own goal is where its reference was when it began to yield.
                if matches!(item.5, Some(Flier::Route(..))) && !yielding.is_yielding() {
                    yielding.own_goal = goal;
                }
                yielding.state = state;
            }
        }
        events
    };
    for (i, event) in events {
        let names = |k: usize| items[k].0.name.clone();
        let blocker_name = match event {
            YieldEvent::Began(d) => names(d.to),
            YieldEvent::Ended { to, .. } => names(to),
        };
        let (drone, _, _, _, _, flier, yielding, _) = &mut items[i];
        let (Some(flier), Some(yielding)) = (flier.as_mut(), yielding.as_deref_mut()) else {
            continue;
        };
        let message = match event {
            YieldEvent::Began(d) => {
                yielding.yields += 1;
                flier.fly_to(d.point, true);
                let p = d.point;
                format!("yields to {blocker_name}: detour to ({:.2}, {:.2}, {:.2})", p.x, p.y, p.z)
            }
            YieldEvent::Ended { after_s, why, .. } => {
                yielding.ended[match why {
                    Release::Reached => 0,
                    Release::Passed => 1,
                    Release::Timeout => 2,
                }] += 1;
                flier.fly_to(yielding.own_goal, false);
                format!("back to its goal after yielding {after_s:.1} s to {blocker_name} ({})", why.name())
            }
        };
        journal.push(clock.step, t, Some(&drone.name), Severity::Info, message);
    }
    for (_, _, _, _, reference, flier, yielding, telemetry) in &mut items {
        let (Some(flier), Some(yielding), Some(telemetry)) =
            (flier.as_ref(), yielding.as_deref_mut(), telemetry.as_deref_mut())
        else {
            continue;
        };
        let to = match yielding.state {
            YieldState::Yielding(d) => {
                yielding.yield_s += clock.dt_s;
                d.to as f64
            }
            _ => -1.0,
        };
        let goal = flier.goal(reference);
        telemetry.set_record(
            "yield",
            clock.step,
            &[
                ("yielding", yielding.is_yielding().into()),
                ("to", to.into()),
                ("goal_x", goal.x.into()),
                ("goal_y", goal.y.into()),
                ("goal_z", goal.z.into()),
            ],
        );
    }
}
