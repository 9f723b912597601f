//! Stalled drones: two drones head on in a corridor too tight to pass stop in front of each other
//! for good and are both reported stalled at the end; drones that fly their routes are not.

mod common;

use safeflight::RunOptions;

/// The head-on corridor with the filters keeping the two drones apart: neither gets to its goal.
fn head_on() -> String {
    common::head_on_corridor("(enabled: true)")
}

#[test]
fn head_on_in_a_tight_corridor_both_drones_are_stalled_at_the_end() {
    let summary = common::run(common::from_text(&head_on()), &RunOptions::default());
    let text = summary.to_text();
    for d in &summary.drones {
        assert!(!d.reached_goal, "{text}");
        assert!(d.stalled_at_end, "{text}");
        assert!(d.stall_episodes >= 1, "{text}");
        // Stalled at least the run's last second (the stall needs 3 s without progress).
        assert!(d.stalled_s > 1.0 && d.stalled_s < summary.sim_time_s - 3.0 + 1e-9, "{text}");
    }
    assert_eq!(text.matches("still stalled at the end (deadlock?)").count(), 2, "{text}");
    let json: serde_json::Value = serde_json::from_str(&summary.to_json()).unwrap();
    assert_eq!(json["drones"][0]["stalled_at_end"], serde_json::json!(true));
    assert!(json["drones"][1]["stalled_s"].as_f64().unwrap() > 1.0);
    assert_eq!(json["stall_window_s"].as_f64(), Some(3.0));
}

#[test]
fn the_two_drones_flying_their_routes_never_stall() {
    let summary = common::run(common::builtin("two_drones"), &RunOptions::default());
    let text = summary.to_text();
    for d in &summary.drones {
        assert!(d.reached_goal, "{text}");
        assert_eq!(d.stall_episodes, 0, "{text}");
        assert_eq!(d.stalled_s, 0.0, "{text}");
        assert!(!d.stalled_at_end, "{text}");
    }
    assert!(!text.contains("stalled"), "{text}");
}

/// In the paper's maze the way to the goal leads round walls, away from the goal as the crow
/// flies for seconds at a time: measured through the free space, that is progress, not a stall
/// (measured as a straight line, seed 1 read as 1.6 s stalled at a turn).
#[test]
fn flying_round_the_maze_walls_is_progress() {
    let summary =
        common::run(common::builtin("paper_maze"), &RunOptions { seed: Some(1), ..RunOptions::default() });
    let text = summary.to_text();
    let d = &summary.drones[0];
    assert!(d.reached_goal, "{text}");
    assert_eq!(d.stall_episodes, 0, "{text}");
}
