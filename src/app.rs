//! Assembly of the simulation `App` from a scenario: resources, entities and plugins.

use crate::scenario::{CollisionPolicySpec, LoadedScenario, MissionSpec};
use crate::scenario::{FilterCostSpec, LinearisationSpec};
use bevy_app::App;
use nalgebra::Vector3;
use rand::SeedableRng;
use safeflight_control::{Lqr, LqrControlPlugin, LqrController};
use safeflight_core::{
    AppliedControl, Collisions, DesiredControl, Drone, DroneThreads, InitialState, MeasuredState,
    MissionStatus, MovingObstacle, Obstacle, Reference, Room, RouteDetour, SceneFreeSpace, SimCorePlugin,
    Telemetry, Vehicle,
};
use safeflight_filter::{
    CostKind, DisturbanceBounds, FilterSettings, Linearisation, PredictiveFilter, StateBounds,
};
use safeflight_free_space::{BoxObstacle, Clearances, FreeSpace};
use safeflight_log::{LogSettings, McapLogPlugin, RunInfo};
use safeflight_mission::{
    AngleBounds, CollisionPolicy, FlightStats, Goal, Mission, MissionPlugin, RouteFollower, Waypoint,
};
use safeflight_physics::{DisturbanceSettings, PhysicsPlugin, PlantSettings};
use safeflight_planner::{Budget, PlannerSettings, PlanningWorld, TrajectorySettings};
use safeflight_replan::{
    PlannedFlight, PlannerLog, ReplanPlugin, ReplanSettings, RouteWorld, SpaceTimeSettings, YieldSettings,
    Yielding,
};
use safeflight_safety::{DroneSeparation, FilterStats, SafetyFilter, SafetyFilterPlugin};
use safeflight_vehicle::{QuadrotorModel, State};
use std::path::PathBuf;
use std::sync::Arc;

/// Overrides and outputs of one run.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Seed to use instead of the scenario's.
    pub seed: Option<u64>,
    /// Duration \[s\] to use instead of the scenario's.
    pub duration_s: Option<f64>,
    /// Where to write the MCAP log; `None` writes no log.
    pub log_path: Option<PathBuf>,
    /// Run without the safety filter even if the scenario enables it (the bare-LQR run).
    pub no_filter: bool,
    /// Threads for the drones' safety filters and replans (`None`: one per core). Results are identical
    /// whatever the count.
    pub threads: Option<usize>,
}

/// Why the app could not be built.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// The LQR design failed for a drone.
    #[error(
        "drone `{drone}`: the tracking LQR (`controller.lqr`) could not be designed: {source}; {}",
        lqr_hint(source)
    )]
    Lqr {
        /// The drone.
        drone: String,
        /// The cause.
        source: safeflight_control::DareError,
    },
    /// The planner's world could not be built.
    #[error("drone `{drone}`: {source}")]
    World {
        /// The drone.
        drone: String,
        /// The cause.
        source: safeflight_planner::WorldError,
    },
    /// The safety filter could not be set up (settings out of range, inadmissible terminal set).
    #[error("drone `{drone}`: safety filter: {source}{hint}")]
    Filter {
        /// The drone.
        drone: String,
        /// The cause.
        source: safeflight_filter::FilterError,
        /// What would work, if known (the largest disturbance the filter certifies).
        hint: String,
    },
    /// The filter's and the planner's clearances contradict each other.
    #[error("drone `{drone}`: {source}")]
    Clearance {
        /// The drone.
        drone: String,
        /// The cause.
        source: safeflight_free_space::ClearanceError,
    },
    /// Two drones start closer than their safety filters can certify.
    #[error("`{field}` {message}")]
    Start {
        /// The scenario field (`drones[k].start`).
        field: String,
        /// Why, and what would do.
        message: String,
    },
    /// The room or an obstacle is invalid.
    #[error("{0}")]
    Geometry(safeflight_free_space::GeometryError),
    /// The log could not be created.
    #[error("cannot create the log: {0}")]
    Log(#[from] safeflight_log::LogError),
    /// An override is out of range.
    #[error("--{option} = {value}: {allowed}")]
    Option {
        /// The option.
        option: &'static str,
        /// Its value.
        value: String,
        /// What is allowed.
        allowed: &'static str,
    },
}

fn v3(a: &[f64; 3]) -> Vector3<f64> {
    Vector3::from(*a)
}

