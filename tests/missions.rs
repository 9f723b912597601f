//! Whole scenarios, run as a user runs them.

mod common;

use safeflight::RunOptions;

#[test]
fn paper_maze_waypoint_mission_reaches_the_goal_without_collision() {
    let s = common::run(common::builtin("paper_maze_waypoints"), &RunOptions::default());
    let d = &s.drones[0];
    assert!(d.reached_goal, "{}", s.to_text());
    assert_eq!(d.collisions, 0, "{}", s.to_text());
    assert_eq!(d.mission, "finished");
    assert_eq!(s.end, "every drone finished");
    assert!(s.steps < 1500, "finished early: {} steps", s.steps);
}

#[test]
fn two_drone_scenario_flies_both_drones_to_their_goals() {
    let s = common::run(common::builtin("two_drones"), &RunOptions::default());
    assert_eq!(s.drones.len(), 2);
    assert_eq!(s.drones[0].name, "cf1");
    assert_eq!(s.drones[1].name, "cf2");
    for d in &s.drones {
        assert!(d.reached_goal, "{}", s.to_text());
        assert_eq!(d.collisions, 0, "{}", s.to_text());
        assert!(d.distance_m > 3.5, "{} flew {} m", d.name, d.distance_m);
    }
}

#[test]
fn bare_lqr_on_step_tracking_exceeds_the_paper_bounds() {
    // The filter's test bench: without a filter the steps drive the LQR past the bounds.
    let s =
        common::run(common::builtin("step_tracking"), &RunOptions { no_filter: true, ..Default::default() });
    let d = &s.drones[0];
    assert_eq!(s.steps, 500);
    assert!(d.max_violation_rad.pitch > 0.0 && d.max_violation_rad.roll > 0.0, "{}", s.to_text());
    assert!(d.violation_steps > 0);
    assert!(d.reached_goal);
}

#[test]
fn a_collision_is_recorded_with_the_obstacle_name_and_stops_the_run() {
    // A route straight through a wall (the check rejects waypoints inside obstacles, not
    // segments through them).
    let text = r#"Scenario(
        name: "crash", duration_s: 10.0,
        room: (min: (-1.0, -1.0, -0.1), max: (1.0, 2.0, 1.5)),
        obstacles: [(name: "wall", center: (0.0, 0.5, 0.7), half_extents: (1.0, 0.025, 0.8))],
        drones: [(name: "cf1", start: (0.0, 0.0, 0.5),
            mission: Waypoints((max_speed_mps: Some(0.5), waypoints: [(position: (0.0, 1.0, 0.5))])))],
        on_collision: StopRun,
    )"#;
    let s = common::run(common::from_text(text), &RunOptions::default());
    let d = &s.drones[0];
    assert_eq!(d.collisions, 1, "{}", s.to_text());
    assert_eq!(d.collision_events[0].with, "wall");
    assert!(s.end.contains("collided with `wall`"), "{}", s.end);
    assert!(d.mission.starts_with("stopped"));
    assert!(!d.reached_goal);
}

#[test]
fn the_same_seed_gives_the_same_summary_and_a_different_seed_a_different_one() {
    let opts = RunOptions::default();
    let a = common::run(common::builtin("paper_maze_waypoints"), &opts);
    let b = common::run(common::builtin("paper_maze_waypoints"), &opts);
    let strip = |mut s: safeflight::Summary| {
        s.wall_time_s = 0.0;
        s.real_time_factor = 0.0;
        s
    };
    let (a, b) = (strip(a), strip(b));
    assert_eq!(a.to_json(), b.to_json());
    let c = strip(common::run(
        common::builtin("paper_maze"),
        &RunOptions { seed: Some(99), ..Default::default() },
    ));
    assert_ne!(
        a.drones[0].max_abs_angle_rad, c.drones[0].max_abs_angle_rad,
        "the disturbance depends on the seed"
    );
}

#[test]
fn duration_override_caps_the_run() {
    let s =
        common::run(common::builtin("hover"), &RunOptions { duration_s: Some(1.0), ..Default::default() });
    assert_eq!(s.steps, 50);
    assert!((s.sim_time_s - 1.0).abs() < 1e-12);
    assert_eq!(s.end, "duration elapsed");
}
