use super::*;

fn model() -> QuadrotorModel {
    QuadrotorModel::new(VehicleParams::crazyflie2())
}

/// A few states away from hover, with large angles and rates, so every term matters.
fn probe_points() -> Vec<(State, Input)> {
    let mut out = Vec::new();
    for (i, s) in [0.0, 0.3, -0.7, 1.1].into_iter().enumerate() {
        let mut x = State::zeros();
        for k in 0..12 {
            x[k] = s * ((k as f64 + 1.0) * 0.37 + i as f64).sin();
        }
        let u = Input::new(0.05, 0.07 + 0.01 * s, 0.06, 0.08 - 0.01 * s);
        out.push((x, u));
    }
    out
}

#[test]
fn hover_is_an_equilibrium() {
    let m = model();
    let mut x = State::zeros();
    x[0] = 0.3;
    x[2] = 1.0;
    assert!(m.derivative(&x, &m.hover_input()).norm() < 1e-12);
}

#[test]
fn analytic_jacobians_match_finite_differences() {
    let m = model();
    let h = 1e-6;
    for (x, u) in probe_points() {
        let (a, b) = m.jacobians(&x, &u);
        for k in 0..12 {
            let mut e = State::zeros();
            e[k] = h;
            let fd = (m.derivative(&(x + e), &u) - m.derivative(&(x - e), &u)) / (2.0 * h);
            let err = (fd - a.column(k)).norm();
            assert!(err < 1e-5 * (1.0 + fd.norm()), "df/dx col {k}: error {err}");
        }
        for k in 0..4 {
            let mut e = Input::zeros();
            e[k] = h;
            let fd = (m.derivative(&x, &(u + e)) - m.derivative(&x, &(u - e))) / (2.0 * h);
            let err = (fd - b.column(k)).norm();
            assert!(err < 1e-5 * (1.0 + fd.norm()), "df/du col {k}: error {err}");
        }
    }
}

#[test]
fn rk4_jacobians_match_finite_differences() {
    let m = model();
    let dt = 0.02;
    let h = 1e-6;
    for (x, u) in probe_points() {
        let (next, ad, bd) = m.rk4_step_with_jacobians(&x, &u, dt);
        assert!((next - m.rk4_step(&x, &u, dt)).norm() < 1e-14);
        for k in 0..12 {
            let mut e = State::zeros();
            e[k] = h;
            let fd = (m.rk4_step(&(x + e), &u, dt) - m.rk4_step(&(x - e), &u, dt)) / (2.0 * h);
            let err = (fd - ad.column(k)).norm();
            assert!(err < 1e-6 * (1.0 + fd.norm()), "Ad col {k}: error {err}");
        }
        for k in 0..4 {
            let mut e = Input::zeros();
            e[k] = h;
            let fd = (m.rk4_step(&x, &(u + e), dt) - m.rk4_step(&x, &(u - e), dt)) / (2.0 * h);
            let err = (fd - bd.column(k)).norm();
            assert!(err < 1e-6 * (1.0 + fd.norm()), "Bd col {k}: error {err}");
        }
    }
}

#[test]
fn hover_linearisation_matches_model_md() {
    let m = model();
    let (a, b) = m.jacobians(&State::zeros(), &m.hover_input());
    let g = 9.81;
    assert!((a[(3, 7)] - g).abs() < 1e-9, "x'' = +g theta");
    assert!((a[(4, 6)] + g).abs() < 1e-9, "y'' = -g phi");
    // Rate gains: (L/sqrt 2)/Ixx = 2005 per N, yaw (km/kf)/Izz = 1158 per N.
    assert!((b[(9, 0)] - 2005.0).abs() < 1.0, "{}", b[(9, 0)]);
    assert!((b[(11, 1)] - 1158.0).abs() < 1.0, "{}", b[(11, 1)]);
}

#[test]
fn rk4_converges_with_fourth_order() {
    let m = model();
    let (x0, u) = probe_points()[2];
    let run = |n: usize| {
        let mut x = x0;
        for _ in 0..n {
            x = m.rk4_step(&x, &u, 0.2 / n as f64);
        }
        x
    };
    let reference = run(2000);
    let e1 = (run(20) - reference).norm();
    let e2 = (run(40) - reference).norm();
    assert!(e1 / e2 > 12.0, "halving dt should cut the error ~16x: {e1} / {e2}");
}

/// The RK4 sensitivities by dense products, `k_ix = A_i (I + c_i k_(i-1)x)`,
/// `k_iu = A_i c_i k_(i-1)u + B_i`: the reference for the blocked propagation.
fn dense_rk4_jacobians(m: &QuadrotorModel, x: &State, u: &Input, dt: f64) -> (StateMatrix, InputMatrix) {
    let (mut kx, mut ku) = m.jacobians(x, u);
    let mut k = m.derivative(x, u);
    let (mut sum_x, mut sum_u) = (kx, ku);
    for (offset, weight) in [(dt / 2.0, 2.0), (dt / 2.0, 2.0), (dt, 1.0)] {
        let xs = x + k * offset;
        let (a, b) = m.jacobians(&xs, u);
        (kx, ku) = (a * (StateMatrix::identity() + kx * offset), a * ku * offset + b);
        sum_x += kx * weight;
        sum_u += ku * weight;
        k = m.derivative(&xs, u);
    }
    (StateMatrix::identity() + sum_x * (dt / 6.0), sum_u * (dt / 6.0))
}

#[test]
fn blocked_sensitivities_equal_the_dense_ones() {
    let m = model();
    let mut points = probe_points();
    points.push((State::zeros(), m.hover_input()));
    for (x, u) in points {
        let (_, ad, bd) = m.rk4_step_with_jacobians(&x, &u, 0.02);
        let (ad_ref, bd_ref) = dense_rk4_jacobians(&m, &x, &u, 0.02);
        assert!((ad - ad_ref).amax() <= 1e-14 * ad_ref.amax(), "{}", (ad - ad_ref).amax());
        assert!((bd - bd_ref).amax() <= 1e-14 * bd_ref.amax(), "{}", (bd - bd_ref).amax());
        // The blocks left out are zero in the dense product too.
        assert!(ad_ref.fixed_view::<9, 3>(3, 0).iter().all(|v| *v == 0.0));
        assert!(ad_ref.fixed_view::<6, 3>(6, 3).iter().all(|v| *v == 0.0));
        assert!(ad_ref.fixed_view::<3, 3>(9, 6).iter().all(|v| *v == 0.0));
    }
}
