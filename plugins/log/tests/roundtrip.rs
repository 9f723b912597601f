//! A two-drone run written through the plugin and read back with the `mcap` crate.

mod common;

use common::*;
use safeflight_log::{LogSettings, finish_log};
use serde_json::Value;

const STEPS: u64 = 120;

fn logged_run(name: &str, settings: LogSettings) -> (std::path::PathBuf, Vec<u8>) {
    let path = temp_path(name);
    let mut app = build_app(Some((&path, settings)));
    run_steps(&mut app, STEPS);
    let written = finish_log(app.world_mut()).expect("finish").expect("a log");
    assert_eq!(written, path);
    let bytes = std::fs::read(&path).expect("read back");
    // Manual checks with other readers: `SAFEFLIGHT_LOG_COPY_DIR=/tmp cargo test ...`.
    if let Some(dir) = std::env::var_os("SAFEFLIGHT_LOG_COPY_DIR") {
        std::fs::copy(&path, std::path::Path::new(&dir).join(format!("{name}.mcap"))).expect("copy");
    }
    (path, bytes)
}

#[test]
fn channels_schemas_counts_timestamps_and_metadata() {
    let (path, bytes) = logged_run("channels", LogSettings::default());
    let summary = mcap::Summary::read(&bytes).unwrap().expect("summary");

    let mut topics: Vec<(String, String, String, String)> = summary
        .channels
        .values()
        .map(|c| {
            let s = c.schema.as_ref().expect("every channel has a schema");
            (c.topic.clone(), c.message_encoding.clone(), s.name.clone(), s.encoding.clone())
        })
        .collect();
    topics.sort();
    let expect = |topic: &str, schema: &str| {
        let found = topics.iter().find(|t| t.0 == topic).unwrap_or_else(|| panic!("no channel {topic}"));
        assert_eq!(
            (found.1.as_str(), found.2.as_str(), found.3.as_str()),
            ("json", schema, "jsonschema"),
            "{topic}"
        );
    };
    expect("/tf", "foxglove.FrameTransform");
    expect("/scene", "foxglove.SceneUpdate");
    expect("/events", "foxglove.Log");
    for d in ["cf1", "cf2"] {
        expect(&format!("/{d}/state"), "safeflight.State");
        expect(&format!("/{d}/reference"), "safeflight.Reference");
        expect(&format!("/{d}/u_des"), "safeflight.MotorThrusts");
        expect(&format!("/{d}/u_safe"), "safeflight.MotorThrusts");
        expect(&format!("/{d}/filter"), "safeflight.telemetry.filter");
    }
    assert_eq!(topics.len(), 3 + 2 * 5);
    for schema in summary.schemas.values() {
        let text = std::str::from_utf8(&schema.data).unwrap();
        assert!(!text.contains("$ref"), "{}", schema.name);
        let _: Value = serde_json::from_str(text).expect("schema is JSON");
    }

    let msgs = read_messages(&bytes);
    let c = counts(&msgs);
    let n = STEPS as usize;
    for d in ["cf1", "cf2"] {
        for ch in ["state", "reference", "u_des", "u_safe", "filter"] {
            assert_eq!(c[format!("/{d}/{ch}").as_str()], n, "/{d}/{ch}");
        }
    }
    assert_eq!(c["/tf"], 2 * n);
    // Periodic scene at steps 0, 50, 100 (1 s at 50 Hz), plus the path update at step 10.
    assert_eq!(c["/scene"], 4);
    assert_eq!(c.get("/cf1/status"), None, "every journal entry is on /events");
    assert_eq!(c["/events"], 2);
    let stats = summary.stats.as_ref().unwrap();
    assert_eq!(stats.message_count as usize, msgs.len());
    assert_eq!((stats.message_start_time, stats.message_end_time), (0, step_ns(STEPS - 1)));

    // Time stamps: monotone over the file, log = publish, per-step channels at step * dt.
    assert!(msgs.windows(2).all(|w| w[0].log_time <= w[1].log_time));
    assert!(msgs.iter().all(|m| m.log_time == m.publish_time));
    for (k, m) in on(&msgs, "/cf2/state").iter().enumerate() {
        assert_eq!(m.log_time, step_ns(k as u64));
        let ts = &m.json["timestamp"];
        assert_eq!(ts["sec"].as_u64().unwrap() * 1_000_000_000 + ts["nsec"].as_u64().unwrap(), m.log_time);
    }
    let scene_times: Vec<u64> = on(&msgs, "/scene").iter().map(|m| m.log_time).collect();
    assert_eq!(scene_times, [0, step_ns(PATH_STEP), step_ns(50), step_ns(100)]);

    // Numeric messages hold the documented fields.
    let state = &on(&msgs, "/cf1/state")[10].json;
    for f in ["x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw", "p", "q", "r"] {
        assert!(state[f].is_f64(), "state.{f}");
    }
    assert!((state["x"].as_f64().unwrap() - 0.5 * 0.2).abs() < 1e-12);
    let u = &on(&msgs, "/cf2/u_des")[0].json;
    assert!((u["total"].as_f64().unwrap() - 2.0 * (0.07 + 0.071 + 0.072 + 0.073)).abs() < 1e-12);
    let reference = &on(&msgs, "/cf2/reference")[0].json;
    assert_eq!(reference["x"], 4.0);
    let filter = &on(&msgs, "/cf1/filter")[3].json;
    assert_eq!((filter["active"].as_bool(), filter["slack"].as_f64()), (Some(true), Some(0.003)));
    assert_eq!(filter["status"], "SolvedByActiveSet");
    let events = on(&msgs, "/events");
    let collision = &events[0];
    assert_eq!(collision.log_time, step_ns(5));
    assert_eq!(collision.json["timestamp"], serde_json::json!({ "sec": 0, "nsec": step_ns(5) }));
    assert_eq!((collision.json["level"].as_u64(), collision.json["name"].as_str()), (Some(3), Some("cf1")));
    assert_eq!(collision.json["message"], "collision with pillar_a");
    assert_eq!(
        (events[1].json["message"].as_str(), events[1].json["name"].as_str()),
        (Some("replanned"), Some("safeflight"))
    );
    assert_eq!(events[1].log_time, step_ns(7));

    // Metadata and attachment.
    assert_eq!(summary.metadata_indexes.len(), 1);
    let meta = mcap::read::metadata(&bytes, &summary.metadata_indexes[0]).unwrap();
    assert_eq!(meta.name, "safeflight");
    assert_eq!(meta.metadata["scenario"], "two_drones");
    assert_eq!(meta.metadata["seed"], "42");
    assert_eq!(meta.metadata["version"], "0.1.0-test");
    assert_eq!(summary.attachment_indexes.len(), 1);
    let att = mcap::read::attachment(&bytes, &summary.attachment_indexes[0]).unwrap();
    assert_eq!(att.name, "two_drones.ron");
    assert_eq!(&*att.data, run_info().scenario_text.as_bytes());
    std::fs::remove_file(path).unwrap();
}

