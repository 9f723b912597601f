//! RRT* (Karaman & Frazzoli 2011) with k-nearest rewiring, informed sampling and shortening.
//!
//! Each iteration samples a state `x` (the goal with probability `goal_bias`; else uniform in
//! the free box, or in the informed set once a solution exists), steers from its nearest node
//! by at most `range`, and, if the new state is admissible:
//!
//! - *choose parent*: among the `k = ceil(k_rrt ln n)` nearest nodes,
//!   `k_rrt = e (1 + 1/d)`, `d = 3`, the one minimising `cost(q) + |q - x_new|` whose edge is
//!   collision-free (candidates checked in that order, lazily);
//! - *rewire*: every neighbour `q` with `cost(x_new) + |x_new - q| < cost(q)` and a free edge
//!   gets `x_new` as parent; the cost change is propagated to all its descendants.
//!
//! The goal is a ball of radius `goal_radius`; a node inside it whose segment to the exact goal
//! is free is a solution, of cost `cost(q) + |q - goal|`, and the returned path ends at the
//! exact goal. Anytime behaviour: whenever the tree's best cost improves by more than
//! `reshorten_gain` (relative) since the last shortening, the tree path is shortened
//! ([`crate::shortcut`] docs) and kept if shorter than the best so far; its cost bounds the
//! informed set. [`plan_warm`] starts with an incumbent (the previous path, shortened) whose cost
//! bounds the informed set from the first iteration. The shortening depends only on the iteration history, so with an iteration
//! budget the returned cost never increases with the number of iterations (same seed).

use std::time::{Duration, Instant};

use nalgebra::Vector3;
use parry3d_f64::math::Vector;
use rand::{Rng, RngExt};

use crate::error::PlanError;
use crate::node_index::NodeIndex;
use crate::sampling::{InformedSet, uniform_in_box};
use crate::shortcut::{path_length, reduce_vertices, shorten, shorten_reduced};
use crate::stats::PlannerStats;
use crate::world::{PlanningWorld, to_glam, to_na};

/// When planning stops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Budget {
    /// A fixed number of sampling iterations: deterministic (same seed, same result).
    Iterations(u64),
    /// A wall-clock budget: for interactive use only, results depend on machine load.
    Time(Duration),
}

/// RRT* settings. Start from [`PlannerSettings::default`] and override fields.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannerSettings {
    /// When to stop (default 3000 iterations).
    pub budget: Budget,
    /// Probability of sampling the goal, in [0, 1] (default 0.05).
    pub goal_bias: f64,
    /// Radius of the goal ball \[m\], > 0 (default 0.05).
    pub goal_radius: f64,
    /// Maximum edge length when steering \[m\]; `None` = 0.2 x room diagonal (as OMPL).
    pub range: Option<f64>,
    /// Sample the informed set once a solution exists (default true).
    pub informed: bool,
    /// Shorten tree paths (vertex reduction + relaxation, default true). Without it the
    /// returned path is the tree path.
    pub shorten: bool,
    /// Relative tree-cost improvement that triggers a new shortening (default 0.005).
    pub reshorten_gain: f64,
}

impl Default for PlannerSettings {
    fn default() -> Self {
        Self {
            budget: Budget::Iterations(3000),
            goal_bias: 0.05,
            goal_radius: 0.05,
            range: None,
            informed: true,
            shorten: true,
            reshorten_gain: 0.005,
        }
    }
}

impl PlannerSettings {
    /// These settings with another budget.
    pub fn with_budget(mut self, budget: Budget) -> Self {
        self.budget = budget;
        self
    }

    fn validate(&self) -> Result<(), PlanError> {
        if !(0.0..=1.0).contains(&self.goal_bias) {
            return Err(PlanError::InvalidSettings("goal_bias must be in [0, 1]"));
        }
        if !(self.goal_radius.is_finite() && self.goal_radius > 0.0) {
            return Err(PlanError::InvalidSettings("goal_radius must be > 0"));
        }
        if let Some(r) = self.range
            && !(r.is_finite() && r > 0.0)
        {
            return Err(PlanError::InvalidSettings("range must be > 0"));
        }
        if !(self.reshorten_gain.is_finite() && self.reshorten_gain >= 0.0) {
            return Err(PlanError::InvalidSettings("reshorten_gain must be >= 0"));
        }
        Ok(())
    }
}

