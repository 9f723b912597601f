//! Closed-loop behaviour of the LQR on the rapier plant.

mod common;

fn step_scenario(target: [f64; 3]) -> String {
    format!(
        r#"Scenario(
    name: "step", duration_s: 8.0,
    room: (min: (-3.0, -3.0, -0.1), max: (3.0, 3.0, 4.0)),
    drones: [(name: "cf1", start: (0.0, 0.0, 1.0),
        mission: Waypoints((waypoints: [(position: ({}, {}, {}), hold_s: 100.0)])))],
)"#,
        target[0], target[1], target[2]
    )
}

#[test]
fn lqr_settles_a_one_metre_step_in_each_axis_within_five_seconds_with_under_ten_percent_overshoot() {
    for axis in 0..3 {
        let mut target = [0.0, 0.0, 1.0];
        target[axis] += 1.0;
        let states = common::trace(common::from_text(&step_scenario(target)), 400);
        let start = [0.0, 0.0, 1.0][axis];
        let progress: Vec<f64> = states.iter().map(|s| s[0][axis] - start).collect();
        let overshoot = progress.iter().cloned().fold(f64::MIN, f64::max) - 1.0;
        assert!(overshoot < 0.10, "axis {axis}: overshoot {:.1} %", overshoot * 100.0);
        // Settled: within 2 % of the step from t = 5 s on (step 250).
        let worst = progress[250..].iter().map(|p| (p - 1.0).abs()).fold(0.0, f64::max);
        assert!(worst < 0.02, "axis {axis}: error {worst:.4} m after 5 s");
        // The other axes stay put.
        let off_axis = states
            .iter()
            .flat_map(|s| {
                (0..3).filter(move |&i| i != axis).map(move |i| (s[0][i] - [0.0, 0.0, 1.0][i]).abs())
            })
            .fold(0.0, f64::max);
        assert!(off_axis < 0.05, "axis {axis}: cross-coupling {off_axis:.4} m");
    }
}

#[test]
fn hover_scenario_holds_within_a_millimetre() {
    let states = common::trace(common::builtin("hover"), 500);
    let worst = states
        .iter()
        .map(|s| (s[0].fixed_rows::<3>(0) - nalgebra::Vector3::new(0.0, 0.0, 1.0)).norm())
        .fold(0.0, f64::max);
    assert!(worst < 1e-3, "drift {worst} m");
}
