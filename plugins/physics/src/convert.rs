//! The one boundary between nalgebra (control maths) and glam (rapier, parry).

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use rapier3d_f64::glamx::{DQuat, DVec3};

pub fn to_glam(v: &Vector3<f64>) -> DVec3 {
    DVec3::new(v.x, v.y, v.z)
}

pub fn from_glam(v: DVec3) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

pub fn quat_to_glam(q: &UnitQuaternion<f64>) -> DQuat {
    DQuat::from_xyzw(q.i, q.j, q.k, q.w)
}

pub fn quat_from_glam(q: DQuat) -> UnitQuaternion<f64> {
    UnitQuaternion::new_normalize(Quaternion::new(q.w, q.x, q.y, q.z))
}
