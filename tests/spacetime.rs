//! The planner knows about time: on the shipped `sliding_door` and `pendulum`, a trajectory
//! that the moving box would cross is replanned before it happens (here: a wait short of the
//! box until the way is clear), with fewer filter interventions than the planner that knows
//! only the walls, no collision, no step over a bound, no uncertified input.

mod common;

use safeflight::{RunOptions, Summary};

/// The shipped scenario `name`, with the planner's look-ahead `lookahead_s` (0: off).
fn shipped(name: &str, seed: u64, lookahead_s: f64) -> Summary {
    let path = format!("{}/scenarios/{name}.ron", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap();
    let text = text.replacen("planner: (", &format!("planner: (moving_lookahead_s: {lookahead_s:?}, "), 1);
    let text = text.replacen("seed: 1,", &format!("seed: {seed},"), 1);
    common::run(common::from_text(&text), &RunOptions::default())
}

#[test]
fn the_planner_waits_for_the_door_instead_of_leaning_on_the_filter() {
    let before = shipped("sliding_door", 1, 0.0);
    let after = shipped("sliding_door", 1, 6.0);
    let (b, a) = (&before.drones[0], &after.drones[0]);
    let (fb, fa) = (b.filter.as_ref().unwrap(), a.filter.as_ref().unwrap());
    let planner = a.planner.as_ref().unwrap();
    assert!(a.reached_goal, "{}", after.to_text());
    assert_eq!(a.collisions, 0, "{}", after.to_text());
    assert_eq!(a.violation_steps, 0);
    assert_eq!(fa.uncertified_steps, 0);
    assert!(planner.waits >= 1, "{}", after.to_text());
    assert!(
        fa.interventions < fb.interventions,
        "interventions {} with the look-ahead, {} without",
        fa.interventions,
        fb.interventions
    );
    assert!(
        fa.chattering * 2.0 < fb.chattering,
        "chattering {} with, {} without",
        fa.chattering,
        fb.chattering
    );
    // Without the look-ahead the planner never sees a conflict.
    let p = b.planner.as_ref().unwrap();
    assert_eq!((p.spacetime_conflicts, p.waits), (0, 0));
}

#[test]
fn the_planner_lets_the_bar_pass_without_a_collision() {
    let after = shipped("pendulum", 1, 6.0);
    let a = &after.drones[0];
    assert!(a.reached_goal && a.collisions == 0 && a.violation_steps == 0, "{}", after.to_text());
    assert_eq!(a.filter.as_ref().unwrap().uncertified_steps, 0);
}