/// Builds the app of a scenario, ready to step.
pub fn build_app(loaded: &LoadedScenario, options: &RunOptions) -> Result<App, SetupError> {
    let s = &loaded.scenario;
    let seed = options.seed.unwrap_or(s.seed);
    let dt = 1.0 / s.control_rate_hz;
    let mut app = App::empty();
    app.add_plugins(SimCorePlugin { dt_s: dt });
    app.insert_resource(Room { min: v3(&s.room.min), max: v3(&s.room.max) });
    let space = free_space(s).map_err(SetupError::Geometry)?;
    app.insert_resource(SceneFreeSpace(space.clone()));
    app.insert_resource(AngleBounds {
        roll_rad: s.angle_bounds_rad.roll,
        pitch_rad: s.angle_bounds_rad.pitch,
        yaw_rad: s.angle_bounds_rad.yaw,
    });
    app.insert_resource(match s.on_collision {
        CollisionPolicySpec::Continue => CollisionPolicy::Continue,
        CollisionPolicySpec::StopDrone => CollisionPolicy::StopDrone,
        CollisionPolicySpec::StopRun => CollisionPolicy::StopRun,
    });
    let gravity = s.gravity_mps2.unwrap_or(loaded.vehicles[0].gravity_mps2);
    app.add_plugins(PhysicsPlugin {
        settings: PlantSettings { gravity_mps2: gravity, substeps: s.physics_substeps, ..Default::default() },
        disturbance: DisturbanceSettings {
            force_box_n: v3(&s.disturbance.force_box_n),
            torque_box_nm: v3(&s.disturbance.torque_box_nm),
            wind_force_n: v3(&s.disturbance.wind_force_n),
        },
        seed,
    });
    app.add_plugins((LqrControlPlugin, MissionPlugin));
    let filtered = s.filter.enabled && !options.no_filter;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    app.insert_resource(DroneThreads(options.threads.unwrap_or(cores).max(1)));
    if filtered {
        app.add_plugins(SafetyFilterPlugin);
        app.insert_resource(DroneSeparation(s.filter.separate_drones));
    }
    let mut starts = Vec::with_capacity(s.drones.len());
    let planned = s.drones.iter().any(|d| matches!(d.mission, MissionSpec::PlanTo(_)));
    // Waypoint routes yield to parked drones on their lines (the deadlock resolution).
    let route_yields = s.mission.resolve_deadlocks && s.drones.len() > 1;
    if planned || route_yields {
        app.add_plugins(ReplanPlugin { settings: replan_settings(s) });
        app.insert_resource(yield_settings(s));
    }

    for o in &s.obstacles {
        app.world_mut().spawn(Obstacle {
            name: o.name.clone(),
            center: v3(&o.center),
            half_extents: v3(&o.half_extents),
        });
    }
    for m in &s.moving_obstacles {
        app.world_mut().spawn(MovingObstacle { script: m.script(), prediction: m.prediction });
    }
    for (index, (d, params)) in s.drones.iter().zip(&loaded.vehicles).enumerate() {
        let mut params = params.clone();
        params.gravity_mps2 = gravity;
        let model = Arc::new(QuadrotorModel::new(params));
        let lqr = Lqr::design(&model, &s.controller.lqr, dt)
            .map_err(|source| SetupError::Lqr { drone: d.name.clone(), source })?;
        let start = v3(&d.start);
        let mut x0 = State::zeros();
        x0.fixed_rows_mut::<3>(0).copy_from(&start);
        x0[8] = d.start_yaw_rad;
        let (mission, goal) = match &d.mission {
            MissionSpec::Waypoints(w) => {
                let waypoints: Vec<Waypoint> = w
                    .waypoints
                    .iter()
                    .map(|p| Waypoint { position: v3(&p.position), yaw: p.yaw_rad, hold_s: p.hold_s })
                    .collect();
                let last = waypoints.last().expect("validated: at least one waypoint").clone();
                let goal = Goal { center: last.position, radius_m: w.goal_radius_m, hold_s: 0.0 };
                (
                    Mission::Waypoints(RouteFollower::new(
                        start,
                        d.start_yaw_rad,
                        waypoints,
                        w.max_speed_mps,
                    )),
                    goal,
                )
            }
            MissionSpec::PlanTo(p) => {
                (Mission::PlanTo, Goal { center: v3(&p.goal), radius_m: p.goal_radius_m, hold_s: p.hold_s })
            }
        };
        let flight = match &d.mission {
            MissionSpec::PlanTo(p) => Some(
                planned_flight(s, &space, p, &model, index, seed, gravity, d.start_yaw_rad)
                    .map_err(|source| SetupError::World { drone: d.name.clone(), source })?,
            ),
            MissionSpec::Waypoints(_) => None,
        };
        let hover = model.hover_input();
        let vehicle_model = model.clone();
        let goal_center = goal.center;
        let mut entity = app.world_mut().spawn((
            (Drone { name: d.name.clone(), index }, Vehicle(model), InitialState(x0), MeasuredState(x0)),
            (Reference::hover(start, d.start_yaw_rad), DesiredControl(hover), AppliedControl(hover)),
            (LqrController(Arc::new(lqr)), mission, goal),
            (MissionStatus::default(), Collisions::default(), FlightStats::default(), Telemetry::default()),
        ));
        if let Some(flight) = flight {
            entity.insert((Yielding::new(flight.goal), flight));
        } else if route_yields {
            // Without a configuration space (a start inside the margin, say) the route cannot
            // choose a detour: it keeps its line, as without the resolution.
            if let Ok(world) = planning_world(s, &space, vehicle_model.params.collision_radius_m) {
                entity.insert((Yielding::new(goal_center), RouteWorld(Arc::new(world)), RouteDetour(None)));
            }
        }
        if filtered {
            let settings = filter_settings(s, dt);
            let filter =
                PredictiveFilter::new(vehicle_model.clone(), settings.clone()).map_err(|source| {
                    let hint = disturbance_hint(&vehicle_model, &settings, &source);
                    SetupError::Filter { drone: d.name.clone(), source, hint }
                })?;
            if matches!(d.mission, MissionSpec::PlanTo(_)) {
                clearances(s, vehicle_model.params.collision_radius_m)
                    .check_tracking(filter.tracking_tube_m())
                    .map_err(|source| SetupError::Clearance { drone: d.name.clone(), source })?;
            }
            starts.push(FilteredStart {
                name: d.name.clone(),
                start: v3(&d.start),
                sphere_m: filter.first_step_clearance_m(),
                hold_m: vehicle_model.params.collision_radius_m + filter.widest_position_tube_m(),
            });
            entity.insert((SafetyFilter::new(filter), FilterStats::new(s.control_rate_hz)));
        }
    }
    if filtered && s.filter.separate_drones {
        starts_apart(&starts)?;
    }
    // The log last: a scenario that cannot be set up leaves no log (nor replaces an earlier one).
    if let Some(path) = &options.log_path {
        let run = RunInfo {
            scenario_name: s.name.clone(),
            seed,
            program_version: concat!("safeflight ", env!("CARGO_PKG_VERSION")).to_owned(),
            scenario_file_name: match loaded.origin.strip_prefix("builtin:") {
                Some(name) => format!("{name}.ron"),
                None => loaded.origin.rsplit('/').next().unwrap_or(&loaded.origin).to_owned(),
            },
            scenario_text: loaded.text.clone(),
            safety_filter: filtered,
        };
        let settings = LogSettings {
            scene_period_s: s.log.scene_period_s,
            wall_clock_fields: s.log.wall_clock_fields,
            ..Default::default()
        };
        app.add_plugins(McapLogPlugin::create(path, &run, settings)?);
    }
    app.finish();
    app.cleanup();
    Ok(app)
}

