//! The physical ranges a scenario's numbers must lie in, and the checks that name the field.
//!
//! Every range is chosen so that an accepted scenario means something for a drone of the
//! Crazyflie's class (or one a few hundred times heavier) and runs to its end in bounded time:
//! the number of control steps, obstacles, drones and planner iterations are all capped, and so
//! are the sizes that the planner's grid and the filter's corridors scale with.

/// A field path and what is wrong with its value.
pub type Invalid = (String, String);

/// Room and obstacle coordinates: within this distance of the origin \[m\].
pub const MAX_COORDINATE_M: f64 = 1.0e4;
/// The room's extent along each axis \[m\] (a hall, not a city: the planner's steering range
/// and grid scale with it).
pub const MAX_ROOM_EXTENT_M: f64 = 1000.0;
/// Simulated time \[s\] (a day).
pub const MAX_DURATION_S: f64 = 86_400.0;
/// Control rates \[Hz\]: the filter's model and the plant's substeps hold from 1 Hz to 10 kHz.
pub const CONTROL_RATE_HZ: (f64, f64) = (1.0, 10_000.0);
/// Control steps of one run (duration x rate): ten million, minutes of wall time bare.
pub const MAX_STEPS: f64 = 1.0e7;
/// Static obstacles of a scenario.
pub const MAX_OBSTACLES: usize = 10_000;
/// Moving obstacles of a scenario: each is a kinematic body moved at every physics substep
/// and a set of constraints in every filter plan.
pub const MAX_MOVING_OBSTACLES: usize = 256;
/// Corners of a moving obstacle's `Loop` (its position is looked up along them every substep).
pub const MAX_LOOP_WAYPOINTS: usize = 1000;
/// Top speed of a moving obstacle's centre [m/s] (a drone's class: the plant's substeps and the
/// filter's steps resolve it).
pub const MOVING_OBSTACLE_SPEED_MPS: f64 = 30.0;
/// The acceleration bound of a constant-velocity prediction [m/s^2].
pub const PREDICTION_ACCEL_MPS2: (f64, f64) = (0.0, 1000.0);
/// Drones of a scenario.
pub const MAX_DRONES: usize = 256;
/// Length of a name (drone, obstacle, scenario) in characters.
pub const MAX_NAME_CHARS: usize = 64;
/// Gravitational acceleration [m/s^2] (Pluto to well beyond Jupiter).
pub const GRAVITY_MPS2: (f64, f64) = (0.1, 50.0);
/// Speeds of a reference or a bound [m/s].
pub const SPEED_MPS: (f64, f64) = (1.0e-3, 30.0);
/// Accelerations of a reference [m/s^2].
pub const ACCEL_MPS2: (f64, f64) = (1.0e-3, 100.0);
/// Body-rate bounds [rad/s].
pub const BODY_RATE_RADPS: (f64, f64) = (1.0e-3, 100.0);
/// Clearances and margins kept from surfaces \[m\].
pub const CLEARANCE_M: (f64, f64) = (0.0, 1.0);
/// Angle margins inside the filter \[rad\].
pub const ANGLE_MARGIN_RAD: (f64, f64) = (0.0, 0.1);
/// The filter's horizon \[steps\].
pub const HORIZON_STEPS: (usize, usize) = (2, 200);
/// The filter's braking tail after the horizon \[steps\].
pub const BRAKING_STEPS: (usize, usize) = (0, 1000);
/// Largest LQR weight (state or input).
pub const MAX_LQR_WEIGHT: f64 = 1.0e9;
/// Weight of the filter's plan tail (relative to `u(0)`'s, which is one).
pub const TAIL_WEIGHT: (f64, f64) = (0.0, 1.0e6);
/// The filter's tightened retry, a fraction of each bound's half width (0: off).
pub const TIGHTENED_RETRY: (f64, f64) = (0.0, 0.5);
/// The filter's look-ahead past a plan's end for moving obstacles \[s\] (or `inf`).
pub const MOVING_LOOKAHEAD_S: (f64, f64) = (0.0, 3600.0);
/// The wait of a blocked drone before it yields \[s\].
pub const YIELD_AFTER_S: (f64, f64) = (0.02, 60.0);
/// The planner's space-time look-ahead \[s\] (0: off; the check's cost grows with it).
pub const PLANNER_LOOKAHEAD_S: (f64, f64) = (0.0, 60.0);
/// RRT* iterations of one plan.
pub const PLANNER_ITERATIONS: (u64, u64) = (1, 1_000_000);
/// Replanning period \[control steps\].
pub const REPLAN_EVERY_STEPS: (u64, u64) = (1, 1_000_000);
/// Probability of sampling the goal: below one, or the tree never explores.
pub const GOAL_BIAS: (f64, f64) = (0.0, 0.95);
/// Time a drone holds at a waypoint or a goal \[s\].
pub const HOLD_S: (f64, f64) = (0.0, MAX_DURATION_S);
/// The largest disturbance force per axis, as a fraction of the vehicle's weight `m g` (beyond
/// half the weight no quadrotor of this kind stays in the air to be filtered).
pub const MAX_FORCE_OF_WEIGHT: f64 = 0.5;
/// The largest disturbance torque per axis, as a fraction of the vehicle's largest roll moment
/// (`lever x (f_max - f_min)`, two motors against two).
pub const MAX_TORQUE_OF_AUTHORITY: f64 = 0.5;
/// Scene re-publication period \[s\].
pub const SCENE_PERIOD_S: (f64, f64) = (1.0e-3, MAX_DURATION_S);

