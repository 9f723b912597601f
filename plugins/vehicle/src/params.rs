//! Vehicle parameters, loaded from a RON file (`assets/vehicles/*.ron`).

use serde::{Deserialize, Serialize};

/// Physical parameters of an X-configuration quadrotor.
///
/// Every field carries its unit in its name. Validate with [`VehicleParams::validate`] after
/// loading: a non-positive mass or inertia, or inconsistent thrust bounds, are errors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleParams {
    /// Human-readable name, e.g. `"Crazyflie 2.0 (cf2x)"`.
    pub name: String,
    /// Where the numbers come from.
    #[serde(default)]
    pub source: String,
    /// Mass \[kg\].
    pub mass_kg: f64,
    /// Principal moments of inertia `[Ixx, Iyy, Izz]` [kg m^2], body frame.
    pub inertia_kg_m2: [f64; 3],
    /// Distance from the centre to each motor \[m\].
    pub arm_length_m: f64,
    /// Thrust coefficient kf [N / rpm^2].
    pub thrust_coefficient: f64,
    /// Torque coefficient km [N m / rpm^2]; the yaw moment per newton of thrust is km / kf \[m\].
    pub torque_coefficient: f64,
    /// Smallest thrust one motor can give \[N\].
    pub motor_thrust_min_n: f64,
    /// Largest thrust one motor can give \[N\].
    pub motor_thrust_max_n: f64,
    /// Radius of the sphere used as collision and planning shape \[m\].
    pub collision_radius_m: f64,
    /// Gravitational acceleration [m/s^2], along world -z.
    #[serde(default = "default_gravity")]
    pub gravity_mps2: f64,
}

fn default_gravity() -> f64 {
    9.81
}

/// A parameter outside its allowed range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("vehicle parameter `{field}` = {value}: {allowed}")]
pub struct ParamError {
    /// The offending field.
    pub field: &'static str,
    /// Its value.
    pub value: f64,
    /// What is allowed.
    pub allowed: &'static str,
}

impl VehicleParams {
    /// The Crazyflie 2.0 of safe-control-gym / gym-pybullet-drones (`cf2x.urdf`), the paper's
    /// vehicle. Identical to `assets/vehicles/crazyflie2.ron`.
    pub fn crazyflie2() -> Self {
        Self {
            name: "Crazyflie 2.0 (cf2x)".into(),
            source: "gym-pybullet-drones / safe-control-gym cf2x.urdf".into(),
            mass_kg: 0.027,
            inertia_kg_m2: [1.4e-5, 1.4e-5, 2.17e-5],
            arm_length_m: 0.0397,
            thrust_coefficient: 3.16e-10,
            torque_coefficient: 7.94e-12,
            motor_thrust_min_n: 0.028162,
            motor_thrust_max_n: 0.148341,
            collision_radius_m: 0.07,
            gravity_mps2: 9.81,
        }
    }

    /// Parses a RON vehicle file. Errors carry RON's `line:col` position.
    pub fn from_ron_str(text: &str) -> Result<Self, ron::error::SpannedError> {
        ron::from_str(text)
    }

