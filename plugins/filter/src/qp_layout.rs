//! Assembly of the QP: variable layout, sparsity pattern built once, numbers updated in place.
//!
//! # The QP
//! Around a nominal trajectory `(x̄(0..=T), ū(0..T))` with `x̄(0) = x(k)` and
//! `x̄(i+1) = f_d(x̄(i), ū(i))` (so the affine residual is zero), the variables are the scaled
//! input deviations and the state deviations
//!
//! ```text
//! z = [ũ(0), ..., ũ(T-1), δx(1), ..., δx(T)],   u(i) = ū(i) + σ ũ(i),   x(i) = x̄(i) + δx(i),
//! ```
//! with `σ = (u_max - u_min) / 2` \[N\] so that every input variable lives in about `[-1, 1]`
//! (inputs in newtons are `~0.06`, which conditions the KKT system badly next to states of order
//! one). Clarabel solves `min 1/2 z'Pz + q'z  s.t.  A z + s = b, s in {0}^{12T} x R_+^{m}`:
//!
//! - dynamics (zero cone): `δx(i+1) - A_i δx(i) - σ B_i ũ(i) = 0`, `i = 0..T-1`, `δx(0) = 0`;
//! - inputs: `u_lo(i) <= ū(i) + σ ũ(i) <= u_hi(i)` (U tightened by the tube);
//! - states: `x_lo(i) <= x̄(i) + δx(i) <= x_hi(i)` for the constrained components at
//!   `i = 1..T-1` (angles, position, optional rates and velocity) and all twelve at `i = T` (S_T);
//! - corridor planes: `a_ij'(p̄(i) + δp(i)) <= β_ij`, `j < P`, at `i = 1..=T` (the separating
//!   half-spaces of the step's safe corridor, see `safeflight_free_space::corridor`; a slot
//!   without a plane lies 1 m beyond the upper x bound). Their normals change every step, in place;
//! - the braking tail (when the filter has one): rows `g(x̄) + w'δx(T) <= β` on the state at
//!   `T`, twelve entries each: the states, inputs and corridor planes of the braking law's
//!   rollout from `x(T)` (`g` on the nominal's tail, `w` its hover-linear sensitivity; see the
//!   filter's `tail`); S_T then applies at the tail's end, and step `T` carries only the
//!   intermediate components;
//! - cost (divided by `σ²`, i.e. in units of the scaled input):
//!   `1/2 ||ũ(0) - (u_des - ū(0))/σ||^2` (paper's eq. 7, the minimiser is the same in newtons), plus
//!   for the multi-step kind `1/2 sum_{1<=j<M} decay^j ||ũ(j) + K_c δx(j)/σ + c_j||^2` with
//!   `c_j = (ū(j) - u_hover + K_c (x̄(j) - x_ref))/σ`, plus `1/2 ε ||ũ(j)||^2` for `j >= 1`:
//!   a proximal term towards the nominal (the previous plan shifted), needed because `u(1..T-1)`
//!   would otherwise not be unique and to keep the plan where the linearisation holds
//!   (see `FilterSettings::tail_proximal_weight`).
//!
//! `P` is constant (it depends on the cost kind and `K_c` only). `A_i, B_i` change every step in
//! place (their structural pattern is the union of the RK4 Jacobians' nonzeros at generic states);
//! `q` and `b` change every step.
#![allow(non_snake_case)]

use crate::predictor::{InputMatrix, StateMatrix};
use clarabel::algebra::CscMatrix;
use nalgebra::SMatrix;
use safeflight_vehicle::{Input, N_INPUTS, N_STATES, State};

const NU: usize = N_INPUTS;

/// Weight of the proximal tail term of the active-set method's iterations on the exact eq. 7
/// (the weight of `ũ(0)` is one).
pub(crate) const PROX_WEIGHT: f64 = 1e-3;
const NX: usize = N_STATES;

