//! The predictive safety filter of the paper's eq. 7, as a sparse LTV QP solved by Clarabel.
//!
//! # Problem
//! At step `k`, given the measured state `x(k)` and the controller's `u_des(k)`:
//!
//! ```text
//! min  ||u_des(k) - u(0|k)||^2                 (or the multi-step cost, see CostKind)
//! s.t. x(0|k) = x(k)
//!      x(i+1|k) = x̄(i+1) + A_i (x(i|k) - x̄(i)) + B_i (u(i|k) - ū(i))      i = 0..T-1
//!      x(i|k) in C ⊖ s(i),  u(i|k) in U ⊖ |K| s(i)                          (tube, i = 1..T-1)
//!      x(T|k) in S_T ⊖ s(T)
//! ```
//! `C`: |roll|, |pitch|, |yaw| bounds (optional rate and velocity bounds) and the sphere (radius
//! plus `clearance_m`) in the free space: the room bounds and, at each step, the separating planes
//! of a safe corridor around the nominal position (see `position`); `U`: motor thrust bounds;
//! `S_T`: the near-hover box
//! of [`crate::TerminalSetSettings`], certified admissible under the terminal LQR at construction
//! (see [`crate::tube`]). `(x̄, ū)` is the nominal: the last certified plan shifted by one step and
//! tracked with the ancillary LQR `K` from `x(k)`, rolled out on the nonlinear RK4 model (LTV,
//! default) or on the hover linearisation.
//!
//! # One step
//! 1. If `certify_desired_first`: roll out `u_des`, then the shifted backup with feedback, on the
//!    prediction model (the nonlinear model itself for the LTV kind) and check every tightened
//!    constraint and S_T. If it passes, `u_safe = u_des` exactly, no QP, and that rollout becomes
//!    the new plan.
//! 2. Otherwise linearise along the nominal and write `A`, `q`, `b` in place. Solve with the
//!    Goldfarb-Idnani dual active-set method, warm-started from the previous step's active set
//!    shifted by one step (exact when it returns: its KKT conditions hold by construction and are
//!    checked, see `active_set`), and with Clarabel when it gives up (step budget, multi-step
//!    cost). Accept a solution only if it is `Solved`/`AlmostSolved`/KKT-verified **and**
//!    satisfies the QP's constraints to `accept_tol` (checked here, independently of the solver).
//! 3. Roll the plan (inputs with feedback towards its states) out on the prediction model and
//!    check C, U and S_T with the linearisation margins as the only slack. If that fails,
//!    re-linearise around that rollout, move every violated state bound of the next QP inwards
//!    by the linearisation error seen there (back-off, see `back_off`; the check keeps the true
//!    bounds) and solve again (sequential QP, `max_qp_solves`).
//! 4. Otherwise fall back: the last certified plan's next input with feedback, then the hover
//!    hold. `u_des` is never applied uncertified.
//!
//! ## Performance note
//! Measured on the 10 s step-tracking run (2-core machine shared with builds; medians of three
//! runs of `cargo bench -p safeflight_filter --bench filter_step`, which prints the breakdown):
//!
//! | T  | step median | p99       | QPs per QP step | active-set steps per QP step | fallbacks |
//! |----|-------------|-----------|-----------------|------------------------------|-----------|
//! | 10 | 0.07 ms     | 0.2 ms    | 1.16            | 4.9                          | 0         |
//! | 20 | 0.15 ms     | 0.6 ms    | 1.30            | 10.1                         | 0         |
//! | 40 | 0.36 ms     | 1.3 ms    | 1.51            | 14.8                         | 0         |
//! | 80 | 0.70 ms     | 4.9 ms    | 1.71            | 21.1                         | 1         |
//!
//! Every QP but one (at T = 80) is solved by the dual active-set method; Clarabel alone takes
//! 2.3-3 ms median at T = 20 and 15-20 ms at T = 80. About 40 % of the time is the prediction
//! (RK4 rollouts with exact Jacobians, once per QP), 45 % the active-set method (one backward
//! pass per row it touches, `O(T * 12^2)`, and `O(|W| * 4T)` per step). The growth with T is
//! slightly faster than linear (x10 from T = 10 to 80) because both the rows' cost and the
//! number of steps grow with T. Before the warm-started method with an updated factor (a primal
//! guess, then a cold dual method refactoring `N'N` at every step) the p99 at T = 20 was
//! 1.9-2.5 ms. Before the back-off of step 3, T = 80 needed 2.33 QPs per QP step and fell back
//! on 225 of 500 steps: the first re-linearised plan missed the terminal tilt bound (0.01 rad,
//! margin 1e-4) by 2e-4 to 6e-4 rad and the sequential QP only converged linearly towards it.