/// `v` finite.
pub fn finite(field: &str, v: f64) -> Result<(), Invalid> {
    if v.is_finite() { Ok(()) } else { Err((field.to_owned(), format!("= {v}: must be a finite number"))) }
}

/// `v` in `[lo, hi]` (`unit` for the message, e.g. "m").
pub fn within(field: &str, v: f64, (lo, hi): (f64, f64), unit: &str) -> Result<(), Invalid> {
    finite(field, v)?;
    if (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err((field.to_owned(), format!("= {v}: must be in [{lo}, {hi}]{}", unit_suffix(unit))))
    }
}

/// `v` in `(0, hi]`.
pub fn positive_up_to(field: &str, v: f64, hi: f64, unit: &str) -> Result<(), Invalid> {
    finite(field, v)?;
    if v > 0.0 && v <= hi {
        Ok(())
    } else {
        Err((field.to_owned(), format!("= {v}: must be in (0, {hi}]{}", unit_suffix(unit))))
    }
}

/// An integer `v` in `lo..=hi`.
pub fn count_within<T: PartialOrd + std::fmt::Display>(
    field: &str,
    v: T,
    (lo, hi): (T, T),
) -> Result<(), Invalid> {
    if v >= lo && v <= hi {
        Ok(())
    } else {
        Err((field.to_owned(), format!("= {v}: must be in {lo}..={hi}")))
    }
}

fn unit_suffix(unit: &str) -> String {
    if unit.is_empty() { String::new() } else { format!(" {unit}") }
}

/// A name that is safe in a file path, a topic and a one-line summary: 1 to
/// [`MAX_NAME_CHARS`] characters from `A-Z a-z 0-9 _ - .`, not starting with `.`.
pub fn name(field: &str, v: &str) -> Result<(), Invalid> {
    let allowed = |c: char| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.');
    let n = v.chars().count();
    if (1..=MAX_NAME_CHARS).contains(&n) && v.chars().all(allowed) && !v.starts_with('.') {
        Ok(())
    } else {
        Err((
            field.to_owned(),
            format!(
                "= {v:?}: must be 1 to {MAX_NAME_CHARS} characters of A-Z, a-z, 0-9, '_', '-', '.' (not starting with '.'), so that it is safe in file names, log topics and the summary"
            ),
        ))
    }
}
