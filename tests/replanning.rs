//! The planner in the loop: RRT* replanning every T steps (the paper's Algorithm 1).

mod common;

use safeflight::{RunOptions, Simulation};
use safeflight_core::{MeasuredState, Reference};
use safeflight_replan::PlannedFlight;

const OPEN_ROOM: &str = r#"Scenario(
    name: "replan", duration_s: 4.0,
    room: (min: (-1.0, -1.0, -0.1), max: (2.0, 2.0, 1.5)),
    obstacles: [(name: "pillar", center: (0.5, 0.5, 0.7), half_extents: (0.15, 0.15, 0.8))],
    drones: [(name: "cf1", start: (0.0, 0.0, 0.5),
        mission: PlanTo((goal: (1.0, 1.0, 0.5), max_speed_mps: 0.5)))],
    planner: (replan_every_steps: 7, iterations: 400),
)"#;

fn attempts(sim: &mut Simulation) -> Vec<u64> {
    let world = sim.app_mut().world_mut();
    let mut q = world.query::<&PlannedFlight>();
    q.single(world).unwrap().log.attempt_steps.clone()
}

#[test]
fn the_planner_fires_exactly_every_t_steps() {
    let mut sim = Simulation::new(common::from_text(OPEN_ROOM), &RunOptions::default()).unwrap();
    for _ in 0..50 {
        sim.step();
    }
    assert_eq!(attempts(&mut sim), vec![0, 7, 14, 21, 28, 35, 42, 49]);
}

#[test]
fn a_drone_that_left_its_plan_replans_at_once() {
    let mut sim = Simulation::new(common::from_text(OPEN_ROOM), &RunOptions::default()).unwrap();
    for _ in 0..10 {
        sim.step();
    }
    // Put the reference far from the drone, as a large disturbance would: the next step's
    // replan must not wait for step 14.
    {
        let world = sim.app_mut().world_mut();
        let mut q = world.query::<(&MeasuredState, &mut Reference)>();
        let (_, mut r) = q.single_mut(world).unwrap();
        r.position.x += 0.5;
    }
    sim.step();
    assert_eq!(attempts(&mut sim), vec![0, 7, 10]);
}

#[test]
fn paper_maze_with_plan_to_reaches_the_goal_without_collision() {
    let s = common::run(common::builtin("paper_maze"), &RunOptions::default());
    let d = &s.drones[0];
    assert!(d.reached_goal, "{}", s.to_text());
    assert_eq!(d.collisions, 0, "{}", s.to_text());
    let p = d.planner.as_ref().expect("planner statistics");
    // A failed replan (no trajectory within the limits from a moving start) keeps the previous
    // trajectory; it must stay rare.
    assert!(p.replans >= 10 && p.failures * 10 <= p.replans + p.failures, "{}", s.to_text());
    assert!(p.adopted >= 1, "{}", s.to_text());
}

#[test]
fn plan_command_prints_json_with_the_path() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_safeflight"))
        .args(["plan", "paper_maze", "--iterations", "800", "--seed", "3", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let d = &v[0];
    assert_eq!(d["found"], true);
    assert_eq!(d["iterations"], 800);
    for f in ["cost_m", "time_to_first_solution_ms", "tree_size", "collision_checks", "planning_time_ms"] {
        assert!(d[f].is_number(), "{f}");
    }
    let path = d["path"].as_array().unwrap();
    assert_eq!(path[0], serde_json::json!([0.0, 0.0, 0.0]));
    assert_eq!(path.last().unwrap(), &serde_json::json!([1.0, 1.2, 0.5]));
    let cost = d["cost_m"].as_f64().unwrap();
    assert!((2.93..3.4).contains(&cost), "{cost}");
}
