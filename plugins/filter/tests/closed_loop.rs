//! Closed loop on the nominal RK4 model: the paper's LQR tracking a step reference, bare and
//! filtered.

mod common;
use common::*;
use nalgebra::Vector3;
use safeflight_filter::*;
use safeflight_vehicle::StateExt;

const BOUNDS: [f64; 3] = [0.2, 0.05, 0.2];
/// Allowed excess over an angle bound on the nonlinear plant \[rad\].
const ANGLE_TOL: f64 = 1e-6;

fn report(name: &str, r: &Run) {
    let n = r.outcomes.len();
    let qp = r.outcomes.iter().filter(|o| o.qp_solved).count();
    let fb = r.outcomes.iter().filter(|o| o.fallback.is_some()).count();
    let iv = r.outcomes.iter().filter(|o| o.intervened).count();
    println!(
        "{name}: max |angles| {:.6?}, QP on {qp}/{n} steps, interventions {iv}, fallbacks {fb}",
        r.max_angles()
    );
}

fn exceeds(angles: [f64; 3]) -> bool {
    (0..3).any(|i| angles[i] > BOUNDS[i] + 1e-3)
}

#[test]
fn filtered_lqr_stays_within_angle_bounds_and_bare_lqr_does_not() {
    let m = model();
    let x0 = hover_at([0.0, 0.0, 1.0].into());
    let bare = run(&m, None, x0, &step_reference, &[], 10.0, None);
    assert!(exceeds(bare.max_angles()), "bare LQR should violate C: {:?}", bare.max_angles());

    let mut f = PredictiveFilter::new(m.clone(), FilterSettings::default()).unwrap();
    let r = run(&m, Some(&mut f), x0, &step_reference, &[], 10.0, None);
    report("LTV filter", &r);
    let a = r.max_angles();
    for i in 0..3 {
        assert!(a[i] <= BOUNDS[i] + ANGLE_TOL, "angle {i}: {} > {}", a[i], BOUNDS[i]);
    }
    assert!(r.outcomes.iter().all(|o| o.fallback != Some(FallbackKind::NoCertifiedPlan)));
    assert!(r.outcomes.iter().any(|o| o.intervened), "the filter must have intervened");
    // Still tracks: ends at the second set point (yaw held at its bound instead of 0.4).
    let last = r.states.last().unwrap();
    assert!((last.position() - nalgebra::Vector3::new(0.5, 0.5, 1.2)).norm() < 0.02, "{:?}", last.position());
    assert!((last[8] - 0.2).abs() < 2e-3, "yaw {}", last[8]);
    // The applied input always lies in U.
    let p = &m.params;
    for u in &r.applied {
        assert!(u.iter().all(|f| *f >= p.motor_thrust_min_n - 1e-12 && *f <= p.motor_thrust_max_n + 1e-12));
    }
}

#[test]
fn filtered_lqr_stays_within_bounds_under_bounded_random_disturbance() {
    let m = model();
    let x0 = hover_at([0.0, 0.0, 1.0].into());
    let (force_n, torque_nm) = (2e-3, 2e-7);
    let settings = FilterSettings {
        disturbance: DisturbanceBounds { force_n: [force_n; 3], torque_nm: [torque_nm; 3] },
        ..Default::default()
    };
    let mut f = PredictiveFilter::new(m.clone(), settings).unwrap();
    let s_t = f.tube().state[20];
    println!("tube at T: roll {:.2e} pitch {:.2e} yaw {:.2e} x {:.2e}", s_t[6], s_t[7], s_t[8], s_t[0]);
    for seed in [1, 2] {
        let mut d = Disturbance::new(force_n, torque_nm, seed);
        let r = run(&m, Some(&mut f), x0, &step_reference, &[], 10.0, Some(&mut d));
        report("LTV filter, disturbed", &r);
        let a = r.max_angles();
        for i in 0..3 {
            assert!(a[i] <= BOUNDS[i] + ANGLE_TOL, "seed {seed} angle {i}: {} > {}", a[i], BOUNDS[i]);
        }
        f = PredictiveFilter::new(m.clone(), f.settings().clone()).unwrap();
    }
}

