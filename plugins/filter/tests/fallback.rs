//! Failures: the filter never applies an uncertified u_des.

mod common;
use common::*;
use safeflight_filter::*;
use safeflight_vehicle::State;

fn space() -> FreeSpace {
    open_space()
}

fn tilted(pitch: f64) -> State {
    let mut x = hover_at([0.0, 0.0, 1.0].into());
    x[7] = pitch;
    x
}

#[test]
fn state_outside_c_before_any_plan_is_reported_loudly_and_u_des_not_applied() {
    let m = model();
    let mut f = PredictiveFilter::new(m.clone(), FilterSettings::default()).unwrap();
    let x = tilted(0.2); // pitch bound is 0.05
    let u_des = m.hover_input();
    let o = f.step(&FilterRequest::new(&x, &u_des, &x, &space()));
    assert!(!o.status.is_certified(), "{:?}", o.status);
    assert_eq!(o.status, FilterStatus::Infeasible);
    assert_eq!(o.fallback, Some(FallbackKind::NoCertifiedPlan));
    assert!(o.intervened && (o.u_safe - u_des).norm() > 1e-4);
    // The hover hold pushes the pitch back (negative pitch torque for positive pitch).
    let (_, tau) = m.mixer.wrench(&o.u_safe);
    assert!(tau.y < 0.0);
    assert!(!f.has_certified_plan());
}

#[test]
fn failure_after_a_plan_uses_the_backup_then_the_hover_hold() {
    let m = model();
    let mut f = PredictiveFilter::new(m.clone(), FilterSettings::default()).unwrap();
    let x = hover_at([0.0, 0.0, 1.0].into());
    let u_des = m.hover_input();
    let o = f.step(&FilterRequest::new(&x, &u_des, &x, &space()));
    assert_eq!(o.status, FilterStatus::DesiredCertified);
    let plan = o.predicted.clone();
    // The plan: the horizon and the braking tail after it.
    let steps = plan.len() - 1;
    assert_eq!(steps, 20 + FilterSettings::default().terminal.braking_steps);
    // The world jumps outside C: nothing is certifiable any more.
    let bad = tilted(-0.3);
    for k in 1..=steps + 5 {
        let o = f.step(&FilterRequest::new(&bad, &u_des, &x, &space()));
        assert!(o.fallback.is_some(), "step {k}: {:?}", o.status);
        assert!(o.intervened, "u_des must never pass uncertified");
        let expected =
            if k < steps { FallbackKind::BackupPlan { index: k } } else { FallbackKind::HoverHold };
        assert_eq!(o.fallback, Some(expected), "step {k}");
    }
    // Non-finite numbers are reported, not propagated.
    let nan = State::repeat(f64::NAN);
    let o = f.step(&FilterRequest::new(&nan, &u_des, &x, &space()));
    assert_eq!(o.status, FilterStatus::NonFiniteInput);
    assert!(o.u_safe.iter().all(|v| v.is_finite()));
}

#[test]
fn safe_u_des_passes_unchanged() {
    let m = model();
    let x = hover_at([0.0, 0.0, 1.0].into());
    let u_des = m.hover_input() + nalgebra::Vector4::new(1e-3, -1e-3, 5e-4, -5e-4);
    let mut f = PredictiveFilter::new(m.clone(), FilterSettings::default()).unwrap();
    let o = f.step(&FilterRequest::new(&x, &u_des, &x, &space()));
    assert_eq!(o.status, FilterStatus::DesiredCertified);
    assert_eq!(o.u_safe, u_des);
    assert!(!o.intervened && !o.qp_solved);
    // Through the QP alone, with the paper's cost (tail weight only for uniqueness), the answer is
    // the same to the solver's accuracy.
    let settings =
        FilterSettings { certify_desired_first: false, tail_proximal_weight: 1e-6, ..Default::default() };
    let mut f = PredictiveFilter::new(m.clone(), settings).unwrap();
    let o = f.step(&FilterRequest::new(&x, &u_des, &x, &space()));
    assert!(o.qp_solved && o.status.is_certified(), "{:?}", o.status);
    assert!((o.u_safe - u_des).norm() < 1e-6, "{:e}", (o.u_safe - u_des).norm());
    // With the default proximal weight the QP trades a little of u(0) for a tail closer to the
    // previous plan: the documented price of that term (0.04 % of the hover thrust here).
    let settings = FilterSettings { certify_desired_first: false, ..Default::default() };
    let mut f = PredictiveFilter::new(m.clone(), settings).unwrap();
    let o = f.step(&FilterRequest::new(&x, &u_des, &x, &space()));
    println!("QP only, default tail weight: |u_safe - u_des| = {:.2e} N", (o.u_safe - u_des).norm());
    assert!((o.u_safe - u_des).norm() < 1e-4);
}

