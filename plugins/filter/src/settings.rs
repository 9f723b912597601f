//! Settings of the predictive safety filter, with validation.
//!
//! Every field carries its unit in its name. [`FilterSettings::validate`] checks the numbers;
//! [`crate::PredictiveFilter::new`] also checks the consequences (the tube must not eat a
//! constraint, the terminal set must be admissible under the ancillary LQR).

use serde::{Deserialize, Serialize};

/// How the prediction model of the QP is linearised.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Linearisation {
    /// One discrete model for the whole horizon: the RK4 Jacobians at hover (zero yaw). Cheap, but
    /// blind to the roll/yaw-rate couplings away from hover (e.g. pitch during a yaw manoeuvre).
    Hover,
    /// Linear time-varying: re-linearised every step along a nominal trajectory (the previous
    /// certified plan shifted by one step, tracked with the ancillary LQR), with the exact RK4
    /// Jacobians of the nonlinear model. The default.
    #[default]
    Trajectory,
}

/// What the QP minimises.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
pub enum CostKind {
    /// The paper's eq. 7: `||u_des - u(0)||^2` only.
    #[default]
    FirstInput,
    /// Pizarro Bejarano et al. 2023: `sum_{j<steps} decay^j ||u_pred(j) - u(j)||^2` with
    /// `u_pred(0) = u_des` and `u_pred(j) = u_hover - K_c (x(j) - x_ref)` the controller's input
    /// along the predicted trajectory (`x(j)` is a decision variable, so the cost stays convex).
    MultiStep {
        /// Number of penalised inputs M (1..=horizon).
        steps: usize,
        /// Weight ratio between consecutive inputs (0.85 in the reference).
        decay: f64,
    },
}

/// The constraint set C on the state (world-frame velocity, ZYX Euler angles, body rates).
/// Position constraints come from the free-space box given at each step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StateBounds {
    /// |roll| bound \[rad\] (paper: 0.2).
    pub roll_rad: f64,
    /// |pitch| bound \[rad\] (paper: 0.05).
    pub pitch_rad: f64,
    /// |yaw| bound \[rad\] (paper: 0.2).
    pub yaw_rad: f64,
    /// Optional |p|, |q|, |r| bounds [rad/s].
    pub body_rate_radps: Option<[f64; 3]>,
    /// Optional |vx|, |vy|, |vz| bounds [m/s], world frame.
    pub velocity_mps: Option<[f64; 3]>,
}

impl Default for StateBounds {
    fn default() -> Self {
        Self { roll_rad: 0.2, pitch_rad: 0.05, yaw_rad: 0.2, body_rate_radps: None, velocity_mps: None }
    }
}

/// The terminal constraint: the braking tail after the horizon (see `braking_steps`), then the
/// terminal set S_T, a box around the hover manifold (any position inside the free space, any
/// admissible yaw), given per axis by its half widths.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TerminalSetSettings {
    /// |vx|, |vy|, |vz| bounds of S_T (at the end of the braking tail, or of the horizon without
    /// one) [m/s].
    pub speed_mps: [f64; 3],
    /// |roll|, |pitch| bounds of S_T \[rad\].
    pub tilt_rad: [f64; 2],
    /// |yaw| bound of S_T \[rad\]; `None`: the constraint set's.
    pub yaw_rad: Option<f64>,
    /// |p|, |q|, |r| bounds of S_T [rad/s].
    pub body_rate_radps: [f64; 3],
    /// Certify the terminal set (the default): check that the terminal law, started anywhere in
    /// it, keeps C and U, and tighten the terminal position and yaw by its excursion, so that
    /// the backup after the horizon is safe too. Off: S_T exactly as given, as the paper's
    /// eq. 7 states it, at the end of the horizon and with no braking tail (for comparisons
    /// with other solvers; nothing then certifies the time after the horizon).
    pub certify: bool,
    /// Steps of the braking tail (certified sets only; 0: S_T at the end of the horizon). The
    /// plan's state at `T` need not be near hover: from it the braking law (an LQR of the
    /// weights below, holding that state's position and yaw) must keep C and U for this many
    /// steps, within the corridor of step `T`, and end in S_T. Linear rows on `x(T)` in the QP
    /// (hover linearisation), the nonlinear rollout in the certificate; the tail is part of
    /// the plan (the backup follows it). It lets a plan end in motion: with the defaults the
    /// law brakes from about 0.3 m/s within the pitch bound and into S_T. The disturbance tube
    /// grows over the tail too: a long tail narrows the force box the filter can certify
    /// (2.49 mN per axis at the defaults, 2.81 mN without a tail).
    pub braking_steps: usize,
    /// Diagonal state weight of the braking law (position, velocity, angles, rates).
    pub braking_q: [f64; 12],
    /// Input weight of the braking law [1/N^2].
    pub braking_r: f64,
}

