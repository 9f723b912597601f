//! Semantic checks after parsing: each error names the field and what is allowed.

use super::ranges::{self, Invalid, count_within, finite, positive_up_to, within};
use super::{FilterCostSpec, FilterSpec, MissionSpec, MovingObstacleSpec, Scenario, Vec3};
use safeflight_core::ObstaclePrediction;
use safeflight_free_space::{FreeSpace, Motion, MotionError, MovingBox, RoomFace};
use safeflight_vehicle::VehicleParams;
use std::collections::HashSet;
use std::f64::consts::{FRAC_PI_2, PI};

fn finite3(field: &str, v: &Vec3) -> Result<(), Invalid> {
    for (i, x) in v.iter().enumerate() {
        finite(&format!("{field}[{i}]"), *x)?;
    }
    Ok(())
}

/// A coordinate vector within [`ranges::MAX_COORDINATE_M`] of the origin.
fn coordinates(field: &str, v: &Vec3) -> Result<(), Invalid> {
    finite3(field, v)?;
    for (i, x) in v.iter().enumerate() {
        let c = ranges::MAX_COORDINATE_M;
        within(&format!("{field}[{i}]"), *x, (-c, c), "m")?;
    }
    Ok(())
}

fn fmt3(v: &Vec3) -> String {
    format!("({}, {}, {})", v[0], v[1], v[2])
}

/// Where a sphere of `radius` at `p` conflicts with the room or an obstacle, if anywhere;
/// `what` says where the radius comes from.
fn placement_problem(space: Option<&FreeSpace>, p: &Vec3, radius: f64, what: &str) -> Option<String> {
    let c = space?.sphere_conflict(&(*p).into(), radius)?;
    Some(format!("= {}: {c} ({what})", fmt3(p)))
}

/// The radius a drone's start and waypoints must keep from every surface, and where it comes
/// from: the vehicle's, plus the filter's clearance when the filter is on.
fn hold_radius(s: &Scenario, vehicle_radius: f64) -> (f64, String) {
    if s.filter.enabled {
        (
            vehicle_radius + s.filter.clearance_m,
            format!(
                "the vehicle's radius {vehicle_radius} m plus the filter's clearance {} m",
                s.filter.clearance_m
            ),
        )
    } else {
        (vehicle_radius, format!("the vehicle's radius {vehicle_radius} m"))
    }
}

