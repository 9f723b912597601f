//! Fixtures: a two-drone world with the core plugin and the log plugin, and an MCAP reader.
#![allow(dead_code)]

use bevy_app::App;
use bevy_ecs::prelude::*;
use nalgebra::{Vector3, Vector4};
use safeflight_core::Severity;
use safeflight_core::prelude::*;
use safeflight_log::{LogSettings, McapLogPlugin, RunInfo};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Control period \[s\].
pub const DT_S: f64 = 0.02;
/// Step at which cf1 publishes its planned path.
pub const PATH_STEP: u64 = 10;

/// A unique file in the cargo test temp dir.
pub fn temp_path(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    dir.join(format!("safeflight_log_{}_{name}.mcap", std::process::id()))
}

pub fn run_info() -> RunInfo {
    RunInfo {
        scenario_name: "two_drones".into(),
        seed: 42,
        program_version: "0.1.0-test".into(),
        scenario_file_name: "two_drones.ron".into(),
        scenario_text: "(name: \"two_drones\", seed: 42)\n".into(),
        safety_filter: true,
    }
}

/// Moves each drone along a deterministic curve and publishes telemetry and events: stands in
/// for the plant and the controllers.
fn fake_flight(
    clock: Res<SimClock>,
    mut journal: ResMut<Journal>,
    mut drones: Query<(
        &Drone,
        &mut MeasuredState,
        &mut Reference,
        &mut DesiredControl,
        &mut AppliedControl,
        &mut Telemetry,
    )>,
) {
    let (k, t) = (clock.step, clock.time_s());
    for (drone, mut x, mut r, mut u_des, mut u_safe, mut tel) in &mut drones {
        let s = 1.0 + drone.index as f64;
        x.0[0] = s * 0.5 * t;
        x.0[1] = -0.2 * s * t;
        x.0[2] = 1.0 + 0.1 * t;
        x.0[3] = s * 0.5;
        x.0[6] = 0.1 * (3.0 * t).sin();
        x.0[7] = 0.04 * (2.0 * t).cos();
        x.0[8] = 0.15 * s * t;
        x.0[11] = 0.15 * s;
        *r = Reference::hover(Vector3::new(2.0 * s, 0.0, 1.0), 0.0);
        u_des.0 = Vector4::new(0.07, 0.071, 0.072, 0.073) * s;
        u_safe.0 = u_des.0 * 0.99;
        let status = if k % 2 == 0 { "Solved" } else { "SolvedByActiveSet" };
        tel.set_record(
            "filter",
            k,
            &[
                ("slack", (0.001 * k as f64).into()),
                ("active", (k % 2 == 1).into()),
                ("status", status.into()),
            ],
        );
        if k == PATH_STEP && drone.name == "cf1" {
            let pts = [Vector3::new(0.0, 0.0, 1.0), Vector3::new(1.0, 0.5, 1.2), Vector3::new(2.0, 0.0, 1.0)];
            tel.set_path("planned_path", k, &pts, [0.1, 0.9, 0.2, 1.0]);
        }
    }
    if k == 5 {
        journal.push(k, t, Some("cf1"), Severity::Warning, "collision with pillar_a");
    }
    if k == 7 {
        journal.push(k, t, None, Severity::Info, "replanned");
    }
}

/// cf1's start and goal.
pub const CF1_START: [f64; 3] = [0.0, 0.0, 1.0];
pub const CF1_GOAL: [f64; 3] = [4.0, 0.0, 1.0];

/// cf1 has a start, a goal and a vehicle (its scene draws all its marks); cf2 has none of them.
fn spawn_drone(world: &mut World, name: &str, index: usize) {
    let mut drone = world.spawn((
        Drone { name: name.into(), index },
        MeasuredState::default(),
        Reference::default(),
        DesiredControl::default(),
        AppliedControl::default(),
        MissionStatus::default(),
        Collisions::default(),
        Telemetry::default(),
    ));
    if name == "cf1" {
        let mut x0 = safeflight_vehicle::State::zeros();
        x0.fixed_rows_mut::<3>(0).copy_from(&Vector3::from(CF1_START));
        let model = safeflight_vehicle::QuadrotorModel::new(safeflight_vehicle::VehicleParams::crazyflie2());
        drone.insert((
            InitialState(x0),
            Vehicle(std::sync::Arc::new(model)),
            safeflight_mission::Goal { center: Vector3::from(CF1_GOAL), radius_m: 0.2, hold_s: 0.0 },
        ));
    }
}

/// The app: core + log (when `log` is given) + the fake flight; 2 drones (spawned in reverse
/// index order), 2 obstacles, a room.
pub fn build_app(log: Option<(&Path, LogSettings)>) -> App {
    build_app_with(
        log.map(|(path, settings)| McapLogPlugin::create(path, &run_info(), settings).expect("log file")),
    )
}

/// Like [`build_app`], with a log plugin made by the caller (e.g. on a test stream).
pub fn build_app_with(log: Option<McapLogPlugin>) -> App {
    let mut app = App::new();
    app.add_plugins(SimCorePlugin { dt_s: DT_S });
    if let Some(plugin) = log {
        app.add_plugins(plugin);
    }
    app.add_systems(SimStep, fake_flight.in_set(SimSystems::Control));
    app.insert_resource(Room { min: Vector3::new(-1.0, -2.0, 0.0), max: Vector3::new(5.0, 2.0, 3.0) });
    let world = app.world_mut();
    spawn_drone(world, "cf2", 1);
    spawn_drone(world, "cf1", 0);
    world.spawn(Obstacle {
        name: "pillar_b".into(),
        center: Vector3::new(3.0, 1.0, 1.5),
        half_extents: Vector3::new(0.2, 0.2, 1.5),
    });
    world.spawn(Obstacle {
        name: "pillar_a".into(),
        center: Vector3::new(1.5, -1.0, 1.5),
        half_extents: Vector3::new(0.25, 0.1, 1.5),
    });
    app.finish();
    app.cleanup();
    app
}

pub fn run_steps(app: &mut App, steps: u64) {
    for _ in 0..steps {
        app.world_mut().run_schedule(SimStep);
    }
}

/// One message read back.
pub struct Msg {
    pub topic: String,
    pub schema: String,
    pub log_time: u64,
    pub publish_time: u64,
    pub json: serde_json::Value,
}

pub fn read_messages(bytes: &[u8]) -> Vec<Msg> {
    mcap::MessageStream::new(bytes)
        .expect("stream")
        .map(|m| {
            let m = m.expect("message");
            Msg {
                topic: m.channel.topic.clone(),
                schema: m.channel.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default(),
                log_time: m.log_time,
                publish_time: m.publish_time,
                json: serde_json::from_slice(&m.data).expect("json message"),
            }
        })
        .collect()
}

pub fn counts(msgs: &[Msg]) -> BTreeMap<&str, usize> {
    let mut c = BTreeMap::new();
    for m in msgs {
        *c.entry(m.topic.as_str()).or_default() += 1;
    }
    c
}

pub fn on<'a>(msgs: &'a [Msg], topic: &str) -> Vec<&'a Msg> {
    msgs.iter().filter(|m| m.topic == topic).collect()
}

pub fn step_ns(step: u64) -> u64 {
    (step as f64 * DT_S * 1e9).round() as u64
}