/// What to change when the tracking LQR cannot be designed.
fn lqr_hint(e: &safeflight_control::DareError) -> &'static str {
    match e {
        safeflight_control::DareError::NoConvergence { .. } => {
            "the Riccati equation is too ill-conditioned for f64 here: LQR weights many orders of magnitude apart, \
             or a vehicle whose attitude dynamics are far faster than the control step (a tiny inertia for \
             `control_rate_hz`)"
        }
        safeflight_control::DareError::Singular => "the hover model cannot be stabilised with these weights",
    }
}

/// The free space of a scenario: its room and obstacles, in scenario order.
pub fn free_space(
    s: &crate::scenario::Scenario,
) -> Result<Arc<FreeSpace>, safeflight_free_space::GeometryError> {
    let obstacles =
        s.obstacles.iter().map(|o| BoxObstacle::new(o.name.clone(), o.center, o.half_extents)).collect();
    FreeSpace::new(safeflight_free_space::Room { min: s.room.min, max: s.room.max }, obstacles).map(Arc::new)
}

/// A vehicle's clearances in a scenario: its collision radius `radius` \[m\], the filter's
/// clearance and the planner's margin.
pub fn clearances(s: &crate::scenario::Scenario, radius: f64) -> Clearances {
    Clearances {
        vehicle_radius_m: radius,
        filter_clearance_m: s.filter.clearance_m,
        planner_margin_m: s.planner.safety_margin_m,
    }
}

