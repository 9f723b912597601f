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
//!      x(T|k) in C ⊖ s(T),  and from x(T|k) the braking law's tail
//!      x(T+j|k) in C ⊖ s(T+j), u(T+j|k) in U ⊖ |K| s(T+j), j = 1..M-1,  x(T+M|k) in S_T ⊖ s(T+M)
//! ```
//! (with `braking_steps = 0`, or an uncertified S_T: `x(T|k) in S_T ⊖ s(T)`, the paper's form).
//! The tail (see `tail`) lets a plan end in motion: the state at `T` need only be one from
//! which the braking law stops within the bounds, not a near-hover state, so a plan of 0.4 s
//! may cruise at what the vehicle can brake from, not at what it can brake from within 0.4 s.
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
//!    check C, U and S_T with the linearisation margins as the only slack. With
//!    `plant_integration_step_s`, every check (and the feedback, and the plan's states) takes
//!    the angles as the plant will report them, the model's plus the plant's integration lead
//!    (see [`crate::IntegratorLead`]); the QP's angle bounds are moved by the nominal's lead.
//!    If that fails, re-linearise around that rollout and solve again (sequential QP,
//!    `max_qp_solves`; once the rollouts stop converging, around the QP's own plan instead,
//!    multiple-shooting style with a damped step, see `shooting`; with `sqp_back_off`, every
//!    violated state bound of the next QP is first moved inwards by the linearisation error
//!    seen there, see `back_off`; the check keeps the true bounds). Then the next nominal: a
//!    hover hold, then a homotopy of wider terminal sets.
//! 4. Otherwise the tightened retry (`tightened_retry`): the sequential QP from the shifted plan
//!    once more with the bounds on the angles, rates and velocities tightened by a fraction of
//!    their half widths (1 % by default), so that a plan's linearisation error up to that much
//!    still keeps the true bounds on the rollout, then from its plan towards the exact bounds
//!    (a tenth, a hundredth, none) while the QPs converge, each failed QP plan approached from
//!    the certified one by the longest step that stays certified (so the cost only goes down).
//!    The last certified plan is applied, `SolvedTightened` unless the exact bounds were
//!    reached: a certified plan, but not the exact minimiser of eq. 7.
//! 5. Otherwise fall back: the last certified plan's next input with feedback, then the hover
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
use crate::integrator_lead::IntegratorLead;
use crate::lqr::{Gain, discrete_lqr_gain};
use crate::outcome::{FallbackKind, FilterOutcome, FilterStatus};
use crate::position::{MovingObstacles, PositionConstraints};
use crate::predictor::{InputMatrix, Predictor, StateMatrix};
use crate::qp_layout::{CostData, QpLayout, Row, StepPattern};
use crate::settings::{CostKind, FilterSettings, SettingsError};
use crate::tube::{Tube, discrete_disturbance};
use bounds::{HorizonBounds, horizon_bounds};
use clarabel::solver::DefaultSolver;
use clarabel_backend::build_solver;
use nalgebra::SVector;
use safeflight_free_space::{Aabb, BoxObstacle, FreeSpace, Room, StepCorridor};
use safeflight_vehicle::{Input, ParamError, QuadrotorModel, State, StateExt, StateIndex};
use std::sync::Arc;
use std::time::Instant;
use tail::BrakingTail;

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
    /// Obstacles that move (scripted boxes, other drones), with their predictions over the
    /// plan: the sphere keeps off them too (see `position`). `None`: only `free_space`.
    pub moving: Option<&'a dyn MovingObstacles>,
}

