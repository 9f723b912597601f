//! The QP itself: Clarabel's answers satisfy the KKT conditions of the assembled problem and
//! match an independent dense ADMM solver on a small instance.

use super::*;
use crate::active_set::{DualActiveSet, GiveUp};
use clarabel::solver::{IPSolver, SolverStatus};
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
        retry_nominals: false,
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
        let o = f.step(&FilterRequest::new(&x, &u_des, &x, &space()));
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
        let o = f.step(&FilterRequest::new(&x, &u_des, &x, &space()));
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
        f.step(&FilterRequest::new(&x, &u_des, &x, &space()));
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
            // Clarabel stops at its own tolerances (1e-7, gap and feasibility); the active-set
            // point is exact to rounding (stationary by construction, feasible to 1e-10) and
            // never costs more than Clarabel's.
            assert!(first < 1e-6 && eq < 1e-9 && ineq < 1e-9, "{first} {diff} {eq} {ineq}");
            assert!(cost(&sol.z) <= cost(&clarabel) + 1e-6 * (1.0 + cost(&clarabel).abs()));
        }
    }
}

/// A reproducible value in `[lo, hi)`.
fn uniform(seed: &mut u64, lo: f64, hi: f64) -> f64 {
    *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    lo + (hi - lo) * ((*seed >> 11) as f64 / (1u64 << 53) as f64)
}

/// Thousands of random problems (feasible, infeasible, degenerate: states far outside C, short
/// horizons at high control rates, extreme and non-finite inputs) never panic, always give a
/// status that matches the input applied, and wherever the dual active-set method solves a QP
/// cold, Clarabel solves the same QP to the same first input; where it reports infeasibility,
/// Clarabel does not find a solution either.
#[test]
fn random_problems_never_panic_and_the_active_set_agrees_with_clarabel() {
    let m = model();
    let mut seed = 99u64;
    let (mut solved, mut agreed, mut infeasible_both, mut statuses) =
        (0, 0, 0, std::collections::BTreeMap::new());
    let mut worst_du: f64 = 0.0;
    for (t, dt) in [(2, 0.02), (5, 0.002), (10, 0.005), (20, 0.02), (20, 0.0001), (20, 0.05)] {
        let settings = FilterSettings { horizon: t, dt_s: dt, ..Default::default() };
        let Ok(mut f) = PredictiveFilter::new(m.clone(), settings) else { continue };
        for k in 0..300 {
            let mut x = State::zeros();
            x[2] = 1.0;
            let spread = [0.0, 0.03, 0.3, 1.0][k % 4];
            for i in 3..12 {
                x[i] = uniform(&mut seed, -spread, spread) * if i >= 9 { 10.0 } else { 1.0 };
            }
            if k % 50 == 7 {
                x[8] = 1e300;
            }
            let mut u = Input::from_fn(|_, _| uniform(&mut seed, -0.05, 0.25));
            if k % 97 == 13 {
                u[1] = f64::NAN;
            }
            if k % 89 == 5 {
                x[4] = f64::INFINITY;
            }
            let o = f.step(&FilterRequest::new(&x, &u, &x, &space()));
            *statuses.entry(format!("{:?}", o.status)).or_insert(0) += 1;
            assert_eq!(o.fallback.is_none(), o.status.is_certified(), "{:?} {:?}", o.status, o.fallback);
            assert!(o.u_safe.iter().all(|v| v.is_finite()), "{o:?}");
            if !o.qp_solved || !f.layout.q.iter().chain(&f.layout.b).all(|v| v.is_finite()) {
                continue;
            }
            // The last QP of the step, cold, by both solvers.
            let mut active = DualActiveSet::new(&f.layout);
            let by_active_set = active.solve(&f.layout, &f.jac, &[], 100_000, 1e-10);
            f.sync_qp_dynamics();
            let updated = f.solver.update_A(&f.layout.A.nzval).is_ok()
                && f.solver.update_q(&f.layout.q).is_ok()
                && f.solver.update_b(&f.layout.b).is_ok();
            assert!(updated);
            f.solver.solve();
            let clarabel = &f.solver.solution;
            match by_active_set {
                Ok(sol) => {
                    solved += 1;
                    assert!(sol.active.iter().all(|(_, l)| *l >= 0.0));
                    let (eq, ineq) = f.layout.violation(&sol.z);
                    assert!(eq < 1e-8 && ineq < 1e-8, "{eq} {ineq}");
                    if clarabel.status == SolverStatus::Solved {
                        // Both optimal: the exact active-set point never costs more than
                        // Clarabel's (which stops at its tolerances), and their inputs agree.
                        let w = f.settings.tail_proximal_weight;
                        let cost = |z: &[f64]| {
                            (0..4).map(|j| 0.5 * z[j] * z[j] + f.layout.q[j] * z[j]).sum::<f64>()
                                + (4..4 * t).map(|j| 0.5 * w * z[j] * z[j]).sum::<f64>()
                        };
                        let (ca, cc) = (cost(&sol.z), cost(&clarabel.x));
                        assert!(
                            ca <= cc + 1e-7 * (1.0 + cc.abs()),
                            "T = {t}, dt = {dt}: cost {ca} above Clarabel's {cc}"
                        );
                        let du = (0..4)
                            .map(|j| (sol.z[j] - clarabel.x[j]).abs() * f.layout.sigma)
                            .fold(0.0, f64::max);
                        worst_du = worst_du.max(du);
                        assert!(du < 1e-4, "T = {t}, dt = {dt}: |u0 - u0_clarabel| = {du} N");
                        agreed += 1;
                    }
                }
                Err(GiveUp::Infeasible) => {
                    assert!(
                        !matches!(clarabel.status, SolverStatus::Solved),
                        "T = {t}, dt = {dt}: the active-set method says infeasible, Clarabel solved it"
                    );
                    infeasible_both += 1;
                }
                Err(_) => {}
            }
        }
    }
    println!(
        "statuses {statuses:?}; active set solved {solved} (Clarabel solved {agreed} too, largest |du0| {worst_du:.1e} N), infeasible for both {infeasible_both}"
    );
    assert!(agreed > 100 && infeasible_both > 20, "{agreed} {infeasible_both}");
}

