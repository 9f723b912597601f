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