/// A found path.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Waypoints \[m\], world frame, from the start to the exact goal; every edge is free.
    pub path: Vec<Vector3<f64>>,
    /// Path length \[m\].
    pub cost: f64,
    /// What the run did.
    pub stats: PlannerStats,
}

/// The result of [`plan`].
pub type PlanOutcome = Result<Plan, PlanError>;

struct Node {
    pos: Vector,
    parent: u32,
    cost: f64,
    children: Vec<u32>,
}

/// A candidate parent: the cost \[m\] of the new node through it and its index, packed so
/// that the integer order is the order by `(cost.total_cmp, index)`, a total order (indices
/// are distinct) that a plain unstable integer sort reproduces, with cheap comparisons.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
struct Candidate(u128);

impl Candidate {
    /// `f64::total_cmp`'s key (an involution on the bits) moved from `i64` to `u64` order.
    fn order_bits(bits: u64) -> u64 {
        let flip = ((bits as i64 >> 63) as u64) >> 1;
        (bits ^ flip) ^ (1 << 63)
    }

    fn new(cost: f64, id: u32) -> Self {
        Self((u128::from(Self::order_bits(cost.to_bits())) << 32) | u128::from(id))
    }

    /// The cost \[m\], bit for bit as given to [`Candidate::new`].
    fn cost(self) -> f64 {
        let key = (self.0 >> 32) as u64 ^ (1 << 63);
        f64::from_bits(key ^ (((key as i64 >> 63) as u64) >> 1))
    }

    fn id(self) -> u32 {
        self.0 as u32
    }
}

const NO_PARENT: u32 = u32::MAX;
/// With a warm-start incumbent of length `c`, tree paths are shortened once their cost is
/// below `WARM_SHORTEN_SLACK c` (shortening typically gains 5-10 % on a tree path).
const WARM_SHORTEN_SLACK: f64 = 1.15;
/// `e (1 + 1/d)` for d = 3 (OMPL's k-nearest RRT* constant).
const K_RRT: f64 = std::f64::consts::E * (1.0 + 1.0 / 3.0);

struct Tree {
    nodes: Vec<Node>,
    index: NodeIndex,
}

impl Tree {
    fn add(&mut self, pos: Vector, parent: u32, cost: f64) -> u32 {
        let id = self.nodes.len() as u32;
        self.nodes.push(Node { pos, parent, cost, children: Vec::new() });
        if parent != NO_PARENT {
            self.nodes[parent as usize].children.push(id);
        }
        self.index.add(pos, id);
        id
    }

    fn reparent(&mut self, id: u32, new_parent: u32, new_cost: f64, stack: &mut Vec<u32>) {
        let old = self.nodes[id as usize].parent;
        let kids = &mut self.nodes[old as usize].children;
        if let Some(k) = kids.iter().position(|&c| c == id) {
            kids.swap_remove(k);
        }
        self.nodes[new_parent as usize].children.push(id);
        let delta = new_cost - self.nodes[id as usize].cost;
        self.nodes[id as usize].parent = new_parent;
        self.nodes[id as usize].cost = new_cost;
        stack.clear();
        stack.extend_from_slice(&self.nodes[id as usize].children);
        while let Some(c) = stack.pop() {
            let n = &mut self.nodes[c as usize];
            n.cost += delta;
            stack.extend_from_slice(&n.children);
        }
    }

    fn path_to(&self, mut id: u32, goal: Vector) -> Vec<Vector> {
        let mut path = Vec::new();
        if self.nodes[id as usize].pos != goal {
            path.push(goal);
        }
        while id != NO_PARENT {
            path.push(self.nodes[id as usize].pos);
            id = self.nodes[id as usize].parent;
        }
        path.reverse();
        path
    }
}

