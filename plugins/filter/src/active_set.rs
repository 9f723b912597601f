//! A warm-started active-set shortcut for the first-input QP, certified by its KKT conditions.
//!
//! With the first-input cost, `P` is diagonal on the scaled inputs and zero on the states, so
//! after eliminating the states (`δx(i) = sum_{j<i} A_{i-1}..A_{j+1} σB_j ũ(j)`) the QP is
//! `min 1/2 ũ'Hũ + q'ũ  s.t.  c_k ũ <= b_k` with `H` diagonal. For a guessed active set `W`
//! (the previous step's active constraints, shifted by one step) the equality-constrained
//! problem has the closed form
//!
//! ```text
//! ũ = ũ_0 - H^-1 C_W' λ,   (C_W H^-1 C_W') λ = C_W ũ_0 - b_W,   ũ_0 = -H^-1 q,
//! ```
//! an `|W| x |W|` system. If `λ >= 0` and every other row holds, the KKT conditions of the
//! convex QP hold, so this *is* its unique optimum (the same point Clarabel converges to). If
//! not, the most negative multiplier leaves or the most violated row joins `W` (a primal-dual
//! active-set step), a few times at most; then the caller falls back to Clarabel. Rows of
//! `C_W` come from one backward pass through the Jacobians each, `O(i * 12^2)`.

use crate::predictor::{InputMatrix, StateMatrix};
use crate::qp_layout::{QpLayout, Row};
use nalgebra::{DMatrix, DVector, SVector};
use safeflight_vehicle::{N_INPUTS, N_STATES};

/// An optimum found by the active-set shortcut.
pub(crate) struct ActiveSetSolution {
    /// The full QP variable `[ũ, δx]`.
    pub z: Vec<f64>,
    /// Active rows and their multipliers.
    pub active: Vec<(usize, f64)>,
}

/// Row `k` of the condensed constraints, `c_k` over the scaled inputs.
fn condensed_row(layout: &QpLayout, jac: &[(StateMatrix, InputMatrix)], k: usize, out: &mut [f64]) {
    out.iter_mut().for_each(|v| *v = 0.0);
    let (i, c, sign, input) = match layout.rows[k] {
        Row::InputUpper { i, m } => (i, m, 1.0, true),
        Row::InputLower { i, m } => (i, m, -1.0, true),
        Row::StateUpper { i, c } => (i, c, 1.0, false),
        Row::StateLower { i, c } => (i, c, -1.0, false),
    };
    if input {
        out[layout.u_col(i) + c] = sign;
        return;
    }
    let mut w = SVector::<f64, N_STATES>::zeros();
    w[c] = sign;
    for j in (0..i).rev() {
        let (a, b) = &jac[j];
        let coeff = b.tr_mul(&w) * layout.sigma;
        let col = layout.u_col(j);
        for m in 0..N_INPUTS {
            out[col + m] = coeff[m];
        }
        w = a.tr_mul(&w);
    }
}

