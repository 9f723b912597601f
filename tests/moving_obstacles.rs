//! Moving box obstacles in whole runs: a box whose script sweeps through a hovering drone hits
//! it (the summary names the box), one that passes clear does not; bad scripts are refused with
//! the field and what is allowed; the log draws the box where it is at every step.

mod common;
#[path = "foxglove/validate.rs"]
mod validate;

use safeflight::RunOptions;
use safeflight::scenario::LoadedScenario;
use serde_json::Value;

/// A drone hovering at (0, 0, 1) for 4 s with the filter off, and a moving box `door`
/// (`MOTION` and the box's `Y`, its centre's y \[m\], are filled in).
const HOVER: &str = r#"Scenario(
    name: "moving", seed: 1, duration_s: 4.0,
    room: (min: (-1.5, -1.0, 0.0), max: (1.5, 1.0, 2.0)),
    moving_obstacles: [(name: "door", center: (-1.0, Y, 1.0), half_extents: (0.1, 0.2, 0.2), motion: MOTION)],
    drones: [(name: "cf1", start: (0.0, 0.0, 1.0),
        mission: Waypoints((waypoints: [(position: (0.0, 0.0, 1.0), hold_s: 100.0)])))],
    filter: (enabled: false),
)"#;

/// Back and forth along x between -1 and 1 at 0.6 m/s.
const BOUNCE: &str = "Bounce(velocity_mps: (0.6, 0.0, 0.0), min: (-1.0, Y, 1.0), max: (1.0, Y, 1.0))";
/// `x = sin(2 pi t / 4 s - pi / 2)` around x = 0, from x = -1 at t = 0 (the centre is moved to 0).
const SINE: &str = "Sine(amplitude_m: (1.0, 0.0, 0.0), period_s: 4.0, phase_rad: -1.5707963267948966)";

/// The scenario with `motion` for a box whose centre is at `y` \[m\].
fn scenario(motion: &str, y: f64) -> String {
    let mut text = HOVER.replace("MOTION", motion).replace("Y", &format!("{y:?}"));
    if motion.starts_with("Sine") {
        text = text.replace("center: (-1.0,", "center: (0.0,");
    }
    text
}

#[test]
fn a_box_sweeping_through_a_hovering_drone_is_a_collision_named_after_it() {
    for motion in [BOUNCE, SINE] {
        let s = common::run(common::from_text(&scenario(motion, 0.0)), &RunOptions::default());
        let d = &s.drones[0];
        assert!(d.collisions >= 1, "{motion}: {}", s.to_text());
        assert_eq!(d.collision_events[0].with, "door", "{motion}");
        // The box's face (x + 0.1) meets the sphere's side at x = -0.07.
        let t = d.collision_events[0].time_s;
        let expected = if motion == BOUNCE {
            (1.0 - 0.1 - 0.07) / 0.6
        } else {
            4.0 / std::f64::consts::TAU * ((-0.17f64).asin() + std::f64::consts::FRAC_PI_2)
        };
        assert!((t - expected).abs() < 0.03, "{motion}: hit at {t} s, expected {expected:.3} s");
    }
}

#[test]
fn a_box_passing_clear_of_the_drone_is_no_collision() {
    // The box's near face at y = 0.1 passes the sphere (radius 0.07 m) 3 cm clear.
    for motion in [BOUNCE, SINE] {
        let s = common::run(common::from_text(&scenario(motion, 0.3)), &RunOptions::default());
        assert_eq!(s.drones[0].collisions, 0, "{motion}: {}", s.to_text());
        assert!(s.completed && s.steps == 200, "{motion}: {}", s.to_text());
    }
}