impl<'a> FilterRequest<'a> {
    /// A request in the free space alone (no moving obstacles).
    pub fn new(state: &'a State, u_des: &'a Input, reference: &'a State, free_space: &'a FreeSpace) -> Self {
        Self { state, u_des, reference, free_space, moving: None }
    }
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
    /// The plant's attitude lead over the model from this step's measured state (`None`: the
    /// plant reports the model's angles; see [`IntegratorLead`]).
    lead: Option<IntegratorLead>,
    /// The QP's bounds on the model's state as written: `qp_lo`/`qp_hi` with the angles moved
    /// by the nominal's lead (used only with a lead).
    model_lo: Vec<State>,
    model_hi: Vec<State>,
    layout: QpLayout,
    /// The room and the corridors along the horizon.
    position: PositionConstraints,
    solver: DefaultSolver<f64>,
    plan: Option<Plan>,
    certified_once: bool,
    nom_x: Vec<State>,
    nom_u: Vec<Input>,
    /// Where the horizon was last linearised, `(x(i), u(i))` for `i = 0..T` (see `shooting`).
    lin_x: Vec<State>,
    lin_u: Vec<Input>,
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
    /// The braking tail after the horizon (`None`: S_T at `T`).
    tail: Option<BrakingTail>,
}

/// A QP's solution from either solver.
pub(super) struct QpAnswer {
    /// The QP variable `[ũ, δx]`.
    pub z: Vec<f64>,
    /// Which solver, and how sure.
    pub status: FilterStatus,
    /// The active inequality rows.
    pub active: Vec<usize>,
    /// Clarabel's iterations (0 for the active-set method).
    pub iterations: u32,
    /// Whether Clarabel ran.
    pub clarabel: bool,
    /// Whether `z` is the QP's minimiser (not an iterate of the proximal iterations).
    pub exact: bool,
}

/// Bisection between `lo`, which passes `test`, and `hi`, which fails it, down to `tol`: the
/// largest value found to pass.
fn largest_passing(mut lo: f64, mut hi: f64, tol: f64, test: impl Fn(f64) -> bool) -> f64 {
    while hi - lo > tol {
        let mid = 0.5 * (lo + hi);
        if test(mid) { lo = mid } else { hi = mid }
    }
    lo
}