impl Default for TerminalSetSettings {
    fn default() -> Self {
        Self {
            speed_mps: [0.05, 0.05, 0.03],
            tilt_rad: [0.02; 2],
            yaw_rad: None,
            body_rate_radps: [0.1; 3],
            certify: true,
            braking_steps: 50,
            braking_q: [0.01, 0.01, 0.01, 3.0, 3.0, 1.0, 30.0, 30.0, 1.0, 1.0, 1.0, 0.01],
            braking_r: 100.0,
        }
    }
}

/// A bounded additive disturbance, known at start-up: per control step, any force and torque with
/// `|F_i| <= force_n[i]` (world frame) and `|tau_i| <= torque_nm[i]` (body frame), held over the
/// step. Zero means the nominal model is trusted.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct DisturbanceBounds {
    /// Force bound per world axis \[N\].
    pub force_n: [f64; 3],
    /// Torque bound per body axis [N m].
    pub torque_nm: [f64; 3],
}

/// Everything the filter needs to know before the first step. As a RON file (`replay-filter
/// --settings`), every field may be left out and takes its default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FilterSettings {
    /// Prediction horizon T \[steps\] (paper: 20).
    pub horizon: usize,
    /// Control period \[s\] (paper: 0.02).
    pub dt_s: f64,
    /// The state constraint set C.
    pub bounds: StateBounds,
    /// The terminal set S_T.
    pub terminal: TerminalSetSettings,
    /// Disturbance bounds for the constraint tightening (tube).
    pub disturbance: DisturbanceBounds,
    /// The cost.
    pub cost: CostKind,
    /// The prediction model.
    pub linearisation: Linearisation,
    /// Try `u_des` first: if `u_des` followed by the shifted backup plan (with LQR feedback), rolled
    /// out on the prediction model, satisfies every constraint, apply it without a QP.
    pub certify_desired_first: bool,
    /// `u_safe` counts as an intervention when `||u_safe - u_des||_2` exceeds this \[N\].
    pub intervention_tol_n: f64,
    /// Extra tightening of the angle bounds \[rad\], absorbing the linearisation error of the LTV
    /// prediction and the solver tolerance so that the nonlinear trajectory stays inside C.
    pub angle_margin_rad: f64,
    /// The integration step \[s\] of a plant that moves the attitude with each of its steps'
    /// final body rates (semi-implicit Euler; rapier: control period / substeps / solver
    /// iterations, 0.5 ms in the scenarios). The filter then bounds the angles that plant will
    /// report, which lead its exact model's by `h/2` times the change of rate since the
    /// measured state (see [`crate::IntegratorLead`]; up to 2.4e-3 rad in a step at full
    /// differential thrust). 0 (default): the model's own angles, for a vehicle the model
    /// describes exactly (the replay of the paper's problems). At most `dt_s`.
    pub plant_integration_step_s: f64,
    /// Extra tightening of the position bounds \[m\] (same purpose as `angle_margin_rad`).
    pub position_margin_m: f64,
    /// Extra tightening of the velocity bounds (terminal set, optional bounds) [m/s].
    pub velocity_margin_mps: f64,
    /// Extra tightening of the body-rate bounds (terminal set, optional bounds) [rad/s].
    pub rate_margin_radps: f64,
    /// Extra clearance kept between the robot sphere and obstacles \[m\] (on top of the radius).
    pub clearance_m: f64,
    /// How the per-step safe corridors of the position constraint are built (separating planes
    /// per step, trust cube).
    pub corridor: safeflight_free_space::CorridorSettings,
    /// How long after a plan's end its hover point must stay off every moving obstacle \[s\]
    /// (`inf`: off its whole path, which makes the terminal set invariant; see `position`).
    /// A finite look-ahead lets a drone stop in a doorway that a door will sweep later, and
    /// guarantees its backup that long. Default 1 s.
    pub moving_lookahead_s: f64,
    /// QPs per step at most: after a QP, its plan is rolled out on the prediction model (the
    /// nonlinear model for the LTV kind) and must satisfy C with at most `angle_margin_rad` of
    /// angle error; if not, the dynamics are re-linearised around that rollout and the QP is
    /// solved again (sequential QP), up to this many times per nominal, then the next nominal,
    /// then the backup. Default 6: measured on `bench --worlds 20` (100 generated worlds and
    /// paper_maze seeds 1-60), 3 QPs with the back-off fell back 37 + 230 times, 6 QPs
    /// without it 8 + 53 (the median step barely changes: most steps need one or two).
    pub max_qp_solves: usize,
    /// After a QP's plan failed its check on the rollout, move each violated bound of the next
    /// QP inwards by the linearisation error seen there (fewer QPs per step when the error is
    /// systematic, slightly conservative). Off (default): plain sequential QP, which converges
    /// to the exact optimum of the nonlinear problem. Measured with 6 QPs: on, the recorded
    /// IPOPT problems certify 483 of 500 (off: 491), `paper_maze_wind` (with the braking
    /// tail's hover-linear rows then) seeds 1-12 fall back on 665 steps (off: 553), the
    /// step-tracking benchmark needs 1.36 QPs per QP step at T = 20 (off: 1.48); a backed-off
    /// QP near the edge of the feasible set turns infeasible.
    pub sqp_back_off: bool,
    /// Once the sequential QP's re-linearisations about each failed plan's closed-loop rollout
    /// stop converging, re-linearise about the QP's own plan instead (the multiple-shooting
    /// Gauss-Newton step, damped; see the filter's `shooting` module). On in the replay
    /// settings of the paper's nominal problem (`assets/filter/psf_replay.ron`), where plans
    /// brake with every angle on its bound: with 30 QPs the fixture certifies 498 of 500
    /// (off: 494), eight recorded problem sets of other manoeuvres 3968 of 4000 (off: 3967).
    /// Off by default: in the closed-loop scenarios (tube, braking tail, corridors, 6 QPs) it
    /// made the flights worse where it matters (`bench --worlds 20`: the paper maze's 60 seeds
    /// fell back 22 times against 6, the 100 generated worlds 17 against 21, and three times
    /// as many replans failed in the forest, 241 against 77).
    pub sqp_shooting: bool,
    /// When the sequential QP around the last plan finds nothing, try again from a hover hold,
    /// then from the plan of a QP with a wider terminal set (a homotopy towards the true one)
    /// before falling back. Off: one sequential QP a step.
    pub retry_nominals: bool,
    /// When no nominal finds a certified plan of the exact problem, one more sequential QP from
    /// the shifted plan with every bound on the angles, rates and velocities tightened by this
    /// fraction of its half width (positions and inputs as they are; if it finds nothing, 0.3
    /// and 3 times this), then from its plan with a tenth and a hundredth of that tightening,
    /// and the exact bounds (see the filter's `solve`), each QP
    /// plan that fails its check approached from the certified plan by the longest step that
    /// stays certified. Each plan is checked on the rollout against the true bounds, so a
    /// tightened QP's plan is certified; where the QPs to the exact bounds do not converge,
    /// the step applies the last certified plan (status
    /// [`crate::FilterStatus::SolvedTightened`]: not the exact minimiser of eq. 7) instead of
    /// falling back. Such plans exist well inside the bounds: IPOPT solves the problems the
    /// exact sequential QP misses with every bound tightened by 1e-3. 0: off, the step falls
    /// back. Default 0.01: on the fixture and on problems recorded from the braking manoeuvres
    /// (`record-problems`, diagonal-climb and zig-zag, seed 1, recorded without the retry) it
    /// certified 500, 500 and 500 of 500 where the exact QPs alone certify 498, 492 and 489
    /// (0.01 alone, without the 0.3 and 3 times: 500, 500, 497; 0.003 alone: 499, 496, 496;
    /// 0.03 alone: 498, 495, 495).
    pub tightened_retry: f64,
    /// Before Clarabel, solve the first-input QP by the dual active-set method, warm-started
    /// from the previous step's active set (shifted); exact when it returns (see `active_set`).
    pub active_set_shortcut: bool,
    /// Steps the dual active-set method may take before handing over to Clarabel, per 20 steps
    /// of horizon (the limit is `active_set_max_iter * ceil(T / 20)`: the number of constraints
    /// that become active grows with T; at T = 80 the method needs up to ~100 steps). With the
    /// braking tail's rows a hard step can take more than 100: measured on `paper_maze_wind`
    /// seed 1 (with the braking tail's hover-linear rows then), a limit of 100 handed 24 QPs to
    /// Clarabel (24 ms each on a slow host, none of them a plan that certified), a limit of 300
    /// none, with the same decisions in 48 runs of four scenarios and the step p99 halved (41
    /// to 19 ms).
    pub active_set_max_iter: usize,
    /// Clarabel's gap and feasibility tolerances (absolute and relative).
    pub solver_tol: f64,
    /// Clarabel's iterative refinement of each KKT solve. It costs about half of Clarabel's time
    /// on this problem; the filter checks every solution itself (`accept_tol`, then the
    /// rollout on the prediction model), so it is off by default.
    pub solver_refinement: bool,
    /// Clarabel's iteration limit (no time limit: decisions must not depend on the wall clock).
    pub solver_max_iter: u32,
    /// A QP solution is accepted only if it satisfies the constraints of the QP to this tolerance
    /// (checked by the filter itself, in the QP's units: scaled inputs, state units).
    pub accept_tol: f64,
    /// Weight of `||ũ(j)||^2 = ||u(j) - ū(j)||^2 / σ^2`, `j >= 1`: a proximal term pulling the plan's
    /// tail towards the nominal (the previous plan, shifted). The paper's cost leaves `u(1..T-1)`
    /// free, so some weight is needed for uniqueness; a weight of order one (the weight of `u(0)`)
    /// is needed for the LTV linearisation to stay valid: measured on the 10 s step-tracking run,
    /// weight 1e-3: 746 QPs, 25 fallbacks (plans failing verification on the nonlinear model),
    /// chattering 63.5 N/s; weight 0.1: 680 QPs, 3 fallbacks, 39.2 N/s; weight 1: 585 QPs,
    /// 0 fallbacks, 16.7 N/s. It does not enter `u(0)`'s own term.
    pub tail_proximal_weight: f64,
    /// Diagonal state weight of the ancillary LQR (tube, terminal law, backup, nominal tracking).
    pub ancillary_q: [f64; 12],
    /// Input weight of the ancillary LQR [1/N^2].
    pub ancillary_r: f64,
}