/// Tries to solve the QP currently held in `layout` (Jacobians `jac`) from the active set
/// `guess`. `None`: not applicable (cost not diagonal), degenerate, or no KKT point within
/// `max_changes` active-set changes.
pub(crate) fn solve(
    layout: &QpLayout,
    jac: &[(StateMatrix, InputMatrix)],
    guess: &[usize],
    max_changes: usize,
    tol: f64,
) -> Option<ActiveSetSolution> {
    let h = layout.u_diag.as_ref()?;
    let t = layout.t;
    let n_u = N_INPUTS * t;
    if layout.q[n_u..].iter().any(|v| *v != 0.0) {
        return None;
    }
    let u0: Vec<f64> = (0..n_u).map(|j| -layout.q[j] / h[j]).collect();
    let n_eq = layout.n_eq;
    let mut active: Vec<usize> = guess.to_vec();
    active.sort_unstable();
    active.dedup();
    // Condensed rows by row index, each computed once per call (the set changes by one row).
    let mut rows: std::collections::HashMap<usize, Vec<f64>> = std::collections::HashMap::new();
    let mut z = vec![0.0; layout.n_var];
    for changes in 0..=max_changes {
        let n_a = active.len();
        let mut cmat = DMatrix::<f64>::zeros(n_a, n_u);
        let mut rhs = DVector::<f64>::zeros(n_a);
        for (r, &k) in active.iter().enumerate() {
            let row = rows.entry(k).or_insert_with(|| {
                let mut row = vec![0.0; n_u];
                condensed_row(layout, jac, k, &mut row);
                row
            });
            let mut cu0 = 0.0;
            for j in 0..n_u {
                cmat[(r, j)] = row[j];
                cu0 += row[j] * u0[j];
            }
            rhs[r] = cu0 - layout.b[n_eq + k];
        }
        let lambda = if n_a > 0 {
            let mut s = DMatrix::<f64>::zeros(n_a, n_a);
            for r1 in 0..n_a {
                for r2 in 0..=r1 {
                    let v: f64 = (0..n_u).map(|j| cmat[(r1, j)] * cmat[(r2, j)] / h[j]).sum();
                    s[(r1, r2)] = v;
                    s[(r2, r1)] = v;
                }
            }
            s.cholesky()?.solve(&rhs)
        } else {
            DVector::zeros(0)
        };
        // ũ = ũ_0 - H^-1 C' λ, then the states by the dynamics.
        let ct_l = cmat.transpose() * &lambda;
        for j in 0..n_u {
            z[j] = u0[j] - ct_l[j] / h[j];
        }
        fill_states(layout, jac, &mut z);
        // Dual feasibility first, then primal.
        let (mut worst_dual, mut worst_dual_at) = (-tol, None);
        for (r, l) in lambda.iter().enumerate() {
            if *l < worst_dual {
                worst_dual = *l;
                worst_dual_at = Some(r);
            }
        }
        if let Some(r) = worst_dual_at {
            if changes == max_changes {
                return None;
            }
            active.remove(r);
            continue;
        }
        match most_violated(layout, &z, &active, tol) {
            None => {
                let active = active.iter().copied().zip(lambda.iter().copied()).collect();
                return Some(ActiveSetSolution { z, active });
            }
            Some((k, _)) => {
                if changes == max_changes {
                    return None;
                }
                active.push(k);
            }
        }
    }
    None
}

/// The states `δx(1..=T)` of `z`'s inputs by the linearised dynamics, written into `z`.
fn fill_states(layout: &QpLayout, jac: &[(StateMatrix, InputMatrix)], z: &mut [f64]) {
    let mut dx = SVector::<f64, N_STATES>::zeros();
    for (i, (a, b)) in jac.iter().enumerate().take(layout.t) {
        let c = layout.u_col(i);
        let du = SVector::<f64, N_INPUTS>::from_column_slice(&z[c..c + N_INPUTS]);
        dx = a * dx + b * du * layout.sigma;
        let xc = layout.x_col(i + 1);
        z[xc..xc + N_STATES].copy_from_slice(dx.as_slice());
    }
}

/// The inequality row outside `active` violated most by `z` (more than `tol`), and by how much.
fn most_violated(layout: &QpLayout, z: &[f64], active: &[usize], tol: f64) -> Option<(usize, f64)> {
    let n_eq = layout.n_eq;
    let mut is_active = vec![false; layout.rows.len()];
    for &k in active {
        is_active[k] = true;
    }
    let mut best: Option<(usize, f64)> = None;
    for (k, rw) in layout.rows.iter().enumerate() {
        let value = match *rw {
            Row::InputUpper { i, m } => z[layout.u_col(i) + m],
            Row::InputLower { i, m } => -z[layout.u_col(i) + m],
            Row::StateUpper { i, c } => z[layout.x_col(i) + c],
            Row::StateLower { i, c } => -z[layout.x_col(i) + c],
        };
        let viol = value - layout.b[n_eq + k];
        if viol > best.map_or(tol, |b| b.1) && !is_active[k] {
            best = Some((k, viol));
        }
    }
    best
}