/// The tube of `settings`' disturbance box under the ancillary feedback `k` (`phi = A - B K`),
/// over the horizon and the braking tail.
fn disturbance_tube(model: &QuadrotorModel, settings: &FilterSettings, phi: &StateMatrix, k: &Gain) -> Tube {
    let e = discrete_disturbance(model, settings.dt_s);
    let d = &settings.disturbance;
    let w = SVector::<f64, 6>::from_column_slice(&[
        d.force_n[0],
        d.force_n[1],
        d.force_n[2],
        d.torque_nm[0],
        d.torque_nm[1],
        d.torque_nm[2],
    ]);
    Tube::new(phi, k, &e, &w, settings.horizon + settings.tail_steps())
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
        let tube = disturbance_tube(&model, &settings, &phi, &k);
        let HorizonBounds { base_lo, base_hi, u_lo, u_hi, terminal_excursion: dx } =
            horizon_bounds(&model, &settings, &tube, &phi, &k)?;
        let margins = settings.linearisation_margins();
        let n = t + settings.tail_steps();
        let b = &settings.bounds;
        let u_hover = model.hover_input();
        let (pmin, pmax) = (model.params.motor_thrust_min_n, model.params.motor_thrust_max_n);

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
        let planes = settings.corridor.max_planes;
        let mut tail = if n > t {
            let ts = &settings.terminal;
            let gain =
                discrete_lqr_gain(&a_h, &b_h, &ts.braking_q, ts.braking_r).map_err(SettingsError::from)?;
            Some(BrakingTail::new(gain, n - t, (&a_h, &b_h), &inter, planes))
        } else {
            None
        };
        let n_tail = tail.as_ref().map_or(0, BrakingTail::n_rows);
        let mut layout = QpLayout::new(t, inter, planes, n_tail, sigma, pattern, cost);
        let radius = model.params.collision_radius_m + settings.clearance_m;
        let mut position = PositionConstraints::new(
            radius,
            settings.corridor,
            (t, dt),
            &tube.state,
            &dx,
            settings.position_margin_m,
            settings.moving_lookahead_s,
        );

        // Representative numbers for Clarabel's equilibration: hover at the origin of an empty
        // 2 m room.
        for i in 0..t {
            layout.set_dynamics(i, &a_h, &b_h);
        }
        let nom_x = vec![State::zeros(); n + 1];
        let nom_u = vec![u_hover; n];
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
        if let Some(tail) = &mut tail {
            tail.write_rows(
                &predictor,
                &mut layout,
                &position,
                (&qp_lo, &qp_hi),
                (&u_lo, &u_hi),
                (&nom_x, &nom_u),
            );
        }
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

        let solver = build_solver(&layout, &settings)?;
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
            lead: None,
            model_lo: qp_lo.clone(),
            model_hi: qp_hi.clone(),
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
            lin_x: vec![State::zeros(); t],
            lin_u: vec![u_hover; t],
            nom_u,
            jac: vec![(a_h, b_h); t],
            qp_dynamics_stale: false,
            active_rows: Vec::new(),
            tail,
        })
    }

    /// The largest force box \[N\], the same on every axis, under which a filter of `settings`
    /// (with their torque box) can be built: the tube it implies leaves every tightened bound
    /// non-empty and the terminal set admissible. `None` when even no force fails (the
    /// settings are wrong whatever the disturbance). Bisection to 1 uN, without setting up a
    /// solver (a few milliseconds).
    pub fn largest_force_box_n(model: &QuadrotorModel, settings: &FilterSettings) -> Option<f64> {
        let with_force = |f: f64| {
            let mut s = settings.clone();
            s.disturbance.force_n = [f; 3];
            s.validate().is_ok() && Self::bounds_exist(model, &s)
        };
        if !with_force(0.0) {
            return None;
        }
        if with_force(1.0) {
            return Some(1.0);
        }
        Some(largest_passing(0.0, 1.0, 1e-6, with_force))
    }

    /// The largest terminal speed box \[m/s\] of the shape of `settings`' (its speeds scaled by
    /// one factor, everything else kept) with which a filter can be built: its terminal law
    /// stays admissible and the tube leaves the bounds non-empty. `None` when `settings`' own
    /// box cannot. Bisection on the factor, to 1e-4 of its lower bracket.
    pub fn largest_terminal_speed_mps(model: &QuadrotorModel, settings: &FilterSettings) -> Option<[f64; 3]> {
        let speeds = settings.terminal.speed_mps;
        let scaled = |f: f64| speeds.map(|v| v * f);
        let builds = |f: f64| {
            let mut s = settings.clone();
            s.terminal.speed_mps = scaled(f);
            s.validate().is_ok() && Self::bounds_exist(model, &s)
        };
        if !builds(1.0) {
            return None;
        }
        let (mut lo, mut hi) = (1.0, 2.0);
        while builds(hi) {
            (lo, hi) = (hi, 2.0 * hi);
            if hi > 1e6 {
                return Some(scaled(lo));
            }
        }
        Some(scaled(largest_passing(lo, hi, 1e-4 * lo, builds)))
    }

    /// The terminal set's speed bound on each axis \[m/s\] and what the disturbance tube, grown
    /// over the horizon and the braking tail, leaves of it for the plan's nominal: `(bound,
    /// left)`.
    pub fn terminal_speed_room(&self) -> [(f64, f64); 3] {
        let n = self.settings.horizon + self.settings.tail_steps();
        std::array::from_fn(|i| {
            let c = StateIndex::VEL + i;
            let left = self.base_hi[n][c] + self.margins[c];
            (left + self.tube.state[n][c], left)
        })
    }

    /// Whether the tube and the terminal set of `settings` leave every bound of the QP non-empty.
    fn bounds_exist(model: &QuadrotorModel, settings: &FilterSettings) -> bool {
        let (a_h, b_h) = model.hover_discrete_jacobians(settings.dt_s);
        let Ok(k) = discrete_lqr_gain(&a_h, &b_h, &settings.ancillary_q, settings.ancillary_r) else {
            return false;
        };
        let phi = a_h - b_h * k;
        let tube = disturbance_tube(model, settings, &phi, &k);
        horizon_bounds(model, settings, &tube, &phi, &k).is_ok()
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

    /// How far (per axis) a drone following a plan of this filter may be from the plan's
    /// position at each plan step `0..=N` \[m\]: the disturbance tube, and at `N` also the
    /// terminal law's excursion (where the plan's hover hold keeps it). Other drones keep off
    /// this plus the collision radius.
    pub fn position_tube(&self) -> &[nalgebra::Vector3<f64>] {
        self.position.check_tube()
    }

    /// The widest entry of [`Self::position_tube`] \[m\]: other drones keep off a drone of this
    /// filter that holds where it is by this plus its collision radius, per axis.
    pub fn widest_position_tube_m(&self) -> f64 {
        self.position_tube().iter().fold(0.0, |m, t| m.max(t.max()))
    }

    /// How far the plan's first step keeps the sphere's centre from any obstacle \[m\]: the
    /// [`Self::clearance_radius`], the position margin and the tube there. A start closer to
    /// an obstacle than this cannot be certified.
    pub fn first_step_clearance_m(&self) -> f64 {
        self.position.qp_clearance_at(1)
    }

    /// Where the next step's plans must stay when the request holds moving obstacles, for the
    /// measured state `x`: the box around `x`'s position and the rest of the last plan, grown by
    /// [`crate::REGION_MARGIN_M`]; obstacles whose reach stays
    /// [`Self::moving_reach_m`] away from it are not asked about (see `position`).
    pub fn moving_region(&self, x: &State) -> Aabb {
        let here = if x.iter().all(|v| v.is_finite()) { x.position() } else { nalgebra::Vector3::zeros() };
        let around = match &self.plan {
            Some(plan) => {
                let from = plan.cursor.min(plan.states.len() - 1);
                plan.states[from..].iter().fold(Aabb::point(&here), |b, s| b.including(&s.position()))
            }
            None => Aabb::point(&here),
        };
        around.inflated(crate::REGION_MARGIN_M)
    }

    /// How near [`Self::moving_region`] a moving obstacle's reach must come to matter \[m\]:
    /// the clearance radius plus the widest tightening of the plan's positions.
    pub fn moving_reach_m(&self) -> f64 {
        self.position.reach()
    }

    /// How many of the request's moving obstacles the last step kept its plans off: those whose
    /// reach came near [`Self::moving_region`] (with many drones, the neighbours).
    pub fn moving_near(&self) -> usize {
        self.position.moving_near()
    }

    /// The safe corridors of the last QP, one per step `1..=T` of the horizon, built around that
    /// QP's nominal (empty planes and a zero box before the first QP).
    pub fn corridors(&self) -> &[StepCorridor] {
        self.position.corridors()
    }

    /// How far, in the worst direction, the filter keeps the end of a certified plan from the
    /// corridor's walls beyond its clearance radius \[m\]: the Euclidean norm of the per-axis
    /// tightening at the plan's end (the disturbance tube, the terminal law's position excursion and the
    /// margin), which is what a plane with normal `n` is tightened by at most
    /// (`sum_c |n_c| t_c <= |t|`). A drone can hover at any reference the planner plans when
    /// `planner_margin >= clearance_m + tracking_tube_m` (see
    /// `safeflight_free_space::Clearances::check_tracking`).
    pub fn tracking_tube_m(&self) -> f64 {
        let t = self.settings.horizon + self.settings.tail_steps();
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
        let region = self.moving_region(x);
        self.position.set_moving(req.moving, &region);
        let finite = finite && self.position.moving_finite();
        let h = self.settings.plant_integration_step_s;
        self.lead = (finite && h > 0.0).then(|| IntegratorLead::new(h, x));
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
            out.planned_inputs.clear();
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
        let (predicted, planned_inputs) = match (&self.plan, fallback) {
            (Some(p), None) => (p.states.clone(), p.inputs.clone()),
            _ => (self.nom_x.clone(), self.nom_u.clone()),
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
            planned_inputs,
        }
    }
}

mod bounds;
mod clarabel_backend;
mod rollout;
mod shooting;
mod solve;
mod tail;
#[cfg(test)]
mod test;
