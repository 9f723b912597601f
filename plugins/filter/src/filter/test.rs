//! The QP itself: Clarabel's answers satisfy the KKT conditions of the assembled problem and
//! match an independent dense ADMM solver on a small instance.

use super::*;
use nalgebra::{DMatrix, DVector};
use safeflight_vehicle::VehicleParams;

fn model() -> Arc<QuadrotorModel> {
    Arc::new(QuadrotorModel::new(VehicleParams::crazyflie2()))
}

fn dense(m: &clarabel::algebra::CscMatrix<f64>) -> DMatrix<f64> {
    let mut d = DMatrix::zeros(m.m, m.n);
    for c in 0..m.n {
        for k in m.colptr[c]..m.colptr[c + 1] {
            d[(m.rowval[k], c)] = m.nzval[k];
        }
    }
    d
}

/// Recorded problems: states and aggressive desired inputs that make the filter intervene.
fn recorded() -> Vec<(State, Input)> {
    let m = model();
    let h = m.hover_input();
    let mut out = Vec::new();
    let mut x = State::zeros();
    x[2] = 1.0;
    out.push((x, h + Input::new(0.06, 0.06, -0.03, -0.03)));
    x[3] = 0.3;
    x[7] = 0.04;
    x[10] = 0.5;
    out.push((x, h + Input::new(-0.03, 0.07, 0.07, -0.03)));
    x[8] = 0.15;
    x[11] = 0.8;
    x[6] = -0.1;
    out.push((x, h + Input::new(0.08, -0.03, 0.08, -0.03)));
    out
}

fn filter(t: usize) -> PredictiveFilter {
    let settings = FilterSettings {
        horizon: t,
        certify_desired_first: false,
        max_qp_solves: 1,
        active_set_shortcut: false,
        ..Default::default()
    };
    PredictiveFilter::new(model(), settings).unwrap()
}

/// An empty room whose centres at the default clearance radius (0.075 m) may be anywhere in
/// `[-1.5, 1.5]^2 x [0.2, 2]`.
fn space() -> FreeSpace {
    let r = 0.075;
    FreeSpace::new(Room { min: [-1.5 - r, -1.5 - r, 0.2 - r], max: [1.5 + r, 1.5 + r, 2.0 + r] }, Vec::new())
        .unwrap()
}

#[test]
fn clarabel_solutions_satisfy_kkt() {
    let mut f = filter(20);
    for (x, u_des) in recorded() {
        let o = f.step(&FilterRequest { state: &x, u_des: &u_des, reference: &x, free_space: &space() });
        assert!(matches!(o.status, FilterStatus::Solved | FilterStatus::NotVerified), "{:?}", o.status);
        assert!(o.intervention_n > 1e-3, "the recorded problems should need an intervention");
        let (p, a) = (dense(&f.layout.P), dense(&f.layout.A));
        let p = DMatrix::from_fn(p.nrows(), p.ncols(), |i, j| if i <= j { p[(i, j)] } else { p[(j, i)] });
        let sol = &f.solver.solution;
        let (z, y, s) = (
            DVector::from_column_slice(&sol.x),
            DVector::from_column_slice(&sol.z),
            DVector::from_column_slice(&sol.s),
        );
        let q = DVector::from_column_slice(&f.layout.q);
        let b = DVector::from_column_slice(&f.layout.b);
        let stationarity = (&p * &z + &q + a.transpose() * &y).amax();
        let primal = (&a * &z + &s - &b).amax();
        let n_eq = f.layout.n_eq;
        let eq_slack = s.rows(0, n_eq).amax();
        let cone = (n_eq..s.len()).map(|i| (-s[i]).max(-y[i])).fold(0.0, f64::max);
        let gap = (n_eq..s.len()).map(|i| s[i] * y[i]).sum::<f64>().abs();
        println!(
            "KKT: stationarity {stationarity:.1e} primal {primal:.1e} eq slack {eq_slack:.1e} cone {cone:.1e} gap {gap:.1e}"
        );
        assert!(stationarity < 1e-6 && primal < 1e-6 && eq_slack < 1e-9 && cone <= 1e-12 && gap < 1e-6);
    }
}

/// OSQP-style ADMM on dense matrices: min 1/2 z'Pz + q'z, l <= Az <= u.
fn admm(
    p: &DMatrix<f64>,
    q: &DVector<f64>,
    a: &DMatrix<f64>,
    l: &DVector<f64>,
    u: &DVector<f64>,
) -> DVector<f64> {
    let (n, m) = (q.len(), l.len());
    let (sigma, rho) = (1e-6, 10.0);
    let kkt = p + DMatrix::identity(n, n) * sigma + a.transpose() * a * rho;
    let chol = kkt.cholesky().expect("ADMM matrix is positive definite");
    let (mut x, mut z, mut y) = (DVector::zeros(n), DVector::zeros(m), DVector::zeros(m));
    for _ in 0..200_000 {
        let rhs = &x * sigma - q + a.transpose() * (&z * rho - &y);
        x = chol.solve(&rhs);
        let ax = a * &x;
        let z_new = DVector::from_fn(m, |i, _| (ax[i] + y[i] / rho).clamp(l[i], u[i]));
        y += (&ax - &z_new) * rho;
        let dz = (&z_new - &z).amax();
        z = z_new;
        if (&ax - &z).amax() < 1e-11 && dz < 1e-11 {
            break;
        }
    }
    x
}

