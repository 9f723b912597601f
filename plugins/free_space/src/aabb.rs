//! Axis-aligned boxes and the exact point-box and segment-box distances.

use nalgebra::Vector3;

/// An axis-aligned box `[min, max]` \[m\], world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Lower corner \[m\].
    pub min: Vector3<f64>,
    /// Upper corner \[m\].
    pub max: Vector3<f64>,
}

impl Aabb {
    /// A box from its corners.
    pub fn new(min: Vector3<f64>, max: Vector3<f64>) -> Self {
        Self { min, max }
    }

    /// A box from its centre and half extents \[m\].
    pub fn from_center_half_extents(center: &Vector3<f64>, half: &Vector3<f64>) -> Self {
        Self { min: center - half, max: center + half }
    }

    /// The degenerate box holding one point.
    pub fn point(p: &Vector3<f64>) -> Self {
        Self { min: *p, max: *p }
    }

    /// The box grown by `d` \[m\] on every side (shrunk for `d < 0`; may become empty).
    pub fn inflated(&self, d: f64) -> Self {
        let e = Vector3::repeat(d);
        Self { min: self.min - e, max: self.max + e }
    }

    /// The box grown by `d[i]` \[m\] on each side along axis `i`.
    pub fn grown(&self, d: &Vector3<f64>) -> Self {
        Self { min: self.min - d, max: self.max + d }
    }

    /// Whether `min > max` on some axis.
    pub fn is_empty(&self) -> bool {
        (0..3).any(|i| self.min[i] > self.max[i])
    }

    /// Whether `p` lies in the closed box.
    pub fn contains(&self, p: &Vector3<f64>) -> bool {
        (0..3).all(|i| p[i] >= self.min[i] && p[i] <= self.max[i])
    }

    /// Whether `p` lies in the open box (strictly inside).
    pub fn contains_strictly(&self, p: &Vector3<f64>) -> bool {
        (0..3).all(|i| p[i] > self.min[i] && p[i] < self.max[i])
    }

    /// Whether the interiors of the two boxes intersect.
    pub fn overlaps(&self, other: &Aabb) -> bool {
        (0..3).all(|i| self.min[i] < other.max[i] && other.min[i] < self.max[i])
    }

    /// The point of the box closest to `p` (`p` itself inside).
    pub fn closest_point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        Vector3::from_fn(|i, _| p[i].clamp(self.min[i], self.max[i]))
    }

    /// Euclidean distance from `p` to the box \[m\] (0 inside).
    pub fn distance(&self, p: &Vector3<f64>) -> f64 {
        self.gaps(p).norm()
    }

    /// Per-axis gaps from `p` to the box, `max(min - p, p - max, 0)` \[m\].
    pub fn gaps(&self, p: &Vector3<f64>) -> Vector3<f64> {
        Vector3::from_fn(|i, _| (self.min[i] - p[i]).max(0.0).max(p[i] - self.max[i]))
    }

    /// Chebyshev (L-infinity) distance from `p` to the box \[m\]: the largest per-axis gap. A
    /// cube of half side `s < gap` around `p` stays `gap - s` away from the box.
    pub fn linf_gap(&self, p: &Vector3<f64>) -> f64 {
        self.gaps(p).max()
    }

    /// Chebyshev distance between two boxes \[m\] (0 when they meet).
    pub fn linf_gap_to_box(&self, other: &Aabb) -> f64 {
        (0..3).map(|i| (other.min[i] - self.max[i]).max(self.min[i] - other.max[i])).fold(0.0, f64::max)
    }

    /// `max_{y in box} n'y`: the support function in direction `n`.
    pub fn support(&self, n: &Vector3<f64>) -> f64 {
        (0..3).map(|i| (n[i] * self.min[i]).max(n[i] * self.max[i])).sum()
    }

    /// The smallest box holding this one and `p`.
    pub fn including(&self, p: &Vector3<f64>) -> Self {
        Self { min: self.min.inf(p), max: self.max.sup(p) }
    }

    /// The intersection (may be empty).
    pub fn intersection(&self, other: &Aabb) -> Self {
        Self { min: self.min.sup(&other.min), max: self.max.inf(&other.max) }
    }
}

/// Whether the exact squared distance \[m^2\] between the segment `a b` and the box `[lo, hi]`
/// is below `r2` (points as `[x, y, z]`, so that glam and nalgebra callers share it).
///
/// `f(t) = sum_j dist_j(a_j + t (b_j - a_j))^2`, `dist_j(x) = max(lo_j - x, 0, x - hi_j)`, is
/// convex and piecewise quadratic in `t in [0, 1]`, with breakpoints where a coordinate
/// crosses a face plane. On each piece the active faces are fixed and the minimiser is in
/// closed form; the minimum over the (at most seven) pieces is the exact distance. The answer
/// is returned as soon as one candidate is below `r2` (the ends first).
#[inline]
pub fn segment_box_closer_than(a: [f64; 3], b: [f64; 3], lo: [f64; 3], hi: [f64; 3], r2: f64) -> bool {
    let d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let f = |t: f64| {
        let mut s = 0.0;
        for j in 0..3 {
            let p = a[j] + d[j] * t;
            let e = (lo[j] - p).max(p - hi[j]).max(0.0);
            s += e * e;
        }
        s
    };
    if f(0.0) < r2 || f(1.0) < r2 {
        return true;
    }
    let mut ts = [0.0f64; 8];
    let mut n = 1;
    for j in 0..3 {
        if d[j] != 0.0 {
            for bound in [lo[j], hi[j]] {
                let t = (bound - a[j]) / d[j];
                if t > 0.0 && t < 1.0 {
                    ts[n] = t;
                    n += 1;
                }
            }
        }
    }
    ts[n] = 1.0;
    n += 1;
    ts[..n].sort_unstable_by(f64::total_cmp);
    for k in 0..n - 1 {
        let (t0, t1) = (ts[k], ts[k + 1]);
        if t1 <= t0 {
            continue;
        }
        let tm = 0.5 * (t0 + t1);
        let (mut num, mut den) = (0.0, 0.0);
        for j in 0..3 {
            let pm = a[j] + d[j] * tm;
            let bound = if pm < lo[j] {
                lo[j]
            } else if pm > hi[j] {
                hi[j]
            } else {
                continue;
            };
            num -= d[j] * (a[j] - bound);
            den += d[j] * d[j];
        }
        let t = if den > 0.0 { (num / den).clamp(t0, t1) } else { t0 };
        if f(t) < r2 {
            return true;
        }
    }
    false
}
