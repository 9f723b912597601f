//! Thin wrapper over kiddo's mutable k-d tree: node positions \[m\] -> node index.

use std::num::NonZeroUsize;

use kiddo::{MutableKdTree, SquaredEuclidean};
use parry3d_f64::math::Vector;

/// Deterministic per-item offset in [-1e-9, 1e-9) m per axis (splitmix64 of the index).
fn jitter(item: u32) -> Vector {
    let mut z = u64::from(item).wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut next = || {
        z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut x = z;
        x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        x ^= x >> 31;
        ((x >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2e-9
    };
    Vector::new(next(), next(), next())
}

/// Incremental k-d tree over the RRT* nodes (item = node index).
pub(crate) struct NodeIndex {
    tree: MutableKdTree<f64, 3>,
    scratch: Vec<u32>,
}

impl NodeIndex {
    pub(crate) fn new() -> Self {
        Self { tree: MutableKdTree::default(), scratch: Vec::new() }
    }

    pub(crate) fn add(&mut self, p: Vector, item: u32) {
        // kiddo splits a full bucket on the level's axis and fails if all its points share
        // that coordinate, which happens when steering towards the goal along an axis-aligned
        // line. The key gets a deterministic offset below 1e-9 m per axis (the node keeps its
        // exact position), so neighbour queries are exact up to 2e-9 m.
        let key = (p + jitter(item)).to_array();
        self.tree.add(&key, item).expect("k-d tree bucket split failed");
    }

    /// Index of the nearest node to `p` (the tree must not be empty).
    pub(crate) fn nearest(&self, p: Vector) -> u32 {
        self.tree.query(&p.to_array()).nearest_one::<SquaredEuclidean<f64>>().execute().item
    }

    /// The `k` nearest node indices to `p`, in no particular order.
    pub(crate) fn k_nearest(&mut self, p: Vector, k: usize) -> &[u32] {
        self.scratch.clear();
        if let Some(k) = NonZeroUsize::new(k) {
            let found =
                self.tree.query(&p.to_array()).nearest_n::<SquaredEuclidean<f64>>(k).unsorted().execute();
            self.scratch.extend(found.iter().map(|r| r.item));
        }
        &self.scratch
    }
}

#[cfg(test)]
mod test {
    use rand::rngs::ChaCha8Rng;
    use rand::{RngExt, SeedableRng};

    use super::*;

    /// The definition: all nodes sorted by squared distance of their jittered key (summed in
    /// kiddo's order x, y, z; ties by index), the first `k`.
    fn brute_force(points: &[Vector], p: Vector, k: usize) -> Vec<u32> {
        let mut d: Vec<(f64, u32)> = (0..points.len() as u32)
            .map(|i| {
                let e = p - (points[i as usize] + jitter(i));
                (e.x * e.x + e.y * e.y + e.z * e.z, i)
            })
            .collect();
        d.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut ids: Vec<u32> = d.into_iter().take(k).map(|(_, i)| i).collect();
        ids.sort_unstable();
        ids
    }

    /// A point in the paper-maze room, some on a coarse grid (shared coordinates, as when
    /// steering along an axis) so that only the jitter separates them.
    fn point(rng: &mut ChaCha8Rng) -> Vector {
        let v = Vector::new(rng.random::<f64>() * 1.6 - 0.3, rng.random::<f64>() * 1.8 - 0.3, rng.random());
        if rng.random::<f64>() < 0.3 { (v * 4.0).round() / 4.0 } else { v }
    }

    #[test]
    fn k_nearest_is_the_brute_force_set() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for n in [1, 2, 5, 17, 31, 33, 64, 301, 1200] {
            let points: Vec<Vector> = (0..n).map(|_| point(&mut rng)).collect();
            let mut index = NodeIndex::new();
            for (i, &q) in points.iter().enumerate() {
                index.add(q, i as u32);
            }
            let k_rrt = (std::f64::consts::E * 4.0 / 3.0 * ((n + 1) as f64).ln()).ceil() as usize;
            for _ in 0..30 {
                let p =
                    if rng.random::<f64>() < 0.2 { points[rng.random_range(0..n)] } else { point(&mut rng) };
                for k in [1, 2, k_rrt.clamp(1, n), n] {
                    let mut got = index.k_nearest(p, k).to_vec();
                    got.sort_unstable();
                    assert_eq!(got, brute_force(&points, p, k), "n {n}, k {k}, p {p:?}");
                }
                assert_eq!(index.nearest(p), brute_force(&points, p, 1)[0], "n {n}, p {p:?}");
            }
        }
    }
}