/// Checks everything that parsing cannot: structure, the physical range of every number (see
/// [`ranges`]), names, and where the drones start and go.
pub fn validate(s: &Scenario, vehicles: &[VehicleParams]) -> Result<(), Invalid> {
    ranges::name("name", &s.name)?;
    positive_up_to("duration_s", s.duration_s, ranges::MAX_DURATION_S, "s")?;
    within("control_rate_hz", s.control_rate_hz, ranges::CONTROL_RATE_HZ, "Hz")?;
    let steps = (s.duration_s * s.control_rate_hz).ceil();
    if steps > ranges::MAX_STEPS {
        return Err((
            "duration_s".into(),
            format!(
                "= {}: at control_rate_hz {} that is {steps} control steps, more than the {} a run may take",
                s.duration_s,
                s.control_rate_hz,
                ranges::MAX_STEPS
            ),
        ));
    }
    count_within("physics_substeps", s.physics_substeps, (1, 1000))?;
    if let Some(g) = s.gravity_mps2 {
        within("gravity_mps2", g, ranges::GRAVITY_MPS2, "m/s^2")?;
    }
    room(s)?;
    obstacles(s)?;
    let moving = moving_obstacles(s)?;
    // The clearances before the placements that use them.
    planner(s)?;
    filter(&s.filter)?;
    within("mission.yield_after_s", s.mission.yield_after_s, ranges::YIELD_AFTER_S, "s")?;
    if s.filter.moving_lookahead_s == f64::INFINITY
        && let Some(k) = s.moving_obstacles.iter().position(|m| {
            matches!(m.prediction, safeflight_core::ObstaclePrediction::ConstantVelocity { .. })
        })
    {
        return Err((
            format!("moving_obstacles[{k}].prediction"),
            "= ConstantVelocity(..): its error bound grows without limit, so it needs a finite `filter.moving_lookahead_s`; use `Script` or a finite look-ahead".into(),
        ));
    }
    count_within("drones (count)", s.drones.len(), (1, ranges::MAX_DRONES))?;
    // Built once for every placement below (the room and the obstacles are valid by now).
    let space = crate::app::free_space(s).ok();
    let space = space.as_deref();
    for (k, v) in vehicles.iter().enumerate() {
        vehicle_under_gravity(s, k, v)?;
    }
    let mut names = HashSet::new();
    for (k, (d, v)) in s.drones.iter().zip(vehicles).enumerate() {
        let f = format!("drones[{k}]");
        ranges::name(&format!("{f}.name"), &d.name)?;
        if !names.insert(d.name.as_str()) {
            return Err((format!("{f}.name"), format!("= \"{}\": drone names must be unique", d.name)));
        }
        let r = v.collision_radius_m;
        let (hold, why) = hold_radius(s, r);
        coordinates(&format!("{f}.start"), &d.start)?;
        within(&format!("{f}.start_yaw_rad"), d.start_yaw_rad, (-PI, PI), "rad")?;
        if let Some(problem) = placement_problem(space, &d.start, hold, &why) {
            return Err((format!("{f}.start"), problem));
        }
        if let Some(problem) = moving_start_problem(&moving, &d.start, hold, &why) {
            return Err((format!("{f}.start"), problem));
        }
        for (j, (other, ov)) in s.drones[..k].iter().zip(vehicles).enumerate() {
            let gap = (0..3).map(|i| (d.start[i] - other.start[i]).powi(2)).sum::<f64>().sqrt();
            let need = hold + ov.collision_radius_m;
            if gap < need {
                return Err((
                    format!("{f}.start"),
                    format!(
                        "= {}: {gap:.4} m from the start of `drones[{j}]` ({}), closer than the {need:.4} m two drones need ({why}, plus the other's radius {} m)",
                        fmt3(&d.start),
                        other.name,
                        ov.collision_radius_m
                    ),
                ));
            }
        }
        mission(s, space, &f, &d.mission, r, hold, &why)?;
    }
    s.controller.lqr.validate().map_err(|block| {
        (format!("controller.lqr.{block}"), "weights must be finite and >= 0 (motor: > 0)".to_owned())
    })?;
    disturbance(s, vehicles)?;
    // Below 1.2 rad (69 degrees): the filter's Euler-angle model holds there.
    within("angle_bounds_rad.roll", s.angle_bounds_rad.roll, (1e-6, 1.2), "rad")?;
    within("angle_bounds_rad.pitch", s.angle_bounds_rad.pitch, (1e-6, 1.2), "rad")?;
    within("angle_bounds_rad.yaw", s.angle_bounds_rad.yaw, (1e-6, PI), "rad")?;
    if s.filter.enabled {
        start_yaw_within_bounds(s)?;
    }
    within("log.scene_period_s", s.log.scene_period_s, ranges::SCENE_PERIOD_S, "s")
}

/// A filtered drone must start inside the filter's constraint set: from a yaw outside the
/// bound (less the filter's angle margin) no plan is certified, and the backup alone flies.
fn start_yaw_within_bounds(s: &Scenario) -> Result<(), Invalid> {
    let (bound, margin) = (s.angle_bounds_rad.yaw, s.filter.angle_margin_rad);
    let limit = bound - margin.max(0.0);
    for (k, d) in s.drones.iter().enumerate() {
        if d.start_yaw_rad.abs() > limit {
            return Err((
                format!("drones[{k}].start_yaw_rad"),
                format!(
                    "= {}: outside the filter's yaw bound, |yaw| <= {limit} rad (`angle_bounds_rad.yaw` {bound} less `filter.angle_margin_rad` {margin}): \
                     the filter cannot certify a start outside its constraint set; start within it, or widen the bound",
                    d.start_yaw_rad
                ),
            ));
        }
    }
    Ok(())
}

/// The largest extent of the room \[m\] (validated finite).
fn room_diagonal(s: &Scenario) -> f64 {
    (0..3).map(|i| (s.room.max[i] - s.room.min[i]).powi(2)).sum::<f64>().sqrt()
}