use crate::active_set::DualActiveSet;
use crate::backup::Plan;
use crate::lqr::{Gain, discrete_lqr_gain};
use crate::outcome::{FallbackKind, FilterOutcome, FilterStatus};
use crate::position::PositionConstraints;
use crate::predictor::{InputMatrix, Predictor, StateMatrix};
use crate::qp_layout::{CostData, QpLayout, Row, StepPattern};
use crate::settings::{CostKind, FilterSettings, SettingsError};
use crate::tube::{Tube, box_excursion, discrete_disturbance};
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT,
    ZeroConeT,
};
use nalgebra::SVector;
use safeflight_free_space::{BoxObstacle, FreeSpace, Room, StepCorridor};
use safeflight_vehicle::{Input, N_STATES, ParamError, QuadrotorModel, State, StateIndex};
use std::sync::Arc;
use std::time::Instant;

/// Why a filter could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FilterError {
    /// Bad settings or an inadmissible consequence of them.
    #[error(transparent)]
    Settings(#[from] SettingsError),
    /// Bad vehicle parameters.
    #[error(transparent)]
    Vehicle(#[from] ParamError),
    /// Clarabel refused the problem at setup.
    #[error("Clarabel setup failed: {reason}")]
    SolverSetup {
        /// Clarabel's message.
        reason: String,
    },
}

/// One step's inputs.
#[derive(Clone, Copy, Debug)]
pub struct FilterRequest<'a> {
    /// Measured state `x(k)`.
    pub state: &'a State,
    /// The controller's input `u_des(k)` \[N\].
    pub u_des: &'a Input,
    /// The controller's reference state (only the multi-step cost uses it).
    pub reference: &'a State,
    /// The room and the obstacles: the sphere of the vehicle's radius plus `clearance_m` must
    /// stay inside and off them.
    pub free_space: &'a FreeSpace,
}

/// The predictive safety filter of one drone. Build once, call [`PredictiveFilter::step`] every
/// control period.
///
/// ## Performance note
/// The QP's pattern and Clarabel's symbolic factorisation are built in [`PredictiveFilter::new`];
/// a step only writes numbers. With `certify_desired_first` most steps need no QP at all.
pub struct PredictiveFilter {
    model: Arc<QuadrotorModel>,
    settings: FilterSettings,
    predictor: Predictor,
    k: Gain,
    u_hover: Input,
    tube: Tube,
    terminal_excursion: State,
    margins: State,
    base_lo: Vec<State>,
    base_hi: Vec<State>,
    u_lo: Vec<Input>,
    u_hi: Vec<Input>,
    x_lo: Vec<State>,
    x_hi: Vec<State>,
    /// The QP's state bounds: `x_lo`/`x_hi` backed off by the linearisation error observed in
    /// this step's earlier re-checks (see [`PredictiveFilter::back_off`]).
    qp_lo: Vec<State>,
    qp_hi: Vec<State>,
    layout: QpLayout,
    /// The room and the corridors along the horizon.
    position: PositionConstraints,
    solver: DefaultSolver<f64>,
    plan: Option<Plan>,
    certified_once: bool,
    nom_x: Vec<State>,
    nom_u: Vec<Input>,
    /// The step Jacobians of the current nominal: the active-set method and the violation check
    /// read them here; `A` in `layout` (for Clarabel) is written from them on demand.
    jac: Vec<(StateMatrix, InputMatrix)>,
    /// Whether `layout.A` lags behind `jac` (see [`PredictiveFilter::sync_qp_dynamics`]).
    qp_dynamics_stale: bool,
    /// The last accepted active set, with the obstacle behind each plane row.
    active_rows: Vec<(Row, Option<u32>)>,
    active_set: DualActiveSet,
    /// Active-set steps of the current filter step.
    active_set_steps: u32,
}

/// Generic states at which the Jacobians' structural pattern is sampled.
fn probe_points(model: &QuadrotorModel) -> Vec<(State, Input)> {
    let h = model.hover_input();
    let mut out = vec![(State::zeros(), h)];
    for (s, du) in [(0.13, 0.011), (-0.21, -0.007), (0.07, 0.003)] {
        let x = State::from_fn(|i, _| s * (1.0 + 0.37 * i as f64) * if i % 2 == 0 { 1.0 } else { -0.8 });
        let u = h + Input::new(du, -0.6 * du, 0.3 * du, -0.9 * du);
        out.push((x, u));
    }
    out
}

/// Safety factor on the linear yaw excursion of the terminal law (nonlinear/linear measured 1.48).
const YAW_EXCURSION_FACTOR: f64 = 2.0;

/// Over-correction of [`PredictiveFilter::back_off`]: the next QP's linearisation error at a
/// violated bound is about the last one (a little less, as the nominal moves closer).
const BACK_OFF_GAIN: f64 = 1.25;

const COMPONENT: [&str; N_STATES] = ["x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw", "p", "q", "r"];

impl PredictiveFilter {
    /// A filter for `model` whose multi-step cost (if selected) predicts the controller with the
    /// filter's own ancillary LQR gain.
    pub fn new(model: Arc<QuadrotorModel>, settings: FilterSettings) -> Result<Self, FilterError> {
        Self::with_controller_gain(model, settings, None)
    }