/// Plans a collision-free path for the robot sphere of `world` from `start` to `goal` \[m\].
///
/// The RNG is borrowed: seed it (`ChaCha8Rng`) for reproducible results. With
/// [`Budget::Iterations`] the same seed and inputs give a bit-identical path.
///
/// Errors: [`PlanError::InvalidStart`] / [`PlanError::InvalidGoal`] with the reason,
/// [`PlanError::NoPathWithinBudget`], [`PlanError::InvalidSettings`].
pub fn plan<R: Rng + ?Sized>(
    world: &PlanningWorld,
    start: Vector3<f64>,
    goal: Vector3<f64>,
    settings: &PlannerSettings,
    rng: &mut R,
) -> PlanOutcome {
    plan_seeded(world, start, goal, settings, &[], rng)
}

/// [`plan`] warm-started from the path being flown, for replanning.
///
/// The seed is `start`, then `previous_path` from its vertex nearest to `start` onwards
/// (from the one after it if that edge is free too), ending at `goal` (appended if the
/// previous path ended elsewhere). If every edge of the seed is collision-free, it is
/// shortened ([`crate::shorten_path`]) and becomes the incumbent solution before the first
/// iteration: its cost bounds the informed sampling from the start, and it is returned unless
/// the search finds a shorter path. So the result is never longer than the seed, and a small
/// budget (a few hundred iterations) suffices. If the seed is blocked (or `previous_path` is
/// empty) this is exactly [`plan`].
///
/// With a seed, [`PlannerStats::first_solution_iteration`] is `Some(0)` and
/// [`PlannerStats::tree_cost`] is the tree's own best (infinite if the tree did not reach the
/// goal). Deterministic like [`plan`].
///
/// ## Performance note
/// About 1-3 ms in release on the paper maze with 300 iterations.
pub fn plan_warm<R: Rng + ?Sized>(
    world: &PlanningWorld,
    start: Vector3<f64>,
    goal: Vector3<f64>,
    settings: &PlannerSettings,
    previous_path: &[Vector3<f64>],
    rng: &mut R,
) -> PlanOutcome {
    plan_seeded(world, start, goal, settings, previous_path, rng)
}

/// The planner's edge check, counted in `checks` (for [`PlannerStats::segment_checks`]).
fn edge_free(world: &PlanningWorld, a: Vector, b: Vector, checks: &mut u64) -> bool {
    *checks += 1;
    world.segment_valid(a, b)
}

/// The collision-free seed of [`plan_warm`] (before shortening), if any; adds its segment
/// checks to `checks`.
fn warm_seed(
    world: &PlanningWorld,
    start: Vector,
    goal: Vector,
    previous: &[Vector3<f64>],
    checks: &mut u64,
) -> Option<Vec<Vector>> {
    let prev: Vec<Vector> = previous.iter().map(to_glam).collect();
    let nearest = (0..prev.len())
        .min_by(|&a, &b| (prev[a] - start).length_squared().total_cmp(&(prev[b] - start).length_squared()))?;
    let mut from = nearest;
    if from + 1 < prev.len() && edge_free(world, start, prev[from + 1], checks) {
        from += 1;
    }
    let mut seed = vec![start];
    seed.extend(prev[from..].iter().copied().filter(|p| (*p - start).length() > 1e-12));
    if seed.last().is_none_or(|p| (*p - goal).length() > 1e-12) {
        seed.push(goal);
    }
    seed.windows(2).all(|e| edge_free(world, e[0], e[1], checks)).then_some(seed)
}

/// [`plan_warm`] from a start that may lie inside the margin: RRT* plans from the end of the
/// way out ([`PlanningWorld::escape_from_margin`]), and the way out comes first in the path.
fn plan_seeded<R: Rng + ?Sized>(
    world: &PlanningWorld,
    start: Vector3<f64>,
    goal: Vector3<f64>,
    settings: &PlannerSettings,
    previous_path: &[Vector3<f64>],
    rng: &mut R,
) -> PlanOutcome {
    settings.validate()?;
    let Some(way) = world.escape_from_margin(to_glam(&start)).map_err(PlanError::InvalidStart)? else {
        return plan_from(world, start, goal, settings, previous_path, rng);
    };
    let root = way[way.len() - 1];
    let mut found = plan_from(world, to_na(root), goal, settings, previous_path, rng)?;
    let lead = path_length(&way);
    found.path.splice(0..0, way[..way.len() - 1].iter().map(|p| to_na(*p)));
    found.cost += lead;
    found.stats.final_cost += lead;
    Ok(found)
}