/// The bound an inequality row carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum Row {
    InputUpper {
        i: usize,
        m: usize,
    },
    InputLower {
        i: usize,
        m: usize,
    },
    StateUpper {
        i: usize,
        c: usize,
    },
    StateLower {
        i: usize,
        c: usize,
    },
    /// Corridor plane `slot` of step `i`: `a'p(i) <= β` on the position.
    Plane {
        i: usize,
        slot: usize,
    },
    /// Row `k` of the braking tail: `nominal + w'δx(T) <= β` (see [`TailRow`]).
    Tail {
        k: usize,
    },
}

/// One row of the braking tail: `nominal + w'δx(T) <= beta`, the bounded quantity at the
/// nominal tail (its rollout on the prediction model) plus its first-order change with the
/// state at `T`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct TailRow {
    /// Coefficients on the twelve state components.
    pub w: [f64; NX],
    /// Bound.
    pub beta: f64,
    /// The bounded quantity on the nominal tail.
    pub nominal: f64,
}

/// One corridor plane of the QP, in absolute terms: `a'p <= beta` on a step's position \[m\].
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct PlaneRow {
    /// Row normal (the corridor's half-space normal, negated).
    pub a: [f64; 3],
    /// Bound \[m\].
    pub beta: f64,
}

/// A triplet list that remembers where each pushed entry lands in the CSC arrays.
struct Triplets {
    rows: usize,
    cols: usize,
    entries: Vec<(usize, usize, f64)>,
}

impl Triplets {
    fn new(rows: usize, cols: usize) -> Self {
        Self { rows, cols, entries: Vec::new() }
    }
    fn push(&mut self, r: usize, c: usize, v: f64) -> usize {
        debug_assert!(r < self.rows && c < self.cols);
        self.entries.push((r, c, v));
        self.entries.len() - 1
    }
    /// The CSC matrix and, for each pushed entry, its index in `nzval`.
    fn build(self) -> (CscMatrix<f64>, Vec<usize>) {
        let mut order: Vec<usize> = (0..self.entries.len()).collect();
        order.sort_by_key(|&k| (self.entries[k].1, self.entries[k].0));
        let mut colptr = vec![0usize; self.cols + 1];
        let mut rowval = Vec::with_capacity(order.len());
        let mut nzval = Vec::with_capacity(order.len());
        let mut slot = vec![0usize; order.len()];
        for (pos, &k) in order.iter().enumerate() {
            let (r, c, v) = self.entries[k];
            if pos > 0 {
                let (pr, pc, _) = self.entries[order[pos - 1]];
                assert!((pr, pc) != (r, c), "duplicate entry ({r}, {c}) in the QP pattern");
            }
            colptr[c + 1] += 1;
            rowval.push(r);
            nzval.push(v);
            slot[k] = pos;
        }
        for c in 0..self.cols {
            colptr[c + 1] += colptr[c];
        }
        (CscMatrix::new(self.rows, self.cols, colptr, rowval, nzval), slot)
    }
}

/// Sparsity pattern of one discrete step: the `(row, col)` entries that may be nonzero.
#[derive(Clone, Debug)]
pub(crate) struct StepPattern {
    pub a: Vec<(usize, usize)>,
    pub b: Vec<(usize, usize)>,
    /// Column-major indices of the entries of `a` and `b`, and of those outside the pattern.
    a_index: Vec<usize>,
    b_index: Vec<usize>,
    a_outside: Vec<usize>,
    b_outside: Vec<usize>,
}

