//! The active-set shortcut returns Clarabel's answer.

mod common;
use common::*;
use safeflight_filter::*;
use safeflight_vehicle::StateExt;

#[test]
fn active_set_shortcut_matches_clarabel_along_a_closed_loop_run() {
    let m = model();
    let k = controller_gain(&m);
    // One QP a step and no tightened retry: where that QP's plan fails its check, both fall
    // back alike (with the retry, a step's plan would come from other QPs in each filter).
    let fast = FilterSettings {
        max_qp_solves: 1,
        certify_desired_first: false,
        tightened_retry: 0.0,
        ..Default::default()
    };
    let slow = FilterSettings { active_set_shortcut: false, ..fast.clone() };
    let mut a = PredictiveFilter::new(m.clone(), fast).unwrap();
    let mut b = PredictiveFilter::new(m.clone(), slow).unwrap();
    let space = open_space();
    let mut x = hover_at([0.0, 0.0, 1.0].into());
    let (mut compared, mut worst) = (0, 0.0f64);
    for s in 0..300 {
        let x_ref = step_reference(s as f64 * DT);
        let u_des = lqr_input(&m, &k, &x, &x_ref);
        let req = FilterRequest::new(&x, &u_des, &x_ref, &space);
        let oa = a.step(&req);
        let ob = b.step(&req);
        if oa.status == FilterStatus::SolvedByActiveSet && ob.status == FilterStatus::Solved {
            compared += 1;
            worst = worst.max((oa.u_safe - ob.u_safe).amax());
        }
        x = m.rk4_step(&x, &oa.u_safe, DT);
    }
    println!("compared {compared} steps, largest |u_active_set - u_clarabel| = {worst:.2e} N");
    assert!(compared > 40, "only {compared} steps compared");
    // Both filters see the same states but keep their own plans (nominals), which differ by
    // Clarabel's tolerance, and the braking tail's rows are linearised along each one's own
    // nominal (measured 2.2e-5 N; 1.1e-5 N with the hover-linear rows); the answers agree far
    // below the motor resolution.
    assert!(worst < 5e-5, "{worst}");
    assert!(x.position().norm() > 0.5, "the drone should have moved");
}