fn room(s: &Scenario) -> Result<(), Invalid> {
    coordinates("room.min", &s.room.min)?;
    coordinates("room.max", &s.room.max)?;
    for i in 0..3 {
        if s.room.min[i] >= s.room.max[i] {
            return Err((
                format!("room.min[{i}]"),
                format!("= {}: must be < room.max[{i}] = {}", s.room.min[i], s.room.max[i]),
            ));
        }
        let extent = s.room.max[i] - s.room.min[i];
        if extent > ranges::MAX_ROOM_EXTENT_M {
            return Err((
                format!("room.max[{i}]"),
                format!(
                    "= {}: the room is {extent} m long on axis {i}, more than the {} m allowed",
                    s.room.max[i],
                    ranges::MAX_ROOM_EXTENT_M
                ),
            ));
        }
    }
    Ok(())
}

fn obstacles(s: &Scenario) -> Result<(), Invalid> {
    count_within("obstacles (count)", s.obstacles.len(), (0, ranges::MAX_OBSTACLES))?;
    let mut names = HashSet::new();
    for (k, o) in s.obstacles.iter().enumerate() {
        let f = format!("obstacles[{k}]");
        ranges::name(&format!("{f}.name"), &o.name)?;
        if !names.insert(o.name.as_str()) {
            return Err((format!("{f}.name"), format!("= \"{}\": obstacle names must be unique", o.name)));
        }
        coordinates(&format!("{f}.center"), &o.center)?;
        for i in 0..3 {
            let field = format!("{f}.half_extents[{i}]");
            positive_up_to(&field, o.half_extents[i], ranges::MAX_ROOM_EXTENT_M, "m")?;
        }
    }
    Ok(())
}

/// Checks the moving obstacles and returns their scripts (valid), in scenario order: count,
/// names (unique among every name a collision report may give: obstacles, moving obstacles,
/// room sides and drones), the box, the script's numbers ([`MovingBox::validate`]), its top
/// speed and reach, and the prediction.
fn moving_obstacles(s: &Scenario) -> Result<Vec<MovingBox>, Invalid> {
    count_within("moving_obstacles (count)", s.moving_obstacles.len(), (0, ranges::MAX_MOVING_OBSTACLES))?;
    let mut taken: HashSet<&str> = RoomFace::ALL.iter().map(|f| f.name()).collect();
    taken.extend(s.obstacles.iter().map(|o| o.name.as_str()));
    taken.extend(s.drones.iter().map(|d| d.name.as_str()));
    let mut scripts = Vec::with_capacity(s.moving_obstacles.len());
    for (k, m) in s.moving_obstacles.iter().enumerate() {
        let f = format!("moving_obstacles[{k}]");
        ranges::name(&format!("{f}.name"), &m.name)?;
        if !taken.insert(m.name.as_str()) {
            return Err((
                format!("{f}.name"),
                format!(
                    "= \"{}\": must differ from every obstacle, moving obstacle, drone and room side (`floor`, `wall_x_min`, ...): collision reports name it",
                    m.name
                ),
            ));
        }
        coordinates(&format!("{f}.center"), &m.center)?;
        for i in 0..3 {
            let field = format!("{f}.half_extents[{i}]");
            positive_up_to(&field, m.half_extents[i], ranges::MAX_ROOM_EXTENT_M, "m")?;
        }
        match &m.motion {
            Motion::Loop { waypoints, .. } => {
                let count = waypoints.len();
                count_within(
                    &format!("{f}.motion.waypoints (count)"),
                    count,
                    (1, ranges::MAX_LOOP_WAYPOINTS),
                )?;
                for (j, w) in waypoints.iter().enumerate() {
                    coordinates(&format!("{f}.motion.waypoints[{j}]"), w)?;
                }
            }
            Motion::Bounce { min, max, .. } => {
                coordinates(&format!("{f}.motion.min"), min)?;
                coordinates(&format!("{f}.motion.max"), max)?;
            }
            Motion::Circle { .. } | Motion::Sine { .. } => {}
        }
        let script = m.script();
        script.validate().map_err(|MotionError::Invalid { field, allowed }| {
            (format!("{f}.{field}"), format!("= {}: must be {allowed}", motion_value(m, field)))
        })?;
        let speed = script.max_speed_mps();
        if speed > ranges::MOVING_OBSTACLE_SPEED_MPS {
            return Err((
                format!("{f}.motion"),
                format!(
                    "= {}: its centre reaches {speed:.3} m/s, more than the {} m/s allowed",
                    motion_text(&m.motion),
                    ranges::MOVING_OBSTACLE_SPEED_MPS
                ),
            ));
        }
        let path = script.swept(0.0, f64::INFINITY);
        let c = ranges::MAX_COORDINATE_M;
        if (0..3).any(|i| path.min[i] < -c || path.max[i] > c) {
            return Err((
                format!("{f}.motion"),
                format!(
                    "= {}: the box's path reaches {} to {}, beyond the {c} m from the origin allowed",
                    motion_text(&m.motion),
                    fmt3(&path.min.into()),
                    fmt3(&path.max.into())
                ),
            ));
        }
        if let ObstaclePrediction::ConstantVelocity { accel_bound_mps2 } = m.prediction {
            let field = format!("{f}.prediction.ConstantVelocity.accel_bound_mps2");
            within(&field, accel_bound_mps2, ranges::PREDICTION_ACCEL_MPS2, "m/s^2")?;
        }
        scripts.push(script);
    }
    Ok(scripts)
}

