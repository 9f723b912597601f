//! The scenario format.

use safeflight_control::LqrWeights;
pub use safeflight_core::ObstaclePrediction;
pub use safeflight_free_space::{Axis, Motion, MovingBox};
use serde::{Deserialize, Serialize};

/// A 3-vector in a scenario file, written `(x, y, z)`.
pub type Vec3 = [f64; 3];

/// A whole scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name used in logs and summaries.
    pub name: String,
    /// Seed of every random stream of the run (disturbances, later the planner).
    #[serde(default)]
    pub seed: u64,
    /// Simulated duration \[s\]; the run ends earlier when every drone has finished.
    pub duration_s: f64,
    /// Control rate \[Hz\] (the paper: 50).
    #[serde(default = "default_rate")]
    pub control_rate_hz: f64,
    /// Physics steps per control step.
    #[serde(default = "default_substeps")]
    pub physics_substeps: u32,
    /// Gravitational acceleration [m/s^2]; `None` takes the vehicle file's.
    #[serde(default)]
    pub gravity_mps2: Option<f64>,
    /// The room: its floor, ceiling and sides are walls.
    pub room: RoomSpec,
    /// Static obstacles.
    #[serde(default)]
    pub obstacles: Vec<ObstacleSpec>,
    /// Box obstacles that move along a script (doors, swinging bars).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub moving_obstacles: Vec<MovingObstacleSpec>,
    /// The drones.
    pub drones: Vec<DroneSpec>,
    /// Controller settings shared by all drones.
    #[serde(default)]
    pub controller: ControllerSpec,
    /// Bounded disturbance acting on every drone.
    #[serde(default)]
    pub disturbance: DisturbanceSpec,
    /// The angle bounds of the constraint set (and of the summary's violation count).
    #[serde(default)]
    pub angle_bounds_rad: AngleBoundsSpec,
    /// What a collision does.
    #[serde(default)]
    pub on_collision: CollisionPolicySpec,
    /// The predictive safety filter (all drones).
    #[serde(default)]
    pub filter: FilterSpec,
    /// Planner settings (for drones whose mission is `PlanTo`).
    #[serde(default)]
    pub planner: PlannerSpec,
    /// Settings shared by every drone's mission: the deadlock resolution.
    #[serde(default)]
    pub mission: MissionSettingsSpec,
    /// Log settings.
    #[serde(default)]
    pub log: LogSpec,
}

fn default_rate() -> f64 {
    50.0
}
fn default_substeps() -> u32 {
    10
}

/// An axis-aligned room.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoomSpec {
    /// Lower corner \[m\].
    pub min: Vec3,
    /// Upper corner \[m\].
    pub max: Vec3,
}

/// A named obstacle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSpec {
    /// Unique name, used in collision reports.
    pub name: String,
    /// Centre of the box \[m\].
    pub center: Vec3,
    /// Half extents of the box \[m\], all > 0.
    pub half_extents: Vec3,
}

/// A named box that moves along a script, e.g.
/// `(name: "door", center: (0.0, 0.5, 1.0), half_extents: (0.3, 0.05, 0.5),
/// motion: Sine(amplitude_m: (0.6, 0.0, 0.0), period_s: 4.0), prediction: Script)`.
///
/// `motion` is one of `Bounce(velocity_mps: (..), min: (..), max: (..))`,
/// `Loop(waypoints: [(..), ..], speed_mps: ..)`, `Circle(radius_m: .., period_s: .., axis: Z,
/// phase_rad: ..)` and `Sine(amplitude_m: (..), period_s: .., phase_rad: ..)` (see
/// [`safeflight_free_space::Motion`]); the box is at `center` at `t = 0`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MovingObstacleSpec {
    /// Unique name (among the static and moving obstacles and the drones), used in collision
    /// reports and the log.
    pub name: String,
    /// Centre of the box at `t = 0` \[m\].
    pub center: Vec3,
    /// Half extents of the box \[m\], all > 0.
    pub half_extents: Vec3,
    /// How its centre moves.
    pub motion: Motion,
    /// How the safety filter predicts it: `Script` (known exactly, the default) or
    /// `ConstantVelocity(accel_bound_mps2: ..)`.
    #[serde(default)]
    pub prediction: ObstaclePrediction,
}