impl StepPattern {
    /// Union of the nonzeros of the given Jacobians, plus the diagonal of `A`.
    pub(crate) fn from_samples(samples: &[(StateMatrix, InputMatrix)]) -> Self {
        let mut a = Vec::new();
        let mut b = Vec::new();
        for c in 0..NX {
            for r in 0..NX {
                if r == c || samples.iter().any(|(sa, _)| sa[(r, c)] != 0.0) {
                    a.push((r, c));
                }
            }
        }
        for c in 0..NU {
            for r in 0..NX {
                if samples.iter().any(|(_, sb)| sb[(r, c)] != 0.0) {
                    b.push((r, c));
                }
            }
        }
        let mut a_mask = [[false; NX]; NX];
        let mut b_mask = [[false; NU]; NX];
        for &(r, c) in &a {
            a_mask[r][c] = true;
        }
        for &(r, m) in &b {
            b_mask[r][m] = true;
        }
        let a_outside = (0..NX * NX).filter(|k| !a_mask[k % NX][k / NX]).collect();
        let b_outside = (0..NX * NU).filter(|k| !b_mask[k % NX][k / NX]).collect();
        let a_index = a.iter().map(|&(r, c)| NX * c + r).collect();
        let b_index = b.iter().map(|&(r, m)| NX * m + r).collect();
        Self { a, b, a_index, b_index, a_outside, b_outside }
    }
}

/// What the cost needs: kind, weights, the controller gain.
#[derive(Clone, Debug)]
pub(crate) struct CostData {
    /// Penalised inputs M (1 = first input only).
    pub steps: usize,
    /// Weight ratio.
    pub decay: f64,
    /// Controller gain K_c (multi-step only).
    pub k_ctrl: SMatrix<f64, NU, NX>,
    /// Regularisation of `ũ(j)`, `j >= 1`.
    pub reg: f64,
}

/// The QP data and where every number lives.
pub(crate) struct QpLayout {
    pub t: usize,
    pub sigma: f64,
    pub inter: Vec<usize>,
    pub n_var: usize,
    pub n_eq: usize,
    pub P: CscMatrix<f64>,
    pub A: CscMatrix<f64>,
    pub q: Vec<f64>,
    pub b: Vec<f64>,
    pattern: StepPattern,
    a_slot: Vec<Vec<usize>>,
    b_slot: Vec<Vec<usize>>,
    pub rows: Vec<Row>,
    /// Each single-entry inequality row (all but the planes, which come last) as `sign z[col]`
    /// (its only entry in `A`): `(col, sign)`. They come in pairs on one column, the upper
    /// bound and then the lower one.
    pub row_entry: Vec<(usize, f64)>,
    /// Corridor planes per step (`P`).
    pub planes_per_step: usize,
    /// Index of the first plane row among the inequality rows.
    pub first_plane: usize,
    /// The planes, `P` per step for `i = 1..=T`, in row order.
    pub planes: Vec<PlaneRow>,
    /// Where each plane's three entries live in `A.nzval`.
    plane_slot: Vec<[usize; 3]>,
    /// Index of the first tail row among the inequality rows (after the planes).
    pub first_tail: usize,
    /// The braking tail's rows, in row order.
    pub tail: Vec<TailRow>,
    /// Where each tail row's twelve entries live in `A.nzval`.
    tail_slot: Vec<[usize; NX]>,
    /// Whether tail row `k`'s coefficients are exactly the negated ones of row `k - 1` (the
    /// lower bound after the upper): its value is then the negated value, bit for bit.
    pub tail_negated: Vec<bool>,
    /// `||w||_1` of each tail row: its value is at most that times `max |δx(T)|`.
    pub tail_l1: Vec<f64>,
    row_index: std::collections::HashMap<Row, usize>,
    /// `diag(P)` over the inputs when P has no other entries (first-input cost), the tail
    /// weight `PROX_WEIGHT` when the cost has no tail term.
    pub u_diag: Option<Vec<f64>>,
    /// Whether the cost has no tail term (`u(0)` alone, the exact eq. 7): `P` is singular on the
    /// tail for Clarabel; the active-set method uses proximal iterations.
    pub exact_tail: bool,
    cost: CostData,
    /// Scratch of [`Self::violation`]: `A z`.
    az: Vec<f64>,
}

