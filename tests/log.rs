//! The MCAP log of a whole run, read back with the `mcap` crate.

mod common;

use safeflight::RunOptions;
use std::collections::BTreeMap;

fn read(path: &std::path::Path) -> Vec<u8> {
    std::fs::read(path).unwrap()
}

#[test]
fn paper_maze_log_has_the_channels_schemas_counts_and_time_stamps() {
    let dir = common::TempDir::new("log");
    let path = dir.path("run.mcap");
    let s = common::run(
        common::builtin("paper_maze_waypoints"),
        &RunOptions { log_path: Some(path.clone()), ..Default::default() },
    );
    assert_eq!(s.log_path.as_deref(), Some(path.as_path()));
    assert!(s.log_error.is_none());
    let bytes = read(&path);
    let summary = mcap::Summary::read(&bytes).unwrap().expect("indexed file has a summary");
    let stats = summary.stats.as_ref().expect("statistics");
    let mut by_topic: BTreeMap<String, (String, String, u64)> = BTreeMap::new();
    for (id, ch) in &summary.channels {
        let schema = ch.schema.as_ref().expect("every channel has a schema");
        let count = stats.channel_message_counts.get(id).copied().unwrap_or(0);
        by_topic.insert(ch.topic.clone(), (schema.name.clone(), schema.encoding.clone(), count));
        assert_eq!(ch.message_encoding, "json");
        assert!(!String::from_utf8_lossy(&schema.data).contains("$ref"));
    }
    let steps = s.steps;
    let expect = [
        ("/tf", "foxglove.FrameTransform", steps),
        ("/cf1/state", "safeflight.State", steps),
        ("/cf1/reference", "safeflight.Reference", steps),
        ("/cf1/u_des", "safeflight.MotorThrusts", steps),
        ("/cf1/u_safe", "safeflight.MotorThrusts", steps),
    ];
    for (topic, schema, count) in expect {
        let (name, enc, n) = by_topic.get(topic).unwrap_or_else(|| panic!("missing {topic}: {by_topic:?}"));
        assert_eq!(name, schema);
        assert_eq!(enc, "jsonschema");
        assert_eq!(*n, count, "{topic}");
    }
    let (scene_schema, _, scenes) = &by_topic["/scene"];
    assert_eq!(scene_schema, "foxglove.SceneUpdate");
    // Re-published every second of simulated time.
    assert_eq!(*scenes, steps.div_ceil(50), "{steps} steps: {by_topic:?}");
    // Goal reached + mission finished, as foxglove.Log.
    assert_eq!(by_topic["/events"].0, "foxglove.Log");
    assert!(by_topic["/events"].2 >= 2);

    // Time stamps: simulation time, step x 20 ms, monotone per channel.
    let mut last: BTreeMap<String, u64> = BTreeMap::new();
    let mut max_time = 0;
    for msg in mcap::MessageStream::new(&bytes).unwrap() {
        let msg = msg.unwrap();
        assert_eq!(msg.log_time, msg.publish_time);
        assert_eq!(msg.log_time % 20_000_000, 0, "{}", msg.channel.topic);
        let prev = last.insert(msg.channel.topic.clone(), msg.log_time);
        assert!(prev.is_none_or(|p| p <= msg.log_time));
        max_time = max_time.max(msg.log_time);
        if msg.channel.topic == "/cf1/state" {
            let v: serde_json::Value = serde_json::from_slice(&msg.data).unwrap();
            for f in ["x", "y", "z", "vx", "roll", "pitch", "yaw", "p", "q", "r"] {
                assert!(v[f].is_number(), "{f} in {v}");
            }
        }
    }
    assert_eq!(max_time, (steps - 1) * 20_000_000);

    // Metadata and the scenario file as an attachment.
    let meta = summary.metadata_indexes.iter().find(|m| m.name == "safeflight").expect("metadata record");
    let meta = mcap::read::metadata(&bytes, meta).unwrap();
    assert_eq!(meta.metadata["scenario"], "paper_maze_waypoints");
    assert_eq!(meta.metadata["seed"], "1");
    let filtered = common::builtin("paper_maze_waypoints").scenario.filter.enabled;
    assert_eq!(meta.metadata["safety_filter"], if filtered { "on" } else { "off" });
    assert!(meta.metadata["version"].contains(env!("CARGO_PKG_VERSION")));
    let att = summary.attachment_indexes.first().expect("attachment");
    let att = mcap::read::attachment(&bytes, att).unwrap();
    assert_eq!(att.name, "paper_maze_waypoints.ron");
    assert_eq!(att.data.as_ref(), include_bytes!("../scenarios/paper_maze_waypoints.ron"));
}

#[test]
fn two_runs_with_one_seed_write_byte_identical_logs() {
    let dir = common::TempDir::new("det");
    let (a, b) = (dir.path("a.mcap"), dir.path("b.mcap"));
    common::run(
        common::builtin("two_drones"),
        &RunOptions { log_path: Some(a.clone()), ..Default::default() },
    );
    common::run(
        common::builtin("two_drones"),
        &RunOptions { log_path: Some(b.clone()), ..Default::default() },
    );
    let (a, b) = (read(&a), read(&b));
    assert!(a.len() > 10_000);
    assert!(a == b, "logs differ");
}

#[test]
fn runs_with_the_planner_in_the_loop_also_write_byte_identical_logs() {
    let dir = common::TempDir::new("det-plan");
    let (a, b) = (dir.path("a.mcap"), dir.path("b.mcap"));
    for p in [&a, &b] {
        let options = RunOptions { log_path: Some(p.clone()), duration_s: Some(4.0), ..Default::default() };
        common::run(common::builtin("paper_maze"), &options);
    }
    let (a, b) = (read(&a), read(&b));
    assert!(a == b, "logs differ");
    // The planner's record is there, without its wall-clock field.
    let summary = mcap::Summary::read(&a).unwrap().unwrap();
    let ch = summary.channels.values().find(|c| c.topic == "/cf1/planner").expect("planner channel");
    let schema = String::from_utf8_lossy(&ch.schema.as_ref().unwrap().data).into_owned();
    assert!(schema.contains("cost_m") && !schema.contains("wall_plan_ms"), "{schema}");
}

#[test]
fn a_run_that_fails_part_way_still_leaves_a_readable_log() {
    use bevy_ecs::prelude::*;
    use safeflight_core::{SimClock, SimStep, SimSystems};
    let dir = common::TempDir::new("fail");
    let path = dir.path("fail.mcap");
    let options = RunOptions { log_path: Some(path.clone()), ..Default::default() };
    let mut sim = safeflight::Simulation::new(common::builtin("paper_maze"), &options).unwrap();
    // A system that breaks at step 30, as a bug in a plugin would.
    sim.app_mut().add_systems(
        SimStep,
        (|clock: Res<SimClock>| assert!(clock.step < 30, "injected failure")).in_set(SimSystems::Control),
    );
    let summary =
        sim.run(&std::sync::atomic::AtomicBool::new(false), std::time::Duration::from_secs(60), &mut |_| {});
    assert!(!summary.completed);
    assert!(
        summary.end.contains("internal error at step 30") && summary.end.contains("injected failure"),
        "{}",
        summary.end
    );
    let bytes = std::fs::read(&path).unwrap();
    let s = mcap::Summary::read(&bytes).unwrap().expect("finished and indexed");
    let state = s.channels.values().find(|c| c.topic == "/cf1/state").unwrap().id;
    assert_eq!(s.stats.unwrap().channel_message_counts[&state], 30, "every completed step is in the log");
}
