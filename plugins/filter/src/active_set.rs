//! The first-input QP by a warm-started dual active-set method (Goldfarb and Idnani 1983) with
//! an updated Cholesky factor, certified by its KKT conditions.
//!
//! With the first-input cost, `P` is diagonal on the scaled inputs and zero on the states, so
//! after eliminating the states (`δx(i) = sum_{j<i} A_{i-1}..A_{j+1} σB_j ũ(j)`) the QP is
//! `min 1/2 ũ'Hũ + q'ũ  s.t.  c_k'ũ <= b_k` with `H` diagonal and positive. In the variable
//! `v = H^{1/2} ũ` it reads `min 1/2 ||v - v_0||^2  s.t.  a_k'v <= b_k` with `a_k = H^{-1/2} c_k`
//! and `v_0 = -H^{-1/2} q`: the projection of `v_0` onto a polyhedron.
//!
//! # The method
//! The dual method keeps a set `W` of active constraints, their multipliers `λ_W >= 0` and the
//! point `v = v_0 - N λ_W` (`N = [a_k, k in W]`) that minimises the cost with `W` held as
//! equalities, and adds the most violated constraint at a time; a constraint whose multiplier
//! would turn negative on the way leaves `W`. Every step keeps dual feasibility and strictly
//! increases the cost, so it terminates, at the QP's unique optimum (the point Clarabel
//! converges to): on return, `v` satisfies every row to `tol`, `λ >= 0` and stationarity
//! holds by construction.
//!
//! - **Warm start.** The previous step's active set, shifted by one step, is loaded first as
//!   equalities (linearly dependent rows skipped); rows with negative multipliers leave one at
//!   a time. What is left is a valid starting point of the dual method, usually only a few
//!   steps from the optimum.
//! - **Re-solve.** When only `q` changes (the proximal iterations of the exact eq. 7), the
//!   active set and its factor are kept and only the multipliers recomputed for the new `v_0`.
//! - **Linear algebra.** `M = N'N = LL'` is kept factored: a row joins with one forward
//!   substitution (its new row of `L` is a by-product of the step direction), a row leaves
//!   with Givens rotations. One step costs `O(|W| n)` for `N'a_p` and `N r`, plus `O(|W|^2)` for
//!   the triangular solves, with `n = 4T`. A state row at step `i` depends on `ũ(0..i)` only, so
//!   products run over that prefix. All buffers live in the solver and are reused.
//! - **Rows.** `c_k` comes from one backward pass through the Jacobians, `O(i * 12^2)`, computed
//!   once when the row is first needed. The Jacobians are copied by rows once per solve, so that
//!   `A_j' w` runs over contiguous rows (with the summation order of the dense product).

use crate::predictor::{InputMatrix, StateMatrix};
use crate::qp_layout::{QpLayout, Row};
use safeflight_vehicle::{N_INPUTS, N_STATES};

/// An optimum found by the active-set method.
pub(crate) struct ActiveSetSolution {
    /// The full QP variable `[ũ, δx]`.
    pub z: Vec<f64>,
    /// Active rows and their multipliers.
    pub active: Vec<(usize, f64)>,
}

/// Why the method gave up (the caller then asks Clarabel).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum GiveUp {
    /// The cost is not diagonal on the inputs (multi-step cost).
    NotApplicable,
    /// More steps than allowed.
    StepLimit,
    /// A violated row cannot be satisfied: the QP is infeasible (or numerically so).
    Infeasible,
    /// The active set became numerically degenerate (a row that should join has no component
    /// outside the others): Clarabel decides.
    Degenerate,
    /// A number of the problem is not finite.
    NotFinite,
}

/// A row whose part outside the active rows' span is below this fraction of its norm (squared)
/// is linearly dependent on them (warm start).
const DEPENDENT_ROW: f64 = 1e-10;

/// A step direction below this fraction of the row's norm (squared) means the row depends on
/// the active ones.
const DEPENDENT_DIRECTION: f64 = 1e-12;