fn plan_from<R: Rng + ?Sized>(
    world: &PlanningWorld,
    start: Vector3<f64>,
    goal: Vector3<f64>,
    settings: &PlannerSettings,
    previous_path: &[Vector3<f64>],
    rng: &mut R,
) -> PlanOutcome {
    let t0 = Instant::now();
    let checks0 = world.collision_checks();
    settings.validate()?;
    let (start, goal) = (to_glam(&start), to_glam(&goal));
    world.point_valid(start).map_err(PlanError::InvalidStart)?;
    world.point_valid(goal).map_err(PlanError::InvalidGoal)?;

    let (lo, hi) = world.free_box();
    let (lo, hi) = (to_glam(&lo), to_glam(&hi));
    let range = settings.range.unwrap_or(0.2 * world.room_diagonal());
    let informed = InformedSet::new(start, goal);
    let mut tree = Tree { nodes: Vec::new(), index: NodeIndex::new() };
    tree.add(start, NO_PARENT, 0.0);

    let mut stats = PlannerStats::default();
    let mut segment_checks: u64 = 0;
    let mut goal_nodes: Vec<u32> = Vec::new();
    let mut best_tree: Option<(u32, f64)> = None;
    let mut last_shortened_cost = f64::INFINITY;
    let mut best_path: Option<(Vec<Vector>, f64)> = None;
    // The last tree path shortened, after vertex reduction.
    let mut last_reduced: Vec<Vector> = Vec::new();
    if let Some(seed) = warm_seed(world, start, goal, previous_path, &mut segment_checks) {
        let p = if settings.shorten { shorten(world, &seed, 8, &mut segment_checks) } else { seed };
        let len = path_length(&p);
        // Tree paths much longer than the incumbent are not worth shortening.
        last_shortened_cost = len * WARM_SHORTEN_SLACK;
        best_path = Some((p, len));
        stats.first_solution_iteration = Some(0);
        stats.time_to_first_solution = Some(t0.elapsed());
    }
    let mut candidates: Vec<Candidate> = Vec::new();
    let mut stack: Vec<u32> = Vec::new();
    let mut iterations: u64 = 0;

    let try_goal = |tree: &Tree, id: u32, goal_nodes: &mut Vec<u32>, checks: &mut u64| {
        let p = tree.nodes[id as usize].pos;
        if (p - goal).length() <= settings.goal_radius && edge_free(world, p, goal, checks) {
            goal_nodes.push(id);
        }
    };
    // A start inside the goal ball is a solution already.
    try_goal(&tree, 0, &mut goal_nodes, &mut segment_checks);

    loop {
        let done = match settings.budget {
            Budget::Iterations(n) => iterations >= n,
            Budget::Time(d) => t0.elapsed() >= d,
        };
        if done {
            break;
        }
        iterations += 1;
        'sample: {
            // Sample.
            let c_best = best_path.as_ref().map(|(_, l)| *l);
            let x = if rng.random::<f64>() < settings.goal_bias {
                goal
            } else {
                match c_best {
                    Some(c) if settings.informed => {
                        informed.sample(rng, c, lo, hi, 64).unwrap_or_else(|| uniform_in_box(rng, lo, hi))
                    }
                    _ => uniform_in_box(rng, lo, hi),
                }
            };

            // Steer.
            let near = tree.index.nearest(x);
            let near_pos = tree.nodes[near as usize].pos;
            let d = (x - near_pos).length();
            if d < 1e-9 {
                break 'sample;
            }
            let new = if d > range { near_pos + (x - near_pos) * (range / d) } else { x };
            if world.point_valid(new).is_err() {
                break 'sample;
            }

            // Choose parent among the k nearest.
            let n = tree.nodes.len();
            let k = ((K_RRT * ((n + 1) as f64).ln()).ceil() as usize).clamp(1, n);
            candidates.clear();
            let mut has_near = false;
            for &q in tree.index.k_nearest(new, k) {
                has_near |= q == near;
                let node = &tree.nodes[q as usize];
                candidates.push(Candidate::new(node.cost + (node.pos - new).length(), q));
            }
            if !has_near {
                candidates
                    .push(Candidate::new(tree.nodes[near as usize].cost + (near_pos - new).length(), near));
            }
            // By cost, then index.
            candidates.sort_unstable();
            let Some(chosen) = candidates
                .iter()
                .position(|c| edge_free(world, tree.nodes[c.id() as usize].pos, new, &mut segment_checks))
            else {
                break 'sample;
            };
            let (new_cost, parent) = (candidates[chosen].cost(), candidates[chosen].id());
            let id = tree.add(new, parent, new_cost);

            // Rewire the other neighbours through the new node.
            for q in candidates.iter().skip(chosen + 1).chain(&candidates[..chosen]).map(|c| c.id()) {
                let qpos = tree.nodes[q as usize].pos;
                let via = new_cost + (qpos - new).length();
                if via < tree.nodes[q as usize].cost && edge_free(world, new, qpos, &mut segment_checks) {
                    tree.reparent(q, id, via, &mut stack);
                }
            }
            try_goal(&tree, id, &mut goal_nodes, &mut segment_checks);
        }
        // Best solution in the tree (costs move when rewiring) and anytime shortening.
        best_tree = goal_nodes
            .iter()
            .map(|&g| (g, tree.nodes[g as usize].cost + (tree.nodes[g as usize].pos - goal).length()))
            .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
        if let Some((g, c)) = best_tree {
            if stats.first_solution_iteration.is_none() {
                stats.first_solution_iteration = Some(iterations);
                stats.time_to_first_solution = Some(t0.elapsed());
            }
            if c < last_shortened_cost * (1.0 - settings.reshorten_gain) {
                last_shortened_cost = c;
                let raw = tree.path_to(g, goal);
                let p = if settings.shorten {
                    let reduced = reduce_vertices(world, &raw, &mut segment_checks);
                    // The same reduced path shortens to the same result, a candidate already.
                    (reduced != last_reduced).then(|| {
                        stats.shortenings += 1;
                        last_reduced.clone_from(&reduced);
                        shorten_reduced(world, reduced, 8, &mut segment_checks)
                    })
                } else {
                    Some(raw)
                };
                if let Some(p) = p {
                    let len = path_length(&p);
                    if best_path.as_ref().is_none_or(|(_, l)| len < *l) {
                        best_path = Some((p, len));
                    }
                }
            }
        }
    }

    stats.iterations = iterations;
    stats.tree_size = tree.nodes.len();
    stats.tree_cost = best_tree.map_or(f64::INFINITY, |(_, c)| c);
    stats.collision_checks = world.collision_checks() - checks0;
    stats.segment_checks = segment_checks;
    stats.planning_time = t0.elapsed();
    match best_path {
        Some((p, len)) => {
            stats.final_cost = len;
            Ok(Plan { path: p.into_iter().map(to_na).collect(), cost: len, stats })
        }
        None => Err(PlanError::NoPathWithinBudget { iterations, tree_size: tree.nodes.len() }),
    }
}

