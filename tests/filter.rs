//! The predictive safety filter in the loop, on the rapier plant.

mod common;

use safeflight::RunOptions;

const DISTURBANCE: &str = "disturbance: (force_box_n: (0.002, 0.002, 0.002), torque_box_nm: (2e-7, 2e-7, 2e-7)),\n    on_collision:";

#[test]
fn step_tracking_stays_inside_every_angle_bound_with_the_filter_and_leaves_them_without() {
    let filtered = common::run(common::builtin("step_tracking"), &RunOptions::default());
    let bare =
        common::run(common::builtin("step_tracking"), &RunOptions { no_filter: true, ..Default::default() });
    let disturbed_text =
        include_str!("../scenarios/step_tracking.ron").replacen("on_collision:", DISTURBANCE, 1);
    let disturbed = common::run(common::from_text(&disturbed_text), &RunOptions::default());

    for (name, s) in [("no disturbance", &filtered), ("bounded disturbance", &disturbed)] {
        let d = &s.drones[0];
        let v = &d.max_violation_rad;
        assert!(v.roll <= 1e-6 && v.pitch <= 1e-6 && v.yaw <= 1e-6, "{name}: {}", s.to_text());
        assert_eq!(d.violation_steps, 0, "{name}");
        let f = d.filter.as_ref().expect("filter ran");
        assert_eq!(f.steps, 500);
        assert!(f.interventions > 100, "{name}: the steps need the filter");
        assert_eq!(f.uncertified_steps, 0, "{name}");
        assert!(d.reached_goal, "{name}: still reaches the last waypoint: {}", s.to_text());
    }
    let d = &bare.drones[0];
    assert!(d.filter.is_none());
    assert!(d.max_violation_rad.roll > 0.1 && d.max_violation_rad.pitch > 0.1, "{}", bare.to_text());
}

#[test]
fn a_reference_through_a_wall_is_corrected_and_nothing_is_hit() {
    // The reference jumps to a point behind a wall: the bare LQR flies straight into it.
    let text = |filter: bool| {
        format!(
            r#"Scenario(
        name: "wall", duration_s: 6.0,
        room: (min: (-1.0, -1.0, -0.1), max: (1.0, 2.0, 1.5)),
        obstacles: [(name: "wall", center: (0.0, 0.45, 0.7), half_extents: (1.0, 0.025, 0.8))],
        drones: [(name: "cf1", start: (0.0, 0.0, 0.6),
            mission: Waypoints((waypoints: [(position: (0.0, 1.0, 0.6), hold_s: 10.0)])))],
        angle_bounds_rad: (roll: 0.2, pitch: 0.2, yaw: 0.2),
        filter: (enabled: {filter}),
        on_collision: StopRun,
    )"#
        )
    };
    let bare = common::run(common::from_text(&text(false)), &RunOptions::default());
    assert_eq!(bare.drones[0].collisions, 1, "{}", bare.to_text());
    assert_eq!(bare.drones[0].collision_events[0].with, "wall");

    let filtered = common::run(common::from_text(&text(true)), &RunOptions::default());
    let d = &filtered.drones[0];
    assert_eq!(d.collisions, 0, "{}", filtered.to_text());
    assert_eq!(filtered.steps, 300, "flies the whole run");
    let f = d.filter.as_ref().unwrap();
    assert!(f.interventions > 0 && f.uncertified_steps == 0, "{}", filtered.to_text());
}

#[test]
fn a_safe_command_passes_unchanged() {
    let text = include_str!("../scenarios/hover.ron").replacen(
        "drones:",
        "filter: (enabled: true),\n    angle_bounds_rad: (roll: 0.2, pitch: 0.05, yaw: 0.2),\n    drones:",
        1,
    );
    let s = common::run(common::from_text(&text), &RunOptions::default());
    let f = s.drones[0].filter.as_ref().unwrap();
    assert_eq!(f.steps, 500);
    assert_eq!(f.interventions, 0, "{}", s.to_text());
    assert_eq!(f.fallbacks, 0);
}

#[test]
fn filtered_runs_are_deterministic() {
    let strip = |mut s: safeflight::Summary| {
        s.wall_time_s = 0.0;
        s.real_time_factor = 0.0;
        for d in &mut s.drones {
            if let Some(f) = &mut d.filter {
                f.solve_us = safeflight::summary::SolveTimes { median: 0.0, p90: 0.0, p99: 0.0, max: 0.0 };
            }
        }
        s.to_json()
    };
    let a = strip(common::run(common::builtin("step_tracking"), &RunOptions::default()));
    let b = strip(common::run(common::builtin("step_tracking"), &RunOptions::default()));
    assert_eq!(a, b);
}

#[test]
fn planning_and_filtering_drones_on_two_threads_gives_bit_identical_runs() {
    let dir = common::TempDir::new("threads");
    let text = safeflight::bench::grid_scenario(4, 1.0);
    let mut logs = Vec::new();
    let mut summaries = Vec::new();
    for threads in [1, 2] {
        let path = dir.path(&format!("t{threads}.mcap"));
        let options =
            RunOptions { log_path: Some(path.clone()), threads: Some(threads), ..Default::default() };
        let mut s = common::run(common::from_text(&text), &options);
        s.wall_time_s = 0.0;
        s.real_time_factor = 0.0;
        s.log_path = None;
        s.layout_path = None;
        for d in &mut s.drones {
            let f = d.filter.as_mut().expect("filtered");
            f.solve_us = safeflight::summary::SolveTimes { median: 0.0, p90: 0.0, p99: 0.0, max: 0.0 };
            if let Some(p) = &mut d.planner {
                p.plan_ms = safeflight::summary::PlanTimes { median: 0.0, max: 0.0 };
            }
        }
        summaries.push(s.to_json());
        logs.push(std::fs::read(&path).unwrap());
    }
    assert_eq!(summaries[0], summaries[1]);
    assert!(logs[0] == logs[1], "logs differ between 1 and 2 threads");
    assert!(summaries[0].contains("\"interventions\""));
}
