//! Deadlock resolution (`mission.resolve_deadlocks`): two drones that block each other for good
//! in a corridor without it both reach their goals with it; the yields are reported,
//! deterministic for any thread count, and the fields are validated.

mod common;

use safeflight::RunOptions;
use safeflight::scenario::LoadedScenario;

/// Two drones head on in a corridor too tight to pass (0.26 m wide, 0.24 m high, for two
/// spheres of 0.07 m), with a side branch 0.6 m wide on cf2's side of the meeting point; both
/// plan their own way (the planner knows only the walls), the filter on, `resolve` the
/// `mission.resolve_deadlocks` field, `duration_s` \[s\].
fn corridor_with_a_branch(resolve: bool, duration_s: f64) -> String {
    format!(
        r#"Scenario(
    name: "branch", seed: 1, duration_s: {duration_s:?},
    room: (min: (-1.5, -0.13, 0.68), max: (1.5, 0.9, 0.92)),
    obstacles: [
        (name: "wall_left", center: (-0.6, 0.515, 0.8), half_extents: (0.95, 0.385, 0.2)),
        (name: "wall_right", center: (1.2, 0.515, 0.8), half_extents: (0.3, 0.385, 0.2)),
    ],
    drones: [
        (name: "cf1", start: (-1.0, 0.0, 0.8),
            mission: PlanTo((goal: (1.0, 0.0, 0.8), goal_radius_m: 0.05, hold_s: 0.5, max_speed_mps: 0.5, max_accel_mps2: Some(1.0)))),
        (name: "cf2", start: (1.0, 0.0, 0.8),
            mission: PlanTo((goal: (-1.0, 0.0, 0.8), goal_radius_m: 0.05, hold_s: 0.5, max_speed_mps: 0.5, max_accel_mps2: Some(1.0)))),
    ],
    on_collision: Continue,
    filter: (enabled: true),
    mission: (resolve_deadlocks: {resolve}),
)"#
    )
}

#[test]
fn head_on_in_a_corridor_the_drones_block_each_other_for_good_without_the_resolution() {
    let summary =
        common::run(common::from_text(&corridor_with_a_branch(false, 14.0)), &RunOptions::default());
    let text = summary.to_text();
    for d in &summary.drones {
        assert!(!d.reached_goal, "{text}");
        assert!(d.stalled_at_end, "{text}");
        assert_eq!(d.yields, 0, "{text}");
    }
    assert!(!text.contains("yielded"), "{text}");
}

#[test]
fn with_the_resolution_the_later_drone_yields_into_the_branch_and_both_arrive() {
    let summary = common::run(common::from_text(&corridor_with_a_branch(true, 24.0)), &RunOptions::default());
    let text = summary.to_text();
    for d in &summary.drones {
        assert!(d.reached_goal, "{text}");
        assert_eq!(d.collisions, 0, "{text}");
        assert!(!d.stalled_at_end, "{text}");
        assert!(!d.yielding_at_end, "{text}");
        assert!(d.min_separation_m.is_some_and(|s| s > 0.0), "{text}");
        assert_eq!(d.violation_steps, 0, "{text}");
        assert_eq!(d.filter.as_ref().map_or(1, |f| f.uncertified_steps), 0, "{text}");
    }
    assert_eq!(summary.drones[0].yields, 0, "cf1 has priority: {text}");
    assert!(summary.drones[1].yields >= 1, "{text}");
    assert!(text.contains("deadlocks: ") && text.contains("yielded"), "{text}");
    let json: serde_json::Value = serde_json::from_str(&summary.to_json()).unwrap();
    assert!(json["drones"][1]["yields"].as_u64().unwrap() >= 1);
    assert!(json["drones"][1]["yield_s"].as_f64().unwrap() > 0.0);
    let ended = &json["drones"][1]["yields_ended"];
    let total: u64 = ["reached", "passed", "timeout"].iter().map(|k| ended[*k].as_u64().unwrap()).sum();
    assert_eq!(total, json["drones"][1]["yields"].as_u64().unwrap());
}

