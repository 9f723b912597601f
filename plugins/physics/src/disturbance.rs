//! Bounded random disturbance: force and torque drawn uniformly from a box each control step.

use nalgebra::Vector3;
use rand::{RngExt, SeedableRng, rngs::ChaCha8Rng};

/// The disturbance acting on every drone of a scenario.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DisturbanceSettings {
    /// Half widths of the uniform force box \[N\], world frame.
    pub force_box_n: Vector3<f64>,
    /// Half widths of the uniform torque box [N m], body frame.
    pub torque_box_nm: Vector3<f64>,
    /// Constant wind force \[N\], world frame.
    pub wind_force_n: Vector3<f64>,
}

impl DisturbanceSettings {
    /// Whether any component is non-zero.
    pub fn is_active(&self) -> bool {
        self.force_box_n.norm() > 0.0 || self.torque_box_nm.norm() > 0.0 || self.wind_force_n.norm() > 0.0
    }
}

/// One drone's seeded stream of disturbance samples. Streams of different drones are
/// independent, so adding a drone does not change the others' disturbances.
#[derive(Debug)]
pub struct DisturbanceStream {
    settings: DisturbanceSettings,
    rng: ChaCha8Rng,
}

impl DisturbanceStream {
    /// The stream of drone `drone_index` in a run seeded with `seed`.
    pub fn new(settings: DisturbanceSettings, seed: u64, drone_index: usize) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(0x5afe_f117 + drone_index as u64);
        Self { settings, rng }
    }

    /// Next sample: `(force \[N\] world frame, torque [N m] body frame)`, wind included.
    pub fn sample(&mut self) -> (Vector3<f64>, Vector3<f64>) {
        let mut draw = |half: &Vector3<f64>| {
            Vector3::from_fn(
                |i, _| if half[i] > 0.0 { self.rng.random_range(-half[i]..=half[i]) } else { 0.0 },
            )
        };
        let force = draw(&self.settings.force_box_n) + self.settings.wind_force_n;
        let torque = draw(&self.settings.torque_box_nm);
        (force, torque)
    }
}

#[cfg(test)]
mod test {
    use super::*;

    #[test]
    fn samples_stay_in_the_box_and_repeat_with_the_seed() {
        let s = DisturbanceSettings {
            force_box_n: Vector3::new(0.01, 0.02, 0.0),
            torque_box_nm: Vector3::new(1e-5, 1e-5, 1e-5),
            wind_force_n: Vector3::new(0.0, 0.0, 0.001),
        };
        let mut a = DisturbanceStream::new(s.clone(), 7, 0);
        let mut b = DisturbanceStream::new(s.clone(), 7, 0);
        let mut c = DisturbanceStream::new(s, 7, 1);
        let mut differs = false;
        for _ in 0..1000 {
            let (fa, ta) = a.sample();
            let (fb, tb) = b.sample();
            let (fc, _) = c.sample();
            assert_eq!((fa, ta), (fb, tb));
            differs |= fa != fc;
            assert!(fa.x.abs() <= 0.01 && fa.y.abs() <= 0.02 && fa.z == 0.001);
            assert!(ta.amax() <= 1e-5);
        }
        assert!(differs, "drones must get independent streams");
    }
}