/// For a filter refused because of its disturbance tube: the largest force box it certifies.
fn disturbance_hint(
    model: &QuadrotorModel,
    settings: &FilterSettings,
    e: &safeflight_filter::FilterError,
) -> String {
    use safeflight_filter::{FilterError, SettingsError};
    let tube_related = matches!(
        e,
        FilterError::Settings(
            SettingsError::TubeTooWide { .. } | SettingsError::TerminalSetNotAdmissible { .. }
        )
    );
    if let FilterError::Settings(SettingsError::TerminalSetNotAdmissible { component, .. }) = e {
        let bound = match *component {
            "roll" | "pitch" | "yaw" => format!("`angle_bounds_rad.{component}`"),
            "motor thrust" => "the vehicle's motor thrust bounds".to_owned(),
            c => format!("`filter.body_rate_bound_radps` / `filter.velocity_bound_mps` ({c})"),
        };
        return format!(
            "; the terminal set `filter.terminal` (speed_mps, tilt_rad, body_rate_radps) is too wide for {bound}: shrink it, or set `certify: false` to state S_T without the certificate"
        );
    }
    if !tube_related || settings.disturbance.force_n.iter().all(|f| *f == 0.0) {
        return String::new();
    }
    let tail = match settings.tail_steps() {
        0 => String::new(),
        m => format!(
            "; the tube grows over the horizon and the braking tail ({m} steps): a shorter one (`filter.terminal.braking_steps`) leaves more room"
        ),
    };
    match PredictiveFilter::largest_force_box_n(model, settings) {
        Some(f) => format!(
            "; this filter certifies force boxes up to {:.2} mN per axis (the scenario asks for ({:.2}, {:.2}, {:.2}) mN: `disturbance.force_box_n` plus the wind's magnitude){tail}",
            f * 1e3,
            settings.disturbance.force_n[0] * 1e3,
            settings.disturbance.force_n[1] * 1e3,
            settings.disturbance.force_n[2] * 1e3
        ),
        None => tail,
    }
}

/// A filtered drone's start as the other drones' filters see it.
struct FilteredStart {
    name: String,
    start: Vector3<f64>,
    /// The sphere its filter keeps off the others at its first plan step \[m\] (its radius, the
    /// clearance, the position margin and the tube there).
    sphere_m: f64,
    /// The half size of the box in which the others' filters hold it while it has no plan
    /// \[m\] (its collision radius plus its widest tube, see `safeflight_safety::predictions`).
    hold_m: f64,
}

/// Whether every filtered drone's first plan can keep off every other's hold box (at the
/// first step no drone has a plan, and each filter takes the others as holding their starts):
/// a start inside that reach could never be certified, and the filters would fall back for
/// the whole run.
fn starts_apart(starts: &[FilteredStart]) -> Result<(), SetupError> {
    for (k, a) in starts.iter().enumerate() {
        for (j, b) in starts[..k].iter().enumerate() {
            for (me, other) in [(a, b), (b, a)] {
                let outside = (me.start - other.start).map(|d| (d.abs() - other.hold_m).max(0.0)).norm();
                if outside < me.sphere_m {
                    return Err(SetupError::Start {
                        field: format!("drones[{k}].start"),
                        message: format!(
                            "= ({:.3}, {:.3}, {:.3}): `{}`'s safety filter keeps a sphere of {:.4} m around it off the box of half size {:.4} m in which `{}` holds at its start (drones[{j}]; its radius plus its widest tube), but it is {:.4} m from that box: no plan can be certified there; start them at least {:.4} m further apart",
                            a.start.x,
                            a.start.y,
                            a.start.z,
                            me.name,
                            me.sphere_m,
                            other.hold_m,
                            other.name,
                            outside,
                            me.sphere_m - outside
                        ),
                    });
                }
            }
        }
    }
    Ok(())
}