/// Reusable workspace of the dual active-set method for one QP size.
pub(crate) struct DualActiveSet {
    n: usize,
    /// `H^{-1/2}` on the inputs.
    h_isqrt: Vec<f64>,
    v0: Vec<f64>,
    v: Vec<f64>,
    /// Active rows (indices into `layout.rows`), in the order of `L`.
    active: Vec<usize>,
    /// Scaled normals `a_k` of the active rows, `n` values each, of which only `[0, len)` is
    /// meaningful (the rest is zero and never read).
    normals: Vec<f64>,
    len: Vec<usize>,
    lambda: Vec<f64>,
    /// Lower-triangular Cholesky factor of `N'N`, row-major with stride `n`.
    chol: Vec<f64>,
    is_active: Vec<bool>,
    /// Scratch: the candidate row, `N'a`, `L^-1 N'a`, `M^-1 N'a`, the primal direction.
    row: Vec<f64>,
    nta: Vec<f64>,
    /// Scratch of the warm start: `N'v_0 - b_W`.
    rhs: Vec<f64>,
    y: Vec<f64>,
    r: Vec<f64>,
    d: Vec<f64>,
    /// Steps of the last call to [`DualActiveSet::solve`] (also when it gave up).
    steps: usize,
    /// The rows of the Jacobians of the QP being solved.
    step_rows: Vec<StepRows>,
    /// Which of [`SUFFIXES`] all of its `A_j` map into themselves.
    closed: [bool; 3],
}

/// Length of the nonzero prefix of row `k`'s condensed normal.
fn prefix_len(layout: &QpLayout, k: usize) -> usize {
    match layout.rows[k] {
        Row::InputUpper { i, m } | Row::InputLower { i, m } => layout.u_col(i) + m + 1,
        Row::StateUpper { i, .. } | Row::StateLower { i, .. } | Row::Plane { i, .. } => layout.u_col(i),
        Row::Tail { .. } => layout.u_col(layout.t),
    }
}

/// The rows of one step's Jacobians `(A_j, B_j)`, for the backward passes of [`condensed_row`].
#[derive(Clone, Copy)]
struct StepRows {
    a: [[f64; N_STATES]; N_STATES],
    b: [[f64; N_INPUTS]; N_STATES],
}

impl StepRows {
    fn of((a, b): &(StateMatrix, InputMatrix)) -> Self {
        Self {
            a: std::array::from_fn(|r| std::array::from_fn(|c| a[(r, c)])),
            b: std::array::from_fn(|r| std::array::from_fn(|c| b[(r, c)])),
        }
    }
}

/// `m'w` from the rows of `m` (twelve of them), bit for bit `m.tr_mul(w)`: nalgebra sums each dot
/// product of twelve as the first eight products paired `(k, k + 4)`, the pairs added in turn,
/// then the last four one by one. Here every column takes that sum at once, row by row, so the
/// loops run over contiguous rows.
///
/// For a `w` that is zero before `S`, the terms of those rows are left out and only the columns
/// from `C0` are written (the caller knows the others are zero). That gives the same bits: a sum
/// that starts at `+0` never becomes `-0`, so adding a (signed) zero product changes nothing.
fn tr_mul_rows<const C: usize, const S: usize, const C0: usize>(
    m: &[[f64; C]; N_STATES],
    w: &[f64; N_STATES],
) -> [f64; C] {
    let mut res = [0.0; C];
    for k in 0..4 {
        let (a, b) = (&m[k][C0..], &m[k + 4][C0..]);
        if k >= S {
            for ((r, a), b) in res[C0..].iter_mut().zip(a).zip(b) {
                *r += a * w[k] + b * w[k + 4];
            }
        } else if k + 4 >= S {
            for (r, b) in res[C0..].iter_mut().zip(b) {
                *r += b * w[k + 4];
            }
        }
    }
    for k in S.max(8)..N_STATES {
        for (r, a) in res[C0..].iter_mut().zip(&m[k][C0..]) {
            *r += a * w[k];
        }
    }
    res
}

/// `m x` for a column-major matrix `m` of twelve rows, bit for bit `m * x` of nalgebra: the
/// first column times `x_0`, then each further column times its entry added in turn.
fn mul_columns<const C: usize>(m: &[f64], x: &[f64; C]) -> [f64; N_STATES] {
    let mut cols = m.chunks_exact(N_STATES).zip(x);
    let (first, &x0) = cols.next().expect("at least one column");
    let mut y: [f64; N_STATES] = std::array::from_fn(|r| first[r] * x0);
    for (col, &xj) in cols {
        for (y, a) in y.iter_mut().zip(col) {
            *y += a * xj;
        }
    }
    y
}

/// The first state of each suffix `S..12` that `A_j'` maps into itself (`w` zero before `S`
/// stays so) when `A_j` has no entries in the rows `S..` left of column `S`. For the quadrotor
/// (see `safeflight_vehicle`'s Jacobian blocks) all three are closed: nothing reads the position,
/// only position and velocity read the velocity, and the body rates do not read the angles.
const SUFFIXES: [usize; 3] = [3, 6, 9];