#[test]
fn tf_and_scene_messages_have_the_foxglove_fields() {
    let (path, bytes) = logged_run("foxglove", LogSettings::default());
    let msgs = read_messages(&bytes);

    let tf = on(&msgs, "/tf");
    // Drones are written in `Drone::index` order although cf2 was spawned first.
    assert_eq!(
        (tf[0].json["child_frame_id"].as_str(), tf[1].json["child_frame_id"].as_str()),
        (Some("cf1"), Some("cf2"))
    );
    for m in &tf {
        let j = &m.json;
        assert_eq!(j["parent_frame_id"], "world");
        for k in ["sec", "nsec"] {
            assert!(j["timestamp"][k].is_u64());
        }
        for k in ["x", "y", "z"] {
            assert!(j["translation"][k].is_f64());
        }
        let q: Vec<f64> = ["x", "y", "z", "w"].iter().map(|k| j["rotation"][k].as_f64().unwrap()).collect();
        assert!((q.iter().map(|v| v * v).sum::<f64>() - 1.0).abs() < 1e-12);
    }
    // A known attitude of cf1 against the ZYX (Rz Ry Rx) half-angle formula.
    let k = 30u64;
    let t = k as f64 * DT_S;
    let (phi, theta, psi) = (0.1 * (3.0 * t).sin(), 0.04 * (2.0 * t).cos(), 0.15 * t);
    let j = &tf[2 * k as usize].json;
    let (cr, sr, cp, sp, cy, sy) = (
        (phi / 2.0).cos(),
        (phi / 2.0).sin(),
        (theta / 2.0).cos(),
        (theta / 2.0).sin(),
        (psi / 2.0).cos(),
        (psi / 2.0).sin(),
    );
    let expected = [
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    ];
    for (key, e) in ["x", "y", "z", "w"].iter().zip(expected) {
        assert!((j["rotation"][key].as_f64().unwrap() - e).abs() < 1e-12, "{key}");
    }

    let scenes = on(&msgs, "/scene");
    let first = &scenes[0].json;
    assert_eq!(first["deletions"], Value::Array(vec![]));
    let entities = first["entities"].as_array().unwrap();
    let ids: Vec<&str> = entities.iter().map(|e| e["id"].as_str().unwrap()).collect();
    let marks = ["cf1/body", "cf1/start", "cf1/goal", "cf1/trail", "cf2/trail"];
    assert_eq!(ids[..3], ["room", "obstacle/pillar_a", "obstacle/pillar_b"]);
    assert_eq!(ids[3..], marks);
    for e in entities {
        // Only the body follows its drone's frame.
        let body = e["id"] == "cf1/body";
        assert_eq!(e["frame_id"], if body { "cf1" } else { "world" });
        assert_eq!(e["frame_locked"], body);
        assert_eq!((e["lifetime"]["sec"].as_i64(), e["lifetime"]["nsec"].as_u64()), (Some(0), Some(0)));
        for a in
            ["metadata", "arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models"]
        {
            assert!(e[a].is_array(), "{a}");
        }
    }
    let room_line = &entities[0]["lines"][0];
    assert_eq!(room_line["type"], 2);
    assert_eq!(room_line["points"].as_array().unwrap().len(), 24);
    for f in ["pose", "thickness", "scale_invariant", "color", "colors", "indices"] {
        assert!(!room_line[f].is_null(), "line.{f}");
    }
    let cube = &entities[1]["cubes"][0];
    assert_eq!(
        (cube["size"]["x"].as_f64(), cube["size"]["y"].as_f64(), cube["size"]["z"].as_f64()),
        (Some(0.5), Some(0.2), Some(3.0))
    );
    assert_eq!(
        (cube["pose"]["position"]["x"].as_f64(), cube["pose"]["orientation"]["w"].as_f64()),
        (Some(1.5), Some(1.0))
    );
    assert!(cube["color"]["a"].as_f64().unwrap() < 1.0);
    assert_eq!(entities[1]["metadata"][0]["value"], "pillar_a");

    // cf1's body: the collision sphere (0.07 m radius), two arms, a heading arrow.
    let body = &entities[3];
    assert_eq!(body["spheres"][0]["size"]["x"], 0.14);
    assert_eq!(
        (body["cylinders"].as_array().unwrap().len(), body["arrows"].as_array().unwrap().len()),
        (2, 1)
    );
    assert!(body["cubes"].as_array().unwrap().is_empty(), "the plot reader takes cubes for obstacles");
    let start = &entities[4]["spheres"][0]["pose"]["position"];
    assert_eq!((start["x"].as_f64(), start["z"].as_f64()), (Some(CF1_START[0]), Some(CF1_START[2])));
    let goal = &entities[5]["spheres"][0];
    assert_eq!(
        (goal["pose"]["position"]["x"].as_f64(), goal["size"]["x"].as_f64()),
        (Some(CF1_GOAL[0]), Some(0.4))
    );

    // The path update carries only the path; the next periodic scene repeats it.
    let path_update = scenes[1].json["entities"].as_array().unwrap();
    assert_eq!(path_update.len(), 1);
    assert_eq!(path_update[0]["id"], "cf1/planned_path");
    let line = &path_update[0]["lines"][0];
    assert_eq!((line["type"].as_u64(), line["points"].as_array().unwrap().len()), (Some(0), 3));
    assert_eq!(line["color"]["g"], 0.9);
    let later = scenes[2].json["entities"].as_array().unwrap();
    let later_ids: Vec<&str> = later.iter().map(|e| e["id"].as_str().unwrap()).collect();
    assert_eq!(later_ids[..4], ["room", "obstacle/pillar_a", "obstacle/pillar_b", "cf1/planned_path"]);
    assert_eq!(later_ids[4..], marks);

    // The trail at step 50: a position every 0.1 s (5 steps) from step 0, the last one now.
    let trail = later.iter().find(|e| e["id"] == "cf1/trail").unwrap();
    let points = trail["lines"][0]["points"].as_array().unwrap();
    assert_eq!(points.len(), 11);
    assert_eq!(trail["lines"][0]["type"], 0);
    let last_x = points[10]["x"].as_f64().unwrap();
    assert!((last_x - 0.5 * 50.0 * DT_S).abs() < 1e-12, "{last_x}");
    std::fs::remove_file(path).unwrap();
}