impl QpLayout {
    /// Column of `ũ(i)`, `i = 0..T-1`.
    pub(crate) fn u_col(&self, i: usize) -> usize {
        NU * i
    }
    /// Column of `δx(i)`, `i = 1..=T`.
    pub(crate) fn x_col(&self, i: usize) -> usize {
        NU * self.t + NX * (i - 1)
    }

    /// Builds the pattern for horizon `t`, the intermediate constrained components `inter`,
    /// `planes_per_step` corridor planes a step, `n_tail` rows of the braking tail (none: S_T at
    /// `T`), the input scale `sigma` \[N\] and the cost.
    pub(crate) fn new(
        t: usize,
        inter: Vec<usize>,
        planes_per_step: usize,
        n_tail: usize,
        sigma: f64,
        pattern: StepPattern,
        cost: CostData,
    ) -> Self {
        let n_var = (NU + NX) * t;
        let n_eq = NX * t;
        let mut layout = Self {
            t,
            sigma,
            inter,
            n_var,
            n_eq,
            P: CscMatrix::zeros((0, 0)),
            A: CscMatrix::zeros((0, 0)),
            q: vec![0.0; n_var],
            b: Vec::new(),
            pattern,
            a_slot: Vec::new(),
            b_slot: Vec::new(),
            rows: Vec::new(),
            row_entry: Vec::new(),
            planes_per_step,
            first_plane: 0,
            planes: Vec::new(),
            plane_slot: Vec::new(),
            first_tail: 0,
            tail: vec![TailRow { w: [0.0; NX], beta: 0.0, nominal: 0.0 }; n_tail],
            tail_slot: Vec::new(),
            tail_negated: vec![false; n_tail],
            tail_l1: vec![0.0; n_tail],
            row_index: std::collections::HashMap::new(),
            u_diag: None,
            exact_tail: false,
            cost,
            az: Vec::new(),
        };
        layout.build_p();
        layout.build_a();
        layout
    }

    fn build_p(&mut self) {
        let t = self.t;
        let mut p = Triplets::new(self.n_var, self.n_var);
        let kc = self.cost.k_ctrl / self.sigma;
        let ktk = kc.transpose() * kc;
        for j in 0..t {
            let w = if j < self.cost.steps { self.cost.decay.powi(j as i32) } else { 0.0 };
            let reg = if j == 0 { 0.0 } else { self.cost.reg };
            let uc = self.u_col(j);
            for m in 0..NU {
                p.push(uc + m, uc + m, w + reg);
            }
            if j >= 1 && j < self.cost.steps {
                let xc = self.x_col(j);
                // Cross block (u rows before x columns: upper triangle) and the x block.
                for c in 0..NX {
                    for m in 0..NU {
                        p.push(uc + m, xc + c, w * kc[(m, c)]);
                    }
                    for r in 0..=c {
                        p.push(xc + r, xc + c, w * ktk[(r, c)]);
                    }
                }
            }
        }
        self.P = p.build().0;
        let n_u = NU * t;
        let mut diag = vec![0.0; n_u];
        let mut only_diag = true;
        for c in 0..self.P.n {
            for k in self.P.colptr[c]..self.P.colptr[c + 1] {
                let r = self.P.rowval[k];
                if r == c && c < n_u {
                    diag[c] = self.P.nzval[k];
                } else if self.P.nzval[k] != 0.0 || c >= n_u {
                    only_diag = false;
                }
            }
        }
        // Without a tail term (`reg = 0`, the exact eq. 7) the active-set method solves a
        // sequence of proximal problems instead, each with `PROX_WEIGHT` on the tail centred at
        // the last solution's tail (see `PredictiveFilter::solve_qp`).
        self.exact_tail = self.cost.reg == 0.0 && self.cost.steps == 1;
        if self.exact_tail {
            diag[NU..].iter_mut().for_each(|d| *d = PROX_WEIGHT);
        }
        self.u_diag = (only_diag && diag.iter().all(|d| *d > 0.0)).then_some(diag);
    }