#[test]
fn hover_linearisation_lets_pitch_exceed_its_bound_in_the_yaw_manoeuvre() {
    let m = model();
    let x0 = hover_at([0.0, 0.0, 1.0].into());
    let mut worst = [0.0; 2];
    for (k, lin) in [Linearisation::Hover, Linearisation::Trajectory].into_iter().enumerate() {
        let mut f =
            PredictiveFilter::new(m.clone(), FilterSettings { linearisation: lin, ..Default::default() })
                .unwrap();
        let r = run(&m, Some(&mut f), x0, &step_reference, &[], 10.0, None);
        report(&format!("{lin:?}"), &r);
        let a = r.max_angles();
        worst[k] = (0..3).map(|i| a[i] - BOUNDS[i]).fold(f64::MIN, f64::max);
    }
    println!("largest excess over an angle bound: hover {:.3e} rad, LTV {:.3e} rad", worst[0], worst[1]);
    assert!(worst[0] > 1e-4, "the hover model should be caught out by the couplings");
    assert!(worst[1] <= ANGLE_TOL);
}

#[test]
fn wall_between_drone_and_reference_is_not_hit() {
    let m = model();
    let r_robot = m.params.collision_radius_m;
    let wall = Aabb::new([0.5, -3.0, 0.0].into(), [0.7, 3.0, 3.0].into());
    let goal = |_t: f64| hover_at([1.2, 0.0, 1.0].into());
    let x0 = hover_at([0.0, 0.0, 1.0].into());
    let bare = run(&m, None, x0, &goal, &[wall], 5.0, None);
    let bare_min = bare.states.iter().map(|x| wall.distance(&x.position())).fold(f64::MAX, f64::min);
    assert!(bare_min < r_robot, "the bare LQR must hit the wall (closest {bare_min})");

    // Angle bounds relaxed so that only the wall limits the motion.
    let mut settings = FilterSettings::default();
    settings.bounds.pitch_rad = 0.2;
    let mut f = PredictiveFilter::new(m.clone(), settings).unwrap();
    let r = run(&m, Some(&mut f), x0, &goal, &[wall], 5.0, None);
    report("wall", &r);
    let closest = r.states.iter().map(|x| wall.distance(&x.position())).fold(f64::MAX, f64::min);
    println!("closest approach of the centre to the wall {closest:.4} m (radius {r_robot})");
    assert!(closest >= r_robot - 1e-6, "sphere penetrated the wall: {closest}");
    assert!(closest < r_robot + 0.1, "the drone should have come close to the wall: {closest}");
    assert!(r.outcomes.iter().any(|o| o.intervened));
}

/// Two boxes offset in x and y whose nearest corners leave a diagonal gap `extra` \[m\] wider
/// than the filter's sphere (radius + clearance), and the way through it: start, goal.
fn diagonal_gap(extra: f64, radius: f64) -> (Vec<Aabb>, Vector3<f64>, Vector3<f64>) {
    let s = (2.0 * radius + extra) / 2.0 / 2f64.sqrt();
    let a = Aabb::new([-s - 1.0, -s - 1.0, 0.0].into(), [-s, -s, 3.0].into());
    let b = Aabb::new([s, s, 0.0].into(), [s + 1.0, s + 1.0, 3.0].into());
    let dir = Vector3::new(1.0, -1.0, 0.0).normalize();
    let mid = Vector3::new(0.0, 0.0, 1.0);
    (vec![a, b], mid - dir * 0.6, mid + dir * 0.6)
}

#[test]
fn a_diagonal_gap_two_centimetres_wider_than_the_sphere_is_flown_through() {
    let m = model();
    let mut f = PredictiveFilter::new(m.clone(), FilterSettings::default()).unwrap();
    let radius = f.clearance_radius();
    let (boxes, start, goal) = diagonal_gap(0.06, radius);
    // The reference moves through the gap at 0.2 m/s and stops on the far side.
    let reference = move |t: f64| hover_at(start + (goal - start) * (t * 0.2 / 1.2).min(1.0));
    let r = run(&m, Some(&mut f), hover_at(start), &reference, &boxes, 10.0, None);
    report("diagonal gap", &r);
    let closest = r
        .states
        .iter()
        .map(|x| boxes.iter().map(|b| b.distance(&x.position())).fold(f64::MAX, f64::min))
        .fold(f64::MAX, f64::min);
    let end = r.states.last().unwrap().position();
    println!("closest approach {closest:.4} m (filter radius {radius}), end {end:?}");
    assert!(closest >= radius - 1e-6, "the sphere came within {closest} m of a box");
    assert!((end - goal).norm() < 0.05, "the drone did not get through: {end:?}");
    assert!(r.outcomes.iter().all(|o| o.fallback.is_none()), "a fallback on the way");
    let a = r.max_angles();
    assert!(a[0] <= 0.2 + ANGLE_TOL && a[1] <= 0.05 + ANGLE_TOL && a[2] <= 0.2 + ANGLE_TOL, "{a:?}");
}