impl Default for FilterSettings {
    fn default() -> Self {
        Self {
            horizon: 20,
            dt_s: 0.02,
            bounds: StateBounds::default(),
            terminal: TerminalSetSettings::default(),
            disturbance: DisturbanceBounds::default(),
            cost: CostKind::FirstInput,
            linearisation: Linearisation::Trajectory,
            certify_desired_first: true,
            intervention_tol_n: 1e-6,
            angle_margin_rad: 1e-4,
            plant_integration_step_s: 0.0,
            position_margin_m: 5e-4,
            velocity_margin_mps: 2e-3,
            rate_margin_radps: 1e-2,
            clearance_m: 0.005,
            corridor: safeflight_free_space::CorridorSettings { max_planes: 6, trust_radius_m: 0.3 },
            moving_lookahead_s: 1.0,
            max_qp_solves: 6,
            sqp_back_off: false,
            sqp_shooting: false,
            retry_nominals: true,
            tightened_retry: 0.01,
            active_set_shortcut: true,
            active_set_max_iter: 300,
            solver_tol: 1e-7,
            solver_refinement: false,
            solver_max_iter: 60,
            accept_tol: 1e-6,
            tail_proximal_weight: 1.0,
            ancillary_q: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.01, 0.01, 0.01],
            ancillary_r: 100.0,
        }
    }
}

