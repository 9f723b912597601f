//! The node index against brute force and kiddo's k-d tree, on trees of many shapes.
use std::num::NonZeroUsize;

use kiddo::{MutableKdTree, SquaredEuclidean};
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

/// A point in the paper-maze room, some on a coarse lattice (shared coordinates, as when
/// steering along an axis, and on many cell boundaries) so that only the jitter separates
/// them.
fn point(rng: &mut ChaCha8Rng) -> Vector {
    let v = Vector::new(rng.random::<f64>() * 1.6 - 0.3, rng.random::<f64>() * 1.8 - 0.3, rng.random());
    if rng.random::<f64>() < 0.3 { (v * 4.0).round() / 4.0 } else { v }
}

/// A query: an existing point, a lattice point, a point far outside the room, or a point.
fn query(rng: &mut ChaCha8Rng, points: &[Vector]) -> Vector {
    match rng.random_range(0..10) {
        0 | 1 => points[rng.random_range(0..points.len())],
        2 => (point(rng) * 4.0).round() / 4.0,
        3 => {
            Vector::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5)
                * 40.0
        }
        _ => point(rng),
    }
}

/// The RRT* neighbour count for `n` nodes.
fn k_rrt(n: usize) -> usize {
    (std::f64::consts::E * 4.0 / 3.0 * ((n + 1) as f64).ln()).ceil() as usize
}

/// Checks `k_nearest` and `nearest` at `p` against the brute force, for several `k`.
fn check(index: &mut NodeIndex, points: &[Vector], p: Vector) {
    let n = points.len();
    for k in [0, 1, 2, k_rrt(n).clamp(1, n), n.saturating_sub(1), n, n + 3] {
        let mut got = index.k_nearest(p, k).to_vec();
        got.sort_unstable();
        assert_eq!(got, brute_force(points, p, k), "n {n}, k {k}, p {p:?}");
    }
    assert_eq!(index.nearest(p), brute_force(points, p, 1)[0], "n {n}, p {p:?}");
}

fn index_of(points: &[Vector]) -> NodeIndex {
    let mut index = NodeIndex::new();
    for (i, &q) in points.iter().enumerate() {
        index.add(q, i as u32);
    }
    index
}

#[test]
fn k_nearest_is_the_brute_force_set() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    // Around the first grid and the refits (64, 192, 576, 1728 keys).
    for n in [1, 2, 5, 17, 33, 63, 64, 65, 191, 192, 193, 301, 577, 1200, 1728, 3000] {
        let points: Vec<Vector> = (0..n).map(|_| point(&mut rng)).collect();
        let mut index = index_of(&points);
        for _ in 0..30 {
            let p = query(&mut rng, &points);
            check(&mut index, &points, p);
        }
    }
}

/// As RRT* uses it: queries between adds, the tree growing out of the box the grid was
/// fitted to (keys clamped into its border cells until the next refit).
#[test]
fn interleaved_adds_and_queries_in_a_growing_tree() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut points: Vec<Vector> = Vec::new();
    let mut index = NodeIndex::new();
    for i in 0..900 {
        let reach = 0.05 + 2.0 * i as f64 / 900.0;
        let q = Vector::new(rng.random(), rng.random(), rng.random::<f64>() * 0.5) * reach;
        let q = if rng.random::<f64>() < 0.3 { (q * 8.0).round() / 8.0 } else { q };
        index.add(q, i as u32);
        points.push(q);
        let p = query(&mut rng, &points);
        check(&mut index, &points, p);
    }
}

/// Degenerate boxes: all nodes on an axis-aligned line, in a plane, or at one point.
#[test]
fn degenerate_trees() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let line = |i: usize| Vector::new(0.25, f64::from(i as u32 % 40) * 0.01, 0.5);
    let plane = |i: usize| Vector::new(f64::from(i as u32 % 17) * 0.1, 0.3, f64::from(i as u32 / 17) * 0.05);
    let same = |_: usize| Vector::new(0.1, 0.2, 0.3);
    let shapes: [&dyn Fn(usize) -> Vector; 3] = [&line, &plane, &same];
    for shape in shapes {
        for n in [10, 64, 200, 700] {
            let points: Vec<Vector> = (0..n).map(shape).collect();
            let mut index = index_of(&points);
            for _ in 0..20 {
                let p = query(&mut rng, &points);
                check(&mut index, &points, p);
            }
        }
    }
}

/// The same sets as kiddo's `nearest_n` and the same item as its `nearest_one`, on the same
/// jittered keys.
#[test]
fn same_results_as_kiddo() {
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    for n in [40, 300, 1300] {
        let points: Vec<Vector> = (0..n).map(|_| point(&mut rng)).collect();
        let mut index = index_of(&points);
        let mut tree: MutableKdTree<f64, 3> = MutableKdTree::default();
        for (i, &q) in points.iter().enumerate() {
            tree.add(&(q + jitter(i as u32)).to_array(), i as u32).expect("k-d tree bucket split");
        }
        for _ in 0..100 {
            let p = query(&mut rng, &points);
            let k = k_rrt(n);
            let nk = NonZeroUsize::new(k).expect("k > 0");
            let q = p.to_array();
            let found = tree.query(&q).nearest_n::<SquaredEuclidean<f64>>(nk).unsorted().execute();
            let mut want: Vec<u32> = found.iter().map(|r| r.item).collect();
            want.sort_unstable();
            let mut got = index.k_nearest(p, k).to_vec();
            got.sort_unstable();
            assert_eq!(got, want, "n {n}, p {p:?}");
            let one = tree.query(&q).nearest_one::<SquaredEuclidean<f64>>().execute().item;
            assert_eq!(index.nearest(p), one, "n {n}, p {p:?}");
        }
    }
}

/// A tree packed into a small ball of a large room (as informed sampling packs it), which the
/// grid leaves to the k-d tree, and the growth that crosses from one to the other.
#[test]
fn crowded_trees_are_answered_by_the_tree_with_the_same_neighbours() {
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let mut points: Vec<Vector> = (0..80)
        .map(|_| Vector::new(rng.random::<f64>() * 8.0, rng.random::<f64>() * 8.0, rng.random::<f64>() * 2.0))
        .collect();
    let centre = Vector::new(3.0, 4.0, 1.0);
    let mut index = index_of(&points);
    let mut answered_by_tree = false;
    for i in 0..2000 {
        let p = centre + Vector::new(rng.random(), rng.random(), rng.random()) * 0.05;
        index.add(p, points.len() as u32);
        points.push(p);
        answered_by_tree |= matches!(index.answer(), Answer::Tree(_));
        if i % 97 == 0 {
            let q = if i % 2 == 0 { p } else { query(&mut rng, &points) };
            check(&mut index, &points, q);
        }
    }
    assert!(answered_by_tree, "the packed tree never crowded the grid");
    for _ in 0..50 {
        let q = centre + Vector::new(rng.random(), rng.random(), rng.random()) * 0.06;
        check(&mut index, &points, q);
    }
}