/// Whether `A` has only zeros in the rows `s..` left of column `s`, for each of [`SUFFIXES`].
fn closed_suffixes(a: &[[f64; N_STATES]; N_STATES]) -> [bool; 3] {
    SUFFIXES.map(|s| a[s..].iter().all(|row| row[..s].iter().all(|v| *v == 0.0)))
}

/// Row `k` of the condensed constraints, `c_k` over the scaled inputs, on its prefix `out`: the
/// backward pass `c(j) = σ B_j' w`, `w <- A_j' w` from `w = ±e_c` at the row's step. `closed`
/// says which [`SUFFIXES`] every `A_j` maps into itself: the pass then runs on the smallest such
/// suffix that holds `c` (the same numbers, fewer products).
fn condensed_row(layout: &QpLayout, steps: &[StepRows], closed: [bool; 3], k: usize, out: &mut [f64]) {
    out.iter_mut().for_each(|v| *v = 0.0);
    let mut w = [0.0; N_STATES];
    let (i, c) = match layout.rows[k] {
        Row::InputUpper { i, m } | Row::InputLower { i, m } => {
            out[layout.u_col(i) + m] =
                if matches!(layout.rows[k], Row::InputUpper { .. }) { 1.0 } else { -1.0 };
            return;
        }
        Row::StateUpper { i, c } => {
            w[c] = 1.0;
            (i, c)
        }
        Row::StateLower { i, c } => {
            w[c] = -1.0;
            (i, c)
        }
        Row::Plane { i, .. } => {
            w[..3].copy_from_slice(&layout.planes[k - layout.first_plane].a);
            (i, 0)
        }
        Row::Tail { k } => {
            w = layout.tail[k].w;
            (layout.t, w.iter().position(|v| *v != 0.0).unwrap_or(0))
        }
    };
    let suffix = (0..3).rev().find(|&n| closed[n] && SUFFIXES[n] <= c).map_or(0, |n| SUFFIXES[n]);
    match suffix {
        9 => backward::<9>(layout, &steps[..i], w, out),
        6 => backward::<6>(layout, &steps[..i], w, out),
        3 => backward::<3>(layout, &steps[..i], w, out),
        _ => backward::<0>(layout, &steps[..i], w, out),
    }
}

/// The backward pass of [`condensed_row`] over `steps` (the row's step is `steps.len()`), for a
/// `w` that every `A_j'` keeps zero before `S`.
fn backward<const S: usize>(layout: &QpLayout, steps: &[StepRows], mut w: [f64; N_STATES], out: &mut [f64]) {
    for j in (0..steps.len()).rev() {
        let col = layout.u_col(j);
        let coeff = tr_mul_rows::<N_INPUTS, S, 0>(&steps[j].b, &w);
        for (o, v) in out[col..col + N_INPUTS].iter_mut().zip(coeff) {
            *o = v * layout.sigma;
        }
        // `A_0` would only carry `w` back to `δx(0) = 0`.
        if j > 0 {
            w = tr_mul_rows::<N_STATES, S, S>(&steps[j].a, &w);
        }
    }
}

/// One entry of a forward substitution `L y = b`: `(b_j - sum_c L_jc y_c) / L_jj` from row `j`
/// of `L` (`row`, its `j + 1` entries up to the diagonal) and the entries `y_0..y_{j-1}` found so
/// far, subtracted in the order of `c`.
fn forward_entry(row: &[f64], y: &[f64], b: f64) -> f64 {
    let (diag, left) = row.split_last().expect("a row holds its diagonal");
    left.iter().zip(y).fold(b, |s, (l, y)| s - l * y) / diag
}

/// `x'y` over the first `len` entries.
fn dot(x: &[f64], y: &[f64], len: usize) -> f64 {
    x[..len].iter().zip(&y[..len]).map(|(a, b)| a * b).sum()
}

impl DualActiveSet {
    /// A workspace for QPs laid out like `layout`.
    pub(crate) fn new(layout: &QpLayout) -> Self {
        let n = N_INPUTS * layout.t;
        let h_isqrt = match &layout.u_diag {
            Some(h) => h.iter().map(|v| 1.0 / v.sqrt()).collect(),
            None => vec![0.0; n],
        };
        Self::with_h_isqrt(layout, h_isqrt)
    }

