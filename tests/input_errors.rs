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
        (with("duration_s: 2.0,", "duration_s: 2.0, control_rate_hz: 0.0,"), "control_rate_hz", "> 0"),
        (with("duration_s: 2.0,", "duration_s: 2.0, physics_substeps: 0,"), "physics_substeps", "1..=1000"),
        (with("duration_s: 2.0", "duration_s: NaN"), "duration_s", "finite"),
        (with("duration_s: 2.0", "duration_s: inf"), "duration_s", "finite"),
        (with("start: (0.0, 0.0, 1.0)", "start: (0.0, NaN, 1.0)"), "drones[0].start[1]", "finite"),
        (with("min: (-1.0, -1.0, -0.1)", "min: (-1.0, 1.0, -0.1)"), "room.min[1]", "must be < room.max[1]"),
        (
            with("half_extents: (0.1, 0.1, 0.5)", "half_extents: (0.1, 0.0, 0.5)"),
            "obstacles[0].half_extents[1]",
            "> 0",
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
        assert!(e.contains("v.ron") && e.contains(field) && e.contains("> 0"), "{e}");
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