/// The dual active-set method of Goldfarb and Idnani (1983) on the condensed first-input QP:
/// start at the unconstrained optimum `ũ_0 = -H^-1 q` (i.e. `u(0) = u_des`, tail = nominal) and
/// add the most violated constraint at a time, keeping the multipliers dual feasible (dropping
/// a constraint when its multiplier would turn negative). For a strictly convex QP (`H`
/// diagonal and positive) it terminates at the optimum; `None` after `max_iter` steps, on a
/// degenerate active set, or when it detects infeasibility (Clarabel then decides).
pub(crate) fn dual_active_set(
    layout: &QpLayout,
    jac: &[(StateMatrix, InputMatrix)],
    max_iter: usize,
    tol: f64,
) -> Option<ActiveSetSolution> {
    let h = layout.u_diag.as_ref()?;
    let n_u = N_INPUTS * layout.t;
    if layout.q[n_u..].iter().any(|v| *v != 0.0) {
        return None;
    }
    let ginv: Vec<f64> = h.iter().map(|v| 1.0 / v).collect();
    let mut z = vec![0.0; layout.n_var];
    for j in 0..n_u {
        z[j] = -layout.q[j] * ginv[j];
    }
    // Active constraints as GI normals n = -c_k (constraint n'x >= -b_k), with multipliers.
    let mut active: Vec<usize> = Vec::new();
    let mut normals: Vec<DVector<f64>> = Vec::new();
    let mut mult: Vec<f64> = Vec::new();
    // Gram matrix N' G^-1 N of the active normals, kept up to date as they come and go.
    let mut gram: Vec<Vec<f64>> = Vec::new();
    let mut row = vec![0.0; n_u];
    let mut steps = 0;
    loop {
        fill_states(layout, jac, &mut z);
        let Some((p, viol)) = most_violated(layout, &z, &active, tol) else {
            let active = active.into_iter().zip(mult).collect();
            return Some(ActiveSetSolution { z, active });
        };
        condensed_row(layout, jac, p, &mut row);
        let np = DVector::from_iterator(n_u, row.iter().map(|v| -v));
        let mut slack = -viol;
        let mut u_plus = 0.0;
        loop {
            steps += 1;
            if steps > max_iter {
                return None;
            }
            let n_a = active.len();
            let ginv_np = DVector::from_fn(n_u, |j, _| ginv[j] * np[j]);
            let rhs = DVector::from_fn(n_a, |a1, _| normals[a1].dot(&ginv_np));
            let (zdir, r) = if n_a == 0 {
                (ginv_np.clone(), DVector::zeros(0))
            } else {
                let m = DMatrix::<f64>::from_fn(n_a, n_a, |a1, a2| gram[a1][a2]);
                let r = m.cholesky()?.solve(&rhs);
                let mut zdir = ginv_np.clone();
                for (a1, nrm) in normals.iter().enumerate() {
                    for j in 0..n_u {
                        zdir[j] -= ginv[j] * nrm[j] * r[a1];
                    }
                }
                (zdir, r)
            };
            let zn = zdir.dot(&np);
            let mut t1 = f64::INFINITY;
            let mut drop = None;
            for (j, rj) in r.iter().enumerate() {
                if *rj > 1e-14 && mult[j] / rj < t1 {
                    t1 = mult[j] / rj;
                    drop = Some(j);
                }
            }
            let dependent = zn <= 1e-14 * np.norm_squared().max(1e-300);
            let t2 = if dependent { f64::INFINITY } else { -slack / zn };
            let t = t1.min(t2);
            if !t.is_finite() {
                return None;
            }
            if !dependent {
                for j in 0..n_u {
                    z[j] += t * zdir[j];
                }
                slack += t * zn;
            }
            for (j, rj) in r.iter().enumerate() {
                mult[j] -= t * rj;
            }
            u_plus += t;
            if t2 <= t1 {
                for (a1, g) in gram.iter_mut().enumerate() {
                    g.push(rhs[a1]);
                }
                let mut new_row: Vec<f64> = rhs.iter().copied().collect();
                new_row.push(np.dot(&ginv_np));
                gram.push(new_row);
                active.push(p);
                normals.push(np);
                mult.push(u_plus);
                break;
            }
            let l = drop.expect("t1 finite");
            active.remove(l);
            normals.remove(l);
            mult.remove(l);
            gram.remove(l);
            for g in &mut gram {
                g.remove(l);
            }
        }
    }
}