#[test]
fn the_yields_are_the_same_for_one_and_two_threads() {
    let run = |threads| {
        let options = RunOptions { threads: Some(threads), duration_s: Some(12.0), ..RunOptions::default() };
        common::run(common::from_text(&corridor_with_a_branch(true, 24.0)), &options)
    };
    let (one, two) = (run(1), run(2));
    assert!(one.drones.iter().any(|d| d.yields > 0), "{}", one.to_text());
    for (a, b) in one.drones.iter().zip(&two.drones) {
        assert_eq!(a.yields, b.yields);
        assert_eq!(a.yield_s.to_bits(), b.yield_s.to_bits());
        assert_eq!(a.min_separation_m.map(f64::to_bits), b.min_separation_m.map(f64::to_bits));
        assert_eq!(a.distance_m.to_bits(), b.distance_m.to_bits());
        assert_eq!(a.stalled_s.to_bits(), b.stalled_s.to_bits());
    }
}

#[test]
fn the_fields_of_the_resolution_are_validated() {
    let error = |text: &str| LoadedScenario::from_text(text, "s.ron", None).unwrap_err().to_string();
    let e = error(
        &corridor_with_a_branch(true, 14.0)
            .replace("yield_after_s", "x")
            .replace("resolve_deadlocks: true", "resolve_deadlocks: true, yield_after_s: 0.0"),
    );
    assert!(e.contains("mission.yield_after_s") && e.contains("[0.02, 60]"), "{e}");
    let e = error(
        &corridor_with_a_branch(true, 14.0).replace("resolve_deadlocks: true", "resolve_deadlocks: maybe"),
    );
    assert!(e.contains("s.ron:") && e.contains("bool"), "{e}");
    let e = error(
        &corridor_with_a_branch(true, 14.0).replace("resolve_deadlocks: true", "resolve_deadlock: true"),
    );
    assert!(e.contains("resolve_deadlock") && e.contains("resolve_deadlocks"), "{e}");
}

/// `cf1` hovers at its only waypoint (parked from the start); `cf2` flies a waypoint route
/// whose straight line runs through `cf1`, nearly dead centre, and the 2 mN disturbance box on.
fn a_route_through_a_parked_drone(resolve: bool) -> String {
    format!(
        r#"Scenario(
    name: "parked_on_the_line", seed: 1, duration_s: 20.0,
    room: (min: (-1.6, -1.6, 0.0), max: (1.6, 1.6, 2.0)),
    drones: [
        (name: "cf1", start: (0.0, 0.0, 1.0),
            mission: Waypoints((waypoints: [(position: (0.0, 0.0, 1.0), hold_s: 0.5)]))),
        (name: "cf2", start: (0.011, -0.6, 1.0),
            mission: Waypoints((max_speed_mps: Some(0.4), waypoints: [(position: (0.0, 1.3, 1.0), hold_s: 1.0)]))),
    ],
    disturbance: (force_box_n: (0.002, 0.002, 0.002)),
    on_collision: Continue,
    filter: (enabled: true),
    mission: (resolve_deadlocks: {resolve}),
)"#
    )
}

#[test]
fn a_waypoint_route_pressed_against_a_parked_drone_stays_there_without_the_resolution() {
    let summary =
        common::run(common::from_text(&a_route_through_a_parked_drone(false)), &RunOptions::default());
    let text = summary.to_text();
    let cf2 = &summary.drones[1];
    assert!(!cf2.reached_goal && cf2.stalled_at_end && cf2.yields == 0, "{text}");
}

#[test]
fn with_the_resolution_the_route_detours_around_the_parked_drone_and_arrives() {
    let summary =
        common::run(common::from_text(&a_route_through_a_parked_drone(true)), &RunOptions::default());
    let text = summary.to_text();
    for d in &summary.drones {
        assert!(d.reached_goal && !d.stalled_at_end && !d.yielding_at_end, "{text}");
        assert_eq!((d.collisions, d.violation_steps), (0, 0), "{text}");
        assert_eq!(d.filter.as_ref().map_or(1, |f| f.uncertified_steps), 0, "{text}");
    }
    assert_eq!(summary.drones[0].yields, 0, "a parked drone never yields: {text}");
    assert_eq!(summary.drones[1].yields, 1, "{text}");
    let json: serde_json::Value = serde_json::from_str(&summary.to_json()).unwrap();
    assert_eq!(json["drones"][1]["yields_ended"]["reached"].as_u64(), Some(1), "{text}");
    assert!(text.contains("cf2") && text.contains("yielded 1 time"), "{text}");
}
