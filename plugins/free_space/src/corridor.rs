//! Convex safe corridors: the polytope of sphere centres around a point that touch nothing.
//!
//! # Construction
//! Given a point `c` (one step of a predicted plan), a radius `R` (the filter's `r_f`) and the
//! obstacles near `c`, [`FreeSpace::corridor`] builds
//!
//! ```text
//! P(c) = { p : n_j'p >= o_j  for each plane j,   p in B(c) }
//! ```
//! - **Planes.** The obstacles are visited nearest first (exact point-box distance, ties by
//!   index). An obstacle `O` already behind a plane, `max_{y in O} n_j'y <= o_j - R`, needs
//!   none. Otherwise, while there are fewer than `max_planes`, it gets the plane through its
//!   closest point `q` to `c` with the normal `n = (c - q) / |c - q|` (for `c` inside `O`, the
//!   face of least penetration), offset `o = n'q + R`.
//! - **Box.** `B(c)` is the room shrunk by `R` intersected with the trust cube `c ± ρ`, where
//!   `ρ` is `trust_radius_m`, lowered below the Chebyshev gap (minus `R`) of every obstacle that
//!   got no plane and is not behind one.
//!
//! # Why every centre in `P(c)` is safe
//! The plane through `q` with normal `n` supports `O` (`q` is the closest point of a convex set
//! to `c`), so `O` lies in `{y : n'y <= n'q}` and any `p` with `n'p >= n'q + R` is at least `R`
//! from `O`; an obstacle behind a plane lies in `{y : n'y <= o_j - R}`, the same argument. Every
//! other obstacle within reach keeps a per-axis gap of at least `R` from the trust cube, and
//! obstacles farther than `R + trust_radius_m` (Chebyshev) from `c` cannot be reached at all;
//! the room's walls are the box. So `P(c)` is a convex subset of the free space of centres.
//! Unlike one box for a whole horizon, it follows the way through diagonal gaps: a gap between
//! two box corners only `2 cm` wider than the sphere leaves a `2 cm` slab, where per-axis
//! inflation closes it.

use crate::aabb::Aabb;
use crate::space::FreeSpace;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// How corridors are built.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CorridorSettings {
    /// Separating planes per corridor at most (the nearest obstacles not already behind one).
    pub max_planes: usize,
    /// Half side of the trust cube around the corridor's point \[m\]: how far a plan may move
    /// from its nominal in one step of the horizon.
    pub trust_radius_m: f64,
}

impl Default for CorridorSettings {
    fn default() -> Self {
        Self { max_planes: 6, trust_radius_m: 0.5 }
    }
}

/// A half-space of centres `normal'p >= offset` \[m\], built against one obstacle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Halfspace {
    /// Unit normal, pointing away from the obstacle.
    pub normal: Vector3<f64>,
    /// Offset \[m\].
    pub offset: f64,
    /// The obstacle it keeps away (index in the scene).
    pub obstacle: u32,
}

impl Halfspace {
    /// `normal'p - offset` \[m\]: >= 0 on the free side.
    pub fn slack(&self, p: &Vector3<f64>) -> f64 {
        self.normal.dot(p) - self.offset
    }
}

/// One corridor: its planes and its box (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct StepCorridor {
    /// The point it was built around \[m\].
    pub center: Vector3<f64>,
    /// The separating planes, nearest obstacle first.
    pub planes: Vec<Halfspace>,
    /// The room shrunk by the radius, intersected with the trust cube (may be empty when the
    /// point lies outside the shrunk room).
    pub bounds: Aabb,
    /// Scratch: candidates with their distances.
    order: Vec<(f64, u32)>,
}

impl Default for StepCorridor {
    fn default() -> Self {
        Self {
            center: Vector3::zeros(),
            planes: Vec::new(),
            bounds: Aabb::point(&Vector3::zeros()),
            order: Vec::new(),
        }
    }
}

impl StepCorridor {
    /// Whether `p` lies in the corridor.
    pub fn contains(&self, p: &Vector3<f64>) -> bool {
        self.bounds.contains(p) && self.planes.iter().all(|h| h.slack(p) >= 0.0)
    }
}

/// The plane that keeps a sphere of `radius` centred near `c` off the box `b`.
fn separating_plane(b: &Aabb, c: &Vector3<f64>, radius: f64, obstacle: u32) -> Halfspace {
    let q = b.closest_point(c);
    let d = (c - q).norm();
    let normal = if d > 1e-9 {
        (c - q) / d
    } else {
        // Inside (or on) the box: the face of least penetration.
        let mut best = (f64::INFINITY, 0, -1.0);
        for a in 0..3 {
            for (depth, sign) in [(c[a] - b.min[a], -1.0), (b.max[a] - c[a], 1.0)] {
                if depth < best.0 {
                    best = (depth, a, sign);
                }
            }
        }
        let mut n = Vector3::zeros();
        n[best.1] = best.2;
        n
    };
    Halfspace { normal, offset: b.support(&normal) + radius, obstacle }
}

impl FreeSpace {
    /// The corridor around `c` \[m\] for spheres of `radius` \[m\], from the obstacles
    /// `candidates` (which must hold every obstacle within Chebyshev distance
    /// `radius + settings.trust_radius_m` of `c`; see [`FreeSpace::candidates`]), into `out`.
    pub fn corridor(
        &self,
        c: &Vector3<f64>,
        radius: f64,
        settings: &CorridorSettings,
        candidates: &[u32],
        out: &mut StepCorridor,
    ) {
        self.corridor_with(c, radius, settings, candidates, &[], out);
    }

    /// [`FreeSpace::corridor`] that also keeps off the boxes `extra` (where moving obstacles
    /// may be at this step); the planes against `extra[j]` name the obstacle
    /// `self.boxes().len() + j`.
    pub fn corridor_with(
        &self,
        c: &Vector3<f64>,
        radius: f64,
        settings: &CorridorSettings,
        candidates: &[u32],
        extra: &[Aabb],
        out: &mut StepCorridor,
    ) {
        let boxes = self.boxes();
        let n_static = boxes.len();
        let get = |i: u32| -> &Aabb {
            let i = i as usize;
            if i < n_static { &boxes[i] } else { &extra[i - n_static] }
        };
        let trust = settings.trust_radius_m.max(0.0);
        out.center = *c;
        out.planes.clear();
        out.order.clear();
        let ids = candidates.iter().copied().chain((0..extra.len()).map(|j| (n_static + j) as u32));
        out.order
            .extend(ids.filter(|&i| get(i).linf_gap(c) < radius + trust).map(|i| (get(i).distance(c), i)));
        out.order.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut rho = trust;
        for &(_, i) in &out.order {
            let b = get(i);
            if out.planes.iter().any(|h| b.support(&h.normal) <= h.offset - radius) {
                continue;
            }
            if out.planes.len() < settings.max_planes {
                out.planes.push(separating_plane(b, c, radius, i));
            } else {
                rho = rho.min(b.linf_gap(c) - radius);
            }
        }
        let rho = rho.max(0.0);
        let room = self.room().aabb().inflated(-radius);
        out.bounds = room.intersection(&Aabb::from_center_half_extents(c, &Vector3::repeat(rho)));
    }
}
