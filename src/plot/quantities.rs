//! The quantities the figures draw, each read from one logged field with its unit: the single
//! place where a figure's series meets the log (and what `tests/plot.rs` checks against it).

use super::data::{DroneData, Series};

/// One logged field against simulation time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trace<'a> {
    /// Topic and field, e.g. `"state.pitch"`.
    pub field: &'static str,
    /// Unit of the values, e.g. `"rad"`.
    pub unit: &'static str,
    /// Time of each sample [s of simulation time].
    pub time_s: &'a [f64],
    /// The values (NaN where a message lacked the field).
    pub values: &'a [f64],
}

/// Which gap of `/<drone>/proximity` (see `safeflight_mission::proximity`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Gap {
    /// `separation_m`: to the nearest other drone's collision sphere (centre distance less both
    /// radii).
    Separation,
    /// `clearance_m`: to the nearest wall, static or moving box (distance less the radius).
    Clearance,
}

/// Which motor command.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Motor {
    /// The controller's (LQR) `u_des`.
    Desired,
    /// The command sent to the plant, `u_safe` (the filter's output, or `u_des` without one).
    Applied,
}

const ANGLES: [(&str, &str); 3] = [("roll", "state.roll"), ("pitch", "state.pitch"), ("yaw", "state.yaw")];
const RATES: [(&str, &str); 3] = [("p", "state.p"), ("q", "state.q"), ("r", "state.r")];
const VELOCITIES: [(&str, &str); 3] = [("vx", "state.vx"), ("vy", "state.vy"), ("vz", "state.vz")];
const REFERENCE_VELOCITIES: [(&str, &str); 3] =
    [("vx", "reference.vx"), ("vy", "reference.vy"), ("vz", "reference.vz")];
const DESIRED: [(&str, &str); 4] =
    [("f1", "u_des.f1"), ("f2", "u_des.f2"), ("f3", "u_des.f3"), ("f4", "u_des.f4")];
const APPLIED: [(&str, &str); 4] =
    [("f1", "u_safe.f1"), ("f2", "u_safe.f2"), ("f3", "u_safe.f3"), ("f4", "u_safe.f4")];

fn trace<'a>(series: &'a Series, (column, field): (&str, &'static str), unit: &'static str) -> Trace<'a> {
    let values = series.column(column).unwrap_or(&[]);
    Trace { field, unit, time_s: &series.time_s[..values.len()], values }
}

impl DroneData {
    /// Roll (0), pitch (1) or yaw (2) \[rad\], ZYX Euler angles of `/<drone>/state`.
    ///
    /// # Panics
    /// If `axis > 2`.
    pub fn attitude(&self, axis: usize) -> Trace<'_> {
        trace(&self.state, ANGLES[axis], "rad")
    }

    /// Body rate p (0), q (1) or r (2) [rad/s] of `/<drone>/state`.
    ///
    /// # Panics
    /// If `axis > 2`.
    pub fn body_rate(&self, axis: usize) -> Trace<'_> {
        trace(&self.state, RATES[axis], "rad/s")
    }

    /// Velocity vx (0), vy (1) or vz (2) [m/s], world frame, of `/<drone>/state`.
    ///
    /// # Panics
    /// If `axis > 2`.
    pub fn velocity(&self, axis: usize) -> Trace<'_> {
        trace(&self.state, VELOCITIES[axis], "m/s")
    }

    /// The reference's (the planned trajectory's) velocity along `axis` [m/s], world frame.
    ///
    /// # Panics
    /// If `axis > 2`.
    pub fn reference_velocity(&self, axis: usize) -> Trace<'_> {
        trace(&self.reference, REFERENCE_VELOCITIES[axis], "m/s")
    }

    /// Thrust of motor `motor` (0..4) \[N\], desired or applied.
    ///
    /// # Panics
    /// If `motor > 3`.
    pub fn motor_thrust(&self, motor: usize, which: Motor) -> Trace<'_> {
        match which {
            Motor::Desired => trace(&self.u_des, DESIRED[motor], "N"),
            Motor::Applied => trace(&self.u_safe, APPLIED[motor], "N"),
        }
    }

    /// A sphere gap of `/<drone>/proximity` \[m\] over time, when the log has it (a drone alone
    /// has no separation; logs before the proximity record have neither).
    pub fn gap(&self, which: Gap) -> Option<Trace<'_>> {
        let series = self.other.get("proximity")?;
        let field = match which {
            Gap::Separation => ("separation_m", "proximity.separation_m"),
            Gap::Clearance => ("clearance_m", "proximity.clearance_m"),
        };
        series.column(field.0)?;
        Some(trace(series, field, "m"))
    }

    /// Positions `[x, y, z]` \[m\], world frame, of `/<drone>/state` with their times \[s\]; finite
    /// samples only.
    pub fn positions(&self) -> (Vec<f64>, Vec<[f64; 3]>) {
        let s = &self.state;
        let (Some(x), Some(y), Some(z)) = (s.column("x"), s.column("y"), s.column("z")) else {
            return (Vec::new(), Vec::new());
        };
        s.time_s
            .iter()
            .zip(x.iter().zip(y).zip(z))
            .map(|(t, ((x, y), z))| (*t, [*x, *y, *z]))
            .filter(|(_, p)| p.iter().all(|v| v.is_finite()))
            .unzip()
    }

    /// Whether the run flew with the safety filter (its `/<drone>/filter` channel is in the log:
    /// a run with `--no-filter` has none).
    pub fn filtered(&self) -> bool {
        self.filter.is_some()
    }
}