#[cfg(test)]
mod test {
    use rand::rngs::ChaCha8Rng;
    use rand::{RngExt, SeedableRng};

    use super::Candidate;

    #[test]
    fn candidates_sort_by_total_cmp_cost_then_index_and_keep_their_bits() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let special = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MIN_POSITIVE,
            5e-324,
            f64::NAN,
            -f64::NAN,
        ];
        for round in 0..200 {
            let n = 1 + round % 40;
            let pairs: Vec<(f64, u32)> = (0..n)
                .map(|_| {
                    let c = if rng.random::<f64>() < 0.2 {
                        special[rng.random_range(0..special.len())]
                    } else {
                        // Few distinct costs, so that the index often breaks the tie.
                        (rng.random_range(-3..8) as f64) * 0.37
                    };
                    (c, rng.random_range(0..50))
                })
                .collect();
            let mut expected = pairs.clone();
            expected.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let mut packed: Vec<Candidate> = pairs.iter().map(|&(c, q)| Candidate::new(c, q)).collect();
            packed.sort_unstable();
            let unpacked: Vec<(u64, u32)> = packed.iter().map(|c| (c.cost().to_bits(), c.id())).collect();
            let expected: Vec<(u64, u32)> = expected.iter().map(|&(c, q)| (c.to_bits(), q)).collect();
            assert_eq!(unpacked, expected);
        }
    }
}
