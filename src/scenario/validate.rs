//! Semantic checks after parsing: each error names the field and what is allowed.

use super::{MissionSpec, Scenario, Vec3};
use safeflight_vehicle::VehicleParams;

type Invalid = (String, String);

fn finite(field: &str, v: f64) -> Result<(), Invalid> {
    if v.is_finite() { Ok(()) } else { Err((field.to_owned(), format!("= {v}: must be a finite number"))) }
}

fn finite3(field: &str, v: &Vec3) -> Result<(), Invalid> {
    for (i, x) in v.iter().enumerate() {
        finite(&format!("{field}[{i}]"), *x)?;
    }
    Ok(())
}

fn positive(field: &str, v: f64) -> Result<(), Invalid> {
    finite(field, v)?;
    if v > 0.0 { Ok(()) } else { Err((field.to_owned(), format!("= {v}: must be > 0"))) }
}

fn non_negative(field: &str, v: f64) -> Result<(), Invalid> {
    finite(field, v)?;
    if v >= 0.0 { Ok(()) } else { Err((field.to_owned(), format!("= {v}: must be >= 0"))) }
}

fn fmt3(v: &Vec3) -> String {
    format!("({}, {}, {})", v[0], v[1], v[2])
}

/// Where a sphere of `radius` at `p` conflicts with the room or an obstacle, if anywhere;
/// `what` says where the radius comes from.
fn placement_problem(s: &Scenario, p: &Vec3, radius: f64, what: &str) -> Option<String> {
    // Validated before: a finite room and obstacles with positive extents.
    let space = crate::app::free_space(s).ok()?;
    let c = space.sphere_conflict(&(*p).into(), radius)?;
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

/// Checks everything that parsing cannot.
pub fn validate(s: &Scenario, vehicles: &[VehicleParams]) -> Result<(), Invalid> {
    if s.name.trim().is_empty() {
        return Err(("name".into(), "must not be empty".into()));
    }
    positive("duration_s", s.duration_s)?;
    positive("control_rate_hz", s.control_rate_hz)?;
    if s.control_rate_hz > 10_000.0 {
        return Err(("control_rate_hz".into(), format!("= {}: must be in (0, 10000]", s.control_rate_hz)));
    }
    if s.physics_substeps == 0 || s.physics_substeps > 1000 {
        return Err(("physics_substeps".into(), format!("= {}: must be in 1..=1000", s.physics_substeps)));
    }
    if let Some(g) = s.gravity_mps2 {
        positive("gravity_mps2", g)?;
    }
    finite3("room.min", &s.room.min)?;
    finite3("room.max", &s.room.max)?;
    for i in 0..3 {
        if s.room.min[i] >= s.room.max[i] {
            return Err((
                format!("room.min[{i}]"),
                format!("= {}: must be < room.max[{i}] = {}", s.room.min[i], s.room.max[i]),
            ));
        }
    }
    for (k, o) in s.obstacles.iter().enumerate() {
        let f = format!("obstacles[{k}]");
        if o.name.trim().is_empty() {
            return Err((format!("{f}.name"), "must not be empty".into()));
        }
        if s.obstacles[..k].iter().any(|p| p.name == o.name) {
            return Err((format!("{f}.name"), format!("= \"{}\": obstacle names must be unique", o.name)));
        }
        finite3(&format!("{f}.center"), &o.center)?;
        for i in 0..3 {
            positive(&format!("{f}.half_extents[{i}]"), o.half_extents[i])?;
        }
    }
    if s.drones.is_empty() {
        return Err(("drones".into(), "must list at least one drone".into()));
    }
    for (k, (d, v)) in s.drones.iter().zip(vehicles).enumerate() {
        let f = format!("drones[{k}]");
        if d.name.trim().is_empty() || d.name.contains(['/', ' ']) {
            return Err((
                format!("{f}.name"),
                format!("= \"{}\": must be non-empty, without spaces or '/'", d.name),
            ));
        }
        if s.drones[..k].iter().any(|p| p.name == d.name) {
            return Err((format!("{f}.name"), format!("= \"{}\": drone names must be unique", d.name)));
        }
        let r = v.collision_radius_m;
        let (hold, why) = hold_radius(s, r);
        finite3(&format!("{f}.start"), &d.start)?;
        finite(&format!("{f}.start_yaw_rad"), d.start_yaw_rad)?;
        if let Some(problem) = placement_problem(s, &d.start, hold, &why) {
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
        match &d.mission {
            MissionSpec::Waypoints(w) => {
                let f = format!("{f}.mission.Waypoints");
                if let Some(v) = w.max_speed_mps {
                    positive(&format!("{f}.max_speed_mps"), v)?;
                }
                positive(&format!("{f}.goal_radius_m"), w.goal_radius_m)?;
                if w.waypoints.is_empty() {
                    return Err((format!("{f}.waypoints"), "must list at least one waypoint".into()));
                }
                for (j, wp) in w.waypoints.iter().enumerate() {
                    let f = format!("{f}.waypoints[{j}]");
                    finite3(&format!("{f}.position"), &wp.position)?;
                    if let Some(y) = wp.yaw_rad {
                        finite(&format!("{f}.yaw_rad"), y)?;
                    }
                    non_negative(&format!("{f}.hold_s"), wp.hold_s)?;
                    if let Some(problem) = placement_problem(s, &wp.position, hold, &why) {
                        return Err((format!("{f}.position"), problem));
                    }
                }
            }
            MissionSpec::PlanTo(p) => {
                let f = format!("{f}.mission.PlanTo");
                finite3(&format!("{f}.goal"), &p.goal)?;
                let why = format!(
                    "the vehicle's radius {r} m plus the planner's margin {} m",
                    s.planner.safety_margin_m
                );
                if let Some(problem) = placement_problem(s, &p.goal, r + s.planner.safety_margin_m, &why) {
                    return Err((format!("{f}.goal"), problem));
                }
                positive(&format!("{f}.goal_radius_m"), p.goal_radius_m)?;
                non_negative(&format!("{f}.hold_s"), p.hold_s)?;
                positive(&format!("{f}.max_speed_mps"), p.max_speed_mps)?;
                if let Some(a) = p.max_accel_mps2 {
                    positive(&format!("{f}.max_accel_mps2"), a)?;
                }
            }
        }
    }
    s.controller.lqr.validate().map_err(|block| {
        (format!("controller.lqr.{block}"), "weights must be finite and >= 0 (motor: > 0)".to_owned())
    })?;
    finite3("disturbance.wind_force_n", &s.disturbance.wind_force_n)?;
    for i in 0..3 {
        non_negative(&format!("disturbance.force_box_n[{i}]"), s.disturbance.force_box_n[i])?;
        non_negative(&format!("disturbance.torque_box_nm[{i}]"), s.disturbance.torque_box_nm[i])?;
    }
    positive("angle_bounds_rad.roll", s.angle_bounds_rad.roll)?;
    positive("angle_bounds_rad.pitch", s.angle_bounds_rad.pitch)?;
    positive("angle_bounds_rad.yaw", s.angle_bounds_rad.yaw)?;
    positive("log.scene_period_s", s.log.scene_period_s)?;
    let p = &s.planner;
    if p.replan_every_steps == 0 {
        return Err(("planner.replan_every_steps".into(), "= 0: must be >= 1".into()));
    }
    if p.iterations == 0 || p.iterations > 10_000_000 {
        return Err(("planner.iterations".into(), format!("= {}: must be in 1..=10000000", p.iterations)));
    }
    if p.warm_iterations == 0 || p.warm_iterations > 10_000_000 {
        return Err((
            "planner.warm_iterations".into(),
            format!("= {}: must be in 1..=10000000", p.warm_iterations),
        ));
    }
    non_negative("planner.safety_margin_m", p.safety_margin_m)?;
    finite("planner.goal_bias", p.goal_bias)?;
    if !(0.0..=1.0).contains(&p.goal_bias) {
        return Err(("planner.goal_bias".into(), format!("= {}: must be in [0, 1]", p.goal_bias)));
    }
    if let Some(r) = p.range_m {
        positive("planner.range_m", r)?;
    }
    positive("planner.max_tracking_error_m", p.max_tracking_error_m)?;
    Ok(())
}