    /// A filter for `model`; `controller_gain` is the primary controller's `K_c` (inputs in
    /// newtons, `u = u_hover - K_c (x - x_ref)`), used by the multi-step cost to predict
    /// `u_pred(j)`. `None`: use the ancillary LQR.
    pub fn with_controller_gain(
        model: Arc<QuadrotorModel>,
        settings: FilterSettings,
        controller_gain: Option<Gain>,
    ) -> Result<Self, FilterError> {
        settings.validate()?;
        model.params.validate()?;
        let t = settings.horizon;
        let dt = settings.dt_s;
        let (a_h, b_h) = model.hover_discrete_jacobians(dt);
        let k = discrete_lqr_gain(&a_h, &b_h, &settings.ancillary_q, settings.ancillary_r)
            .map_err(SettingsError::from)?;
        let phi = a_h - b_h * k;
        let e = discrete_disturbance(&model, dt);
        let d = &settings.disturbance;
        let w = SVector::<f64, 6>::from_column_slice(&[
            d.force_n[0],
            d.force_n[1],
            d.force_n[2],
            d.torque_nm[0],
            d.torque_nm[1],
            d.torque_nm[2],
        ]);
        let tube = Tube::new(&phi, &k, &e, &w, t);

        // Terminal set certificate: excursion of kappa_f from the S_T box (linear model).
        let b = &settings.bounds;
        let ts = &settings.terminal;
        let margin = settings.angle_margin_rad;
        let margins = settings.linearisation_margins();
        let mut h = State::zeros();
        for i in 0..3 {
            h[StateIndex::VEL + i] = ts.speed_mps;
            h[StateIndex::RATES + i] = ts.body_rate_radps;
        }
        h[StateIndex::ROLL] = ts.tilt_rad;
        h[StateIndex::PITCH] = ts.tilt_rad;
        let (mut dx, du) = box_excursion(&phi, &k, &h, 20_000);
        // The hover linearisation cannot see yaw move under the terminal law (it does, through
        // the Euler kinematics: 1.5x the linear value from the corners of S_T, see the tests);
        // keep a factor of two on it.
        dx[StateIndex::YAW] *= YAW_EXCURSION_FACTOR;
        let u_hover = model.hover_input();
        let pmin = model.params.motor_thrust_min_n;
        let pmax = model.params.motor_thrust_max_n;
        let admissible = |component: &'static str, excursion: f64, limit: f64| {
            if excursion <= limit {
                Ok(())
            } else {
                Err(SettingsError::TerminalSetNotAdmissible { component, excursion, limit })
            }
        };
        admissible("roll", dx[StateIndex::ROLL], b.roll_rad - margin)?;
        admissible("pitch", dx[StateIndex::PITCH], b.pitch_rad - margin)?;
        admissible("yaw", dx[StateIndex::YAW], b.yaw_rad - margin)?;
        admissible("motor thrust", du.amax(), (u_hover[0] - pmin).min(pmax - u_hover[0]))?;
        if let Some(r) = b.body_rate_radps {
            for i in 0..3 {
                admissible(COMPONENT[9 + i], dx[StateIndex::RATES + i], r[i])?;
            }
        }
        if let Some(v) = b.velocity_mps {
            for i in 0..3 {
                admissible(COMPONENT[3 + i], dx[StateIndex::VEL + i], v[i])?;
            }
        }

        // Static (non-position) bounds along the horizon, tightened by the tube.
        let inf = f64::INFINITY;
        let mut base_lo = vec![State::repeat(-inf); t + 1];
        let mut base_hi = vec![State::repeat(inf); t + 1];
        let mut half = vec![State::repeat(inf); t + 1];
        for i in 1..=t {
            let hw = &mut half[i];
            hw[StateIndex::ROLL] = b.roll_rad;
            hw[StateIndex::PITCH] = b.pitch_rad;
            hw[StateIndex::YAW] = b.yaw_rad;
            if let Some(r) = b.body_rate_radps {
                for j in 0..3 {
                    hw[StateIndex::RATES + j] = r[j];
                }
            }
            if let Some(v) = b.velocity_mps {
                for j in 0..3 {
                    hw[StateIndex::VEL + j] = v[j];
                }
            }
            if i == t {
                for j in 0..3 {
                    hw[StateIndex::VEL + j] = hw[StateIndex::VEL + j].min(ts.speed_mps);
                    hw[StateIndex::RATES + j] = hw[StateIndex::RATES + j].min(ts.body_rate_radps);
                }
                hw[StateIndex::ROLL] = hw[StateIndex::ROLL].min(ts.tilt_rad);
                hw[StateIndex::PITCH] = hw[StateIndex::PITCH].min(ts.tilt_rad);
                hw[StateIndex::YAW] -= dx[StateIndex::YAW];
            }
            for c in 3..N_STATES {
                hw[c] -= margins[c];
            }
            for c in 3..N_STATES {
                if hw[c].is_finite() {
                    let s = tube.state[i][c];
                    if s >= hw[c] {
                        return Err(SettingsError::TubeTooWide {
                            component: COMPONENT[c],
                            step: i,
                            tightening: s,
                            half_width: hw[c],
                        }
                        .into());
                    }
                    base_lo[i][c] = -(hw[c] - s);
                    base_hi[i][c] = hw[c] - s;
                }
            }
        }
        let mut u_lo = Vec::with_capacity(t);
        let mut u_hi = Vec::with_capacity(t);
        for i in 0..t {
            let ti = tube.input[i];
            if 2.0 * ti.amax() >= pmax - pmin || (u_hover - ti).min() <= pmin || (u_hover + ti).max() >= pmax
            {
                return Err(SettingsError::TubeTooWide {
                    component: "motor thrust",
                    step: i,
                    tightening: ti.amax(),
                    half_width: (u_hover[0] - pmin).min(pmax - u_hover[0]),
                }
                .into());
            }
            u_lo.push(Input::repeat(pmin) + ti);
            u_hi.push(Input::repeat(pmax) - ti);
        }