/// Re-solving after only the linear term changed (what the proximal iterations of the exact
/// eq. 7 do) gives the answer of a fresh solve warm-started from the last active set.
#[test]
fn resolve_after_a_new_linear_term_matches_a_fresh_solve() {
    let mut f = filter(20);
    let mut seed = 7u64;
    for (x, u_des) in recorded() {
        f.step(&FilterRequest::new(&x, &u_des, &x, &space()));
        // The centre enters `q` times `PROX_WEIGHT` (1e-3): a shift of up to 0.3 in `q`.
        let mut solver = DualActiveSet::new(&f.layout);
        let first = solver.solve(&f.layout, &f.jac, &[], 1000, 1e-10).expect("solved");
        let center: Vec<f64> = (0..4 * 19).map(|_| uniform(&mut seed, -300.0, 300.0)).collect();
        f.layout.set_prox_center(Some(&center));
        let again = solver.resolve(&f.layout, &f.jac, 1000, 1e-10).expect("re-solved");
        let guess: Vec<usize> = first.active.iter().map(|(k, _)| *k).collect();
        let fresh = DualActiveSet::new(&f.layout).solve(&f.layout, &f.jac, &guess, 1000, 1e-10);
        f.layout.set_prox_center(None);
        let fresh = fresh.expect("solved");
        let diff = again.z.iter().zip(&fresh.z).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        println!(
            "{} active before, {} after, |z_resolve - z_fresh| {diff:.1e}",
            first.active.len(),
            again.active.len()
        );
        assert!(diff < 1e-9, "{diff}");
        assert!(again.active.iter().all(|(_, l)| *l >= 0.0));
    }
}