/// A motion as a scenario file writes it (RON).
fn motion_text(m: &Motion) -> String {
    ron::to_string(m).unwrap_or_else(|_| format!("{m:?}"))
}

/// The value of the field of a moving obstacle that [`MovingBox::validate`] names, as written.
fn motion_value(m: &MovingObstacleSpec, field: &str) -> String {
    match (&m.motion, field) {
        (_, "center") => fmt3(&m.center),
        (_, "half_extents") => fmt3(&m.half_extents),
        (Motion::Bounce { velocity_mps, .. }, "motion.velocity_mps") => fmt3(velocity_mps),
        (Motion::Bounce { min, max, .. }, _) => format!("{} / {}", fmt3(min), fmt3(max)),
        (Motion::Loop { waypoints, .. }, "motion.waypoints") => ron::to_string(waypoints).unwrap_or_default(),
        (Motion::Loop { speed_mps, .. }, _) => speed_mps.to_string(),
        (Motion::Circle { radius_m, .. }, "motion.radius_m") => radius_m.to_string(),
        (Motion::Circle { period_s, .. } | Motion::Sine { period_s, .. }, "motion.period_s") => {
            period_s.to_string()
        }
        (Motion::Circle { phase_rad, .. } | Motion::Sine { phase_rad, .. }, "motion.phase_rad") => {
            phase_rad.to_string()
        }
        (Motion::Sine { amplitude_m, .. }, _) => fmt3(amplitude_m),
        (Motion::Circle { .. }, _) => motion_text(&m.motion),
    }
}

/// Where a sphere of `radius` at `p` comes too close to a moving box at `t = 0`, if anywhere;
/// `what` says where the radius comes from.
fn moving_start_problem(moving: &[MovingBox], p: &Vec3, radius: f64, what: &str) -> Option<String> {
    moving.iter().find_map(|m| {
        let gap = m.aabb_at(0.0).distance(&(*p).into());
        if gap <= 0.0 {
            Some(format!("= {}: inside moving obstacle `{}` at t = 0 ({what})", fmt3(p), m.name))
        } else if gap < radius {
            Some(format!(
                "= {}: {gap:.4} m from moving obstacle `{}` at t = 0, closer than the {radius:.4} m it needs ({what})",
                fmt3(p),
                m.name
            ))
        } else {
            None
        }
    })
}

/// The vehicle's hover thrust with the scenario's gravity (which overrides the vehicle file's)
/// inside its motor bounds.
fn vehicle_under_gravity(s: &Scenario, k: usize, v: &VehicleParams) -> Result<(), Invalid> {
    let Some(g) = s.gravity_mps2 else { return Ok(()) };
    let hover = v.mass_kg * g / 4.0;
    if hover > v.motor_thrust_min_n && hover < v.motor_thrust_max_n {
        return Ok(());
    }
    Err((
        "gravity_mps2".into(),
        format!(
            "= {g}: drone `drones[{k}]` ({}) would need {hover:.4} N per motor to hover (m g / 4), outside its motor thrust bounds ({}, {}) N",
            s.drones[k].name, v.motor_thrust_min_n, v.motor_thrust_max_n
        ),
    ))
}