        // The QP layout.
        let mut inter = vec![0, 1, 2, StateIndex::ROLL, StateIndex::PITCH, StateIndex::YAW];
        if b.velocity_mps.is_some() {
            inter.extend([3, 4, 5]);
        }
        if b.body_rate_radps.is_some() {
            inter.extend([9, 10, 11]);
        }
        inter.sort_unstable();
        let samples: Vec<_> = probe_points(&model)
            .iter()
            .map(|(x, u)| {
                let (_, a, bb) = model.rk4_step_with_jacobians(x, u, dt);
                (a, bb)
            })
            .collect();
        let pattern = StepPattern::from_samples(&samples);
        let (steps, decay) = match settings.cost {
            CostKind::FirstInput => (1, 1.0),
            CostKind::MultiStep { steps, decay } => (steps, decay),
        };
        let cost = CostData {
            steps,
            decay,
            k_ctrl: controller_gain.unwrap_or(k),
            reg: settings.tail_proximal_weight,
        };
        let sigma = 0.5 * (pmax - pmin);
        let mut layout = QpLayout::new(t, inter, settings.corridor.max_planes, sigma, pattern, cost);
        let radius = model.params.collision_radius_m + settings.clearance_m;
        let mut position =
            PositionConstraints::new(radius, settings.corridor, &tube.state, &dx, settings.position_margin_m);

