//! State samplers: uniform in the free box, and informed (Gammell et al. 2014).
//!
//! Informed sampling: once a solution of cost `c_best` exists, only states `x` with
//! `|x - start| + |x - goal| < c_best` can lie on a better path. They form a prolate
//! hyperspheroid with foci `start`, `goal`, transverse diameter `c_best` and conjugate
//! diameters `sqrt(c_best^2 - c_min^2)`, `c_min = |goal - start|`. A uniform sample of the
//! unit ball is scaled by the semi-axes and rotated so its first axis points from start to
//! goal; samples outside the free box are rejected.

use parry3d_f64::math::Vector;
use rand::{Rng, RngExt};

/// Uniform sample in the axis-aligned box `[lo, hi]`.
pub(crate) fn uniform_in_box<R: Rng + ?Sized>(rng: &mut R, lo: Vector, hi: Vector) -> Vector {
    let u = Vector::new(rng.random::<f64>(), rng.random::<f64>(), rng.random::<f64>());
    lo + (hi - lo) * u
}

/// Uniform sample in the unit ball (rejection from the cube: acceptance pi/6).
fn unit_ball<R: Rng + ?Sized>(rng: &mut R) -> Vector {
    loop {
        let v = uniform_in_box(rng, Vector::splat(-1.0), Vector::splat(1.0));
        if v.length_squared() <= 1.0 {
            return v;
        }
    }
}

/// The prolate hyperspheroid of all states that could improve a path of cost `c_best`.
pub(crate) struct InformedSet {
    centre: Vector,
    axes: [Vector; 3],
    c_min: f64,
}

impl InformedSet {
    pub(crate) fn new(start: Vector, goal: Vector) -> Self {
        let d = goal - start;
        let c_min = d.length();
        let e1 = if c_min > 0.0 { d / c_min } else { Vector::X };
        // Any orthonormal completion: the set is rotationally symmetric about e1.
        let helper = if e1.x.abs() < 0.9 { Vector::X } else { Vector::Y };
        let e2 = e1.cross(helper).normalize();
        let e3 = e1.cross(e2);
        Self { centre: (start + goal) * 0.5, axes: [e1, e2, e3], c_min }
    }

    /// A uniform sample of the informed set of `c_best` inside `[lo, hi]`, or `None` after
    /// `tries` rejected draws.
    pub(crate) fn sample<R: Rng + ?Sized>(
        &self,
        rng: &mut R,
        c_best: f64,
        lo: Vector,
        hi: Vector,
        tries: usize,
    ) -> Option<Vector> {
        let r1 = 0.5 * c_best;
        let r2 = 0.5 * (c_best * c_best - self.c_min * self.c_min).max(0.0).sqrt();
        for _ in 0..tries {
            let u = unit_ball(rng);
            let x = self.centre
                + self.axes[0] * (u.x * r1)
                + self.axes[1] * (u.y * r2)
                + self.axes[2] * (u.z * r2);
            if x.cmpge(lo).all() && x.cmple(hi).all() {
                return Some(x);
            }
        }
        None
    }
}
