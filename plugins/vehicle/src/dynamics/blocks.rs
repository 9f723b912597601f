//! The Jacobians and RK4 sensitivities by their nonzero columns.
//!
//! Split the state into position `P`, velocity `V`, Euler angles `E` and body rates `W` (three
//! components each). `f` does not read `p`; `p'` reads `v` only (identity), `v'` the angles,
//! `eta'` the angles and rates, `omega'` the rates. So the continuous state Jacobian `A` is the
//! identity block `P<-V` plus its columns `E` (nonzero in rows `V, E`) and `W` (rows `E, W`), and
//! the input Jacobian `B` has the rows `V` (every column `R e3 / m`) and `W`.
//!
//! The RK4 stage sensitivities `k_ix = A_i (I + c_i k_(i-1)x)` inherit that structure: their
//! columns `P` are zero and their columns `V` are `[I; 0; 0; 0]` (nothing reads `p`, only
//! `p' = v` reads `v`), and rows `W` never see columns `E`. So a stage is its ten columns
//! `[k_ix(E) k_ix(W) k_iu]` (a [`Columns`] matrix, like `[A(E) A(W) B]` of the continuous
//! Jacobian), and the chain rule is two 6x3 products: `A(E)` on the rows `E` of the previous
//! stage and `A(W)` on its rows `W`, plus the identity `P<-V` (rows `P` are `c_i` times the
//! rows `V`). Every entry is computed with the same operations, in the same order, as the dense
//! propagation; only products with structurally zero blocks are left out.

use super::{InputMatrix, StateMatrix};
use crate::{N_INPUTS, N_STATES};

/// Columns of a [`Columns`] matrix: `E`, `W`, then the inputs.
pub(super) const N_COLUMNS: usize = 6 + N_INPUTS;

/// Ten columns of twelve rows, column-major: `[M(E) M(W) M_u]` of a Jacobian or sensitivity.
pub(super) type Columns = [[f64; N_STATES]; N_COLUMNS];

/// First row of the velocity, angle and rate blocks.
const V: usize = 3;
const E: usize = 6;
const W: usize = 9;

/// `o[r0 + r] += h (a[0][r0 + r] m[k0] + a[1][r0 + r] m[k0 + 1] + a[2][r0 + r] m[k0 + 2])` for
/// the six rows `r`: the terms and order of the dense product `h A m` (one column of it) restricted
/// to the three nonzero columns `a` of `A` (rows `r0..r0 + 6`) that multiply the rows
/// `k0..k0 + 3` of `m`.
#[inline(always)]
fn mul_add<const R0: usize, const K0: usize>(
    o: &mut [f64; N_STATES],
    a: &[[f64; N_STATES]],
    m: &[f64; N_STATES],
    h: f64,
) {
    let (m0, m1, m2) = (m[K0], m[K0 + 1], m[K0 + 2]);
    for r in R0..R0 + 6 {
        o[r] += h * (a[0][r] * m0 + a[1][r] * m1 + a[2][r] * m2);
    }
}

/// The sensitivities `(dk/dx, dk/du)` of one RK4 stage (or a weighted sum of them).
#[derive(Clone, Copy, Debug)]
pub(super) struct Sensitivity {
    /// The diagonal of the `P<-V` block (1 for a stage, the sum of the weights for a sum).
    pv: f64,
    /// `[dk/dx(E) dk/dx(W) dk/du]`.
    cols: Columns,
}

impl Sensitivity {
    /// The first stage: the continuous Jacobian `j = [A(E) A(W) B]` itself.
    pub(super) fn first(j: &Columns) -> Self {
        Self { pv: 1.0, cols: *j }
    }

    /// Moves on to the next stage at offset `h` along this one `m`: `A (I + h m_x)` and
    /// `B + h A m_u`, for the continuous Jacobian `j = [A(E) A(W) B]`, column by column (rows
    /// `E` of `W` columns first gather `A(E)`, then `A(W)`, as in the dense product).
    pub(super) fn advance(&mut self, j: &Columns, h: f64) {
        for (c, (o, jc)) in self.cols.iter_mut().zip(j).enumerate() {
            let m = *o;
            *o = *jc;
            for r in 0..3 {
                o[r] += h * m[V + r];
            }
            mul_add::<V, E>(o, &j[0..3], &m, h);
            // Columns E have no rows W: A(W) sees zeros there.
            if c >= 3 {
                mul_add::<E, W>(o, &j[3..6], &m, h);
            }
        }
        self.pv = 1.0;
    }

    /// `self += w s`.
    pub(super) fn add_scaled(&mut self, s: &Self, w: f64) {
        self.pv += w * s.pv;
        for (a, v) in self.cols.as_flattened_mut().iter_mut().zip(s.cols.as_flattened()) {
            *a += w * v;
        }
    }

    /// The discrete Jacobians `(I + h sum_x, h sum_u)` of a weighted sum of stages.
    pub(super) fn discrete(&self, h: f64) -> (StateMatrix, InputMatrix) {
        let mut a = StateMatrix::identity();
        for i in 0..3 {
            a[(i, V + i)] = self.pv * h;
        }
        for (c, col) in self.cols[..6].iter().enumerate() {
            for (r, v) in col.iter().enumerate() {
                a[(r, E + c)] = if r == E + c { v * h + 1.0 } else { v * h };
            }
        }
        let b = InputMatrix::from_fn(|r, c| self.cols[6 + c][r] * h);
        (a, b)
    }
}

/// The dense `(df/dx, df/du)` of a continuous Jacobian `j = [A(E) A(W) B]`.
pub(super) fn dense(j: &Columns) -> (StateMatrix, InputMatrix) {
    let mut a = StateMatrix::zeros();
    for i in 0..3 {
        a[(i, V + i)] = 1.0;
    }
    for (c, col) in j[..6].iter().enumerate() {
        a.column_mut(E + c).copy_from_slice(col);
    }
    let b = InputMatrix::from_fn(|r, c| j[6 + c][r]);
    (a, b)
}
