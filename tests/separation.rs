//! Drones kept apart by their filters: each drone's filter keeps its plan off the others' plans
//! (`filter.separate_drones`, on by default; see `safeflight_safety::predictions`). The gaps are
//! measured here from the drones' traced states, independently of the summary.

mod common;

use safeflight::RunOptions;

/// Two drones whose straight routes cross at the room's centre at the same height and time.
fn crossing(separate: bool) -> String {
    format!(
        r#"Scenario(
    name: "crossing", seed: 1, duration_s: 12.0,
    room: (min: (-1.5, -1.5, 0.0), max: (1.5, 1.5, 2.0)),
    drones: [
        (name: "cf1", start: (-1.0, 0.0, 1.0),
            mission: Waypoints((max_speed_mps: Some(0.4), waypoints: [(position: (1.0, 0.0, 1.0), hold_s: 1.0)]))),
        (name: "cf2", start: (0.0, -1.0, 1.0),
            mission: Waypoints((max_speed_mps: Some(0.4), waypoints: [(position: (0.0, 1.0, 1.0), hold_s: 1.0)]))),
    ],
    on_collision: Continue,
    filter: (enabled: true, separate_drones: {separate}),
)"#
    )
}

/// The smallest centre distance between the two drones over a trace \[m\].
fn min_distance(trace: &[Vec<safeflight_vehicle::State>]) -> f64 {
    trace
        .iter()
        .map(|xs| (xs[0].fixed_rows::<3>(0) - xs[1].fixed_rows::<3>(0)).norm())
        .fold(f64::INFINITY, f64::min)
}

const RADIUS_M: f64 = 0.07;

#[test]
fn crossing_drones_pass_each_other_with_the_filters_keeping_them_apart() {
    let summary = common::run(common::from_text(&crossing(true)), &RunOptions::default());
    for d in &summary.drones {
        assert_eq!(d.collisions, 0, "{}", summary.to_text());
        assert!(d.reached_goal, "{}", summary.to_text());
        assert_eq!(d.violation_steps, 0, "{}", summary.to_text());
        let f = d.filter.as_ref().unwrap();
        assert_eq!(f.uncertified_steps, 0, "{}", summary.to_text());
    }
    let trace = common::trace(common::from_text(&crossing(true)), 400);
    let d = min_distance(&trace);
    assert!(d > 2.0 * RADIUS_M, "centre distance {d}");
}

/// The same routes with `separate_drones: false`: they collide, so the test above is not vacuous.
#[test]
fn without_separation_the_crossing_drones_collide() {
    let summary = common::run(common::from_text(&crossing(false)), &RunOptions::default());
    assert!(summary.drones.iter().all(|d| d.collisions >= 1), "{}", summary.to_text());
}

/// Head on in a corridor too tight to pass: the filters stop the drones in front of each other
/// (neither reaches its goal), and they never touch.
#[test]
fn head_on_in_a_tight_corridor_the_drones_stop_short_of_each_other() {
    let text = &common::head_on_corridor("(enabled: true)");
    let summary = common::run(common::from_text(text), &RunOptions::default());
    for d in &summary.drones {
        assert_eq!(d.collisions, 0, "{}", summary.to_text());
        assert!(!d.reached_goal, "{}", summary.to_text());
        assert_eq!(d.filter.as_ref().unwrap().uncertified_steps, 0, "{}", summary.to_text());
    }
    let d = min_distance(&common::trace(common::from_text(text), 400));
    assert!(d > 2.0 * RADIUS_M, "centre distance {d}");
}

/// Two drones hovering at their starts, `cf2` `dy` \[m\] behind `cf1` along y (and 0.011 m off
/// its axis), with a 2 mN disturbance box.
fn side_by_side(dy: f64) -> String {
    format!(
        r#"Scenario(
    name: "side_by_side", seed: 1, duration_s: 1.0,
    room: (min: (-1.5, -1.5, 0.0), max: (1.5, 1.5, 2.0)),
    drones: [
        (name: "cf1", start: (0.0, 0.0, 1.0), mission: Waypoints((waypoints: [(position: (0.0, 0.0, 1.0), hold_s: 0.5)]))),
        (name: "cf2", start: (0.011, {:?}, 1.0), mission: Waypoints((waypoints: [(position: (0.011, {:?}, 1.0), hold_s: 0.5)]))),
    ],
    disturbance: (force_box_n: (0.002, 0.002, 0.002)),
    filter: (enabled: true),
)"#,
        -dy, -dy
    )
}

#[test]
fn starts_closer_than_the_filters_can_certify_are_refused_with_the_distance_that_would_do() {
    // 0.15 m apart: the scenario's check passes (two radii plus the clearance is 0.145 m), but
    // `cf2`'s first plan cannot keep off the box `cf1`'s filter holds it in.
    let loaded = common::from_text(&side_by_side(0.15));
    let Err(e) = safeflight::build_app(&loaded, &RunOptions::default()) else { panic!("refused") };
    let e = e.to_string();
    assert!(e.contains("`drones[1].start`") && e.contains("`cf1`") && e.contains("further apart"), "{e}");
    let more: f64 = e.split("at least ").nth(1).and_then(|r| r.split(' ').next()).unwrap().parse().unwrap();
    assert!(more > 0.0 && more < 0.05, "{e}");
    // That much further (and a millimetre): both filters certify from the first step on.
    let summary = common::run(common::from_text(&side_by_side(0.15 + more + 1e-3)), &RunOptions::default());
    for d in &summary.drones {
        assert_eq!(d.filter.as_ref().map(|f| f.uncertified_steps), Some(0), "{}", summary.to_text());
    }
}