    fn with_h_isqrt(layout: &QpLayout, h_isqrt: Vec<f64>) -> Self {
        let n = N_INPUTS * layout.t;
        Self {
            n,
            h_isqrt,
            v0: vec![0.0; n],
            v: vec![0.0; n],
            active: Vec::new(),
            normals: Vec::new(),
            len: Vec::new(),
            lambda: Vec::new(),
            chol: Vec::new(),
            is_active: vec![false; layout.rows.len()],
            row: vec![0.0; n],
            nta: Vec::new(),
            rhs: Vec::new(),
            y: Vec::new(),
            r: Vec::new(),
            d: vec![0.0; n],
            steps: 0,
            step_rows: Vec::new(),
            closed: [false; 3],
        }
    }

    /// Steps of the last call to [`DualActiveSet::solve`], whatever its result.
    pub(crate) fn steps_taken(&self) -> u32 {
        self.steps as u32
    }

    fn l(&self, r: usize, c: usize) -> f64 {
        self.chol[r * self.n + c]
    }

    /// Row `r` of `L` up to and including its diagonal.
    fn l_row(&self, r: usize) -> &[f64] {
        &self.chol[r * self.n..r * self.n + r + 1]
    }

    /// The scaled normal of row `k` into `self.row` (zero past its prefix); returns the prefix
    /// length.
    fn load_row(&mut self, layout: &QpLayout, k: usize) -> usize {
        let len = prefix_len(layout, k);
        self.row[len..].iter_mut().for_each(|v| *v = 0.0);
        condensed_row(layout, &self.step_rows, self.closed, k, &mut self.row[..len]);
        for (v, s) in self.row[..len].iter_mut().zip(&self.h_isqrt) {
            *v *= s;
        }
        len
    }

    /// `nta = N'a` and `y = L^-1 N'a` for `a = self.row` (prefix `len`).
    fn project(&mut self, len: usize) {
        let n_a = self.active.len();
        self.nta.clear();
        self.y.clear();
        for j in 0..n_a {
            let l = len.min(self.len[j]);
            let nj = &self.normals[j * self.n..];
            self.nta.push(dot(nj, &self.row, l));
        }
        for j in 0..n_a {
            let s = forward_entry(self.l_row(j), &self.y, self.nta[j]);
            self.y.push(s);
        }
    }

    /// `r = L'^-1 y` (so `r = M^-1 N'a` after [`Self::project`]).
    fn back_substitute(&mut self) {
        let n_a = self.active.len();
        self.r.clear();
        self.r.extend_from_slice(&self.y);
        let n = self.n;
        for j in (0..n_a).rev() {
            // Column `j` of `L` below the diagonal: entries `(c, j)`, `c = j+1..n_a`, `n` apart.
            let (head, below) = self.r.split_at_mut(j + 1);
            let column = self.chol.get((j + 1) * n + j..).unwrap_or(&[]).iter().step_by(n);
            let s = column.zip(below.iter()).fold(head[j], |s, (l, r)| s - l * r);
            head[j] = s / self.chol[j * n + j];
        }
    }

    /// Appends `self.row` (row `k`, prefix `len`) to `W` with multiplier `lambda`; `self.y` must
    /// hold `L^-1 N'a` and `diag2 = ||a||^2 - ||y||^2 > 0`.
    fn push(&mut self, k: usize, len: usize, lambda: f64, diag2: f64) {
        let n_a = self.active.len();
        let n = self.n;
        self.chol.resize((n_a + 1) * n, 0.0);
        let base = n_a * n;
        self.chol[base..base + n_a].copy_from_slice(&self.y);
        self.chol[base + n_a] = diag2.sqrt();
        self.normals.resize((n_a + 1) * n, 0.0);
        self.normals[base..base + len].copy_from_slice(&self.row[..len]);
        self.len.push(len);
        self.lambda.push(lambda);
        self.active.push(k);
        self.is_active[k] = true;
    }