#[test]
fn clarabel_matches_an_independent_admm_solver_on_a_small_instance() {
    let mut f = filter(4);
    for (x, u_des) in recorded() {
        let o = f.step(&FilterRequest { state: &x, u_des: &u_des, reference: &x, free_space: &space() });
        if !o.qp_solved || !matches!(o.status, FilterStatus::Solved | FilterStatus::NotVerified) {
            continue;
        }
        let (p, a) = (dense(&f.layout.P), dense(&f.layout.A));
        let p = DMatrix::from_fn(p.nrows(), p.ncols(), |i, j| if i <= j { p[(i, j)] } else { p[(j, i)] });
        let q = DVector::from_column_slice(&f.layout.q);
        let b = DVector::from_column_slice(&f.layout.b);
        let n_eq = f.layout.n_eq;
        let l = DVector::from_fn(b.len(), |i, _| if i < n_eq { b[i] } else { f64::NEG_INFINITY });
        let z_admm = admm(&p, &q, &a, &l, &b);
        let z = DVector::from_column_slice(&f.solver.solution.x);
        let diff_u0 = (z.rows(0, 4) - z_admm.rows(0, 4)).amax();
        let obj = |z: &DVector<f64>| 0.5 * z.dot(&(&p * z)) + q.dot(z);
        println!(
            "T=4: |u0 clarabel - u0 admm| = {diff_u0:.2e} (scaled), objective {:.8} vs {:.8}",
            obj(&z),
            obj(&z_admm)
        );
        assert!(diff_u0 < 1e-4, "{diff_u0}");
        assert!((obj(&z) - obj(&z_admm)).abs() < 1e-6 * (1.0 + obj(&z).abs()));
    }
}

/// The dual active-set method returns Clarabel's optimum on the recorded problems, cold and
/// warm-started from a wrong guess (every row of the terminal set).
#[test]
fn dual_active_set_matches_clarabel_on_recorded_problems() {
    let mut f = filter(20);
    for (x, u_des) in recorded() {
        f.step(&FilterRequest { state: &x, u_des: &u_des, reference: &x, free_space: &space() });
        let clarabel = f.solver.solution.x.clone();
        let terminal: Vec<usize> = (0..f.layout.n_ineq())
            .filter(|&k| {
                matches!(f.layout.rows[k], Row::StateUpper { i: 20, .. } | Row::StateLower { i: 20, .. })
            })
            .collect();
        for guess in [Vec::new(), terminal] {
            let mut solver = DualActiveSet::new(&f.layout);
            let sol = solver.solve(&f.layout, &f.jac, &guess, 1000, 1e-10).expect("solved");
            let diff = sol.z.iter().zip(&clarabel).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            let first = (0..4).map(|m| (sol.z[m] - clarabel[m]).abs() * f.layout.sigma).fold(0.0, f64::max);
            let (eq, ineq) = f.layout.violation(&sol.z);
            let (_, clarabel_ineq) = f.layout.violation(&clarabel);
            for z in [&sol.z, &clarabel] {
                let (by_steps, sparse) = (f.layout.violation_by_steps(z, &f.jac), f.layout.violation(z));
                assert_eq!(
                    (by_steps.0.to_bits(), by_steps.1.to_bits()),
                    (sparse.0.to_bits(), sparse.1.to_bits())
                );
            }
            let cost = |z: &[f64]| {
                (0..4).map(|m| 0.5 * z[m] * z[m] + f.layout.q[m] * z[m]).sum::<f64>()
                    + (4..80).map(|j| 0.5 * f.settings.tail_proximal_weight * z[j] * z[j]).sum::<f64>()
            };
            println!(
                "guess of {} rows: {} steps, {} active, |z - z_clarabel| {diff:.1e}, |u0 - u0_clarabel| {first:.1e} N, \
                 eq {eq:.1e} ineq {ineq:.1e} (Clarabel {clarabel_ineq:.1e}), cost {:.12} (Clarabel {:.12})",
                guess.len(),
                solver.steps_taken(),
                sol.active.len(),
                cost(&sol.z),
                cost(&clarabel),
            );
            assert!(sol.active.iter().all(|(_, l)| *l >= 0.0));
            // Clarabel stops at its own tolerances (1e-8, gap and feasibility); the active-set
            // point is exact to rounding (stationary by construction, feasible to 1e-10).
            assert!(first < 1e-8 && diff < 1e-5 && eq < 1e-9 && ineq < 1e-9, "{first} {diff} {eq} {ineq}");
        }
    }
}
