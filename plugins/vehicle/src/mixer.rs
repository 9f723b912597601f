//! The cf2x mixer: motor thrusts to collective thrust and body torques, and back.

use crate::{Input, VehicleParams};
use nalgebra::{Matrix4, Vector3};

/// Linear map between motor thrusts `[f1..f4]` \[N\] and the wrench `[T, tau_x, tau_y, tau_z]`
/// (\[N\], [N m], body frame), with the cf2x signs:
///
/// `T = f1+f2+f3+f4`, `tau_x = l (f1+f2-f3-f4)`, `tau_y = l (-f1+f2+f3-f4)`,
/// `tau_z = c (-f1+f2-f3+f4)` with `l = L/sqrt(2)` and `c = km/kf`.
#[derive(Clone, Debug)]
pub struct Mixer {
    /// Motor thrusts to wrench.
    pub forward: Matrix4<f64>,
    /// Wrench to motor thrusts.
    pub inverse: Matrix4<f64>,
}

impl Mixer {
    /// Builds the mixer of a vehicle.
    pub fn new(params: &VehicleParams) -> Self {
        let l = params.lever_m();
        let c = params.yaw_moment_per_thrust_m();
        #[rustfmt::skip]
        let forward = Matrix4::new(
            1.0, 1.0, 1.0, 1.0,
            l, l, -l, -l,
            -l, l, l, -l,
            -c, c, -c, c,
        );
        let inverse = forward.try_inverse().expect("cf2x mixer is invertible for l, c > 0");
        Self { forward, inverse }
    }

    /// Collective thrust \[N\] and body torques [N m] of the motor thrusts `u`.
    pub fn wrench(&self, u: &Input) -> (f64, Vector3<f64>) {
        let w = self.forward * u;
        (w[0], Vector3::new(w[1], w[2], w[3]))
    }

    /// Motor thrusts \[N\] that produce the collective thrust `thrust` \[N\] and torques `torque` [N m].
    pub fn motor_thrusts(&self, thrust: f64, torque: &Vector3<f64>) -> Input {
        self.inverse * nalgebra::Vector4::new(thrust, torque.x, torque.y, torque.z)
    }
}

#[cfg(test)]
mod test {
    use super::*;

    #[test]
    fn inverse_round_trips_and_signs_follow_cf2x() {
        let m = Mixer::new(&VehicleParams::crazyflie2());
        let u = Input::new(0.05, 0.06, 0.07, 0.08);
        let (t, tau) = m.wrench(&u);
        assert!((t - 0.26).abs() < 1e-12);
        let back = m.motor_thrusts(t, &tau);
        assert!((back - u).norm() < 1e-12);
        // Motors 1 and 2 up, 3 and 4 down: positive roll torque.
        let (_, tau) = m.wrench(&Input::new(0.1, 0.1, 0.0, 0.0));
        assert!(tau.x > 0.0 && tau.y.abs() < 1e-15);
    }
}