/// The configuration space of a vehicle of collision radius `radius` \[m\] in a scenario's
/// free space, with the planner's safety margin.
pub fn planning_world(
    s: &crate::scenario::Scenario,
    space: &FreeSpace,
    radius: f64,
) -> Result<PlanningWorld, safeflight_planner::WorldError> {
    PlanningWorld::from_free_space(space, &clearances(s, radius))
}

/// The planning state of a `PlanTo` drone: its configuration space, trajectory limits and
/// random stream.
#[allow(clippy::too_many_arguments)]
fn planned_flight(
    s: &crate::scenario::Scenario,
    space: &FreeSpace,
    p: &crate::scenario::PlanToSpec,
    model: &QuadrotorModel,
    index: usize,
    seed: u64,
    gravity: f64,
    yaw: f64,
) -> Result<PlannedFlight, safeflight_planner::WorldError> {
    let world = planning_world(s, space, model.params.collision_radius_m)?;
    let tilt = s.angle_bounds_rad.roll.min(s.angle_bounds_rad.pitch);
    let a_max = p.max_accel_mps2.unwrap_or(0.6 * gravity * tilt.tan());
    let mut limits = TrajectorySettings::new(p.max_speed_mps, a_max);
    limits.yaw = yaw;
    let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(0x91a2_0000 + index as u64);
    Ok(PlannedFlight {
        goal: v3(&p.goal),
        world: Arc::new(world),
        limits,
        trajectory: None,
        path: Vec::new(),
        rng,
        log: PlannerLog::default(),
        spacetime: Default::default(),
    })
}

/// The safety filter's settings of a scenario.
pub fn filter_settings(s: &crate::scenario::Scenario, dt_s: f64) -> FilterSettings {
    let f = &s.filter;
    FilterSettings {
        horizon: f.horizon_steps,
        dt_s,
        bounds: StateBounds {
            roll_rad: s.angle_bounds_rad.roll,
            pitch_rad: s.angle_bounds_rad.pitch,
            yaw_rad: s.angle_bounds_rad.yaw,
            body_rate_radps: f.body_rate_bound_radps,
            velocity_mps: f.velocity_bound_mps,
        },
        disturbance: DisturbanceBounds {
            force_n: [0, 1, 2].map(|i| s.disturbance.force_box_n[i] + s.disturbance.wind_force_n[i].abs()),
            torque_nm: s.disturbance.torque_box_nm,
        },
        cost: match f.cost {
            FilterCostSpec::FirstInput => CostKind::FirstInput,
            FilterCostSpec::MultiStep { steps, decay } => CostKind::MultiStep { steps, decay },
        },
        linearisation: match f.linearisation {
            LinearisationSpec::Trajectory => Linearisation::Trajectory,
            LinearisationSpec::Hover => Linearisation::Hover,
        },
        clearance_m: f.clearance_m,
        angle_margin_rad: f.angle_margin_rad,
        terminal: f.terminal.clone(),
        tail_proximal_weight: f.tail_weight,
        tightened_retry: f.tightened_retry,
        moving_lookahead_s: f.moving_lookahead_s,
        plant_integration_step_s: PlantSettings { substeps: s.physics_substeps, ..Default::default() }
            .attitude_integration_step_s(dt_s),
        ..FilterSettings::default()
    }
}

/// The replanning settings of a scenario.
pub fn replan_settings(s: &crate::scenario::Scenario) -> ReplanSettings {
    let p = &s.planner;
    let goal_radius = s
        .drones
        .iter()
        .find_map(|d| match &d.mission {
            MissionSpec::PlanTo(p) => Some(p.goal_radius_m),
            MissionSpec::Waypoints(_) => None,
        })
        .unwrap_or(0.05);
    let planner = PlannerSettings {
        budget: Budget::Iterations(p.iterations),
        goal_bias: p.goal_bias,
        goal_radius,
        range: p.range_m,
        ..PlannerSettings::default()
    };
    ReplanSettings {
        replan_every_steps: p.replan_every_steps,
        warm_planner: PlannerSettings { budget: Budget::Iterations(p.warm_iterations), ..planner.clone() },
        planner,
        max_tracking_error_m: p.max_tracking_error_m,
        spacetime: SpaceTimeSettings {
            enabled: p.moving_lookahead_s > 0.0,
            lookahead_s: p.moving_lookahead_s,
            ..SpaceTimeSettings::default()
        },
        ..ReplanSettings::default()
    }
}