#[test]
fn two_identical_runs_give_identical_bytes() {
    let (a_path, a) = logged_run("det_a", LogSettings::default());
    let (b_path, b) = logged_run("det_b", LogSettings::default());
    assert!(a == b, "files differ ({} vs {} bytes)", a.len(), b.len());
    std::fs::remove_file(a_path).unwrap();
    std::fs::remove_file(b_path).unwrap();
}

#[test]
fn decimation_thins_the_per_step_channels_only() {
    let settings = LogSettings { every_n_steps: 4, ..Default::default() };
    let (path, bytes) = logged_run("decimated", settings);
    let msgs = read_messages(&bytes);
    let c = counts(&msgs);
    assert_eq!(c["/cf1/state"], 30);
    assert_eq!(c["/tf"], 60);
    assert_eq!(c["/cf2/filter"], 30);
    assert_eq!((c.get("/cf1/status"), c["/events"], c["/scene"]), (None, 2, 4));
    let times: Vec<u64> = on(&msgs, "/cf1/state").iter().map(|m| m.log_time).collect();
    assert_eq!(times[..3], [0, step_ns(4), step_ns(8)]);
    std::fs::remove_file(path).unwrap();
}

#[test]
fn finish_log_is_idempotent_and_optional() {
    let path = temp_path("twice");
    let mut app = build_app(Some((&path, LogSettings::default())));
    run_steps(&mut app, 3);
    assert_eq!(finish_log(app.world_mut()).unwrap(), Some(path.clone()));
    assert_eq!(finish_log(app.world_mut()).unwrap(), None);
    // Steps after finishing write nothing and do not fail.
    run_steps(&mut app, 3);
    drop(app);
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(counts(&read_messages(&bytes))["/cf1/state"], 3);
    std::fs::remove_file(path).unwrap();

    // Without the plugin the simulation runs and there is nothing to finish.
    let mut bare = build_app(None);
    run_steps(&mut bare, 5);
    assert_eq!(finish_log(bare.world_mut()).unwrap(), None);
}

