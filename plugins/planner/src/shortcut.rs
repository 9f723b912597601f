//! Deterministic path shortening: greedy vertex reduction plus elastic relaxation.
//!
//! Input: a collision-free polyline (every edge passes [`PlanningWorld::is_segment_valid`]).
//! Output: a collision-free polyline with the same end points that is never longer.
//!
//! 1. *Vertex reduction*: from vertex `i`, jump to the farthest `j > i` whose straight segment
//!    is valid (found by a galloping search, `farthest_visible`).
//! 2. *Subdivision + relaxation*: each edge gets its midpoint, then every interior vertex `v`
//!    between `a` and `b` moves towards its projection `m` on the chord `ab`:
//!    `v' = v + t (m - v)` for the largest `t` in {1, 1/2, 1/4, 1/8} with both new edges valid.
//!    `|a - v| + |v - b|` is convex in `v` and minimal on `ab`, so every accepted move shortens
//!    the path. Moves and shortcuts keep 1 mm of extra clearance. Repeated, this pulls the polyline taut around obstacle corners (the
//!    locally shortest path in its homotopy class), adding vertices only where the path bends.
//!
//! No randomness: the same input gives the same output, bit for bit.

use parry3d_f64::math::Vector;

use crate::world::PlanningWorld;

/// Extra clearance \[m\] kept by moves of the shortener beyond radius + margin, so that the
/// smoothed trajectory's conservative sweep (which pads the radius by the chord sagitta) is not
/// blocked by waypoints that touch an obstacle exactly.
pub(crate) const SHORTEN_CLEARANCE: f64 = 1e-3;

/// The shortener's segment check, counted in `checks`.
fn free(world: &PlanningWorld, a: Vector, b: Vector, checks: &mut u64) -> bool {
    *checks += 1;
    world.segment_valid_radius(a, b, world.inflation() + SHORTEN_CLEARANCE)
}

/// Length of a polyline \[m\].
pub(crate) fn path_length(path: &[Vector]) -> f64 {
    path.windows(2).map(|w| (w[1] - w[0]).length()).sum()
}

/// Greedy vertex reduction (step 1 of the module docs); adds its segment checks to `checks`.
pub(crate) fn reduce_vertices(world: &PlanningWorld, path: &[Vector], checks: &mut u64) -> Vec<Vector> {
    let n = path.len();
    if n <= 2 {
        return path.to_vec();
    }
    let mut out = Vec::with_capacity(n);
    out.push(path[0]);
    let mut i = 0;
    while i < n - 1 {
        i = farthest_visible(world, path, i, checks);
        out.push(path[i]);
    }
    out
}

/// A vertex `j > i` of `path` that `path[i]` sees (free segment), as far along as a galloping
/// search finds: the last vertex if free, else `i + 2, i + 4, i + 8, ...` while free (`i + 1`
/// is always kept), then bisection between the last free and the first blocked one. O(log n) checks per call where a full scan needs O(n); it
/// finds the farthest visible vertex whenever visibility from `path[i]` ends at one vertex (as
/// around convex obstacles), and a nearer one otherwise, which the next rounds can still remove.
fn farthest_visible(world: &PlanningWorld, path: &[Vector], i: usize, checks: &mut u64) -> usize {
    let last = path.len() - 1;
    if free(world, path[i], path[last], checks) {
        return last;
    }
    // `lo` is visible (or the next vertex, always kept), `hi` is blocked.
    let (mut lo, mut hi) = (i + 1, last);
    let mut step = 1;
    while lo + step < hi {
        if !free(world, path[i], path[lo + step], checks) {
            hi = lo + step;
            break;
        }
        lo += step;
        step *= 2;
    }
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if free(world, path[i], path[mid], checks) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

fn relax_sweep(world: &PlanningWorld, path: &mut [Vector], checks: &mut u64) {
    for i in 1..path.len().saturating_sub(1) {
        let (a, v, b) = (path[i - 1], path[i], path[i + 1]);
        let ab = b - a;
        let len2 = ab.length_squared();
        let m = if len2 > 0.0 { a + ab * ((v - a).dot(ab) / len2).clamp(0.0, 1.0) } else { a };
        let mut t = 1.0;
        for _ in 0..4 {
            let cand = v + (m - v) * t;
            if free(world, a, cand, checks) && free(world, cand, b, checks) {
                path[i] = cand;
                break;
            }
            t *= 0.5;
        }
    }
}

fn subdivide(path: &[Vector], min_edge: f64) -> Vec<Vector> {
    let mut out = Vec::with_capacity(path.len() * 2);
    for w in path.windows(2) {
        out.push(w[0]);
        if (w[1] - w[0]).length() > min_edge {
            out.push((w[0] + w[1]) * 0.5);
        }
    }
    if let Some(&last) = path.last() {
        out.push(last);
    }
    out
}

/// Shortens a valid polyline (see the module docs). `rounds` subdivision/relaxation rounds;
/// the segment checks are added to `checks`.
pub(crate) fn shorten(
    world: &PlanningWorld,
    path: &[Vector],
    rounds: usize,
    checks: &mut u64,
) -> Vec<Vector> {
    shorten_reduced(world, reduce_vertices(world, path, checks), rounds, checks)
}

/// [`shorten`] of a path that [`reduce_vertices`] returned: the subdivision/relaxation rounds.
pub(crate) fn shorten_reduced(
    world: &PlanningWorld,
    reduced: Vec<Vector>,
    rounds: usize,
    checks: &mut u64,
) -> Vec<Vector> {
    let mut best = reduced;
    let mut best_len = path_length(&best);
    for _ in 0..rounds {
        let mut p = subdivide(&best, 0.01);
        for _ in 0..3 {
            relax_sweep(world, &mut p, checks);
        }
        let p = reduce_vertices(world, &p, checks);
        let len = path_length(&p);
        if len < best_len {
            let gain = best_len - len;
            best = p;
            best_len = len;
            if gain < 1e-5 {
                break;
            }
        } else {
            break;
        }
    }
    best
}

#[cfg(test)]
mod test {
    use super::*;

    /// The greedy reduction by a full scan from the end (the definition).
    fn reduce_by_scan(world: &PlanningWorld, path: &[Vector], checks: &mut u64) -> Vec<Vector> {
        let n = path.len();
        let mut out = vec![path[0]];
        let mut i = 0;
        while i < n - 1 {
            let mut j = n - 1;
            while j > i + 1 && !free(world, path[i], path[j], checks) {
                j -= 1;
            }
            out.push(path[j]);
            i = j;
        }
        out
    }

    #[test]
    fn galloping_reduction_matches_the_full_scan_around_the_maze_walls() {
        use rand::SeedableRng;
        let world = crate::paper_maze(0.02).unwrap();
        let start = nalgebra::Vector3::from(crate::PAPER_MAZE_START);
        let goal = nalgebra::Vector3::from(crate::PAPER_MAZE_GOAL);
        for seed in 1..=4 {
            let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(seed);
            let settings = crate::PlannerSettings::default().with_budget(crate::Budget::Iterations(300));
            let plan = crate::plan(&world, start, goal, &settings, &mut rng).unwrap();
            // A dense path that bends around both wall edges.
            let path = subdivide(
                &subdivide(&plan.path.iter().map(crate::world::to_glam).collect::<Vec<_>>(), 0.01),
                0.01,
            );
            let (mut fast, mut scan) = (0, 0);
            assert_eq!(reduce_vertices(&world, &path, &mut fast), reduce_by_scan(&world, &path, &mut scan));
            assert!(fast * 2 < scan, "seed {seed}: {fast} checks against {scan} for {} points", path.len());
        }
    }
}