    /// Checks every field against its allowed range: finite, positive, and within what a
    /// multirotor from a few grams to a few hundred kilograms can have (so that no derived
    /// quantity, e.g. the mixer's inverse, over- or underflows).
    pub fn validate(&self) -> Result<(), ParamError> {
        let within = |field: &'static str, value: f64, lo: f64, hi: f64, allowed: &'static str| {
            if value.is_finite() && value >= lo && value <= hi {
                Ok(())
            } else {
                Err(ParamError { field, value, allowed })
            }
        };
        within("mass_kg", self.mass_kg, 1e-3, 1e3, "must be in [0.001, 1000] kg")?;
        for (i, field) in ["inertia_kg_m2[0]", "inertia_kg_m2[1]", "inertia_kg_m2[2]"].into_iter().enumerate()
        {
            within(field, self.inertia_kg_m2[i], 1e-9, 1e3, "must be in [1e-9, 1000] kg m^2")?;
        }
        within("arm_length_m", self.arm_length_m, 1e-3, 10.0, "must be in [0.001, 10] m")?;
        within("thrust_coefficient", self.thrust_coefficient, 1e-15, 1.0, "must be in [1e-15, 1] N/rpm^2")?;
        within("torque_coefficient", self.torque_coefficient, 1e-18, 1.0, "must be in [1e-18, 1] N m/rpm^2")?;
        let ratio = self.yaw_moment_per_thrust_m();
        if !(ratio.is_finite() && ratio > 1e-6 && ratio <= 1.0) {
            return Err(ParamError {
                field: "torque_coefficient",
                value: self.torque_coefficient,
                allowed: "torque_coefficient / thrust_coefficient (yaw moment per newton) must be in (1e-6, 1] m",
            });
        }
        within("motor_thrust_max_n", self.motor_thrust_max_n, 1e-4, 1e4, "must be in [0.0001, 10000] N")?;
        within("collision_radius_m", self.collision_radius_m, 1e-3, 10.0, "must be in [0.001, 10] m")?;
        within("gravity_mps2", self.gravity_mps2, 0.1, 50.0, "must be in [0.1, 50] m/s^2")?;
        let min = self.motor_thrust_min_n;
        if !(min.is_finite() && min >= 0.0 && min < self.motor_thrust_max_n) {
            return Err(ParamError {
                field: "motor_thrust_min_n",
                value: min,
                allowed: "must be finite, >= 0 and < motor_thrust_max_n",
            });
        }
        let hover = self.hover_thrust_per_motor_n();
        if !(hover > min && hover < self.motor_thrust_max_n) {
            return Err(ParamError {
                field: "mass_kg",
                value: self.mass_kg,
                allowed: "hover thrust m g / 4 must lie strictly inside the motor thrust bounds",
            });
        }
        Ok(())
    }

    /// Thrust per motor that balances gravity, `m g / 4` \[N\].
    pub fn hover_thrust_per_motor_n(&self) -> f64 {
        self.mass_kg * self.gravity_mps2 / 4.0
    }

    /// Roll/pitch lever of each motor, `L / sqrt(2)` \[m\] (X configuration).
    pub fn lever_m(&self) -> f64 {
        self.arm_length_m / std::f64::consts::SQRT_2
    }

    /// Yaw moment per newton of thrust, `km / kf` \[m\].
    pub fn yaw_moment_per_thrust_m(&self) -> f64 {
        self.torque_coefficient / self.thrust_coefficient
    }
}

#[cfg(test)]
mod test {
    use super::*;

    #[test]
    fn crazyflie_is_valid_and_matches_model_md() {
        let p = VehicleParams::crazyflie2();
        p.validate().unwrap();
        assert!((p.hover_thrust_per_motor_n() - 0.06622).abs() < 1e-5);
        assert!((p.lever_m() - 0.028072).abs() < 1e-6);
        assert!((p.yaw_moment_per_thrust_m() - 0.025127).abs() < 1e-6);
    }

    #[test]
    fn asset_file_matches_builtin() {
        let text = include_str!("../../../assets/vehicles/crazyflie2.ron");
        let p = VehicleParams::from_ron_str(text).unwrap();
        assert_eq!(p, VehicleParams::crazyflie2());
    }

    #[test]
    fn bad_values_name_the_field() {
        let mut p = VehicleParams::crazyflie2();
        p.mass_kg = -1.0;
        assert_eq!(p.validate().unwrap_err().field, "mass_kg");
        let mut p = VehicleParams::crazyflie2();
        p.inertia_kg_m2[2] = 0.0;
        assert_eq!(p.validate().unwrap_err().field, "inertia_kg_m2[2]");
        let mut p = VehicleParams::crazyflie2();
        p.arm_length_m = f64::NAN;
        assert_eq!(p.validate().unwrap_err().field, "arm_length_m");
    }
}
