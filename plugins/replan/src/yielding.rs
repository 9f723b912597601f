//! The deadlock-resolution system: reads every drone, runs [`crate::detour::step_yields`],
//! and switches the goal of each drone that yields or returns.

use crate::PlannedFlight;
use crate::detour::{Agent, Release, YieldEvent, YieldSettings, YieldState, step_yields};
use bevy_ecs::prelude::*;
use nalgebra::Vector3;
use safeflight_core::{
    Drone, Journal, MeasuredState, MissionStatus, Reference, Severity, SimClock, Telemetry, Vehicle,
};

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

/// Points `flight` at `goal` \[m\]: the next replan (this step, [`crate::replan_paths`] runs
/// after this system) plans there cold from where the drone is, and is adopted.
fn retarget(flight: &mut PlannedFlight, goal: Vector3<f64>) {
    flight.goal = goal;
    flight.path.clear();
    flight.trajectory = None;
}

/// Every step, in the drones' priority order ([`Drone::index`]): a blocked drone that has
/// waited long enough yields with a detour, a yielding drone whose blocker has passed returns
/// to its own goal (see [`crate::detour`]). Journals each change and writes the telemetry
/// record `yield` (`yielding`, `to`: the blocker's index or -1, `goal_x`, `goal_y`, `goal_z`:
/// the goal flown to now, the detour while yielding \[m\]) of every drone with a [`Yielding`].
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
        Option<&mut PlannedFlight>,
        Option<&mut Yielding>,
        Option<&mut Telemetry>,
    )>,
) {
    let t = clock.time_s();
    let mut items: Vec<_> = drones.iter_mut().collect();
    items.sort_by_key(|item| item.0.index);
    let events = {
        let agents: Vec<Agent> = items
            .iter()
            .map(|(_, x, vehicle, status, reference, flight, yielding, _)| {
                let parked = status.is_done() || status.reached_goal_at_s.is_some();
                let planning = flight.as_deref().zip(yielding.as_deref());
                Agent {
                    position: x.0.fixed_rows::<3>(0).into_owned(),
                    velocity: x.0.fixed_rows::<3>(3).into_owned(),
                    radius_m: vehicle.0.params.collision_radius_m,
                    goal: planning.map_or(reference.position, |(_, y)| y.own_goal),
                    route: flight.as_deref().map_or(&[], |f| f.path.as_slice()),
                    parked,
                    world: planning.filter(|_| !parked).map(|(f, _)| &*f.world),
                }
            })
            .collect();
        let mut states: Vec<YieldState> =
            items.iter().map(|item| item.6.as_deref().map_or(YieldState::Free, |y| y.state)).collect();
        let events = step_yields(&agents, &mut states, t, &settings);
        for (item, state) in items.iter_mut().zip(states) {
            if let Some(yielding) = item.6.as_deref_mut() {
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
        let (drone, _, _, _, _, flight, yielding, _) = &mut items[i];
        let (Some(flight), Some(yielding)) = (flight.as_deref_mut(), yielding.as_deref_mut()) else {
            continue;
        };
        let message = match event {
            YieldEvent::Began(d) => {
                yielding.yields += 1;
                retarget(flight, d.point);
                let p = d.point;
                format!("yields to {blocker_name}: detour to ({:.2}, {:.2}, {:.2})", p.x, p.y, p.z)
            }
            YieldEvent::Ended { after_s, why, .. } => {
                yielding.ended[match why {
                    Release::Reached => 0,
                    Release::Passed => 1,
                    Release::Timeout => 2,
                }] += 1;
                retarget(flight, yielding.own_goal);
                format!("back to its goal after yielding {after_s:.1} s to {blocker_name} ({})", why.name())
            }
        };
        journal.push(clock.step, t, Some(&drone.name), Severity::Info, message);
    }
    for (_, _, _, _, _, flight, yielding, telemetry) in &mut items {
        let (Some(flight), Some(yielding), Some(telemetry)) =
            (flight.as_deref(), yielding.as_deref_mut(), telemetry.as_deref_mut())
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
        let goal = flight.goal;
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