    /// Removes the `j`-th active row, restoring `L` by Givens rotations.
    fn remove(&mut self, j: usize) {
        let n = self.n;
        let n_a = self.active.len();
        self.is_active[self.active[j]] = false;
        self.active.remove(j);
        self.len.remove(j);
        self.lambda.remove(j);
        // Only the nonzero prefix of a normal is ever read.
        for r in j..n_a - 1 {
            self.normals.copy_within((r + 1) * n..(r + 1) * n + self.len[r], r * n);
        }
        self.normals.truncate((n_a - 1) * n);
        // Row r of L holds r + 1 entries (one more after the shift, until rotated away).
        for r in j..n_a - 1 {
            self.chol.copy_within((r + 1) * n..(r + 1) * n + r + 2, r * n);
        }
        self.chol.truncate((n_a - 1) * n);
        // Rows j.. now have one entry right of the diagonal: rotate columns (c, c+1) to clear it.
        for c in j..n_a - 1 {
            let (a, b) = (self.l(c, c), self.l(c, c + 1));
            let rho = a.hypot(b);
            let (cs, sn) = if rho > 0.0 { (a / rho, b / rho) } else { (1.0, 0.0) };
            for r in c..n_a - 1 {
                let (p, q) = (self.chol[r * n + c], self.chol[r * n + c + 1]);
                self.chol[r * n + c] = cs * p + sn * q;
                self.chol[r * n + c + 1] = -sn * p + cs * q;
            }
            self.chol[c * n + c + 1] = 0.0;
        }
    }

    fn clear(&mut self) {
        for &k in &self.active {
            self.is_active[k] = false;
        }
        self.active.clear();
        self.normals.clear();
        self.len.clear();
        self.lambda.clear();
        self.chol.clear();
    }

    /// `v = v_0 - N λ`.
    fn update_point(&mut self) {
        self.v.copy_from_slice(&self.v0);
        for (j, lam) in self.lambda.iter().enumerate() {
            let nj = &self.normals[j * self.n..j * self.n + self.len[j]];
            for (v, a) in self.v.iter_mut().zip(nj) {
                *v -= lam * a;
            }
        }
    }

    /// Loads `guess` as equalities and drops rows with negative multipliers until `λ >= 0`.
    fn warm_start(&mut self, layout: &QpLayout, guess: &[usize]) {
        self.load_guess(layout, guess);
        self.drop_negative(layout);
    }

    /// Loads `guess` as equalities (linearly dependent rows skipped).
    fn load_guess(&mut self, layout: &QpLayout, guess: &[usize]) {
        for &k in guess {
            if k >= layout.rows.len() || self.is_active[k] {
                continue;
            }
            if self.active.len() >= self.n {
                // `n` independent rows span the space: any further row depends on them.
                break;
            }
            let len = self.load_row(layout, k);
            self.project(len);
            let norm2 = dot(&self.row, &self.row, len);
            let diag2 = norm2 - self.y.iter().map(|v| v * v).sum::<f64>();
            if diag2 > DEPENDENT_ROW * norm2 {
                self.push(k, len, 0.0, diag2);
            }
        }
    }

    /// Sets the multipliers of the rows in `W` held as equalities for the current `v_0`, dropping
    /// the most negative one at a time until `λ >= 0` (a start of the dual method).
    fn drop_negative(&mut self, layout: &QpLayout) {
        let n_eq = layout.n_eq;
        // `N'v_0 - b_W`, row by row: it only loses the entries of the rows that leave.
        self.rhs.clear();
        for j in 0..self.active.len() {
            let nj = &self.normals[j * self.n..];
            self.rhs.push(dot(nj, &self.v0, self.len[j]) - layout.b[n_eq + self.active[j]]);
        }
        while !self.active.is_empty() {
            // λ = M^-1 (N'v_0 - b_W)
            self.y.clear();
            for j in 0..self.active.len() {
                let s = forward_entry(self.l_row(j), &self.y, self.rhs[j]);
                self.y.push(s);
            }
            self.back_substitute();
            let mut most_negative: Option<(usize, f64)> = None;
            for (j, v) in self.r.iter().enumerate() {
                if *v < most_negative.map_or(0.0, |m| m.1) {
                    most_negative = Some((j, *v));
                }
            }
            self.lambda.copy_from_slice(&self.r);
            match most_negative.map(|m| m.0) {
                Some(j) => {
                    self.remove(j);
                    self.rhs.remove(j);
                }
                None => break,
            }
        }
    }

    /// The point the QP projects, `v_0 = -H^{-1/2} q`, from `layout`'s `q` (which must be finite).
    fn set_target(&mut self, layout: &QpLayout) -> Result<(), GiveUp> {
        if !layout.q.iter().all(|x| x.is_finite()) {
            return Err(GiveUp::NotFinite);
        }
        for j in 0..self.n {
            self.v0[j] = -layout.q[j] * self.h_isqrt[j];
        }
        Ok(())
    }