impl MovingObstacleSpec {
    /// The box and its script.
    pub fn script(&self) -> MovingBox {
        MovingBox {
            name: self.name.clone(),
            center: self.center,
            half_extents: self.half_extents,
            motion: self.motion.clone(),
        }
    }
}

/// One drone.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DroneSpec {
    /// Unique name (the log's frame and topic prefix).
    pub name: String,
    /// Vehicle: a built-in name (`crazyflie2`, `crazyflie2_crazyswarm2`) or the path of a
    /// vehicle RON file, relative to the scenario file.
    #[serde(default = "default_vehicle")]
    pub vehicle: String,
    /// Start position \[m\]; the drone starts hovering there.
    pub start: Vec3,
    /// Start yaw \[rad\].
    #[serde(default)]
    pub start_yaw_rad: f64,
    /// What the drone does.
    pub mission: MissionSpec,
}

fn default_vehicle() -> String {
    "crazyflie2".into()
}

/// A mission.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum MissionSpec {
    /// Fly through waypoints in order; the last one is the goal.
    Waypoints(WaypointsSpec),
    /// Find the way to a goal: RRT* replanned every `planner.replan_every_steps` steps.
    PlanTo(PlanToSpec),
}

/// A planned flight to a goal.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanToSpec {
    /// Goal position \[m\].
    pub goal: Vec3,
    /// Radius of the goal region \[m\] (also the planner's goal ball).
    #[serde(default = "default_plan_goal_radius")]
    pub goal_radius_m: f64,
    /// Time the drone must stay in the goal region before its mission is finished \[s\].
    #[serde(default = "one_second")]
    pub hold_s: f64,
    /// Speed limit of the trajectory [m/s].
    #[serde(default = "default_plan_speed")]
    pub max_speed_mps: f64,
    /// Per-axis acceleration limit of the trajectory [m/s^2]; default: 60 % of the physical
    /// limit `g tan(bound)` of the tighter of the roll and pitch bounds.
    #[serde(default)]
    pub max_accel_mps2: Option<f64>,
}

fn default_plan_goal_radius() -> f64 {
    0.05
}
fn default_plan_speed() -> f64 {
    0.5
}

