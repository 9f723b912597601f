//! The space-time check against brute force: a dense time grid of the true distance between the
//! drone's reference and each predicted box.

use nalgebra::Vector3;
use safeflight_free_space::{Aabb, Axis, Motion, MovingBox};
use safeflight_planner::{
    BoxObstacle, BoxPrediction, PlanningWorld, Room, SpaceTimeQuery, StartState, Trajectory,
    TrajectorySettings, WaitQuery, arc_length_at, first_conflict, plan_wait,
};

const RADIUS: f64 = 0.11;
const RESOLUTION: f64 = 0.01;
/// Brute-force grid step \[s\].
const GRID: f64 = 5e-4;

fn world(obstacles: Vec<BoxObstacle>) -> PlanningWorld {
    PlanningWorld::new(Room { min: [-1.0, -1.0, 0.0], max: [3.0, 2.0, 1.5] }, obstacles, 0.07, 0.04).unwrap()
}

/// A flight at up to 0.5 m/s from rest, from (0, 0, 0.5) to (1.5, 1.2, 0.8) (a straight line
/// in the empty room: the corner is reduced away).
fn trajectory(w: &PlanningWorld) -> (Vec<Vector3<f64>>, Trajectory) {
    let path = vec![Vector3::new(0.0, 0.0, 0.5), Vector3::new(1.5, 0.0, 0.5), Vector3::new(1.5, 1.2, 0.8)];
    let tr =
        Trajectory::new(w, &path, &StartState::at_rest(path[0]), &TrajectorySettings::new(0.5, 1.0)).unwrap();
    (path, tr)
}

fn moving(center: [f64; 3], half: [f64; 3], motion: Motion) -> MovingBox {
    MovingBox { name: "m".into(), center, half_extents: half, motion }
}

/// Boxes that cross the flight, or come near it, on every kind of script, and forecasts.
fn predictions() -> Vec<BoxPrediction> {
    let script = |m| BoxPrediction::Script(m);
    vec![
        // A door across the flight, always covering its crossing point.
        script(moving(
            [0.8, 0.64, 0.66],
            [0.02, 0.3, 0.5],
            Motion::Sine { amplitude_m: [0.0, 0.3, 0.0], period_s: 5.0, phase_rad: 0.3 },
        )),
        script(moving(
            [1.5, 0.6, 0.6],
            [0.1, 0.1, 0.1],
            Motion::Circle { radius_m: 0.4, period_s: 3.0, axis: Axis::Z, phase_rad: 1.0 },
        )),
        script(moving(
            [0.4, -0.3, 0.5],
            [0.1, 0.1, 0.1],
            Motion::Bounce { velocity_mps: [0.3, 0.4, 0.0], min: [0.0, -0.6, 0.5], max: [2.0, 0.6, 0.5] },
        )),
        script(moving(
            [2.2, 1.0, 0.8],
            [0.05, 0.2, 0.2],
            Motion::Loop { waypoints: vec![[1.2, 1.0, 0.8], [1.2, 0.2, 0.5]], speed_mps: 0.35 },
        )),
        // Never near: the check must prove it.
        script(moving(
            [0.0, 1.6, 1.2],
            [0.1, 0.1, 0.1],
            Motion::Sine { amplitude_m: [1.0, 0.0, 0.0], period_s: 4.0, phase_rad: 0.0 },
        )),
        BoxPrediction::ConstantVelocity {
            name: "cv".into(),
            half_extents: Vector3::new(0.1, 0.1, 0.2),
            observed_at_s: 0.5,
            center: Vector3::new(1.0, -0.9, 0.5),
            velocity: Vector3::new(0.0, 0.25, 0.0),
            accel_bound_mps2: 0.05,
        },
    ]
}

/// The predicted box at time `t` \[s\] (not a hull over an interval).
fn box_at(b: &BoxPrediction, t: f64) -> Aabb {
    b.swept(t, t)
}

/// First grid time in `[from, to]` at which the sphere of `radius` touches `b`.
fn brute(tr: &Trajectory, start_s: f64, b: &BoxPrediction, from: f64, to: f64, radius: f64) -> Option<f64> {
    let n = ((to - from) / GRID).ceil() as usize;
    (0..=n)
        .map(|k| (from + GRID * k as f64).min(to))
        .find(|&t| box_at(b, t).distance(&tr.sample(t - start_s).pos) < radius)
}

