//! System-level tests of the step schedule: set order, clock, and each plugin's systems on a
//! hand-built world with several drones.

mod common;

use bevy_app::App;
use bevy_ecs::prelude::*;
use nalgebra::Vector3;
use safeflight_control::{Lqr, LqrControlPlugin, LqrController, LqrWeights};
use safeflight_core::FilteredCommand;
use safeflight_core::prelude::*;
use safeflight_mission::{FlightStats, Goal, Mission, MissionPlugin, RouteFollower, Waypoint};
use safeflight_physics::{DisturbanceSettings, PhysicsPlugin, PlantBody, PlantSettings};
use safeflight_vehicle::{QuadrotorModel, State, VehicleParams};
use std::sync::Arc;

#[derive(Resource, Default)]
struct Trace(Vec<&'static str>);

fn probe(name: &'static str) -> impl FnMut(ResMut<Trace>) {
    move |mut t: ResMut<Trace>| t.0.push(name)
}

#[test]
fn the_sets_run_in_order_once_per_step_and_the_clock_counts_steps() {
    let mut app = App::empty();
    app.add_plugins(SimCorePlugin { dt_s: 0.02 }).init_resource::<Trace>();
    // Added in reverse to show that the set order, not the insertion order, decides.
    let sets = [
        (SimSystems::Log, "log"),
        (SimSystems::Monitor, "monitor"),
        (SimSystems::Actuate, "actuate"),
        (SimSystems::Filter, "filter"),
        (SimSystems::Control, "control"),
        (SimSystems::Reference, "reference"),
        (SimSystems::Plan, "plan"),
        (SimSystems::Sense, "sense"),
    ];
    for (set, name) in sets {
        app.add_systems(SimStep, probe(name).in_set(set));
    }
    app.finish();
    app.cleanup();
    for _ in 0..3 {
        app.world_mut().run_schedule(SimStep);
    }
    let order = ["sense", "plan", "reference", "control", "filter", "actuate", "monitor", "log"];
    let trace = &app.world().resource::<Trace>().0;
    assert_eq!(trace.len(), 24);
    for chunk in trace.chunks(8) {
        assert_eq!(chunk, order);
    }
    let clock = app.world().resource::<SimClock>();
    assert_eq!(clock.step, 3);
    assert!((clock.time_s() - 0.06).abs() < 1e-15);
    assert_eq!(clock.time_ns(), 60_000_000);
}

fn spawn_drone(world: &mut World, index: usize, start: Vector3<f64>, waypoints: Vec<Waypoint>) -> Entity {
    let model = Arc::new(QuadrotorModel::new(VehicleParams::crazyflie2()));
    let lqr = Lqr::design(&model, &LqrWeights::default(), 0.02).unwrap();
    let mut x0 = State::zeros();
    x0.fixed_rows_mut::<3>(0).copy_from(&start);
    let goal = Goal { center: waypoints.last().unwrap().position, radius_m: 0.05, hold_s: 0.0 };
    let hover = model.hover_input();
    world
        .spawn((
            (
                Drone { name: format!("cf{index}"), index },
                Vehicle(model),
                InitialState(x0),
                MeasuredState(x0),
            ),
            (Reference::hover(start, 0.0), DesiredControl(hover), AppliedControl(hover)),
            (
                LqrController(Arc::new(lqr)),
                Mission::Waypoints(RouteFollower::new(start, 0.0, waypoints, Some(0.5))),
                goal,
            ),
            (MissionStatus::default(), Collisions::default(), FlightStats::default(), Telemetry::default()),
        ))
        .id()
}

fn sim_app() -> App {
    let mut app = App::empty();
    app.add_plugins(SimCorePlugin { dt_s: 0.02 })
        .insert_resource(Room { min: Vector3::new(-3.0, -3.0, -0.1), max: Vector3::new(3.0, 3.0, 3.0) })
        .add_plugins(PhysicsPlugin {
            settings: PlantSettings::default(),
            disturbance: DisturbanceSettings::default(),
            seed: 0,
        })
        .add_plugins((LqrControlPlugin, MissionPlugin));
    app
}

#[test]
fn plant_systems_create_bodies_for_every_drone_and_sense_their_states() {
    let mut app = sim_app();
    let starts = [Vector3::new(0.0, 0.0, 1.0), Vector3::new(1.0, 0.0, 1.0), Vector3::new(-1.0, 1.0, 0.5)];
    let drones: Vec<Entity> = starts
        .iter()
        .enumerate()
        .map(|(i, s)| {
            spawn_drone(app.world_mut(), i, *s, vec![Waypoint { position: *s, yaw: None, hold_s: 100.0 }])
        })
        .collect();
    app.finish();
    app.cleanup();
    for _ in 0..50 {
        app.world_mut().run_schedule(SimStep);
    }
    let world = app.world();
    let mut ids = Vec::new();
    for (e, s) in drones.iter().zip(&starts) {
        ids.push(world.get::<PlantBody>(*e).expect("body created").id);
        let x = &world.get::<MeasuredState>(*e).unwrap().0;
        assert!((x.fixed_rows::<3>(0) - s).norm() < 1e-3, "hovering at its start");
        assert_eq!(world.get::<FlightStats>(*e).unwrap().steps, 50);
    }
    ids.dedup();
    assert_eq!(ids.len(), 3, "one body per drone");
}

#[test]
fn mission_systems_follow_routes_detect_goals_and_end_the_run_when_all_are_done() {
    let mut app = sim_app();
    let a = spawn_drone(
        app.world_mut(),
        0,
        Vector3::new(0.0, 0.0, 1.0),
        vec![Waypoint { position: Vector3::new(0.5, 0.0, 1.0), yaw: None, hold_s: 0.5 }],
    );
    let b = spawn_drone(
        app.world_mut(),
        1,
        Vector3::new(0.0, 1.0, 1.0),
        vec![Waypoint { position: Vector3::new(0.0, 1.5, 1.5), yaw: None, hold_s: 0.5 }],
    );
    app.finish();
    app.cleanup();
    let mut steps = 0;
    while app.world().resource::<RunState>().stop.is_none() {
        app.world_mut().run_schedule(SimStep);
        steps += 1;
        assert!(steps < 1000, "the run must end");
        // The reference moves at the route's speed limit (0.5 m/s).
        let r = app.world().get::<Reference>(a).unwrap();
        assert!(r.velocity.norm() <= 0.5 + 1e-12);
    }
    let world = app.world();
    assert_eq!(world.resource::<RunState>().stop.as_deref(), Some("every drone finished"));
    for e in [a, b] {
        let status = world.get::<MissionStatus>(e).unwrap();
        assert_eq!(status.phase, MissionPhase::Finished);
        assert!(status.reached_goal_at_s.unwrap() > 0.9);
    }
    let journal = world.resource::<Journal>();
    assert_eq!(journal.entries.iter().filter(|e| e.message.starts_with("reached the goal")).count(), 2);
}

#[test]
fn control_system_commands_hover_at_the_reference_and_reacts_to_an_error() {
    let mut world = World::new();
    let e = spawn_drone(
        &mut world,
        0,
        Vector3::new(0.0, 0.0, 1.0),
        vec![Waypoint { position: Vector3::new(0.0, 0.0, 1.0), yaw: None, hold_s: 1.0 }],
    );
    use bevy_ecs::system::RunSystemOnce;
    world.run_system_once(safeflight_control::track_references).unwrap();
    let hover = world.get::<Vehicle>(e).unwrap().0.hover_input();
    assert!((world.get::<DesiredControl>(e).unwrap().0 - hover).norm() < 1e-15);
    // Below the reference: more thrust on every motor, and u_safe follows u_des without a filter.
    world.get_mut::<MeasuredState>(e).unwrap().0[2] = 0.9;
    world.run_system_once(safeflight_control::track_references).unwrap();
    let u = world.get::<DesiredControl>(e).unwrap().0;
    assert!(u.iter().zip(hover.iter()).all(|(a, b)| a > b));
    // u_safe is not the controller's to write: without a filter the pass-through copies it.
    assert_eq!(world.get::<AppliedControl>(e).unwrap().0, hover);
    world.run_system_once(safeflight_core::pass_through_commands).unwrap();
    assert_eq!(world.get::<AppliedControl>(e).unwrap().0, u);
}

/// A drone without a filter: its applied command is its u_des clamped to the motor bounds (what
/// the plant applies, so the log records it); a drone with a filter is left to the filter.
#[test]
fn pass_through_applies_u_des_clamped_to_the_motor_bounds() {
    use bevy_ecs::system::RunSystemOnce;
    let mut world = World::new();
    let start = Vector3::new(0.0, 0.0, 1.0);
    let wp = || vec![Waypoint { position: Vector3::new(0.0, 0.0, 1.0), yaw: None, hold_s: 1.0 }];
    let bare = spawn_drone(&mut world, 0, start, wp());
    let filtered = spawn_drone(&mut world, 1, start, wp());
    world.entity_mut(filtered).insert(FilteredCommand);
    let model = world.get::<Vehicle>(bare).unwrap().0.clone();
    let (lo, hi) = (model.params.motor_thrust_min_n, model.params.motor_thrust_max_n);
    let wild = safeflight_vehicle::Input::new(-1.0, 0.5 * (lo + hi), 2.0 * hi, hi);
    for e in [bare, filtered] {
        world.get_mut::<DesiredControl>(e).unwrap().0 = wild;
    }
    world.run_system_once(safeflight_core::pass_through_commands).unwrap();
    assert_eq!(
        world.get::<AppliedControl>(bare).unwrap().0,
        safeflight_vehicle::Input::new(lo, 0.5 * (lo + hi), hi, hi)
    );
    assert_eq!(world.get::<AppliedControl>(filtered).unwrap().0, model.hover_input(), "left to its filter");
}

/// A non-finite command never reaches the plant silently: the drone is stopped, the journal
/// names it and the run ends with the error.
#[test]
fn a_non_finite_command_is_a_fault_in_the_journal_and_ends_the_run() {
    let mut app = sim_app();
    let start = Vector3::new(0.0, 0.0, 1.0);
    let good =
        spawn_drone(app.world_mut(), 0, start, vec![Waypoint { position: start, yaw: None, hold_s: 9.0 }]);
    let other = Vector3::new(1.0, 0.0, 1.0);
    let bad =
        spawn_drone(app.world_mut(), 1, other, vec![Waypoint { position: other, yaw: None, hold_s: 9.0 }]);
    app.add_systems(
        SimStep,
        (move |mut q: Query<&mut DesiredControl>, clock: Res<SimClock>| {
            if clock.step == 5 {
                q.get_mut(bad).unwrap().0[2] = f64::NAN;
            }
        })
        .in_set(SimSystems::Control)
        .after(safeflight_control::track_references),
    );
    app.finish();
    app.cleanup();
    for _ in 0..10 {
        app.world_mut().run_schedule(SimStep);
    }
    let world = app.world();
    let failure = world.resource::<RunState>().failure.clone().expect("the run failed");
    assert!(failure.contains("non-finite command of drone `cf1` at step 5"), "{failure}");
    let journal = world.resource::<Journal>();
    assert!(
        journal.entries.iter().any(|e| e.drone.as_deref() == Some("cf1") && e.message.contains("non-finite"))
    );
    assert!(world.get::<PlantBody>(bad).unwrap().frozen);
    assert!(!world.get::<PlantBody>(good).unwrap().frozen);
    let x = world.get::<MeasuredState>(bad).unwrap().0;
    assert!(x.iter().all(|v| v.is_finite()), "the frozen drone's state stays finite: {x:?}");
}