/// The predictive safety filter (the paper's eq. 7).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FilterSpec {
    /// Filter every drone's command (`--no-filter` turns it off for one run).
    pub enabled: bool,
    /// Prediction horizon T \[steps\] (the paper: 20).
    pub horizon_steps: usize,
    /// The cost: the paper's first-input cost, or the multi-step cost of Pizarro Bejarano et al.
    pub cost: FilterCostSpec,
    /// The prediction model: `Trajectory` (re-linearised every step, the default) or `Hover`.
    pub linearisation: LinearisationSpec,
    /// Optional |p|, |q|, |r| bounds [rad/s].
    pub body_rate_bound_radps: Option<Vec3>,
    /// Optional |vx|, |vy|, |vz| bounds [m/s].
    pub velocity_bound_mps: Option<Vec3>,
    /// Clearance kept between the drone's sphere and obstacles \[m\], on top of its radius.
    pub clearance_m: f64,
    /// Tightening of the angle bounds inside the filter \[rad\]. It absorbs the mismatch between
    /// the filter's RK4 model and the rapier plant (semi-implicit Euler over the substeps: up to
    /// ~6e-4 rad over one step in the harshest manoeuvres at 10 substeps).
    pub angle_margin_rad: f64,
    /// The terminal constraint: a braking tail after the horizon, then the set S_T, per axis:
    /// `(speed_mps: (0.05, 0.05, 0.03), tilt_rad: (0.02, 0.02), yaw_rad: None,
    /// body_rate_radps: (0.1, 0.1, 0.1), certify: true, braking_steps: 50, braking_q: (...),
    /// braking_r: 100.0)` (see `safeflight_filter::TerminalSetSettings`).
    pub terminal: safeflight_filter::TerminalSetSettings,
    /// Weight of the plan's tail (inputs 1..T, towards the last plan) next to `u(0)`'s; 0 is the
    /// exact eq. 7 (`u(0)` closest to `u_des` among every certified plan; more fallbacks in
    /// closed loop, see the README).
    pub tail_weight: f64,
    /// When no plan of the exact problem is certified: one more sequential QP with the angle,
    /// rate and velocity bounds tightened by this fraction of their half widths, then towards
    /// the exact bounds, before falling back (0: off; see
    /// `safeflight_filter::FilterSettings::tightened_retry`).
    pub tightened_retry: f64,
    /// Keep the drones apart: each drone's filter keeps its plan off the other drones' plans
    /// (one after the other, in the drones' order; see `safeflight_safety::predictions`).
    pub separate_drones: bool,
    /// How long after a plan's end its hover point must stay off every moving obstacle \[s\]
    /// (`inf`: off the obstacle's whole path; see `safeflight_filter::FilterSettings`).
    pub moving_lookahead_s: f64,
}

impl Default for FilterSpec {
    fn default() -> Self {
        Self {
            enabled: false,
            horizon_steps: 20,
            cost: FilterCostSpec::FirstInput,
            linearisation: LinearisationSpec::Trajectory,
            body_rate_bound_radps: None,
            velocity_bound_mps: None,
            clearance_m: 0.005,
            angle_margin_rad: 1e-3,
            terminal: safeflight_filter::TerminalSetSettings::default(),
            tail_weight: 1.0,
            tightened_retry: 0.01,
            separate_drones: true,
            moving_lookahead_s: 1.0,
        }
    }
}

/// The filter's cost.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum FilterCostSpec {
    /// `||u_des - u(0)||^2` (the paper).
    #[default]
    FirstInput,
    /// `sum_{j<steps} decay^j ||u_pred(j) - u(j)||^2` (less chattering).
    MultiStep {
        /// Penalised inputs M.
        steps: usize,
        /// Weight ratio 0.85 in the reference.
        decay: f64,
    },
}

/// The filter's prediction model.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum LinearisationSpec {
    /// Re-linearised along the previous plan every step (sees roll/yaw-rate couplings).
    #[default]
    Trajectory,
    /// One model linearised at hover.
    Hover,
}

/// RRT* and replanning settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlannerSpec {
    /// Replan every this many control steps (the paper's T).
    pub replan_every_steps: u64,
    /// RRT* iterations of a cold plan (the first, and after the drone left its plan).
    pub iterations: u64,
    /// RRT* iterations of a regular replan, warm-started with the path being flown.
    pub warm_iterations: u64,
    /// Clearance kept from every surface on top of the vehicle's radius \[m\]. With the filter
    /// on it must be at least the filter's clearance plus its tracking tube (`safeflight check`
    /// prints both): 0.04 m covers the default filter under a 2 mN disturbance box.
    pub safety_margin_m: f64,
    /// Probability of sampling the goal.
    pub goal_bias: f64,
    /// Steering range \[m\]; `None`: 0.2 x the room's diagonal (as OMPL).
    pub range_m: Option<f64>,
    /// Distance from the reference beyond which the drone has left its plan \[m\].
    pub max_tracking_error_m: f64,
    /// How far ahead the planner checks its trajectories against the moving boxes \[s\]: a
    /// trajectory that a box would cross within it is replanned, around the box or as a wait
    /// short of it. 0 turns the check off (the planner then knows only the static walls).
    pub moving_lookahead_s: f64,
}

