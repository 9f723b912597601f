//! Bookkeeping of a flight: angle bounds and their violations, the collision policy.

use bevy_ecs::prelude::{Component, Resource};
use nalgebra::Vector3;

/// Angle bounds `|roll| <= roll_rad`, `|pitch| <= pitch_rad`, `|yaw| <= yaw_rad` (the paper's
/// constraint set C: 0.2, 0.05, 0.2 rad).
#[derive(Resource, Clone, Debug, PartialEq)]
pub struct AngleBounds {
    /// Roll bound \[rad\].
    pub roll_rad: f64,
    /// Pitch bound \[rad\].
    pub pitch_rad: f64,
    /// Yaw bound \[rad\].
    pub yaw_rad: f64,
}

impl Default for AngleBounds {
    fn default() -> Self {
        Self { roll_rad: 0.2, pitch_rad: 0.05, yaw_rad: 0.2 }
    }
}

impl AngleBounds {
    /// The bounds as a vector `[roll, pitch, yaw]`.
    pub fn as_vector(&self) -> Vector3<f64> {
        Vector3::new(self.roll_rad, self.pitch_rad, self.yaw_rad)
    }
}

/// What happens when a drone touches something.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CollisionPolicy {
    /// Record it and fly on.
    Continue,
    /// Record it and stop that drone (it is frozen where it hit); the others fly on.
    StopDrone,
    /// Record it and end the run.
    #[default]
    StopRun,
}

/// What was measured of one drone's flight (a drone with it also gets
/// [`crate::ProximityStats`] and [`crate::ProgressStats`]).
#[derive(Component, Clone, Debug, Default, PartialEq)]
#[require(crate::ProximityStats, crate::ProgressStats)]
pub struct FlightStats {
    /// Steps flown.
    pub steps: u64,
    /// Largest `|roll|, |pitch|, |yaw|` \[rad\].
    pub max_abs_angle_rad: Vector3<f64>,
    /// Largest excess over each bound \[rad\] (0 if never exceeded).
    pub max_violation_rad: Vector3<f64>,
    /// Steps at which at least one bound was exceeded.
    pub violation_steps: u64,
    /// Steps at which each bound was exceeded.
    pub violation_steps_per_axis: [u64; 3],
    /// Largest speed [m/s].
    pub max_speed_mps: f64,
    /// Path length flown \[m\].
    pub distance_m: f64,
    /// Collisions already handled by the collision policy.
    pub collisions_seen: usize,
    /// Last position seen \[m\].
    pub last_position: Option<Vector3<f64>>,
}

impl FlightStats {
    /// Accounts one step at state angles `euler` \[rad\], position `p` \[m\] and velocity `v` [m/s].
    pub fn record(&mut self, euler: &Vector3<f64>, p: &Vector3<f64>, v: &Vector3<f64>, bounds: &AngleBounds) {
        self.steps += 1;
        let abs = euler.abs();
        self.max_abs_angle_rad = self.max_abs_angle_rad.sup(&abs);
        let excess = (abs - bounds.as_vector()).map(|e| e.max(0.0));
        self.max_violation_rad = self.max_violation_rad.sup(&excess);
        let mut any = false;
        for i in 0..3 {
            if excess[i] > 0.0 {
                self.violation_steps_per_axis[i] += 1;
                any = true;
            }
        }
        self.violation_steps += u64::from(any);
        self.max_speed_mps = self.max_speed_mps.max(v.norm());
        if let Some(last) = self.last_position {
            self.distance_m += (p - last).norm();
        }
        self.last_position = Some(*p);
    }
}