#[test]
fn journal_entries_after_the_last_step_are_flushed_by_finish() {
    let path = temp_path("late_event");
    let mut app = build_app(Some((&path, LogSettings::default())));
    run_steps(&mut app, 4);
    app.world_mut().resource_mut::<safeflight_core::Journal>().push(
        4,
        0.08,
        Some("cf2"),
        safeflight_core::Severity::Error,
        "run aborted",
    );
    finish_log(app.world_mut()).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let msgs = read_messages(&bytes);
    let events = on(&msgs, "/events");
    let late = events.last().unwrap();
    assert_eq!(late.json["message"], "run aborted");
    assert_eq!(
        (late.log_time, late.json["level"].as_u64(), late.json["name"].as_str()),
        (step_ns(4), Some(4), Some("cf2"))
    );
    std::fs::remove_file(path).unwrap();
}

#[test]
fn invalid_settings_are_rejected_before_the_file_exists() {
    let path = temp_path("invalid");
    let bad = LogSettings { every_n_steps: 0, ..Default::default() };
    let err = safeflight_log::McapLogPlugin::create(&path, &run_info(), bad).err().expect("rejected");
    assert!(
        matches!(err, safeflight_log::LogError::Settings(safeflight_log::SettingsError::EveryNSteps(0))),
        "{err}"
    );
    assert!(!path.exists());
}