/// A setting, or a consequence of the settings, that cannot work.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SettingsError {
    /// A number outside its range.
    #[error("filter setting `{field}` = {value}: {allowed}")]
    OutOfRange {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },
    /// The disturbance tube consumes a whole constraint within the horizon.
    #[error(
        "the disturbance tube tightens `{component}` by {tightening:.4} at step {step}, more than its half width {half_width:.4}"
    )]
    TubeTooWide {
        /// Constrained quantity.
        component: &'static str,
        /// Horizon step.
        step: usize,
        /// Tightening at that step.
        tightening: f64,
        /// Half width of the constraint.
        half_width: f64,
    },
    /// The terminal set is not admissible: the ancillary LQR started in it leaves C.
    #[error(
        "terminal set not admissible: `{component}` reaches {excursion:.4} under the terminal law, limit {limit:.4}"
    )]
    TerminalSetNotAdmissible {
        /// Quantity that leaves its bound.
        component: &'static str,
        /// Largest excursion from S_T under the terminal law.
        excursion: f64,
        /// Its bound.
        limit: f64,
    },
    /// The ancillary LQR did not converge.
    #[error("ancillary LQR: {0}")]
    Lqr(#[from] crate::lqr::LqrError),
}

fn check(field: &'static str, value: f64, ok: bool, allowed: &'static str) -> Result<(), SettingsError> {
    if ok && value.is_finite() { Ok(()) } else { Err(SettingsError::OutOfRange { field, value, allowed }) }
}