    /// Solves the QP held in `layout` (Jacobians `jac`), warm-started from the rows `guess`.
    pub(crate) fn solve(
        &mut self,
        layout: &QpLayout,
        jac: &[(StateMatrix, InputMatrix)],
        guess: &[usize],
        max_steps: usize,
        tol: f64,
    ) -> Result<ActiveSetSolution, GiveUp> {
        let n = self.n;
        if layout.u_diag.is_none() || layout.q[n..].iter().any(|v| *v != 0.0) {
            return Err(GiveUp::NotApplicable);
        }
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if !(finite(&layout.b) && jac.iter().all(|(a, b)| finite(a.as_slice()) && finite(b.as_slice()))) {
            return Err(GiveUp::NotFinite);
        }
        self.set_target(layout)?;
        self.clear();
        self.step_rows.clear();
        self.step_rows.extend(jac.iter().take(layout.t).map(StepRows::of));
        self.closed = [true; 3];
        for rows in self.step_rows.iter().skip(1) {
            let closed = closed_suffixes(&rows.a);
            self.closed = std::array::from_fn(|n| self.closed[n] && closed[n]);
        }
        self.warm_start(layout, guess);
        self.steps = 0;
        self.iterate(layout, jac, max_steps, tol)
    }

    /// Solves the QP of the last successful [`Self::solve`] (or `resolve`) again after only its
    /// linear cost term `q` changed (same rows, same Jacobians, same `H`): the active set and
    /// its factor are kept, their multipliers recomputed for the new `v_0` and the dual method
    /// continues from there. The same answer as [`Self::solve`] warm-started from the last
    /// active set, without rebuilding the rows and the factor.
    pub(crate) fn resolve(
        &mut self,
        layout: &QpLayout,
        jac: &[(StateMatrix, InputMatrix)],
        max_steps: usize,
        tol: f64,
    ) -> Result<ActiveSetSolution, GiveUp> {
        self.set_target(layout)?;
        self.drop_negative(layout);
        self.steps = 0;
        self.iterate(layout, jac, max_steps, tol)
    }

    /// The dual method's steps from the current `W` and `λ` to the optimum.
    fn iterate(
        &mut self,
        layout: &QpLayout,
        jac: &[(StateMatrix, InputMatrix)],
        max_steps: usize,
        tol: f64,
    ) -> Result<ActiveSetSolution, GiveUp> {
        let n = self.n;
        let mut z = vec![0.0; layout.n_var];
        loop {
            self.update_point();
            self.fill_z(layout, jac, &mut z);
            let Some((p, viol)) = self.most_violated(layout, &z, tol) else {
                let active = self.active.iter().copied().zip(self.lambda.iter().copied()).collect();
                return Ok(ActiveSetSolution { z, active });
            };
            let len_p = self.load_row(layout, p);
            let norm2 = dot(&self.row, &self.row, len_p);
            let mut slack = viol;
            let mut lambda_p = 0.0;
            loop {
                self.steps += 1;
                if self.steps > max_steps {
                    return Err(GiveUp::StepLimit);
                }
                self.project(len_p);
                self.back_substitute();
                // d = -(I - N M^-1 N') a_p, the direction that lowers a_p'v fastest within W.
                for (d, a) in self.d.iter_mut().zip(&self.row) {
                    *d = -a;
                }
                for (j, rj) in self.r.iter().enumerate() {
                    let nj = &self.normals[j * n..j * n + self.len[j]];
                    for (d, a) in self.d.iter_mut().zip(nj) {
                        *d += rj * a;
                    }
                }
                let dd = self.d.iter().map(|v| v * v).sum::<f64>();
                let (mut t1, mut block) = (f64::INFINITY, None);
                for (j, rj) in self.r.iter().enumerate() {
                    if *rj > 1e-14 && self.lambda[j] / rj < t1 {
                        t1 = self.lambda[j] / rj;
                        block = Some(j);
                    }
                }
                // With `n` rows in `W` the step direction is zero in exact arithmetic (they
                // span the space); rounding must not make it look independent.
                let dependent = self.active.len() >= n || dd <= DEPENDENT_DIRECTION * norm2;
                let t2 = if dependent { f64::INFINITY } else { slack / dd };
                let t = t1.min(t2);
                if !t.is_finite() {
                    return Err(GiveUp::Infeasible);
                }
                if !dependent {
                    slack -= t * dd;
                }
                for (lam, rj) in self.lambda.iter_mut().zip(&self.r) {
                    *lam = (*lam - t * rj).max(0.0);
                }
                lambda_p += t;
                if t2 <= t1 {
                    let diag2 = norm2 - self.y.iter().map(|v| v * v).sum::<f64>();
                    if self.active.len() >= n || diag2.max(dd).is_nan() || diag2.max(dd) <= 0.0 {
                        return Err(GiveUp::Degenerate);
                    }
                    self.push(p, len_p, lambda_p, diag2.max(dd));
                    break;
                }
                self.remove(block.expect("t1 is finite"));
            }
        }
    }