        // Representative numbers for Clarabel's equilibration: hover at the origin of an empty
        // 2 m room.
        for i in 0..t {
            layout.set_dynamics(i, &a_h, &b_h);
        }
        let nom_x = vec![State::zeros(); t + 1];
        let nom_u = vec![u_hover; t];
        let predictor = Predictor::new(settings.linearisation, model.clone(), dt);
        let mut filter_lo = base_lo.clone();
        let mut filter_hi = base_hi.clone();
        let room = FreeSpace::new(
            Room { min: [-1.0 - radius; 3], max: [1.0 + radius; 3] },
            Vec::<BoxObstacle>::new(),
        )
        .expect("a valid room");
        position.fill_room_bounds(&room, &mut filter_lo, &mut filter_hi);
        let (mut qp_lo, mut qp_hi) = (filter_lo.clone(), filter_hi.clone());
        position.set_corridors(
            &room,
            &nom_x,
            &mut layout,
            (&filter_lo, &filter_hi),
            (&mut qp_lo, &mut qp_hi),
        );
        layout.set_vectors(
            &nom_x,
            &nom_u,
            &filter_lo,
            &filter_hi,
            &u_lo,
            &u_hi,
            &u_hover,
            &u_hover,
            &State::zeros(),
        );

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
        let solver =
            DefaultSolver::new(&layout.P, &layout.q, &layout.A, &layout.b, &cones, clarabel_settings)
                .map_err(|e| FilterError::SolverSetup { reason: e.to_string() })?;
        if !solver.is_data_update_allowed() {
            return Err(FilterError::SolverSetup { reason: "Clarabel does not allow data updates".into() });
        }
        Ok(Self {
            model,
            settings,
            predictor,
            k,
            u_hover,
            tube,
            terminal_excursion: dx,
            margins,
            base_lo,
            base_hi,
            u_lo,
            u_hi,
            qp_lo,
            qp_hi,
            x_lo: filter_lo,
            x_hi: filter_hi,
            active_set: DualActiveSet::new(&layout),
            active_set_steps: 0,
            layout,
            position,
            solver,
            plan: None,
            certified_once: false,
            nom_x,
            nom_u,
            jac: vec![(a_h, b_h); t],
            qp_dynamics_stale: false,
            active_rows: Vec::new(),
        })
    }

    /// The settings.
    pub fn settings(&self) -> &FilterSettings {
        &self.settings
    }

    /// The vehicle model.
    pub fn model(&self) -> &Arc<QuadrotorModel> {
        &self.model
    }

    /// The ancillary LQR gain `K` (tube, terminal law, backup) [N per state unit].
    pub fn ancillary_gain(&self) -> &Gain {
        &self.k
    }

    /// The constraint tightening along the horizon.
    pub fn tube(&self) -> &Tube {
        &self.tube
    }

    /// Largest excursion of each state component under the terminal law from S_T (linear model).
    pub fn terminal_excursion(&self) -> &State {
        &self.terminal_excursion
    }

    /// QP size: `(variables, equality rows, inequality rows)`.
    pub fn qp_size(&self) -> (usize, usize, usize) {
        (self.layout.n_var, self.layout.n_eq, self.layout.n_ineq())
    }

    /// Whether some plan has been certified since construction.
    pub fn has_certified_plan(&self) -> bool {
        self.certified_once
    }

    /// The radius the filter keeps around the sphere's centre, the vehicle's collision radius
    /// plus `clearance_m` \[m\].
    pub fn clearance_radius(&self) -> f64 {
        self.position.radius()
    }

    /// The safe corridors of the last QP, one per step `1..=T` of the horizon, built around that
    /// QP's nominal (empty planes and a zero box before the first QP).
    pub fn corridors(&self) -> &[StepCorridor] {
        self.position.corridors()
    }

    /// How far, in the worst direction, the filter keeps the end of a certified plan from the
    /// corridor's walls beyond its clearance radius \[m\]: the Euclidean norm of the per-axis
    /// tightening at `T` (the disturbance tube, the terminal law's position excursion and the
    /// margin), which is what a plane with normal `n` is tightened by at most
    /// (`sum_c |n_c| t_c <= |t|`). A drone can hover at any reference the planner plans when
    /// `planner_margin >= clearance_m + tracking_tube_m` (see
    /// `safeflight_free_space::Clearances::check_tracking`).
    pub fn tracking_tube_m(&self) -> f64 {
        let t = self.settings.horizon;
        let per_axis = nalgebra::Vector3::from_fn(|c, _| {
            self.tube.state[t][c] + self.terminal_excursion[c] + self.settings.position_margin_m
        });
        per_axis.norm()
    }

    /// The hover-holding LQR input at `x` for the hold state `hold` (clamped to U) \[N\].
    pub fn hover_hold_input(&self, x: &State, hold: &State) -> Input {
        self.model.clamp_input(&Plan::hold(hold).input(0, x, &self.k, &self.u_hover))
    }

    fn fill_step_bounds(&mut self, space: &FreeSpace) {
        self.x_lo.copy_from_slice(&self.base_lo);
        self.x_hi.copy_from_slice(&self.base_hi);
        self.position.fill_room_bounds(space, &mut self.x_lo, &mut self.x_hi);
    }

    /// Builds the corridors around the current nominal into the QP (positions of
    /// `qp_lo`/`qp_hi`, plane rows).
    fn set_corridors(&mut self, space: &FreeSpace) {
        self.position.set_corridors(
            space,
            &self.nom_x,
            &mut self.layout,
            (&self.x_lo, &self.x_hi),
            (&mut self.qp_lo, &mut self.qp_hi),
        );
    }

    /// Rolls the prediction model out from `x` following `plan` (from its cursor): `first` (or
    /// the plan's input) at step 0, then the plan's inputs with feedback towards its states, then
    /// the hover hold; inputs clamped to the tightened U. With `jacobians`, writes the step
    /// Jacobians into the QP. Returns the largest Jacobian entry outside the pattern.
    fn rollout(&mut self, plan: Option<&Plan>, x: &State, first: Option<&Input>, jacobians: bool) -> f64 {
        match plan {
            Some(p) => self.rollout_with(p, x, first, jacobians),
            None => {
                let p = self.plan.take().expect("plan exists during a step");
                let dropped = self.rollout_with(&p, x, first, jacobians);
                self.plan = Some(p);
                dropped
            }
        }
    }

    fn rollout_with(&mut self, plan: &Plan, x: &State, first: Option<&Input>, jacobians: bool) -> f64 {
        self.nom_x[0] = *x;
        let mut dropped: f64 = 0.0;
        for i in 0..self.settings.horizon {
            let xi = self.nom_x[i];
            let u = match (i, first) {
                (0, Some(u)) => *u,
                _ => plan.input(i, &xi, &self.k, &self.u_hover).sup(&self.u_lo[i]).inf(&self.u_hi[i]),
            };
            self.nom_u[i] = u;
            self.nom_x[i + 1] = if jacobians {
                let (next, a, b) = self.predictor.step_with_jacobians(&xi, &u);
                dropped = dropped.max(self.layout.dropped(i, &a, &b));
                self.jac[i] = (a, b);
                self.qp_dynamics_stale = true;
                next
            } else {
                self.predictor.step(&xi, &u)
            };
        }
        dropped
    }

    /// Writes the Jacobians of the current nominal into the QP's `A`, if it lags behind (only
    /// Clarabel and the sparse violation check read `A`: most steps never need it).
    fn sync_qp_dynamics(&mut self) {
        if self.qp_dynamics_stale {
            for (i, (a, b)) in self.jac.iter().enumerate() {
                self.layout.set_dynamics(i, a, b);
            }
            self.qp_dynamics_stale = false;
        }
    }

    /// Rolls the prediction model out from `x` with `u_des` first, then the backup with feedback
    /// (as [`Self::rollout`]), stopping at the first input or state outside the tightened
    /// constraints: whether the whole rollout is safe (then `nom_x`/`nom_u` hold it).
    fn desired_rollout_is_safe(&mut self, space: &FreeSpace, x: &State, u_des: &Input) -> bool {
        let plan = self.plan.take().expect("plan exists during a step");
        self.nom_x[0] = *x;
        let mut safe = true;
        for i in 0..self.settings.horizon {
            let xi = self.nom_x[i];
            let u = if i == 0 {
                *u_des
            } else {
                plan.input(i, &xi, &self.k, &self.u_hover).sup(&self.u_lo[i]).inf(&self.u_hi[i])
            };
            self.nom_u[i] = u;
            let next = self.predictor.step(&xi, &u);
            self.nom_x[i + 1] = next;
            let input_ok = (0..4).all(|m| u[m] >= self.u_lo[i][m] && u[m] <= self.u_hi[i][m]);
            let state_ok =
                (0..N_STATES).all(|c| next[c] >= self.x_lo[i + 1][c] && next[c] <= self.x_hi[i + 1][c]);
            if !(input_ok && state_ok) {
                safe = false;
                break;
            }
        }
        self.plan = Some(plan);
        safe && self.position.rollout_clear(space, &self.nom_x, true)
    }

    /// Whether the current rollout satisfies every tightened constraint and S_T, the state bounds
    /// widened by the linearisation margins (verifying a QP plan against C itself rather than
    /// against the QP's tightened C).
    fn rollout_is_safe_with_margins(&self) -> bool {
        let t = self.settings.horizon;
        let inputs_ok = (0..t).all(|i| {
            let u = &self.nom_u[i];
            (0..4).all(|m| u[m] >= self.u_lo[i][m] && u[m] <= self.u_hi[i][m])
        });
        inputs_ok
            && (1..=t).all(|i| {
                let x = &self.nom_x[i];
                (0..N_STATES).all(|c| {
                    let w = self.margins[c];
                    x[c] >= self.x_lo[i][c] - w && x[c] <= self.x_hi[i][c] + w
                })
            })
    }

    /// Whether the current rollout is certified: [`Self::rollout_is_safe_with_margins`] and the
    /// exact clearance of every obstacle.
    fn rollout_is_certified(&mut self, space: &FreeSpace) -> bool {
        self.rollout_is_safe_with_margins() && self.position.rollout_clear(space, &self.nom_x, false)
    }

    /// After a plan failed its re-check: moves each violated state bound of the next QP inwards
    /// by the linearisation error seen there (rollout minus QP prediction, less the margin the
    /// check allows), times [`BACK_OFF_GAIN`]. The check itself keeps the true bounds
    /// (`x_lo`/`x_hi`): a backed-off QP is only more conservative, never less safe.
    fn back_off(&mut self, qp: &Plan) {
        // Positions are not backed off: the next QP's corridors are built around the rollout.
        for i in 1..=self.settings.horizon {
            for c in 3..N_STATES {
                let (r, q, w) = (self.nom_x[i][c], qp.states[i][c], self.margins[c]);
                if r > self.x_hi[i][c] + w {
                    self.qp_hi[i][c] -= BACK_OFF_GAIN * (r - q - w).max(0.0);
                }
                if r < self.x_lo[i][c] - w {
                    self.qp_lo[i][c] += BACK_OFF_GAIN * (q - r - w).max(0.0);
                }
            }
        }
    }

    /// The last accepted active set, one step later: each row moved one step earlier, plus the
    /// terminal rows as they were.
    fn shifted_active_rows(&self) -> Vec<usize> {
        let t = self.settings.horizon;
        let mut out = Vec::new();
        for &(row, obstacle) in &self.active_rows {
            if let (Row::Plane { i, .. }, Some(o)) = (row, obstacle) {
                // The plane against the same obstacle one step earlier (and at T, at T).
                if i >= 2 {
                    out.extend(self.position.plane_row_for(&self.layout, i - 1, o));
                }
                if i == t {
                    out.extend(self.position.plane_row_for(&self.layout, t, o));
                }
                continue;
            }
            let shifted = match row {
                Row::InputUpper { i, m } if i >= 1 => Some(Row::InputUpper { i: i - 1, m }),
                Row::InputLower { i, m } if i >= 1 => Some(Row::InputLower { i: i - 1, m }),
                Row::StateUpper { i, c } if i >= 2 => Some(Row::StateUpper { i: i - 1, c }),
                Row::StateLower { i, c } if i >= 2 => Some(Row::StateLower { i: i - 1, c }),
                _ => None,
            };
            if let Some(k) = shifted.and_then(|r| self.layout.row_index(&r)) {
                out.push(k);
            }
            if matches!(row, Row::StateUpper { i, .. } | Row::StateLower { i, .. } if i == t) {
                out.extend(self.layout.row_index(&row));
            }
        }
        out.sort_unstable();
        out.dedup();
        out
    }

    fn accept_nominal_as_plan(&mut self) {
        self.plan = Some(Plan { inputs: self.nom_u.clone(), states: self.nom_x.clone(), cursor: 0 });
        self.certified_once = true;
    }

    /// One filter step (see the module docs). Never panics on bad numbers: a non-finite input
    /// gives [`FilterStatus::NonFiniteInput`] and a fallback.
    pub fn step(&mut self, req: &FilterRequest<'_>) -> FilterOutcome {
        let started = Instant::now();
        self.active_set_steps = 0;
        let x = req.state;
        let u_des = req.u_des;
        let finite = x.iter().all(|v| v.is_finite())
            && u_des.iter().all(|v| v.is_finite())
            && req.reference.iter().all(|v| v.is_finite());
        if self.plan.is_none() {
            let hold = if x.iter().all(|v| v.is_finite()) { *x } else { State::zeros() };
            self.plan = Some(Plan::hold(&hold));
        }
        let mut outcome = if !finite {
            self.fallback(x, u_des, FilterStatus::NonFiniteInput, 0, 0, started)
        } else {
            self.fill_step_bounds(req.free_space);
            self.certify_or_solve(req, started)
        };
        if let Some(p) = &mut self.plan {
            p.advance();
        }
        outcome.solve_time_us = started.elapsed().as_secs_f64() * 1e6;
        outcome
    }

    fn certify_or_solve(&mut self, req: &FilterRequest<'_>, started: Instant) -> FilterOutcome {
        let x = req.state;
        let u_des = req.u_des;
        let space = req.free_space;
        if self.settings.certify_desired_first && self.desired_rollout_is_safe(space, x, u_des) {
            self.accept_nominal_as_plan();
            return self.outcome(*u_des, u_des, FilterStatus::DesiredCertified, 0, 0, None, started);
        }
        self.qp_lo.copy_from_slice(&self.x_lo);
        self.qp_hi.copy_from_slice(&self.x_hi);
        // Nominal: the backup (shifted plan with feedback).
        let mut dropped = self.rollout(None, x, None, true);
        self.set_corridors(space);
        let mut iterations = 0;
        let mut active_now: Vec<usize> = Vec::new();
        let mut clarabel_used = false;
        let t = self.settings.horizon;
        for solve in 1..=self.settings.max_qp_solves {
            self.layout.set_vectors(
                &self.nom_x,
                &self.nom_u,
                &self.qp_lo,
                &self.qp_hi,
                &self.u_lo,
                &self.u_hi,
                u_des,
                &self.u_hover,
                req.reference,
            );
            // The dual active-set method first (exact when it returns), Clarabel otherwise.
            let guess: Vec<usize> = if solve == 1 { self.shifted_active_rows() } else { active_now.clone() };
            let shortcut = if self.settings.active_set_shortcut {
                // On `GiveUp` (step limit, infeasible, multi-step cost) Clarabel decides.
                let budget = self.settings.active_set_max_iter * t.div_ceil(20);
                let sol = self.active_set.solve(&self.layout, &self.jac, &guess, budget, 1e-10);
                self.active_set_steps += self.active_set.steps_taken();
                sol.ok()
            } else {
                None
            };
            let (z, status) = match shortcut {
                Some(sol) => {
                    active_now = sol.active.iter().map(|(k, _)| *k).collect();
                    (sol.z, FilterStatus::SolvedByActiveSet)
                }
                None => {
                    self.sync_qp_dynamics();
                    let updated = self.solver.update_A(&self.layout.A.nzval).is_ok()
                        && self.solver.update_q(&self.layout.q).is_ok()
                        && self.solver.update_b(&self.layout.b).is_ok();
                    if !updated {
                        return self.fallback(
                            x,
                            u_des,
                            FilterStatus::SolverFailure,
                            iterations,
                            solve,
                            started,
                        );
                    }
                    self.solver.solve();
                    clarabel_used = true;
                    let sol = &self.solver.solution;
                    iterations += sol.iterations;
                    let status = match sol.status {
                        SolverStatus::Solved => FilterStatus::Solved,
                        SolverStatus::AlmostSolved => FilterStatus::AlmostSolved,
                        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                            FilterStatus::Infeasible
                        }
                        SolverStatus::MaxIterations | SolverStatus::MaxTime => FilterStatus::MaxIterations,
                        _ => FilterStatus::SolverFailure,
                    };
                    if !status.is_certified() {
                        return self.fallback(x, u_des, status, iterations, solve, started);
                    }
                    let n_eq = self.layout.n_eq;
                    let zmax = sol.z[n_eq..].iter().fold(1.0f64, |m, v| m.max(*v));
                    active_now =
                        (0..self.layout.n_ineq()).filter(|&k| sol.z[n_eq + k] > 1e-6 * zmax).collect();
                    (sol.x.clone(), status)
                }
            };
            let z = &z;
            let (eq, ineq) = if dropped == 0.0 {
                self.layout.violation_by_steps(z, &self.jac)
            } else {
                self.sync_qp_dynamics();
                self.layout.violation(z)
            };
            let ok = z.iter().all(|v| v.is_finite())
                && eq <= self.settings.accept_tol
                && ineq <= self.settings.accept_tol
                && dropped <= 1e-9;
            if !ok {
                return self.fallback(x, u_des, FilterStatus::SolutionRejected, iterations, solve, started);
            }
            let inputs: Vec<Input> = (0..t).map(|i| self.layout.input(z, &self.nom_u[i], i)).collect();
            let mut states = Vec::with_capacity(t + 1);
            states.push(*x);
            states.extend((1..=t).map(|i| self.layout.state(z, &self.nom_x[i], i)));
            let qp_plan = Plan { inputs, states, cursor: 0 };
            // Verify on the prediction model itself (a plain rollout); if that fails, the same
            // rollout with Jacobians is the next nominal (sequential QP).
            self.rollout(Some(&qp_plan), x, None, false);
            let verified = self.rollout_is_certified(space);
            if !verified && solve < self.settings.max_qp_solves {
                self.back_off(&qp_plan);
                dropped = self.rollout(Some(&qp_plan), x, None, true);
                self.set_corridors(space);
            }
            if verified {
                let u_safe = self.nom_u[0];
                self.accept_nominal_as_plan();
                self.active_rows = active_now
                    .iter()
                    .map(|&k| (self.layout.rows[k], self.position.row_obstacle(&self.layout, k)))
                    .collect();
                let mut out = self.outcome(u_safe, u_des, status, iterations, solve, None, started);
                if !clarabel_used {
                    out.qp_time_us = 0.0;
                }
                return out;
            }
        }
        self.fallback(x, u_des, FilterStatus::NotVerified, iterations, self.settings.max_qp_solves, started)
    }

    fn fallback(
        &mut self,
        x: &State,
        u_des: &Input,
        status: FilterStatus,
        iterations: u32,
        qp_solves: usize,
        started: Instant,
    ) -> FilterOutcome {
        let plan = self.plan.as_ref().expect("plan exists during a step");
        let kind = if !self.certified_once {
            FallbackKind::NoCertifiedPlan
        } else if plan.cursor < plan.len() {
            FallbackKind::BackupPlan { index: plan.cursor }
        } else {
            FallbackKind::HoverHold
        };
        let finite = x.iter().all(|v| v.is_finite());
        let u = if finite {
            self.model.clamp_input(&plan.input(0, x, &self.k, &self.u_hover))
        } else {
            // Nothing is known about the state: the plan's open-loop input, or hover.
            plan.inputs.get(plan.cursor).copied().unwrap_or(self.u_hover)
        };
        let predicted_ok = finite;
        if predicted_ok {
            self.rollout(None, x, Some(&u), false);
        }
        let mut out = self.outcome(u, u_des, status, iterations, qp_solves, Some(kind), started);
        if !predicted_ok {
            out.predicted.clear();
        }
        out
    }

    #[allow(clippy::too_many_arguments)]
    fn outcome(
        &self,
        u_safe: Input,
        u_des: &Input,
        status: FilterStatus,
        iterations: u32,
        qp_solves: usize,
        fallback: Option<FallbackKind>,
        started: Instant,
    ) -> FilterOutcome {
        let qp_solved = qp_solves > 0;
        let diff = u_safe - u_des;
        let intervention_n = if diff.iter().all(|v| v.is_finite()) { diff.norm() } else { f64::INFINITY };
        let predicted = match (&self.plan, fallback) {
            (Some(p), None) => p.states.clone(),
            _ => self.nom_x.clone(),
        };
        FilterOutcome {
            u_safe,
            intervention_n,
            intervened: intervention_n > self.settings.intervention_tol_n,
            status,
            qp_solved,
            qp_solves,
            iterations,
            active_set_steps: self.active_set_steps,
            solve_time_us: started.elapsed().as_secs_f64() * 1e6,
            qp_time_us: if qp_solved { self.solver.solution.solve_time * 1e6 } else { 0.0 },
            fallback,
            predicted,
        }
    }
}

#[cfg(test)]
mod test;