fn mission(
    s: &Scenario,
    space: Option<&FreeSpace>,
    f: &str,
    m: &MissionSpec,
    r: f64,
    hold: f64,
    why: &str,
) -> Result<(), Invalid> {
    let diag = room_diagonal(s);
    match m {
        MissionSpec::Waypoints(w) => {
            let f = format!("{f}.mission.Waypoints");
            if let Some(v) = w.max_speed_mps {
                within(&format!("{f}.max_speed_mps"), v, ranges::SPEED_MPS, "m/s")?;
            }
            positive_up_to(&format!("{f}.goal_radius_m"), w.goal_radius_m, diag, "m (the room's diagonal)")?;
            count_within(&format!("{f}.waypoints (count)"), w.waypoints.len(), (1, 100_000))?;
            for (j, wp) in w.waypoints.iter().enumerate() {
                let f = format!("{f}.waypoints[{j}]");
                coordinates(&format!("{f}.position"), &wp.position)?;
                if let Some(y) = wp.yaw_rad {
                    within(&format!("{f}.yaw_rad"), y, (-PI, PI), "rad")?;
                }
                within(&format!("{f}.hold_s"), wp.hold_s, ranges::HOLD_S, "s")?;
                if let Some(problem) = placement_problem(space, &wp.position, hold, why) {
                    return Err((format!("{f}.position"), problem));
                }
            }
        }
        MissionSpec::PlanTo(p) => {
            let f = format!("{f}.mission.PlanTo");
            coordinates(&format!("{f}.goal"), &p.goal)?;
            let margin = s.planner.safety_margin_m;
            let why = format!("the vehicle's radius {r} m plus the planner's margin {margin} m");
            if let Some(problem) = placement_problem(space, &p.goal, r + margin, &why) {
                return Err((format!("{f}.goal"), problem));
            }
            positive_up_to(&format!("{f}.goal_radius_m"), p.goal_radius_m, diag, "m (the room's diagonal)")?;
            within(&format!("{f}.hold_s"), p.hold_s, ranges::HOLD_S, "s")?;
            within(&format!("{f}.max_speed_mps"), p.max_speed_mps, ranges::SPEED_MPS, "m/s")?;
            if let Some(a) = p.max_accel_mps2 {
                within(&format!("{f}.max_accel_mps2"), a, ranges::ACCEL_MPS2, "m/s^2")?;
            }
        }
    }
    Ok(())
}

/// Disturbances within a fraction of the weakest vehicle's weight and control authority.
fn disturbance(s: &Scenario, vehicles: &[VehicleParams]) -> Result<(), Invalid> {
    let d = &s.disturbance;
    finite3("disturbance.wind_force_n", &d.wind_force_n)?;
    finite3("disturbance.force_box_n", &d.force_box_n)?;
    finite3("disturbance.torque_box_nm", &d.torque_box_nm)?;
    let weight = |v: &VehicleParams| v.mass_kg * s.gravity_mps2.unwrap_or(v.gravity_mps2);
    let authority = |v: &VehicleParams| v.lever_m() * 2.0 * (v.motor_thrust_max_n - v.motor_thrust_min_n);
    let max_force = vehicles.iter().map(weight).fold(f64::INFINITY, f64::min) * ranges::MAX_FORCE_OF_WEIGHT;
    let max_torque =
        vehicles.iter().map(authority).fold(f64::INFINITY, f64::min) * ranges::MAX_TORQUE_OF_AUTHORITY;
    let force_why = format!("N ({} of the lightest drone's weight)", ranges::MAX_FORCE_OF_WEIGHT);
    let torque_why =
        format!("N m ({} of the weakest drone's roll authority)", ranges::MAX_TORQUE_OF_AUTHORITY);
    for i in 0..3 {
        let max_force = (max_force * 1e6).floor() / 1e6;
        let max_torque = (max_torque * 1e9).floor() / 1e9;
        within(&format!("disturbance.force_box_n[{i}]"), d.force_box_n[i], (0.0, max_force), &force_why)?;
        within(
            &format!("disturbance.wind_force_n[{i}]"),
            d.wind_force_n[i],
            (-max_force, max_force),
            &force_why,
        )?;
        within(
            &format!("disturbance.torque_box_nm[{i}]"),
            d.torque_box_nm[i],
            (0.0, max_torque),
            &torque_why,
        )?;
    }
    Ok(())
}

