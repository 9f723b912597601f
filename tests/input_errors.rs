//! Bad input gets a clear error naming the file and position, or the field and what is allowed.

use safeflight::scenario::{LoadedScenario, ScenarioError};

const GOOD: &str = r#"Scenario(
    name: "t",
    duration_s: 2.0,
    room: (min: (-1.0, -1.0, -0.1), max: (1.0, 1.0, 2.0)),
    obstacles: [(name: "box", center: (0.5, 0.5, 0.5), half_extents: (0.1, 0.1, 0.5))],
    drones: [(name: "cf1", start: (0.0, 0.0, 1.0),
        mission: Waypoints((waypoints: [(position: (-0.5, 0.0, 1.0))])))],
)"#;

fn error_of(text: &str) -> String {
    match LoadedScenario::from_text(text, "bad.ron", None) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

fn with(from: &str, to: &str) -> String {
    assert!(GOOD.contains(from), "fixture lacks {from}");
    GOOD.replacen(from, to, 1)
}

#[test]
fn the_fixture_itself_is_valid() {
    LoadedScenario::from_text(GOOD, "good.ron", None).unwrap();
    // Without the filter, a start outside the angle bounds is only counted as a violation.
    let unfiltered = with("start: (0.0, 0.0, 1.0)", "start: (0.0, 0.0, 1.0), start_yaw_rad: 1.0");
    LoadedScenario::from_text(&unfiltered, "good.ron", None).unwrap();
}

#[test]
fn syntax_errors_name_file_line_and_column() {
    let e = error_of(&with("duration_s: 2.0", "duration_s: 2.0.0"));
    assert!(e.starts_with("bad.ron:3:"), "{e}");
    let err =
        LoadedScenario::from_text(&with("duration_s: 2.0,", "duration_s: 2.0"), "bad.ron", None).unwrap_err();
    match err {
        ScenarioError::Parse { line, col, .. } => assert!(line >= 3 && col > 0, "{line}:{col}"),
        other => panic!("expected a parse error, got {other}"),
    }
}

#[test]
fn unknown_fields_are_errors_with_their_position() {
    let e = error_of(&with("duration_s: 2.0,", "duration_s: 2.0, sed: 4,"));
    assert!(e.starts_with("bad.ron:3:"), "{e}");
    assert!(e.contains("sed"), "{e}");
}

#[test]
fn semantic_errors_name_the_field_and_the_allowed_range() {
    let cases = [
        (
            with("start: (0.0, 0.0, 1.0)", "start: (0.5, 0.5, 0.5)"),
            "drones[0].start",
            "inside obstacle `box`",
        ),
        (with("start: (0.0, 0.0, 1.0)", "start: (3.0, 0.0, 1.0)"), "drones[0].start", "outside the room"),
        (
            with("position: (-0.5, 0.0, 1.0)", "position: (0.5, 0.5, 0.2)"),
            "waypoints[0].position",
            "inside obstacle `box`",
        ),
        (
            with("position: (-0.5, 0.0, 1.0)", "position: (0.0, 0.0, 5.0)"),
            "waypoints[0].position",
            "outside the room",
        ),
        (with("duration_s: 2.0,", "duration_s: 2.0, control_rate_hz: 0.0,"), "control_rate_hz", "[1, 10000] Hz"),
        (with("duration_s: 2.0,", "duration_s: 2.0, physics_substeps: 0,"), "physics_substeps", "1..=1000"),
        (with("duration_s: 2.0", "duration_s: NaN"), "duration_s", "finite"),
        (with("duration_s: 2.0", "duration_s: inf"), "duration_s", "finite"),
        (with("start: (0.0, 0.0, 1.0)", "start: (0.0, NaN, 1.0)"), "drones[0].start[1]", "finite"),
        (with("min: (-1.0, -1.0, -0.1)", "min: (-1.0, 1.0, -0.1)"), "room.min[1]", "must be < room.max[1]"),
        (
            with("half_extents: (0.1, 0.1, 0.5)", "half_extents: (0.1, 0.0, 0.5)"),
            "obstacles[0].half_extents[1]",
            "(0, 1000] m",
        ),
        (
            with("name: \"cf1\",", "name: \"cf1\", vehicle: \"nope.ron\","),
            "drones[0].vehicle",
            "unknown vehicle",
        ),
        // 0.072 m from the box: outside the vehicle's radius, inside the filter's clearance.
        (
            with("duration_s: 2.0,", "duration_s: 2.0, filter: (enabled: true),")
                .replace("start: (0.0, 0.0, 1.0)", "start: (0.328, 0.5, 0.5)"),
            "drones[0].start",
            "0.0720 m from obstacle `box`, closer than the 0.0750 m it needs (the vehicle's radius 0.07 m plus the filter's clearance 0.005 m)",
        ),
        (
            with(
                "mission: Waypoints((waypoints: [(position: (-0.5, 0.0, 1.0))])))],",
                "mission: Waypoints((waypoints: [(position: (-0.5, 0.0, 1.0))]))),
                 (name: \"cf2\", start: (0.1, 0.0, 1.0), mission: Waypoints((waypoints: [(position: (0.0, -0.5, 1.0))])))],",
            ),
            "drones[1].start",
            "0.1000 m from the start of `drones[0]` (cf1), closer than the 0.1400 m two drones need",
        ),
    ];
    for (text, field, allowed) in cases {
        let e = error_of(&text);
        assert!(e.starts_with("bad.ron: "), "{e}");
        assert!(e.contains(&format!("`{field}`")) || e.contains(field), "expected field {field}: {e}");
        assert!(e.contains(allowed), "expected '{allowed}': {e}");
    }
}

#[test]
fn bad_vehicle_files_name_their_field() {
    let dir = std::env::temp_dir().join(format!("safeflight-vehicle-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let good = include_str!("../assets/vehicles/crazyflie2.ron");
    for (from, to, field) in [
        ("mass_kg: 0.027", "mass_kg: -0.027", "mass_kg"),
        ("arm_length_m: 0.0397", "arm_length_m: 1e-320", "arm_length_m"),
        ("mass_kg: 0.027", "mass_kg: 1e308", "mass_kg"),
        (
            "inertia_kg_m2: (1.4e-5, 1.4e-5, 2.17e-5)",
            "inertia_kg_m2: (1.4e-5, 0.0, 2.17e-5)",
            "inertia_kg_m2[1]",
        ),
    ] {
        std::fs::write(dir.join("v.ron"), good.replace(from, to)).unwrap();
        std::fs::write(dir.join("s.ron"), with("name: \"cf1\",", "name: \"cf1\", vehicle: \"v.ron\","))
            .unwrap();
        let e = LoadedScenario::from_path(&dir.join("s.ron")).unwrap_err().to_string();
        assert!(e.contains("v.ron") && e.contains(field) && e.contains("must be in ["), "{e}");
    }
    std::fs::write(dir.join("v.ron"), good.replace("mass_kg: 0.027,", "mass_kg: 0.027, colour: 3,")).unwrap();
    let e = LoadedScenario::from_path(&dir.join("s.ron")).unwrap_err().to_string();
    assert!(e.contains("v.ron:") && e.contains("colour"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_missing_file_is_an_io_error_naming_it() {
    let e = LoadedScenario::from_path(std::path::Path::new("/nonexistent/x.ron")).unwrap_err().to_string();
    assert!(e.starts_with("/nonexistent/x.ron: cannot read"), "{e}");
}

#[test]
fn every_shipped_scenario_is_valid() {
    for entry in std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "ron") {
            LoadedScenario::from_path(&path).unwrap_or_else(|e| panic!("{e}"));
        }
    }
}

/// Every number has a physical range, and the error names the field and the range: an accepted
/// scenario is one that runs to its end in bounded time and means something.
#[test]
fn numbers_outside_their_physical_range_name_the_field_and_the_range() {
    let filtered =
        |f: &str| with("duration_s: 2.0,", &format!("duration_s: 2.0, filter: (enabled: true, {f}),"));
    let planner = |f: &str| with("duration_s: 2.0,", &format!("duration_s: 2.0, planner: ({f}),"));
    let cases = [
        (with("max: (1.0, 1.0, 2.0)", "max: (1e308, 1.0, 2.0)"), "room.max[0]", "[-10000, 10000] m"),
        (
            with("max: (1.0, 1.0, 2.0)", "max: (5000.0, 1.0, 2.0)"),
            "room.max[0]",
            "more than the 1000 m allowed",
        ),
        (with("duration_s: 2.0", "duration_s: 1e9"), "duration_s", "(0, 86400] s"),
        (
            with("duration_s: 2.0,", "duration_s: 80000.0, control_rate_hz: 1000.0,"),
            "duration_s",
            "more than the 10000000 a run may take",
        ),
        (
            with("duration_s: 2.0,", "duration_s: 2.0, gravity_mps2: Some(1e-300),"),
            "gravity_mps2",
            "[0.1, 50]",
        ),
        (
            with("duration_s: 2.0,", "duration_s: 2.0, gravity_mps2: Some(40.0),"),
            "gravity_mps2",
            "per motor to hover (m g / 4), outside its motor thrust bounds",
        ),
        (
            with("start: (0.0, 0.0, 1.0)", "start: (0.0, 0.0, 1.0), start_yaw_rad: 1e300"),
            "drones[0].start_yaw_rad",
            "[-3.14",
        ),
        (
            // A filtered drone must start inside the constraint set (the default yaw bound 0.2).
            with("start: (0.0, 0.0, 1.0)", "start: (0.0, 0.0, 1.0), start_yaw_rad: 1.0").replacen(
                "duration_s: 2.0,",
                "duration_s: 2.0, filter: (enabled: true),",
                1,
            ),
            "drones[0].start_yaw_rad",
            "outside the filter's yaw bound, |yaw| <= 0.199 rad",
        ),
        (with("name: \"t\"", "name: \"../../escaped\""), "name", "safe in file names"),
        (with("name: \"cf1\"", "name: \"cf\\n1\""), "drones[0].name", "safe in file names"),
        (with("name: \"box\"", "name: \"a box\""), "obstacles[0].name", "safe in file names"),
        (
            with("duration_s: 2.0,", "duration_s: 2.0, disturbance: (force_box_n: (1e10, 0.0, 0.0)),"),
            "disturbance.force_box_n[0]",
            "of the lightest drone's weight",
        ),
        (
            with("duration_s: 2.0,", "duration_s: 2.0, disturbance: (force_box_n: (1e308, 0.0, 0.0)),"),
            "disturbance.force_box_n[0]",
            "must be in [0, 0.13",
        ),
        (
            with("duration_s: 2.0,", "duration_s: 2.0, disturbance: (wind_force_n: (0.0, -1.0, 0.0)),"),
            "disturbance.wind_force_n[1]",
            "weight",
        ),
        (filtered("horizon_steps: 1"), "filter.horizon_steps", "2..=200"),
        (filtered("clearance_m: -1.0"), "filter.clearance_m", "[0, 1] m"),
        (filtered("clearance_m: 1e308"), "filter.clearance_m", "[0, 1] m"),
        (filtered("angle_margin_rad: NaN"), "filter.angle_margin_rad", "finite"),
        (filtered("tail_weight: -1.0"), "filter.tail_weight", "[0, 1000000]"),
        (filtered("tightened_retry: 0.9"), "filter.tightened_retry", "[0, 0.5] of each bound's half width"),
        (
            filtered("terminal: (speed_mps: (0.0, 0.1, 0.1))"),
            "filter.terminal.speed_mps[0]",
            "[0.001, 30] m/s",
        ),
        (planner("goal_bias: 1.0"), "planner.goal_bias", "[0, 0.95]"),
        (planner("iterations: 10000000"), "planner.iterations", "1..=1000000"),
        (planner("safety_margin_m: 1e308"), "planner.safety_margin_m", "[0, 1] m"),
        (
            with(
                "waypoints: [(position: (-0.5, 0.0, 1.0))]",
                "max_speed_mps: Some(1e308), waypoints: [(position: (-0.5, 0.0, 1.0))]",
            ),
            "mission.Waypoints.max_speed_mps",
            "[0.001, 30] m/s",
        ),
        (
            with(
                "waypoints: [(position: (-0.5, 0.0, 1.0))]",
                "max_speed_mps: Some(1e-300), waypoints: [(position: (-0.5, 0.0, 1.0))]",
            ),
            "mission.Waypoints.max_speed_mps",
            "[0.001, 30] m/s",
        ),
        (
            with("duration_s: 2.0,", "duration_s: 2.0, log: (scene_period_s: 1e-300),"),
            "log.scene_period_s",
            "[0.001, 86400] s",
        ),
    ];
    for (text, field, allowed) in cases {
        let e = error_of(&text);
        assert!(e.starts_with("bad.ron: "), "{e}");
        assert!(e.contains(&format!("`{field}`")) || e.contains(field), "expected field {field}: {e}");
        assert!(e.contains(allowed), "expected '{allowed}': {e}");
        assert!(!e.contains('\n'), "one line: {e}");
    }
}

/// Tens of thousands of obstacles are refused quickly by count, and the name check is linear.
#[test]
fn many_obstacles_are_checked_quickly_or_refused_by_count() {
    let boxes = |n: usize| {
        (0..n)
            .map(|i| {
                format!(
                    "(name: \"b{i}\", center: (0.9, 0.9, {}), half_extents: (0.01, 0.01, 0.01)),",
                    0.1 + 1e-4 * i as f64
                )
            })
            .collect::<String>()
    };
    let obstacles = "obstacles: [(name: \"box\", center: (0.5, 0.5, 0.5), half_extents: (0.1, 0.1, 0.5))],";
    let e = error_of(&GOOD.replace(obstacles, &format!("obstacles: [{}],", boxes(20_000))));
    assert!(e.contains("obstacles (count)") && e.contains("0..=10000"), "{e}");
    let ok = GOOD.replace(obstacles, &format!("obstacles: [{}],", boxes(10_000)));
    LoadedScenario::from_text(&ok, "many.ron", None).unwrap();
}