#[test]
fn hover_states_are_equilibria_and_the_terminal_law_keeps_s_t_inside_c() {
    let m = model();
    let f = PredictiveFilter::new(m.clone(), FilterSettings::default()).unwrap();
    // (i) every hover state (any position, any yaw) is invariant under u_hover.
    for (p, yaw) in [([0.3, -1.0, 2.0], 0.0), ([1.0, 1.0, 0.5], 0.19), ([-2.0, 0.4, 1.0], -0.2)] {
        let mut x = hover_at(p.into());
        x[8] = yaw;
        let next = m.rk4_step(&x, &m.hover_input(), DT);
        assert!((next - x).amax() < 1e-12, "hover at yaw {yaw} drifts by {:e}", (next - x).amax());
    }
    // (ii) the terminal law, started at the corners of S_T on the nonlinear model, stays in C
    // and U and within the certified excursion (plus a small nonlinear slack).
    let ts = &f.settings().terminal;
    let exc = *f.terminal_excursion();
    let k = *f.ancillary_gain();
    let hold = hover_at([0.0, 0.0, 1.0].into());
    let mut worst = [0.0f64; 12];
    for corner in 0..256u32 {
        let sgn = |b: u32| if corner & (1 << b) != 0 { 1.0 } else { -1.0 };
        let mut x = hold;
        for i in 0..3 {
            x[3 + i] = sgn(i as u32) * ts.speed_mps[i];
            x[9 + i] = sgn(3 + i as u32) * ts.body_rate_radps[i];
        }
        x[6] = sgn(6) * ts.tilt_rad[0];
        x[7] = sgn(7) * ts.tilt_rad[1];
        for _ in 0..500 {
            let u = m.hover_input() - k * (x - hold);
            assert!(u.iter().all(|f| *f > m.params.motor_thrust_min_n && *f < m.params.motor_thrust_max_n));
            x = m.rk4_step(&x, &u, DT);
            assert!(
                x[6].abs() <= 0.2 && x[7].abs() <= 0.05 && x[8].abs() <= 0.2,
                "corner {corner}: {:?}",
                x.as_slice()
            );
            for c in 0..12 {
                worst[c] = worst[c].max((x[c] - hold[c]).abs() / exc[c]);
            }
        }
        assert!((x - hold).amax() < 1e-3, "the terminal law must converge");
    }
    // Nonlinear excursion / certified excursion, per component: the linear certificate is
    // accurate to a few per cent; yaw (invisible to the hover linearisation) carries a factor 2.
    println!("nonlinear / certified terminal excursion: {worst:.3?}");
    for (c, w) in worst.iter().enumerate() {
        assert!(*w <= 1.05, "component {c}: {w}");
    }
}

#[test]
fn settings_are_validated_with_typed_errors() {
    let m = model();
    let s = FilterSettings { horizon: 1, ..Default::default() };
    assert!(matches!(
        PredictiveFilter::new(m.clone(), s),
        Err(FilterError::Settings(SettingsError::OutOfRange { field: "horizon", .. }))
    ));
    let mut s = FilterSettings::default();
    s.terminal.speed_mps = [1.0; 3];
    assert!(matches!(
        PredictiveFilter::new(m.clone(), s),
        Err(FilterError::Settings(SettingsError::TerminalSetNotAdmissible { .. }))
    ));
    let s = FilterSettings {
        disturbance: DisturbanceBounds { force_n: [0.05; 3], torque_nm: [0.0; 3] },
        ..Default::default()
    };
    assert!(matches!(
        PredictiveFilter::new(m.clone(), s),
        Err(FilterError::Settings(SettingsError::TubeTooWide { .. }))
    ));
    for bad in [-0.1, 0.6, f64::NAN] {
        let s = FilterSettings { tightened_retry: bad, ..Default::default() };
        assert!(matches!(
            PredictiveFilter::new(m.clone(), s),
            Err(FilterError::Settings(SettingsError::OutOfRange { field: "tightened_retry", .. }))
        ));
    }
}

/// The terminal speed box after the tube is S_T less the tube's tightening at the end of the
/// braking tail, and the largest box of its shape that `largest_terminal_speed_mps` reports
/// builds a filter, where one a per cent wider does not.
#[test]
fn the_terminal_speed_room_and_the_largest_admissible_box() {
    let m = model();
    // `paper_maze_wind`'s filter with its old terminal set.
    let mut settings = FilterSettings {
        disturbance: DisturbanceBounds { force_n: [3e-3, 0.0, 0.0], torque_nm: [0.0; 3] },
        ..Default::default()
    };
    settings.terminal.speed_mps = [0.05; 3];
    settings.terminal.tilt_rad = [0.03; 2];
    settings.terminal.body_rate_radps = [0.3, 0.3, 0.1];
    let f = PredictiveFilter::new(m.clone(), settings.clone()).unwrap();
    let n = settings.horizon + settings.tail_steps();
    let room = f.terminal_speed_room();
    for (i, (bound, left)) in room.iter().enumerate() {
        assert!((bound - settings.terminal.speed_mps[i]).abs() < 1e-12, "{room:?}");
        let tightening = f.tube().state[n][3 + i];
        assert!((bound - left - tightening).abs() < 1e-12, "{room:?}");
    }
    // The force along x only: y and z keep their bounds, x loses most of its own.
    assert!(room[0].1 < 0.6 * room[0].0 && room[1].1 == room[1].0, "{room:?}");

    let largest = PredictiveFilter::largest_terminal_speed_mps(&m, &settings).unwrap();
    let ratio = largest[0] / settings.terminal.speed_mps[0];
    assert!(ratio > 1.0, "{largest:?}");
    for (l, s) in largest.iter().zip(settings.terminal.speed_mps) {
        assert!((l / s - ratio).abs() < 1e-12, "the shape is kept: {largest:?}");
    }
    let with = |speeds: [f64; 3]| {
        let mut s = settings.clone();
        s.terminal.speed_mps = speeds;
        PredictiveFilter::new(m.clone(), s)
    };
    assert!(with(largest).is_ok());
    assert!(matches!(
        with(largest.map(|v| v * 1.01)),
        Err(FilterError::Settings(SettingsError::TerminalSetNotAdmissible { .. }))
    ));
}