impl FilterSettings {
    /// Steps of the braking tail that the filter certifies (see
    /// [`TerminalSetSettings::braking_steps`]; none when S_T is not certified).
    pub fn tail_steps(&self) -> usize {
        if self.terminal.certify { self.terminal.braking_steps } else { 0 }
    }

    /// The linearisation margins per state component (position, velocity, angles, rates).
    pub fn linearisation_margins(&self) -> safeflight_vehicle::State {
        let mut m = safeflight_vehicle::State::zeros();
        for i in 0..3 {
            m[i] = self.position_margin_m;
            m[3 + i] = self.velocity_margin_mps;
            m[6 + i] = self.angle_margin_rad;
            m[9 + i] = self.rate_margin_radps;
        }
        m
    }

    /// Checks every number against its range.
    pub fn validate(&self) -> Result<(), SettingsError> {
        let pos = |f: &'static str, v: f64| check(f, v, v > 0.0, "must be finite and > 0");
        let nonneg = |f: &'static str, v: f64| check(f, v, v >= 0.0, "must be finite and >= 0");
        check("horizon", self.horizon as f64, (2..=400).contains(&self.horizon), "must be in 2..=400")?;
        pos("dt_s", self.dt_s)?;
        pos("bounds.roll_rad", self.bounds.roll_rad)?;
        pos("bounds.pitch_rad", self.bounds.pitch_rad)?;
        pos("bounds.yaw_rad", self.bounds.yaw_rad)?;
        check("bounds.roll_rad", self.bounds.roll_rad, self.bounds.roll_rad < 1.2, "must be < 1.2 rad")?;
        check("bounds.pitch_rad", self.bounds.pitch_rad, self.bounds.pitch_rad < 1.2, "must be < 1.2 rad")?;
        if let Some(r) = self.bounds.body_rate_radps {
            for v in r {
                pos("bounds.body_rate_radps", v)?;
            }
        }
        if let Some(r) = self.bounds.velocity_mps {
            for v in r {
                pos("bounds.velocity_mps", v)?;
            }
        }
        for v in self.terminal.speed_mps {
            pos("terminal.speed_mps", v)?;
        }
        for v in self.terminal.tilt_rad {
            pos("terminal.tilt_rad", v)?;
        }
        if let Some(v) = self.terminal.yaw_rad {
            pos("terminal.yaw_rad", v)?;
        }
        for v in self.terminal.body_rate_radps {
            pos("terminal.body_rate_radps", v)?;
        }
        let braking = self.terminal.braking_steps;
        check("terminal.braking_steps", braking as f64, braking <= 1000, "must be in 0..=1000")?;
        for v in self.terminal.braking_q {
            nonneg("terminal.braking_q", v)?;
        }
        pos("terminal.braking_r", self.terminal.braking_r)?;
        for v in self.disturbance.force_n {
            nonneg("disturbance.force_n", v)?;
        }
        for v in self.disturbance.torque_nm {
            nonneg("disturbance.torque_nm", v)?;
        }
        if let CostKind::MultiStep { steps, decay } = self.cost {
            check("cost.steps", steps as f64, steps >= 1 && steps <= self.horizon, "must be in 1..=horizon")?;
            check("cost.decay", decay, decay > 0.0 && decay <= 1.0, "must be in (0, 1]")?;
        }
        nonneg("intervention_tol_n", self.intervention_tol_n)?;
        nonneg("angle_margin_rad", self.angle_margin_rad)?;
        let h = self.plant_integration_step_s;
        check("plant_integration_step_s", h, h >= 0.0 && h <= self.dt_s, "must be in 0..=dt_s")?;
        nonneg("clearance_m", self.clearance_m)?;
        nonneg("position_margin_m", self.position_margin_m)?;
        let planes = self.corridor.max_planes;
        check("corridor.max_planes", planes as f64, planes <= 64, "must be in 0..=64")?;
        pos("corridor.trust_radius_m", self.corridor.trust_radius_m)?;
        let lookahead = self.moving_lookahead_s;
        if lookahead.is_nan() || lookahead < 0.0 {
            let allowed = "must be >= 0 (inf: the obstacle's whole path)";
            return Err(SettingsError::OutOfRange { field: "moving_lookahead_s", value: lookahead, allowed });
        }
        nonneg("velocity_margin_mps", self.velocity_margin_mps)?;
        nonneg("rate_margin_radps", self.rate_margin_radps)?;
        check(
            "solver_tol",
            self.solver_tol,
            self.solver_tol > 0.0 && self.solver_tol < 1e-2,
            "must be in (0, 1e-2)",
        )?;
        check("max_qp_solves", self.max_qp_solves as f64, self.max_qp_solves >= 1, "must be >= 1")?;
        check(
            "tightened_retry",
            self.tightened_retry,
            (0.0..=0.5).contains(&self.tightened_retry),
            "must be in [0, 0.5] (a fraction of each bound's half width; 0: off)",
        )?;
        check("solver_max_iter", self.solver_max_iter as f64, self.solver_max_iter >= 1, "must be >= 1")?;
        pos("accept_tol", self.accept_tol)?;
        nonneg("tail_proximal_weight", self.tail_proximal_weight)?;
        for v in self.ancillary_q {
            nonneg("ancillary_q", v)?;
        }
        pos("ancillary_r", self.ancillary_r)?;
        Ok(())
    }
}