    /// Writes the proximal centre `center` (scaled tail inputs `ũ(1..T)`) into `q`'s tail (see
    /// [`Self::exact_tail`]); `None` clears it (the exact problem, for Clarabel).
    pub(crate) fn set_prox_center(&mut self, center: Option<&[f64]>) {
        let tail = &mut self.q[NU..NU * self.t];
        match center {
            Some(c) => tail.iter_mut().zip(c).for_each(|(q, c)| *q = -PROX_WEIGHT * c),
            None => tail.iter_mut().for_each(|q| *q = 0.0),
        }
    }

    fn build_a(&mut self) {
        let t = self.t;
        let mut rows = Vec::new();
        for i in 0..t {
            for m in 0..NU {
                rows.push(Row::InputUpper { i, m });
                rows.push(Row::InputLower { i, m });
            }
        }
        let n_tail = self.tail.len();
        for i in 1..=t {
            let comps: Vec<usize> = if i < t || n_tail > 0 { self.inter.clone() } else { (0..NX).collect() };
            for c in comps {
                rows.push(Row::StateUpper { i, c });
                rows.push(Row::StateLower { i, c });
            }
        }
        let first_plane = rows.len();
        for i in 1..=t {
            for slot in 0..self.planes_per_step {
                rows.push(Row::Plane { i, slot });
            }
        }
        let first_tail = rows.len();
        rows.extend((0..n_tail).map(|k| Row::Tail { k }));
        let m_total = self.n_eq + rows.len();
        let mut a = Triplets::new(m_total, self.n_var);
        let mut a_ids = vec![Vec::new(); t];
        let mut b_ids = vec![Vec::new(); t];
        for i in 0..t {
            let r0 = NX * i;
            let xn = self.x_col(i + 1);
            for r in 0..NX {
                a.push(r0 + r, xn + r, 1.0);
            }
            if i >= 1 {
                let xc = self.x_col(i);
                for &(r, c) in &self.pattern.a {
                    a_ids[i].push(a.push(r0 + r, xc + c, 0.0));
                }
            }
            let uc = self.u_col(i);
            for &(r, m) in &self.pattern.b {
                b_ids[i].push(a.push(r0 + r, uc + m, 0.0));
            }
        }
        let row_entry: Vec<(usize, f64)> = rows[..first_plane]
            .iter()
            .map(|row| match *row {
                Row::InputUpper { i, m } => (self.u_col(i) + m, 1.0),
                Row::InputLower { i, m } => (self.u_col(i) + m, -1.0),
                Row::StateUpper { i, c } => (self.x_col(i) + c, 1.0),
                Row::StateLower { i, c } => (self.x_col(i) + c, -1.0),
                Row::Plane { .. } | Row::Tail { .. } => unreachable!("planes and the tail come last"),
            })
            .collect();
        for (k, &(col, sign)) in row_entry.iter().enumerate() {
            a.push(self.n_eq + k, col, sign);
        }
        assert!(
            row_entry.chunks(2).all(|p| p.len() == 2 && p[0].0 == p[1].0),
            "single-entry rows come in upper-lower pairs on one column"
        );
        let plane_ids: Vec<[usize; 3]> = rows[first_plane..first_tail]
            .iter()
            .enumerate()
            .map(|(j, row)| {
                let Row::Plane { i, .. } = *row else { unreachable!("planes come last") };
                let (r, xc) = (self.n_eq + first_plane + j, self.x_col(i));
                [a.push(r, xc, 1.0), a.push(r, xc + 1, 0.0), a.push(r, xc + 2, 0.0)]
            })
            .collect();
        let xt = self.x_col(t);
        let tail_ids: Vec<[usize; NX]> = (0..n_tail)
            .map(|k| std::array::from_fn(|c| a.push(self.n_eq + first_tail + k, xt + c, 0.0)))
            .collect();
        // `I` sits in the columns of δx(i+1) and `-A_i` in those of δx(i): no collision.
        let (mat, slot) = a.build();
        self.plane_slot = plane_ids.into_iter().map(|ids| ids.map(|id| slot[id])).collect();
        self.tail_slot = tail_ids.into_iter().map(|ids| ids.map(|id| slot[id])).collect();
        self.planes = vec![PlaneRow { a: [1.0, 0.0, 0.0], beta: 0.0 }; first_tail - first_plane];
        self.first_plane = first_plane;
        self.first_tail = first_tail;
        self.a_slot = a_ids.into_iter().map(|ids| ids.into_iter().map(|id| slot[id]).collect()).collect();
        self.b_slot = b_ids.into_iter().map(|ids| ids.into_iter().map(|id| slot[id]).collect()).collect();
        self.A = mat;
        self.b = vec![0.0; m_total];
        self.row_index = rows.iter().enumerate().map(|(k, r)| (*r, k)).collect();
        self.rows = rows;
        self.row_entry = row_entry;
    }