/// The deadlock resolution's settings of a scenario (`mission`).
pub fn yield_settings(s: &crate::scenario::Scenario) -> YieldSettings {
    YieldSettings {
        enabled: s.mission.resolve_deadlocks,
        blocked_for_s: s.mission.yield_after_s,
        ..YieldSettings::default()
    }
}

/// Number of control steps of a run of `duration_s` at `rate_hz`.
pub fn step_count(duration_s: f64, rate_hz: f64) -> u64 {
    (duration_s * rate_hz - 1e-9).ceil().max(0.0) as u64
}

/// A filter horizon shorter than this \[s\] gets a note from `safeflight check`: at 250 Hz the
/// default 20 steps (0.08 s) never reached `paper_maze`'s goal in 30 s, 100 steps did in 12 s.
const SHORT_HORIZON_S: f64 = 0.2;

/// What `safeflight check` prints about a scenario whose run was built: its size, and per
/// drone the clearances the plant, the filter and the planner keep and how they relate.
pub fn check_report(loaded: &LoadedScenario, app: &App) -> String {
    use std::fmt::Write;
    let s = &loaded.scenario;
    let mut out =
        format!("{}: ok ({} drone(s), {} obstacle(s))\n", loaded.origin, s.drones.len(), s.obstacles.len());
    let world = app.world();
    let mut drones: Vec<_> = world
        .iter_entities()
        .filter_map(|e| Some((e.get::<Drone>()?, e.get::<Vehicle>()?, e.get::<SafetyFilter>())))
        .collect();
    drones.sort_by_key(|(d, ..)| d.index);
    for (d, v, filter) in drones {
        let c = clearances(s, v.0.params.collision_radius_m);
        let planned = matches!(s.drones[d.index].mission, MissionSpec::PlanTo(_));
        let _ = write!(out, "  {}: vehicle radius {} m", d.name, c.vehicle_radius_m);
        if planned {
            let _ = write!(out, "; planner radius {:.4} m", c.planner_radius());
        }
        match filter {
            Some(f) => {
                let envelope = PredictiveFilter::largest_force_box_n(&v.0, f.0.settings())
                    .map_or("-".to_owned(), |b| format!("{:.2}", b * 1e3));
                let fs = f.0.settings();
                let _ = write!(
                    out,
                    "; filter horizon {} steps ({:.2} s) + braking tail {} ({:.2} s), radius {:.4} m, tracking tube {:.5} m, certified force box up to {envelope} mN per axis",
                    fs.horizon,
                    fs.horizon as f64 * fs.dt_s,
                    fs.tail_steps(),
                    fs.tail_steps() as f64 * fs.dt_s,
                    f.0.clearance_radius(),
                    f.0.tracking_tube_m()
                );
                if planned {
                    let _ = write!(
                        out,
                        " (planner margin {} m >= filter clearance {} m + tube)",
                        c.planner_margin_m, c.filter_clearance_m
                    );
                }
                let room = f.0.terminal_speed_room();
                if room.iter().any(|(bound, left)| left < bound) {
                    let list = |v: [f64; 3]| v.map(|x| format!("{x:.3}")).join(", ");
                    let largest = PredictiveFilter::largest_terminal_speed_mps(&v.0, fs)
                        .map_or("-".to_owned(), |s| format!("({})", list(s)));
                    let _ = write!(
                        out,
                        "; terminal speed box after the tube ({}) of ({}) m/s (this filter admits up to {largest})",
                        list(room.map(|r| r.1)),
                        list(room.map(|r| r.0))
                    );
                }
                if (fs.horizon as f64) * fs.dt_s < SHORT_HORIZON_S {
                    let _ = write!(
                        out,
                        "; note: a horizon under {SHORT_HORIZON_S} s gives short plans and a slow drone (the paper's is 0.4 s: raise `filter.horizon_steps` to about {})",
                        (0.4 / fs.dt_s).round()
                    );
                }
                let h = fs.plant_integration_step_s;
                if h > 0.0 {
                    let _ = write!(
                        out,
                        "; angles bounded as the plant reports them ({:.2} ms integration lead)",
                        h * 1e3
                    );
                }
                let _ = writeln!(out);
            }
            None => {
                let _ = writeln!(out, "; no filter");
            }
        }
    }
    out
}