    /// `z = [ũ, δx]` for the current `v`: `ũ = H^{-1/2} v`, states by the linearised dynamics.
    fn fill_z(&self, layout: &QpLayout, jac: &[(StateMatrix, InputMatrix)], z: &mut [f64]) {
        for j in 0..self.n {
            z[j] = self.v[j] * self.h_isqrt[j];
        }
        let mut dx = [0.0; N_STATES];
        for (i, (a, b)) in jac.iter().enumerate().take(layout.t) {
            let c = layout.u_col(i);
            let du: &[f64; N_INPUTS] = z[c..c + N_INPUTS].try_into().expect("four inputs");
            let (a_dx, b_du) = (mul_columns(a.as_slice(), &dx), mul_columns(b.as_slice(), du));
            for ((d, a), b) in dx.iter_mut().zip(a_dx).zip(b_du) {
                *d = a + b * layout.sigma;
            }
            let xc = layout.x_col(i + 1);
            z[xc..xc + N_STATES].copy_from_slice(&dx);
        }
    }

    /// The inequality row outside `W` violated most by `z` (more than `tol`), and by how much.
    fn most_violated(&self, layout: &QpLayout, z: &[f64], tol: f64) -> Option<(usize, f64)> {
        let b = &layout.b[layout.n_eq..];
        let mut best: Option<(usize, f64)> = None;
        let mut worst = tol;
        // The single-entry rows, by pairs on one column (see `QpLayout::row_entry`).
        for (p, ((pair, b), active)) in layout
            .row_entry
            .chunks_exact(2)
            .zip(b.chunks_exact(2))
            .zip(self.is_active.chunks_exact(2))
            .enumerate()
        {
            let value = z[pair[0].0];
            for r in 0..2 {
                // `sign` is ±1: the product is `z` or `-z` exactly.
                let viol = pair[r].1 * value - b[r];
                if viol > worst && !active[r] {
                    worst = viol;
                    best = Some((2 * p + r, viol));
                }
            }
        }
        // Step by step: plane `j` lies at step `1 + j / planes_per_step`.
        for (i, first) in (0..layout.planes.len()).step_by(layout.planes_per_step.max(1)).enumerate() {
            let xc = layout.x_col(1 + i);
            for j in first..(first + layout.planes_per_step).min(layout.planes.len()) {
                let k = layout.first_plane + j;
                let viol = layout.plane_value_at(z, j, xc) - b[k];
                if viol > worst && !self.is_active[k] {
                    worst = viol;
                    best = Some((k, viol));
                }
            }
        }
        // Tail rows: `|w'δx(T)| <= ||w||_1 max|δx(T)|` rules most out without a product; a
        // lower bound's row is the negated upper one, one product for both.
        if !layout.tail.is_empty() {
            let xc = layout.x_col(layout.t);
            let dx: &[f64; N_STATES] = z[xc..xc + N_STATES].try_into().expect("twelve states");
            let dmax = dx.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let mut last: Option<f64> = None;
            for j in 0..layout.tail.len() {
                let k = layout.first_tail + j;
                if layout.tail_l1[j] * dmax - b[k] <= worst || self.is_active[k] {
                    last = None;
                    continue;
                }
                let value = match (layout.tail_negated[j], last) {
                    (true, Some(v)) => -v,
                    _ => layout.tail_value_fast(dx, j),
                };
                last = Some(value);
                let viol = value - b[k];
                if viol > worst {
                    worst = viol;
                    best = Some((k, viol));
                }
            }
        }
        best
    }
}

#[cfg(test)]
mod test {
    use super::*;
    use nalgebra::SVector;

    /// A reproducible value in `[-1, 1)`, exactly zero (of either sign) one time in four.
    fn value(seed: &mut u64) -> f64 {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let v = (*seed >> 11) as f64 / (1u64 << 52) as f64 - 1.0;
        match *seed % 8 {
            0 => 0.0,
            1 => -0.0,
            _ => v,
        }
    }

    /// A step's Jacobians with random entries (some of them signed zeros).
    fn random_jacobians(seed: &mut u64) -> (StateMatrix, InputMatrix) {
        (StateMatrix::from_fn(|_, _| value(seed)), InputMatrix::from_fn(|_, _| value(seed)))
    }