    /// Index of an inequality row, if the QP has it.
    pub(crate) fn row_index(&self, row: &Row) -> Option<usize> {
        self.row_index.get(row).copied()
    }

    /// Number of inequality rows.
    pub(crate) fn n_ineq(&self) -> usize {
        self.rows.len()
    }

    /// Writes the Jacobians of step `i` into `A` (in place), their entries in the pattern (see
    /// [`Self::dropped`] for the others). `A_0` is not part of the QP (`δx(0) = 0`).
    pub(crate) fn set_dynamics(&mut self, i: usize, ad: &StateMatrix, bd: &InputMatrix) {
        let nz = &mut self.A.nzval;
        let (ad, bd) = (ad.as_slice(), bd.as_slice());
        if i >= 1 {
            for (&slot, &k) in self.a_slot[i].iter().zip(&self.pattern.a_index) {
                nz[slot] = -ad[k];
            }
        }
        for (&slot, &k) in self.b_slot[i].iter().zip(&self.pattern.b_index) {
            nz[slot] = -self.sigma * bd[k];
        }
    }

    /// The largest entry of step `i`'s Jacobians outside the pattern, which `A` leaves out (0 if
    /// none, the usual case; they should all be zero).
    pub(crate) fn dropped(&self, i: usize, ad: &StateMatrix, bd: &InputMatrix) -> f64 {
        let (ad, bd) = (ad.as_slice(), bd.as_slice());
        let a_out: &[usize] = if i >= 1 { &self.pattern.a_outside } else { &[] };
        let outside = || {
            let a = a_out.iter().map(|&k| ad[k]);
            a.chain(self.pattern.b_outside.iter().map(|&k| bd[k]))
        };
        // Zeros drop nothing; otherwise the largest magnitude (NaN aside).
        if outside().all(|v| v == 0.0) { 0.0 } else { outside().fold(0.0, |m, v| m.max(v.abs())) }
    }

    /// Plane row `j` (`0..T P`, in row order: step `1 + j / P`, slot `j % P`).
    pub(crate) fn plane_step(&self, j: usize) -> usize {
        1 + j / self.planes_per_step
    }

    /// Sets the corridor plane `slot` of step `i` (written into `A` in place; `b` by
    /// [`Self::set_vectors`]).
    pub(crate) fn set_plane(&mut self, i: usize, slot: usize, plane: PlaneRow) {
        let j = (i - 1) * self.planes_per_step + slot;
        self.planes[j] = plane;
        for (c, &k) in self.plane_slot[j].iter().enumerate() {
            self.A.nzval[k] = plane.a[c];
        }
    }

    /// Sets tail row `k` (written into `A` in place; `b` by [`Self::set_vectors`]).
    pub(crate) fn set_tail(&mut self, k: usize, row: TailRow) {
        self.tail_negated[k] = k > 0 && (0..NX).all(|c| row.w[c] == -self.tail[k - 1].w[c]);
        self.tail_l1[k] = row.w.iter().map(|v| v.abs()).sum();
        self.tail[k] = row;
        for (c, &slot) in self.tail_slot[k].iter().enumerate() {
            self.A.nzval[slot] = row.w[c];
        }
    }