fn planner(s: &Scenario) -> Result<(), Invalid> {
    let p = &s.planner;
    count_within("planner.replan_every_steps", p.replan_every_steps, ranges::REPLAN_EVERY_STEPS)?;
    count_within("planner.iterations", p.iterations, ranges::PLANNER_ITERATIONS)?;
    count_within("planner.warm_iterations", p.warm_iterations, ranges::PLANNER_ITERATIONS)?;
    within("planner.safety_margin_m", p.safety_margin_m, ranges::CLEARANCE_M, "m")?;
    within("planner.goal_bias", p.goal_bias, ranges::GOAL_BIAS, "")?;
    within("planner.moving_lookahead_s", p.moving_lookahead_s, ranges::PLANNER_LOOKAHEAD_S, "s")?;
    let diag = room_diagonal(s);
    if let Some(r) = p.range_m {
        positive_up_to("planner.range_m", r, diag, "m (the room's diagonal)")?;
    }
    positive_up_to("planner.max_tracking_error_m", p.max_tracking_error_m, diag, "m (the room's diagonal)")
}

fn filter(f: &FilterSpec) -> Result<(), Invalid> {
    count_within("filter.horizon_steps", f.horizon_steps, ranges::HORIZON_STEPS)?;
    if let FilterCostSpec::MultiStep { steps, decay } = f.cost {
        count_within("filter.cost.MultiStep.steps", steps, (1, f.horizon_steps))?;
        positive_up_to("filter.cost.MultiStep.decay", decay, 1.0, "")?;
    }
    if let Some(b) = f.body_rate_bound_radps {
        for (i, v) in b.iter().enumerate() {
            within(&format!("filter.body_rate_bound_radps[{i}]"), *v, ranges::BODY_RATE_RADPS, "rad/s")?;
        }
    }
    if let Some(b) = f.velocity_bound_mps {
        for (i, v) in b.iter().enumerate() {
            within(&format!("filter.velocity_bound_mps[{i}]"), *v, ranges::SPEED_MPS, "m/s")?;
        }
    }
    within("filter.clearance_m", f.clearance_m, ranges::CLEARANCE_M, "m")?;
    within("filter.angle_margin_rad", f.angle_margin_rad, ranges::ANGLE_MARGIN_RAD, "rad")?;
    let t = &f.terminal;
    for (i, v) in t.speed_mps.iter().enumerate() {
        within(&format!("filter.terminal.speed_mps[{i}]"), *v, ranges::SPEED_MPS, "m/s")?;
    }
    for (i, v) in t.tilt_rad.iter().enumerate() {
        within(&format!("filter.terminal.tilt_rad[{i}]"), *v, (1e-6, FRAC_PI_2), "rad")?;
    }
    if let Some(y) = t.yaw_rad {
        within("filter.terminal.yaw_rad", y, (1e-6, PI), "rad")?;
    }
    for (i, v) in t.body_rate_radps.iter().enumerate() {
        within(&format!("filter.terminal.body_rate_radps[{i}]"), *v, ranges::BODY_RATE_RADPS, "rad/s")?;
    }
    count_within("filter.terminal.braking_steps", t.braking_steps, ranges::BRAKING_STEPS)?;
    for (i, v) in t.braking_q.iter().enumerate() {
        within(&format!("filter.terminal.braking_q[{i}]"), *v, (0.0, ranges::MAX_LQR_WEIGHT), "")?;
    }
    positive_up_to("filter.terminal.braking_r", t.braking_r, ranges::MAX_LQR_WEIGHT, "1/N^2")?;
    if f.moving_lookahead_s != f64::INFINITY {
        within("filter.moving_lookahead_s", f.moving_lookahead_s, ranges::MOVING_LOOKAHEAD_S, "s (or inf)")?;
    }
    within(
        "filter.tightened_retry",
        f.tightened_retry,
        ranges::TIGHTENED_RETRY,
        "of each bound's half width",
    )?;
    within("filter.tail_weight", f.tail_weight, ranges::TAIL_WEIGHT, "")
}