    /// Asserts that each pair holds the same numbers, bit for bit (signed zeros included).
    fn assert_same_bits(pairs: [(Vec<f64>, Vec<f64>); 2]) {
        for (dense, other) in pairs {
            for (d, o) in dense.iter().zip(&other) {
                assert_eq!(d.to_bits(), o.to_bits(), "{d} vs {o}");
            }
        }
    }

    #[test]
    fn products_by_columns_and_by_rows_are_bit_for_bit_the_dense_ones() {
        let mut seed = 11;
        for _ in 0..500 {
            let (a, b) = random_jacobians(&mut seed);
            let x: [f64; N_STATES] = std::array::from_fn(|_| value(&mut seed));
            let u: [f64; N_INPUTS] = std::array::from_fn(|_| value(&mut seed));
            assert_same_bits([
                ((a * SVector::from(x)).as_slice().to_vec(), mul_columns(a.as_slice(), &x).to_vec()),
                ((b * SVector::from(u)).as_slice().to_vec(), mul_columns(b.as_slice(), &u).to_vec()),
            ]);
            let rows = StepRows::of(&(a, b));
            assert_same_bits([
                (
                    a.tr_mul(&SVector::from(x)).as_slice().to_vec(),
                    tr_mul_rows::<N_STATES, 0, 0>(&rows.a, &x).to_vec(),
                ),
                (
                    b.tr_mul(&SVector::from(x)).as_slice().to_vec(),
                    tr_mul_rows::<N_INPUTS, 0, 0>(&rows.b, &x).to_vec(),
                ),
            ]);
        }
    }

    /// A `w` zero before `S` through an `A` that keeps it so.
    fn suffix_case<const S: usize>(seed: &mut u64) -> ([[f64; N_STATES]; N_STATES], [f64; N_STATES]) {
        let (a, b) = random_jacobians(seed);
        let mut rows = StepRows::of(&(a, b)).a;
        for row in &mut rows[S..] {
            row[..S].iter_mut().for_each(|v| *v = 0.0);
        }
        let w = std::array::from_fn(|k| if k < S { 0.0 } else { value(seed) });
        (rows, w)
    }

    fn suffix_matches<const S: usize>(seed: &mut u64) {
        let (rows, w) = suffix_case::<S>(seed);
        assert!(closed_suffixes(&rows)[SUFFIXES.iter().position(|&s| s == S).expect("a suffix")]);
        let full = tr_mul_rows::<N_STATES, 0, 0>(&rows, &w);
        let short = tr_mul_rows::<N_STATES, S, S>(&rows, &w);
        for c in 0..N_STATES {
            let want = if c < S { 0.0 } else { full[c] };
            assert_eq!(short[c].to_bits(), want.to_bits(), "S = {S}, column {c}");
            if c < S {
                assert_eq!(full[c].to_bits(), 0.0f64.to_bits(), "S = {S}: column {c} of the full product");
            }
        }
        let b: [[f64; N_INPUTS]; N_STATES] = std::array::from_fn(|_| std::array::from_fn(|_| value(seed)));
        let (full, short) = (tr_mul_rows::<N_INPUTS, 0, 0>(&b, &w), tr_mul_rows::<N_INPUTS, S, 0>(&b, &w));
        assert_same_bits([(full.to_vec(), short.to_vec()), (vec![], vec![])]);
    }

    #[test]
    fn products_on_a_closed_suffix_are_bit_for_bit_the_full_ones() {
        let mut seed = 5;
        for _ in 0..500 {
            suffix_matches::<3>(&mut seed);
            suffix_matches::<6>(&mut seed);
            suffix_matches::<9>(&mut seed);
        }
    }

    #[test]
    fn the_quadrotor_jacobians_close_every_suffix() {
        let model = safeflight_vehicle::QuadrotorModel::new(safeflight_vehicle::VehicleParams::crazyflie2());
        let mut x = safeflight_vehicle::State::zeros();
        for (k, v) in [0.3, -0.2, 0.5, 0.4, -0.3, 0.2, 0.15, -0.08, 0.6, 0.9, -1.1, 0.4].iter().enumerate() {
            x[k] = *v;
        }
        let u = model.hover_input() * 1.1;
        let (_, a, b) = model.rk4_step_with_jacobians(&x, &u, 0.02);
        assert_eq!(closed_suffixes(&StepRows::of(&(a, b)).a), [true; 3]);
    }
}