    /// `w'δx(T)` of tail row `k` at `z`, summed in the order of the sparse product.
    pub(crate) fn tail_value(&self, z: &[f64], k: usize) -> f64 {
        let xc = self.x_col(self.t);
        let w = &self.tail[k].w;
        (0..NX).fold(0.0, |s, c| s + w[c] * z[xc + c])
    }

    /// `w'δx(T)` of tail row `k` for `dx = δx(T)`, in four independent sums (for the active-set
    /// method's search of the most violated row; [`Self::tail_value`] is the sparse product's).
    pub(crate) fn tail_value_fast(&self, dx: &[f64; NX], k: usize) -> f64 {
        let w = &self.tail[k].w;
        let part = |o: usize| w[o] * dx[o] + w[o + 4] * dx[o + 4] + w[o + 8] * dx[o + 8];
        (part(0) + part(1)) + (part(2) + part(3))
    }

    /// Fills `b` from the nominal trajectory and the (tightened) bounds, and `q` from the cost.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn set_vectors(
        &mut self,
        x_nom: &[State],
        u_nom: &[Input],
        x_lo: &[State],
        x_hi: &[State],
        u_lo: &[Input],
        u_hi: &[Input],
        u_des: &Input,
        u_hover: &Input,
        x_ref: &State,
    ) {
        let s = self.sigma;
        for v in &mut self.b[..self.n_eq] {
            *v = 0.0;
        }
        for (k, row) in self.rows.iter().enumerate() {
            self.b[self.n_eq + k] = match *row {
                Row::InputUpper { i, m } => (u_hi[i][m] - u_nom[i][m]) / s,
                Row::InputLower { i, m } => (u_nom[i][m] - u_lo[i][m]) / s,
                Row::StateUpper { i, c } => x_hi[i][c] - x_nom[i][c],
                Row::StateLower { i, c } => x_nom[i][c] - x_lo[i][c],
                Row::Plane { i, .. } => {
                    let pl = &self.planes[k - self.first_plane];
                    pl.beta - (0..3).map(|c| pl.a[c] * x_nom[i][c]).sum::<f64>()
                }
                Row::Tail { k } => self.tail[k].beta - self.tail[k].nominal,
            };
        }
        self.q.iter_mut().for_each(|v| *v = 0.0);
        let d = (u_des - u_nom[0]) / s;
        for m in 0..NU {
            self.q[m] = -d[m];
        }
        let kc = self.cost.k_ctrl / s;
        for j in 1..self.cost.steps.min(self.t) {
            let w = self.cost.decay.powi(j as i32);
            let mut e = x_nom[j] - x_ref;
            e[8] = safeflight_vehicle::wrap_angle(e[8]);
            let cj = (u_nom[j] - u_hover + self.cost.k_ctrl * e) / s;
            let (uc, xc) = (self.u_col(j), self.x_col(j));
            for m in 0..NU {
                self.q[uc + m] += w * cj[m];
            }
            let g = kc.transpose() * cj;
            for c in 0..NX {
                self.q[xc + c] += w * g[c];
            }
        }
    }

    /// Largest violation of `A z + s = b, s in cones` by `z`: `(equality, inequality)`.
    pub(crate) fn violation(&mut self, z: &[f64]) -> (f64, f64) {
        let az = &mut self.az;
        az.clear();
        az.resize(self.A.m, 0.0);
        for (col, &zc) in z.iter().enumerate().take(self.A.n) {
            let range = self.A.colptr[col]..self.A.colptr[col + 1];
            for (&r, &v) in self.A.rowval[range.clone()].iter().zip(&self.A.nzval[range]) {
                az[r] += v * zc;
            }
        }
        let (az_eq, az_ineq) = az.split_at(self.n_eq);
        let (b_eq, b_ineq) = self.b.split_at(self.n_eq);
        let eq = az_eq.iter().zip(b_eq).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        let ineq = az_ineq.iter().zip(b_ineq).map(|(a, b)| (a - b).max(0.0)).fold(0.0, f64::max);
        (eq, ineq)
    }

    /// [`Self::violation`] from the step Jacobians `jac` that `A` was written from, by dense
    /// blocks; for an `A` that dropped nothing (every entry outside the pattern exactly zero).
    /// Then it is the same number, bit for bit, at a fraction of the cost: each row sums the same
    /// products in the same (ascending column) order, the others being zeros (a sum that starts
    /// at `+0` never becomes `-0`, so a zero product changes nothing).
    pub(crate) fn violation_by_steps(&self, z: &[f64], jac: &[(StateMatrix, InputMatrix)]) -> (f64, f64) {
        let mut eq: f64 = 0.0;
        for (i, (a, b)) in jac.iter().enumerate().take(self.t) {
            // Row block i: δx(i+1) - A_i δx(i) - σ B_i ũ(i), its columns in that order.
            let mut y = [0.0; NX];
            let (uc, neg_sigma) = (self.u_col(i), -self.sigma);
            for (col, &zu) in b.as_slice().chunks_exact(NX).zip(&z[uc..uc + NU]) {
                for (y, v) in y.iter_mut().zip(col) {
                    *y += neg_sigma * v * zu;
                }
            }
            if i >= 1 {
                let xc = self.x_col(i);
                for (col, &zx) in a.as_slice().chunks_exact(NX).zip(&z[xc..xc + NX]) {
                    for (y, v) in y.iter_mut().zip(col) {
                        *y += -v * zx;
                    }
                }
            }
            let xn = self.x_col(i + 1);
            for (r, y) in y.iter().enumerate() {
                eq = eq.max((y + 1.0 * z[xn + r] - self.b[NX * i + r]).abs());
            }
        }
        let b_ineq = &self.b[self.n_eq..];
        let ineq = self
            .row_entry
            .iter()
            .zip(b_ineq)
            .map(|(&(col, sign), b)| (0.0 + sign * z[col] - b).max(0.0))
            .fold(0.0, f64::max);
        let planes = (0..self.planes.len())
            .map(|j| (self.plane_value(z, j) - b_ineq[self.first_plane + j]).max(0.0))
            .fold(0.0, f64::max);
        let tail = (0..self.tail.len())
            .map(|k| (self.tail_value(z, k) - b_ineq[self.first_tail + k]).max(0.0))
            .fold(0.0, f64::max);
        (eq, ineq.max(planes).max(tail))
    }

    /// `a_j'δp(i)` of plane row `j` at `z`, summed in the order of the sparse product.
    pub(crate) fn plane_value(&self, z: &[f64], j: usize) -> f64 {
        self.plane_value_at(z, j, self.x_col(self.plane_step(j)))
    }

    /// [`Self::plane_value`] with the column of the plane's step, `x_col(plane_step(j))`, given.
    pub(crate) fn plane_value_at(&self, z: &[f64], j: usize, xc: usize) -> f64 {
        let a = &self.planes[j].a;
        0.0 + a[0] * z[xc] + a[1] * z[xc + 1] + a[2] * z[xc + 2]
    }

    /// Input of step `i` of the solution `z` \[N\].
    pub(crate) fn input(&self, z: &[f64], u_nom: &Input, i: usize) -> Input {
        let c = self.u_col(i);
        u_nom + Input::from_column_slice(&z[c..c + NU]) * self.sigma
    }

    /// State of step `i >= 1` of the solution `z`.
    pub(crate) fn state(&self, z: &[f64], x_nom: &State, i: usize) -> State {
        let c = self.x_col(i);
        x_nom + State::from_column_slice(&z[c..c + NX])
    }
}