#[test]
fn a_forecast_that_misses_its_bound_is_named_in_the_summary() {
    // The sine's acceleration reaches 1.0 (2 pi / 4 s)^2 = 2.47 m/s^2.
    let with_bound = |a: f64| {
        scenario(SINE, 0.3)
            .replace(
                "motion: Sine(",
                &format!("prediction: ConstantVelocity(accel_bound_mps2: {a:?}), motion: Sine("),
            )
            .replace("filter: (enabled: false)", "filter: (enabled: true)")
    };
    let s = common::run(common::from_text(&with_bound(0.1)), &RunOptions::default());
    assert_eq!(s.forecast_misses.len(), 1, "{}", s.to_text());
    let m = &s.forecast_misses[0];
    assert!(m.obstacle == "door" && m.error_m > m.bound_m && m.time_s > 0.0, "{m:?}");
    assert!(
        s.to_text().contains("moving box `door`: its constant-velocity forecast missed by"),
        "{}",
        s.to_text()
    );
    let s = common::run(common::from_text(&with_bound(3.0)), &RunOptions::default());
    assert!(s.forecast_misses.is_empty() && !s.to_text().contains("forecast missed"), "{}", s.to_text());
}

fn error_of(text: &str) -> String {
    match LoadedScenario::from_text(text, "bad.ron", None) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_moving_obstacles_name_the_field_and_what_is_allowed() {
    let good = scenario(SINE, 0.3);
    LoadedScenario::from_text(&good, "good.ron", None).unwrap();
    let with = |from: &str, to: &str| {
        assert!(good.contains(from), "fixture lacks {from}");
        good.replacen(from, to, 1)
    };
    let cases = [
        (
            with("period_s: 4.0", "period_s: 0.0"),
            "`moving_obstacles[0].motion.period_s`",
            "= 0: must be finite and > 0",
        ),
        (with("period_s: 4.0", "period_s: NaN"), "`moving_obstacles[0].motion.period_s`", "finite and > 0"),
        (
            with("half_extents: (0.1, 0.2, 0.2)", "half_extents: (0.1, -0.2, 0.2)"),
            "`moving_obstacles[0].half_extents[1]`",
            "(0, 1000] m",
        ),
        (
            with("name: \"door\"", "name: \"cf1\""),
            "`moving_obstacles[0].name`",
            "must differ from every obstacle",
        ),
        (with("name: \"door\"", "name: \"floor\""), "`moving_obstacles[0].name`", "room side"),
        (
            with(
                "drones:",
                "obstacles: [(name: \"door\", center: (1.0, 0.8, 1.0), half_extents: (0.1, 0.1, 0.1))],\n    drones:",
            ),
            "`moving_obstacles[0].name`",
            "must differ",
        ),
        (
            with("center: (0.0, 0.3, 1.0)", "center: (0.0, 0.3, 1e9)"),
            "`moving_obstacles[0].center[2]`",
            "[-10000, 10000] m",
        ),
        (
            with("amplitude_m: (1.0, 0.0, 0.0)", "amplitude_m: (100.0, 0.0, 0.0)"),
            "`moving_obstacles[0].motion`",
            "= Sine(amplitude_m:(100.0,0.0,0.0),period_s:4.0,phase_rad:-1.5707963267948966): its centre reaches 157.080 m/s, more than the 30 m/s allowed",
        ),
        (
            with(
                "phase_rad: -1.5707963267948966)",
                "phase_rad: -1.5707963267948966), prediction: ConstantVelocity(accel_bound_mps2: -1.0)",
            ),
            "`moving_obstacles[0].prediction.ConstantVelocity.accel_bound_mps2`",
            "[0, 1000] m/s^2",
        ),
        // A forecast whose error grows without limit, asked to hold forever.
        (
            with(
                "phase_rad: -1.5707963267948966)",
                "phase_rad: -1.5707963267948966), prediction: ConstantVelocity(accel_bound_mps2: 1.0)",
            )
            .replace("filter: (enabled: false)", "filter: (enabled: false, moving_lookahead_s: inf)"),
            "`moving_obstacles[0].prediction`",
            "needs a finite `filter.moving_lookahead_s`",
        ),
        (
            with("filter: (enabled: false)", "filter: (enabled: false, moving_lookahead_s: -1.0)"),
            "`filter.moving_lookahead_s`",
            "s (or inf)",
        ),
        // At t = 0 the box (x from -1.1 to -0.9) holds a drone started at x = -1.
        (
            with("start: (0.0, 0.0, 1.0)", "start: (-1.0, 0.3, 1.0)"),
            "`drones[0].start`",
            "inside moving obstacle `door` at t = 0",
        ),
        (
            with("start: (0.0, 0.0, 1.0)", "start: (-0.85, 0.3, 1.0)"),
            "`drones[0].start`",
            "0.0500 m from moving obstacle `door` at t = 0, closer than the 0.0700 m it needs (the vehicle's radius 0.07 m)",
        ),
    ];
    for (text, field, allowed) in cases {
        let e = error_of(&text);
        assert!(e.starts_with("bad.ron: "), "{e}");
        assert!(e.contains(field), "expected field {field}: {e}");
        assert!(e.contains(allowed), "expected '{allowed}': {e}");
    }
    // A misspelt field of the script is a parse error at its position, never a silent default.
    let e = error_of(&with("period_s: 4.0", "period: 4.0"));
    assert!(e.starts_with("bad.ron:4:") && e.contains("period"), "{e}");
    let e = error_of(&with(
        "phase_rad: -1.5707963267948966)",
        "phase_rad: -1.5707963267948966), prediction: ConstantVelocity(accel: 1.0)",
    ));
    assert!(e.starts_with("bad.ron:4:") && e.contains("accel"), "{e}");
}

#[test]
fn the_log_draws_the_box_where_it_is_at_every_step_and_twice_the_same() {
    let dir = common::TempDir::new("moving-log");
    let text = scenario(SINE, 0.3);
    let script = common::from_text(&text).scenario.moving_obstacles[0].script();
    let mut files = Vec::new();
    for name in ["a.mcap", "b.mcap"] {
        let path = dir.path(name);
        let s = common::run(
            common::from_text(&text),
            &RunOptions { log_path: Some(path.clone()), ..Default::default() },
        );
        assert!(s.log_error.is_none() && s.steps == 200, "{}", s.to_text());
        files.push(std::fs::read(&path).unwrap());
    }
    assert!(files[0] == files[1], "two runs of one seed write different logs");
    let bytes = &files[0];
    let summary = mcap::Summary::read(bytes).unwrap().expect("indexed");
    let channel = summary.channels.values().find(|c| c.topic == "/scene/moving").expect("/scene/moving");
    let schema = channel.schema.as_ref().unwrap();
    assert_eq!((schema.name.as_str(), schema.encoding.as_str()), ("foxglove.SceneUpdate", "jsonschema"));
    let schema: Value = serde_json::from_slice(&schema.data).unwrap();
    assert_eq!(summary.stats.as_ref().unwrap().channel_message_counts[&channel.id], 200, "one a step");
    let mut steps = 0;
    for msg in mcap::MessageStream::new(bytes).unwrap() {
        let msg = msg.unwrap();
        if msg.channel.topic != "/scene/moving" {
            continue;
        }
        assert_eq!(msg.log_time, steps * 20_000_000);
        let update: Value = serde_json::from_slice(&msg.data).unwrap();
        validate::validate(&schema, &update).unwrap_or_else(|e| panic!("step {steps}: {e}\n{update}"));
        let entities = update["entities"].as_array().unwrap();
        assert_eq!(entities.len(), 1);
        assert_eq!(entities[0]["id"], "moving/door");
        let cube = &entities[0]["cubes"][0];
        let p = &cube["pose"]["position"];
        let want = script.center_at(steps as f64 * 0.02);
        for (axis, v) in ["x", "y", "z"].iter().zip(want.iter()) {
            assert!((p[axis].as_f64().unwrap() - v).abs() < 1e-12, "step {steps}: {p} vs {want}");
        }
        assert_eq!(cube["size"], serde_json::json!({ "x": 0.2, "y": 0.4, "z": 0.4 }));
        steps += 1;
    }
    assert_eq!(steps, 200);
    // The generated layout's 3D panel shows the topic.
    let layout: Value = serde_json::from_str(
        &std::fs::read_to_string(safeflight_log::layout_path(&dir.path("a.mcap"))).unwrap(),
    )
    .unwrap();
    assert_eq!(layout["configById"]["3D!safeflight"]["topics"]["/scene/moving"]["visible"], true);
}