impl Default for PlannerSpec {
    fn default() -> Self {
        Self {
            replan_every_steps: 20,
            iterations: 1500,
            warm_iterations: 300,
            safety_margin_m: 0.04,
            goal_bias: 0.05,
            range_m: None,
            max_tracking_error_m: 0.25,
            moving_lookahead_s: 6.0,
        }
    }
}

/// Settings shared by every drone's mission.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MissionSettingsSpec {
    /// Resolve deadlocks: a `PlanTo` drone blocked by a drone of higher priority (earlier in
    /// `drones`), or by one parked at its goal, yields with a detour goal and then returns to
    /// its own (see `safeflight_replan::detour`). `false`: stalls are only reported.
    pub resolve_deadlocks: bool,
    /// Time a drone must be blocked without a break before it yields \[s\].
    pub yield_after_s: f64,
}

impl Default for MissionSettingsSpec {
    fn default() -> Self {
        Self { resolve_deadlocks: true, yield_after_s: 1.0 }
    }
}

/// A waypoint route.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WaypointsSpec {
    /// Speed of the reference along the route [m/s]; `None` makes each waypoint a step.
    #[serde(default)]
    pub max_speed_mps: Option<f64>,
    /// The waypoints (at least one).
    pub waypoints: Vec<WaypointSpec>,
    /// Radius of the goal region around the last waypoint \[m\].
    #[serde(default = "default_goal_radius")]
    pub goal_radius_m: f64,
}

fn default_goal_radius() -> f64 {
    0.1
}

/// One waypoint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WaypointSpec {
    /// Position \[m\].
    pub position: Vec3,
    /// Yaw from this waypoint on \[rad\]; `None` keeps the previous one.
    #[serde(default)]
    pub yaw_rad: Option<f64>,
    /// Time the reference stays here before moving on \[s\]; at the last waypoint, the time the
    /// drone must stay in the goal region before its mission is finished.
    #[serde(default)]
    pub hold_s: f64,
}

/// Controller settings.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    /// LQR weights (default: the published ones).
    #[serde(default)]
    pub lqr: LqrWeights,
}

/// Bounded disturbance: uniform in a box each control step, plus a constant wind force.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DisturbanceSpec {
    /// Half widths of the force box \[N\], world frame.
    #[serde(default)]
    pub force_box_n: Vec3,
    /// Half widths of the torque box [N m], body frame.
    #[serde(default)]
    pub torque_box_nm: Vec3,
    /// Constant wind force \[N\], world frame.
    #[serde(default)]
    pub wind_force_n: Vec3,
}

/// Angle bounds \[rad\].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AngleBoundsSpec {
    /// |roll| bound \[rad\].
    pub roll: f64,
    /// |pitch| bound \[rad\].
    pub pitch: f64,
    /// |yaw| bound \[rad\].
    pub yaw: f64,
}

impl Default for AngleBoundsSpec {
    fn default() -> Self {
        Self { roll: 0.2, pitch: 0.05, yaw: 0.2 }
    }
}

/// What a collision does.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum CollisionPolicySpec {
    /// Record it and fly on.
    Continue,
    /// Record it and stop that drone.
    StopDrone,
    /// Record it and end the run.
    #[default]
    StopRun,
}

/// Log settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LogSpec {
    /// Write an MCAP log.
    #[serde(default = "yes")]
    pub enabled: bool,
    /// How often the static scene is re-published [s of simulated time].
    #[serde(default = "one_second")]
    pub scene_period_s: f64,
    /// Also log wall-clock timings (planning and solve times); two runs of one seed then no
    /// longer give byte-identical logs.
    #[serde(default)]
    pub wall_clock_fields: bool,
}

fn yes() -> bool {
    true
}
fn one_second() -> f64 {
    1.0
}

impl Default for LogSpec {
    fn default() -> Self {
        Self { enabled: true, scene_period_s: 1.0, wall_clock_fields: false }
    }
}
