//! State and input vectors of the 12-state model.

use nalgebra::{SVector, Vector3, Vector4};

/// Number of states of the model.
pub const N_STATES: usize = 12;
/// Number of inputs (motor thrusts) of the model.
pub const N_INPUTS: usize = 4;

/// Full state `[p, v, phi, theta, psi, p, q, r]` (see the crate docs for frames and units).
pub type State = SVector<f64, N_STATES>;
/// Motor thrusts `[f1, f2, f3, f4]` \[N\].
pub type Input = Vector4<f64>;

/// Offsets of the state's blocks.
pub struct StateIndex;

impl StateIndex {
    /// Position x, y, z \[m\], world frame.
    pub const POS: usize = 0;
    /// Velocity [m/s], world frame.
    pub const VEL: usize = 3;
    /// Roll phi \[rad\].
    pub const ROLL: usize = 6;
    /// Pitch theta \[rad\].
    pub const PITCH: usize = 7;
    /// Yaw psi \[rad\].
    pub const YAW: usize = 8;
    /// Body rates p, q, r [rad/s].
    pub const RATES: usize = 9;
}

/// Accessors on a [`State`].
pub trait StateExt {
    /// Position \[m\], world frame.
    fn position(&self) -> Vector3<f64>;
    /// Velocity [m/s], world frame.
    fn velocity(&self) -> Vector3<f64>;
    /// Euler angles `[roll, pitch, yaw]` \[rad\].
    fn euler(&self) -> Vector3<f64>;
    /// Body rates `[p, q, r]` [rad/s].
    fn rates(&self) -> Vector3<f64>;
}

impl StateExt for State {
    fn position(&self) -> Vector3<f64> {
        self.fixed_rows::<3>(StateIndex::POS).into()
    }
    fn velocity(&self) -> Vector3<f64> {
        self.fixed_rows::<3>(StateIndex::VEL).into()
    }
    fn euler(&self) -> Vector3<f64> {
        self.fixed_rows::<3>(StateIndex::ROLL).into()
    }
    fn rates(&self) -> Vector3<f64> {
        self.fixed_rows::<3>(StateIndex::RATES).into()
    }
}

/// Wraps an angle to `(-pi, pi]`.
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let mut w = a.rem_euclid(TAU);
    if w > PI {
        w -= TAU;
    }
    w
}

#[cfg(test)]
mod test {
    use super::wrap_angle;
    use std::f64::consts::PI;

    #[test]
    fn wrap_is_in_half_open_interval() {
        for a in [-7.0, -PI, -1.0, 0.0, 1.0, PI, 4.0, 10.0, 3.0 * PI] {
            let w = wrap_angle(a);
            assert!(w > -PI && w <= PI, "{a} -> {w}");
            assert!(
                ((a - w) / (2.0 * PI)).fract().abs() < 1e-9
                    || ((a - w) / (2.0 * PI)).fract().abs() > 1.0 - 1e-9
            );
        }
        assert_eq!(wrap_angle(-PI), PI);
    }
}
