//! The Clarabel backend: the sparse interior-point solver of record, built once with the QP's
//! pattern (its symbolic factorisation is reused), its numbers updated in place.

use super::{FilterError, PredictiveFilter, QpAnswer};
use crate::outcome::FilterStatus;
use crate::qp_layout::QpLayout;
use crate::settings::FilterSettings;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT,
    ZeroConeT,
};

/// A multiplier above this fraction of the largest marks its row active.
const ACTIVE_MULTIPLIER: f64 = 1e-6;

/// Clarabel for QPs laid out like `layout`.
pub(super) fn build_solver(
    layout: &QpLayout,
    settings: &FilterSettings,
) -> Result<DefaultSolver<f64>, FilterError> {
    let tol = settings.solver_tol;
    let clarabel_settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .input_sparse_dropzeros(false)
        .tol_gap_abs(tol)
        .tol_gap_rel(tol)
        .tol_feas(tol)
        .tol_ktratio(tol.sqrt().min(1e-4))
        .max_iter(settings.solver_max_iter)
        .iterative_refinement_enable(settings.solver_refinement)
        .build()
        .map_err(|e| FilterError::SolverSetup { reason: e.to_string() })?;
    let cones: Vec<SupportedConeT<f64>> = vec![ZeroConeT(layout.n_eq), NonnegativeConeT(layout.n_ineq())];
    let solver = DefaultSolver::new(&layout.P, &layout.q, &layout.A, &layout.b, &cones, clarabel_settings)
        .map_err(|e| FilterError::SolverSetup { reason: e.to_string() })?;
    if !solver.is_data_update_allowed() {
        return Err(FilterError::SolverSetup { reason: "Clarabel does not allow data updates".into() });
    }
    Ok(solver)
}

impl PredictiveFilter {
    /// Solves the QP held in the layout with Clarabel: the solution, or why there is none.
    pub(super) fn solve_by_clarabel(&mut self) -> Result<QpAnswer, FilterStatus> {
        self.sync_qp_dynamics();
        let updated = self.solver.update_A(&self.layout.A.nzval).is_ok()
            && self.solver.update_q(&self.layout.q).is_ok()
            && self.solver.update_b(&self.layout.b).is_ok();
        if !updated {
            return Err(FilterStatus::SolverFailure);
        }
        self.solver.solve();
        let sol = &self.solver.solution;
        let status = match sol.status {
            SolverStatus::Solved => FilterStatus::Solved,
            SolverStatus::AlmostSolved => FilterStatus::AlmostSolved,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => FilterStatus::Infeasible,
            SolverStatus::MaxIterations | SolverStatus::MaxTime => FilterStatus::MaxIterations,
            _ => FilterStatus::SolverFailure,
        };
        if !status.is_certified() {
            return Err(status);
        }
        let n_eq = self.layout.n_eq;
        let zmax = sol.z[n_eq..].iter().fold(1.0f64, |m, v| m.max(*v));
        let active =
            (0..self.layout.n_ineq()).filter(|&k| sol.z[n_eq + k] > ACTIVE_MULTIPLIER * zmax).collect();
        Ok(QpAnswer {
            z: sol.x.clone(),
            status,
            active,
            iterations: sol.iterations,
            clarabel: true,
            exact: true,
        })
    }
}
