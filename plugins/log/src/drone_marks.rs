//! What `/scene` draws of each drone: its body (in the drone's own frame, so that it follows
//! `/tf` between scene updates), a marker at its start and at its goal, and its trail.

use crate::foxglove::{
    ArrowPrimitive, Color, CylinderPrimitive, EmptyArray, LinePrimitive, LineType, Pose, Quaternion,
    SpherePrimitive, Vector3,
};
use nalgebra::{UnitQuaternion, Vector3 as NaVector3};

/// Size of a drone's drawn body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DroneBody {
    /// Radius of the sphere the planner and the filter keep clear of obstacles \[m\].
    pub collision_radius_m: f64,
    /// Distance from the centre to a motor \[m\] (X configuration: arms at +/-45 deg).
    pub arm_length_m: f64,
}

/// The region a drone must reach.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GoalRegion {
    /// Centre \[m\], world frame.
    pub center: NaVector3<f64>,
    /// Radius \[m\].
    pub radius_m: f64,
}

/// Diameter of the start marker \[m\].
const START_DIAMETER_M: f64 = 0.06;
/// Diameter of an arm \[m\].
const ARM_DIAMETER_M: f64 = 0.008;
/// Line thickness of a trail \[m\].
const TRAIL_THICKNESS_M: f64 = 0.01;

/// Colour of the drone of list position `index` (trail, arms), from a fixed palette.
pub(crate) fn drone_color(index: usize) -> Color {
    const PALETTE: [[f64; 3]; 6] = [
        [0.12, 0.47, 0.71],
        [1.0, 0.5, 0.05],
        [0.17, 0.63, 0.17],
        [0.84, 0.15, 0.16],
        [0.58, 0.4, 0.74],
        [0.55, 0.34, 0.29],
    ];
    let [r, g, b] = PALETTE[index % PALETTE.len()];
    Color { r, g, b, a: 1.0 }
}

fn translucent(c: Color, a: f64) -> Color {
    Color { a, ..c }
}

/// The body's primitives, in the drone's frame: the collision sphere (translucent), two arms
/// (cylinders along +/-45 deg in the body xy plane) and a heading arrow along body +x.
pub(crate) struct BodyPrimitives {
    pub hull: [SpherePrimitive; 1],
    pub arms: [CylinderPrimitive; 2],
    pub heading: [ArrowPrimitive; 1],
}

impl BodyPrimitives {
    pub fn new(body: &DroneBody, color: Color) -> Self {
        let d = 2.0 * body.collision_radius_m;
        let arm = |yaw_deg: f64| {
            // A cylinder's axis is its z: turn it onto body x, then about z by the arm's angle.
            let q = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw_deg.to_radians())
                * UnitQuaternion::from_euler_angles(0.0, std::f64::consts::FRAC_PI_2, 0.0);
            CylinderPrimitive {
                pose: Pose {
                    position: Vector3::default(),
                    orientation: Quaternion { x: q.i, y: q.j, z: q.k, w: q.w },
                },
                size: Vector3 { x: ARM_DIAMETER_M, y: ARM_DIAMETER_M, z: 2.0 * body.arm_length_m },
                bottom_scale: 1.0,
                top_scale: 1.0,
                color,
            }
        };
        Self {
            hull: [SpherePrimitive {
                pose: Pose::IDENTITY,
                size: Vector3 { x: d, y: d, z: d },
                color: translucent(color, 0.25),
            }],
            arms: [arm(45.0), arm(-45.0)],
            heading: [ArrowPrimitive {
                pose: Pose::IDENTITY,
                shaft_length: body.arm_length_m,
                shaft_diameter: 0.5 * ARM_DIAMETER_M,
                head_length: 0.5 * body.arm_length_m,
                head_diameter: 1.5 * ARM_DIAMETER_M,
                color: Color { r: 0.9, g: 0.1, b: 0.1, a: 1.0 },
            }],
        }
    }
}

/// A sphere of diameter `diameter_m` centred at `center`, world frame.
pub(crate) fn marker_sphere(center: &NaVector3<f64>, diameter_m: f64, color: Color) -> SpherePrimitive {
    SpherePrimitive {
        pose: Pose { position: center.into(), orientation: Quaternion::IDENTITY },
        size: Vector3 { x: diameter_m, y: diameter_m, z: diameter_m },
        color,
    }
}

/// The start marker: a small opaque sphere.
pub(crate) fn start_marker(start: &NaVector3<f64>, color: Color) -> SpherePrimitive {
    marker_sphere(start, START_DIAMETER_M, color)
}

/// The goal marker: a translucent green sphere of the goal region.
pub(crate) fn goal_marker(goal: &GoalRegion) -> SpherePrimitive {
    marker_sphere(&goal.center, 2.0 * goal.radius_m, Color { r: 0.1, g: 0.8, b: 0.2, a: 0.3 })
}

/// The trail: a line strip through `points` (world frame).
pub(crate) fn trail_line(points: &[Vector3], color: Color) -> LinePrimitive<'_> {
    LinePrimitive {
        kind: LineType::LineStrip,
        pose: Pose::IDENTITY,
        thickness: TRAIL_THICKNESS_M,
        scale_invariant: false,
        points,
        color: translucent(color, 0.8),
        colors: EmptyArray,
        indices: EmptyArray,
    }
}

#[cfg(test)]
mod test {
    use super::*;

    #[test]
    fn arms_lie_in_the_body_plane_at_45_degrees() {
        let body =
            BodyPrimitives::new(&DroneBody { collision_radius_m: 0.07, arm_length_m: 0.04 }, drone_color(0));
        for (arm, angle) in body.arms.iter().zip([45.0_f64, -45.0]) {
            let o = &arm.pose.orientation;
            let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(o.w, o.x, o.y, o.z));
            let axis = q * NaVector3::z();
            let want = NaVector3::new(angle.to_radians().cos(), angle.to_radians().sin(), 0.0);
            assert!((axis - want).norm() < 1e-12, "{axis} vs {want}");
            assert!((arm.size.z - 0.08).abs() < 1e-12);
        }
        assert!((body.hull[0].size.x - 0.14).abs() < 1e-12);
    }
}