#[test]
fn the_check_is_never_late_and_never_far_early() {
    let w = world(Vec::new());
    let (_, tr) = trajectory(&w);
    for (start_s, from, to) in [(0.0, 0.0, 9.0), (1.3, 2.0, 6.0), (-0.7, 0.0, 12.0)] {
        for (j, b) in predictions().into_iter().enumerate() {
            let v_box = match &b {
                BoxPrediction::Script(m) => m.max_speed_mps(),
                BoxPrediction::ConstantVelocity { velocity, accel_bound_mps2, .. } => {
                    velocity.norm() + accel_bound_mps2 * (to - from + 2.0)
                }
            };
            let q = SpaceTimeQuery {
                start_s,
                from_s: from,
                to_s: to,
                radius_m: RADIUS,
                resolution_s: RESOLUTION,
                time_margin_s: 0.0,
            };
            let found = first_conflict(&tr, std::slice::from_ref(&b), &q).map(|c| c.time_s);
            let truth = brute(&tr, start_s, &b, from, to, RADIUS);
            // Never later than the first contact on the grid.
            if let Some(t) = truth {
                let c = found
                    .unwrap_or_else(|| panic!("box {j}, window {from}..{to}: a contact at {t} s was missed"));
                assert!(c <= t + 1e-9, "box {j}: reported {c} s after the contact at {t} s");
            }
            // Never much earlier: a slightly larger sphere touches within the resolution.
            if let Some(c) = found {
                let slack = 3.0 * (0.5 + v_box) * RESOLUTION + 1e-3;
                let near = brute(&tr, start_s, &b, from, to, RADIUS + slack)
                    .unwrap_or_else(|| panic!("box {j}: a conflict at {c} s, but nothing within {slack} m"));
                assert!(
                    near <= c + RESOLUTION + GRID,
                    "box {j}: reported {c} s, the near miss is at {near} s"
                );
            }
        }
    }
    // Box 4 never comes near, box 0 crosses: both verdicts are certain.
    let q = SpaceTimeQuery {
        start_s: 0.0,
        from_s: 0.0,
        to_s: 30.0,
        radius_m: RADIUS,
        resolution_s: RESOLUTION,
        time_margin_s: 0.0,
    };
    assert!(first_conflict(&tr, &predictions()[4..5], &q).is_none());
    assert!(first_conflict(&tr, &predictions()[0..1], &q).is_some());
}

#[test]
fn the_position_hull_holds_every_sample() {
    let w = world(Vec::new());
    let (_, tr) = trajectory(&w);
    for (a, b) in [(-1.0, 0.3), (0.0, tr.duration()), (1.234, 1.244), (2.9, 3.7), (tr.duration() - 0.1, 99.0)]
    {
        let hull = tr.position_hull(a, b).inflated(1e-12);
        let n = 2000;
        for k in 0..=n {
            let p = tr.sample(a + (b - a) * k as f64 / n as f64).pos;
            assert!(hull.contains(&p), "[{a}, {b}]: {p:?} outside {hull:?}");
        }
    }
    // Tight on a short interval: within the distance flown.
    let hull = tr.position_hull(1.0, 1.01);
    assert!((hull.max - hull.min).norm() < 0.5 * 0.01 * 1.5);
}

#[test]
fn a_wait_stops_short_of_a_door_and_stays_clear() {
    let w = world(Vec::new());
    let (path, tr) = trajectory(&w);
    // A door across x = 0.8, shut for good from t = 0 on (it slides only in z, far above).
    let door = BoxPrediction::Script(moving(
        [0.8, 0.6, 0.5],
        [0.02, 1.0, 0.6],
        Motion::Sine { amplitude_m: [0.0, 0.0, 0.01], period_s: 10.0, phase_rad: 0.0 },
    ));
    let boxes = [door];
    let check = SpaceTimeQuery {
        start_s: 2.0,
        from_s: 2.0,
        to_s: 8.0,
        radius_m: RADIUS,
        resolution_s: RESOLUTION,
        time_margin_s: 0.0,
    };
    let conflict = first_conflict(&tr, &boxes, &check).expect("the flight crosses the door");
    let start = StartState::at_rest(path[0]);
    let before_m = arc_length_at(start.pos, &path, &conflict.position);
    let q = WaitQuery { check, hold_s: 5.0, step_m: 0.05, before_m };
    let wait = plan_wait(&w, &path, &start, &TrajectorySettings::new(0.5, 1.0), &boxes, &q).unwrap();
    assert!(wait.stop.x < 0.8 - 0.02 - RADIUS && wait.stop.x > 0.8 - 0.02 - RADIUS - 0.1, "{:?}", wait.stop);
    let long = SpaceTimeQuery { to_s: 40.0, ..check };
    assert!(first_conflict(&wait.trajectory, &boxes, &long).is_none());
    for k in 0..4000 {
        let t = 2.0 + k as f64 * 0.01;
        let gap = box_at(&boxes[0], t).distance(&wait.trajectory.sample(t - 2.0).pos);
        assert!(gap >= RADIUS, "at {t} s the wait is {gap} m from the door");
    }
}

#[test]
fn a_detour_goes_around_where_the_box_will_be() {
    use rand::SeedableRng;
    let w = world(Vec::new());
    let (_, tr) = trajectory(&w);
    // A small box swinging across the flight, in open space: there is room around it.
    let bar = BoxPrediction::Script(moving(
        [0.8, 0.64, 0.66],
        [0.05, 0.05, 0.1],
        Motion::Sine { amplitude_m: [0.0, 0.2, 0.0], period_s: 2.0, phase_rad: 0.0 },
    ));
    let boxes = [bar];
    let q = SpaceTimeQuery {
        start_s: 0.0,
        from_s: 0.0,
        to_s: 6.0,
        radius_m: RADIUS,
        resolution_s: RESOLUTION,
        time_margin_s: 0.0,
    };
    let conflict = first_conflict(&tr, &boxes, &q).expect("the bar swings through the flight");
    let start = StartState::at_rest(Vector3::new(0.0, 0.0, 0.5));
    let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(3);
    let (found, detour) = safeflight_planner::plan_detour(
        &w,
        &start,
        Vector3::new(1.5, 1.2, 0.8),
        &safeflight_planner::PlannerSettings::default(),
        &TrajectorySettings::new(0.5, 1.0),
        &boxes,
        &conflict,
        (0.0, 6.0),
        &q,
        &mut rng,
    )
    .expect("room to go around");
    assert!(found.path.len() >= 2);
    assert!(first_conflict(&detour, &boxes, &q).is_none());
    assert!(brute(&detour, 0.0, &boxes[0], 0.0, 6.0, RADIUS).is_none());
}
