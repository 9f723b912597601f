//! Node positions \[m\] -> node index: a uniform grid over the nodes' keys, searched nearest
//! cells first, for the nearest and the k nearest nodes (replaces kiddo's k-d tree).
//!
//! RRT* asks for `k ~ e (1 + 1/3) ln n` neighbours (15-25 for a few hundred nodes), a large
//! share of a small tree: kiddo spent a third of such a query collecting results, and a linear
//! scan (random order) inserts far more candidates. Here the cells around the query are
//! visited in an order precomputed per octant of the query's cell, sorted by a lower bound on
//! their distance, so the k-best heap fills with near keys and its threshold drops fast; a
//! cell is skipped when its keys' bounding box is no nearer than the threshold, and the
//! search stops at the first cell whose bound is no nearer. Below [`FIRST_GRID`] keys all keys
//! are scanned.
//!
//! The results are those of kiddo's `nearest_one` / `nearest_n` on the same keys, bit for
//! bit: the squared Euclidean distance to the jittered key, summed x, y, z ([`dist2`]); a key
//! is skipped only when a bound that cannot exceed its distance, in floating point too, is no
//! better than the current k-th best. Ties at the k-th distance (two keys exactly as far, which
//! the jitter makes practically impossible) may be broken differently than kiddo did.

use std::collections::BinaryHeap;
use std::num::NonZeroUsize;
use std::sync::LazyLock;

use kiddo::{MutableKdTree, SquaredEuclidean};
use parry3d_f64::math::Vector;

/// Below this many keys there is no grid: the queries scan all keys (cheaper for so few).
const FIRST_GRID: usize = 64;
/// The grid is rebuilt (fitted to the keys' bounding box) when the number of keys reaches
/// this factor times the number at the last build; keys added meanwhile go into the cells of
/// the current grid.
const REBUILD_FACTOR: usize = 3;
/// Target mean number of keys per cell when the grid is (re)built (measured on paper_maze:
/// 2 is best, 1.5 and 3 within 2 M instructions).
const KEYS_PER_CELL: f64 = 2.0;
/// Most cells per axis.
const MAX_DIM: i32 = 48;
/// The grid answers while the mean number of keys in a key's cell (`sum c^2 / n` over the
/// cells) is at most this; above, the keys crowd into few cells (a tree packed into a small
/// informed ellipsoid of a large room, say, which no grid fitted to the room resolves) and the
/// k-d tree answers instead. A random fill at [`KEYS_PER_CELL`] gives about 3; paper_maze's
/// trees stay mostly below 20, the 0.7 m hops of `bench --scaling` in their 8 m room reach
/// 30-500. Chosen by instructions (callgrind) of both: 8, 16, 32, 64, 128 give 913, 904, 898,
/// 898, 898 M for paper_maze and 1825, 1825, 1823, 1820, 1826 M for 16 drones (the grid alone:
/// 896 and 1994 M, kiddo alone: 938 and 1941 M).
const CROWDED: usize = 64;
/// The cells within this Chebyshev radius (in cells) of the query's are visited in a
/// precomputed order, nearest first.
const NEAR: i32 = 2;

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

/// Squared distance \[m^2\] from `q` to `p`, summed x, y, z as kiddo's `SquaredEuclidean`, so
/// that the neighbours are ranked by the same numbers as before.
#[inline(always)]
fn dist2(q: [f64; 3], p: [f64; 3]) -> f64 {
    let (dx, dy, dz) = (q[0] - p[0], q[1] - p[1], q[2] - p[2]);
    dx * dx + dy * dy + dz * dz
}

/// A node's key \[m\] (position plus [`jitter`]) and its item.
#[derive(Clone, Copy)]
struct Key {
    p: [f64; 3],
    item: u32,
}

/// The keys of one grid cell and their bounding box \[m\] (empty: `lo` > `hi`).
struct Cell {
    keys: Vec<Key>,
    lo: [f64; 3],
    hi: [f64; 3],
}

impl Cell {
    fn new() -> Self {
        Self { keys: Vec::new(), lo: [f64::INFINITY; 3], hi: [f64::NEG_INFINITY; 3] }
    }

    /// Adds `key`; returns the number of keys before it.
    fn push(&mut self, key: Key) -> usize {
        for a in 0..3 {
            self.lo[a] = self.lo[a].min(key.p[a]);
            self.hi[a] = self.hi[a].max(key.p[a]);
        }
        self.keys.push(key);
        self.keys.len() - 1
    }

    /// Squared distance \[m^2\] from `q` to the bounding box, computed like [`dist2`]: rounding
    /// is monotonic, so it is at most [`dist2`] of every key of the cell, bit for bit.
    #[inline(always)]
    fn gap2(&self, q: [f64; 3]) -> f64 {
        let g = |a: usize| (self.lo[a] - q[a]).max(q[a] - self.hi[a]).max(0.0);
        let (gx, gy, gz) = (g(0), g(1), g(2));
        gx * gx + gy * gy + gz * gz
    }
}

/// What a search collects: the nearest key, or the k nearest.
trait Collector {
    /// Squared distance \[m^2\] a key must beat to be taken.
    fn threshold(&self) -> f64;
    /// Takes a key closer than [`Collector::threshold`].
    fn take(&mut self, d2: f64, item: u32);
}

/// The nearest key so far (strictly closer wins: the first one found on ties).
struct Nearest {
    d2: f64,
    item: u32,
}

impl Collector for Nearest {
    #[inline(always)]
    fn threshold(&self) -> f64 {
        self.d2
    }

    #[inline(always)]
    fn take(&mut self, d2: f64, item: u32) {
        (self.d2, self.item) = (d2, item);
    }
}

/// A key taken by [`KBest`]: squared distance \[m^2\] and item, ordered by the distance only
/// (its bits: it is never negative nor NaN, so they order like the numbers).
#[derive(Clone, Copy, PartialEq, Eq)]
struct Entry(u64, u32);

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.cmp(&other.0)
    }
}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

/// The `k` nearest keys so far: unordered until there are `k`, then a max-heap.
struct KBest {
    k: usize,
    fill: Vec<Entry>,
    heap: BinaryHeap<Entry>,
    threshold: f64,
}

impl KBest {
    /// An empty collection of `k` > 0 keys in `buffer` (cleared; handed back by
    /// [`KBest::into_vec`]).
    fn new(k: usize, mut buffer: Vec<Entry>) -> Self {
        buffer.clear();
        Self { k, fill: buffer, heap: BinaryHeap::new(), threshold: f64::INFINITY }
    }

    /// The keys taken (the `k` nearest once all are offered), in no particular order.
    fn into_vec(self) -> Vec<Entry> {
        if self.heap.is_empty() { self.fill } else { self.heap.into_vec() }
    }
}

impl Collector for KBest {
    #[inline(always)]
    fn threshold(&self) -> f64 {
        self.threshold
    }

    #[inline(always)]
    fn take(&mut self, d2: f64, item: u32) {
        let e = Entry(d2.to_bits(), item);
        if let Some(mut top) = self.heap.peek_mut() {
            *top = e;
        } else {
            self.fill.push(e);
            if self.fill.len() < self.k {
                return;
            }
            self.heap = BinaryHeap::from(std::mem::take(&mut self.fill));
        }
        self.threshold = self.heap.peek().map_or(f64::INFINITY, |top| f64::from_bits(top.0));
    }
}

/// Offers each of `keys` closer than the threshold to `col`.
#[inline(always)]
fn offer<C: Collector>(keys: &[Key], q: [f64; 3], col: &mut C) {
    let mut threshold = col.threshold();
    for key in keys {
        let d2 = dist2(q, key.p);
        if d2 < threshold {
            col.take(d2, key.item);
            threshold = col.threshold();
        }
    }
}

/// Cell offsets near a query's cell with a lower bound on their distance (see
/// [`octant_order`]).
type Order = Vec<([i32; 3], f64)>;

/// The visiting orders of the cells near a query's, per octant ([`octant_order`]).
static ORDERS: LazyLock<[Order; 8]> = LazyLock::new(|| std::array::from_fn(octant_order));

/// For a query in octant `octant` of its cell (bit `a` set: in the upper half along axis `a`),
/// the cell at offset `d` (in cells): a lower bound on its distance from the query, and the
/// distance from the octant's centre, both in cell sides, squared.
fn offset_distances(octant: usize, d: [i32; 3]) -> (f64, f64) {
    // Per-axis gap from a query at `frac` (in cell sides) inside its cell.
    let gap = |d: i32, frac: f64| match d.signum() {
        1 => f64::from(d) - frac,
        -1 => f64::from(-d) - 1.0 + frac,
        _ => 0.0,
    };
    let (mut bound, mut centre) = (0.0, 0.0);
    for (a, &da) in d.iter().enumerate() {
        // The octant's half of the cell: [0, 0.5) or [0.5, 1]; the bound is the gap from its
        // far end.
        let (lo, hi) = if octant >> a & 1 == 1 { (0.5, 1.0) } else { (0.0, 0.5) };
        let g = gap(da, if da > 0 { hi } else { lo });
        let c = gap(da, (lo + hi) / 2.0);
        (bound, centre) = (bound + g * g, centre + c * c);
    }
    (bound, centre)
}

/// Offsets (in cells) of the cells within Chebyshev radius [`NEAR`] of a query's cell, each
/// with a lower bound on its distance from a query in octant `octant` of its cell (in cell
/// sides, squared), sorted by that bound, then by the distance from the octant's centre (near
/// keys first), then lexicographically.
fn octant_order(octant: usize) -> Order {
    let r = -NEAR..=NEAR;
    let mut order: Vec<([i32; 3], f64, f64)> = r
        .clone()
        .flat_map(|x| r.clone().flat_map(move |y| (-NEAR..=NEAR).map(move |z| [x, y, z])))
        .map(|d| {
            let (bound, centre) = offset_distances(octant, d);
            (d, bound, centre)
        })
        .collect();
    order.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.2.total_cmp(&b.2)).then(a.0.cmp(&b.0)));
    order.into_iter().map(|(d, bound, _)| (d, bound)).collect()
}

/// Uniform grid of cubic cells of side `h` \[m\] from `origin` \[m\], `dims` cells per axis,
/// surrounded by [`NEAR`] layers of empty cells; keys outside the grid go to its border cells
/// (their bounding boxes keep the search exact).
struct Grid {
    origin: [f64; 3],
    h: f64,
    inv_h: f64,
    dims: [i32; 3],
    /// Cells per padded axis 1 and 2 (the linear index is x-major).
    padded: [i32; 2],
    cells: Vec<Cell>,
    /// Per query octant: the cells near the query's as linear index offsets, and a lower
    /// bound \[m^2\] on [`dist2`] of their keys, ascending ([`octant_order`]).
    near: [Vec<(isize, f64)>; 8],
    /// Slack \[m\] on the distance bounds from the cell indices, for their rounding.
    margin: f64,
    /// `sum c^2` over the cells' key counts `c` (see [`CROWDED`]).
    crowding: usize,
}

impl Grid {
    /// A grid fitted to the bounding box of `keys`, about [`KEYS_PER_CELL`] keys per cell.
    fn fit(keys: &[Key], orders: &[Order; 8]) -> Self {
        let (origin, h, dims) = Self::geometry(keys);
        let scale = origin.iter().map(|o| o.abs()).fold(0.0, f64::max) + f64::from(MAX_DIM) * h;
        let margin = 1e-9 * (h + scale);
        let padded = [dims[1] + 2 * NEAR, dims[2] + 2 * NEAR];
        let n_cells = ((dims[0] + 2 * NEAR) * padded[0] * padded[1]) as usize;
        let near = std::array::from_fn(|o| {
            // Keys a bound `b` (cell sides, squared) away are at least this far \[m^2\].
            let bound2 = |b: f64| (b.sqrt() * h - margin).max(0.0).powi(2);
            let delta = |d: [i32; 3]| ((d[0] * padded[0] + d[1]) * padded[1] + d[2]) as isize;
            orders[o].iter().map(|&(d, b)| (delta(d), bound2(b))).collect()
        });
        let cells = (0..n_cells).map(|_| Cell::new()).collect();
        let mut grid = Self { origin, h, inv_h: 1.0 / h, dims, padded, cells, near, margin, crowding: 0 };
        for &key in keys {
            grid.push(key);
        }
        grid
    }

    /// Origin \[m\], cell side \[m\] and cells per axis for `keys`: their bounding box in
    /// cubes of about [`KEYS_PER_CELL`] keys, at most [`MAX_DIM`] per axis (one cell if the box
    /// is a point).
    fn geometry(keys: &[Key]) -> ([f64; 3], f64, [i32; 3]) {
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for key in keys {
            for a in 0..3 {
                lo[a] = lo[a].min(key.p[a]);
                hi[a] = hi[a].max(key.p[a]);
            }
        }
        let extent: [f64; 3] = std::array::from_fn(|a| (hi[a] - lo[a]).max(0.0));
        let widest = extent.iter().copied().fold(0.0, f64::max);
        if keys.is_empty() || !(widest > 0.0 && widest.is_finite()) {
            return ([0.0; 3], 1.0, [1; 3]);
        }
        // Thin axes count as 1/MAX_DIM of the widest so that h stays sensible.
        let floor = widest / f64::from(MAX_DIM);
        let volume: f64 = extent.iter().map(|e| e.max(floor)).product();
        let h = (volume * KEYS_PER_CELL / keys.len() as f64).cbrt().max(floor);
        (lo, h, extent.map(|e| ((e / h).ceil() as i32).clamp(1, MAX_DIM)))
    }

    fn push(&mut self, key: Key) {
        let i = self.linear(self.locate(key.p).0);
        let before = self.cells[i].push(key);
        // (c + 1)^2 - c^2
        self.crowding += 2 * before + 1;
    }

    /// Whether the keys crowd into few cells (see [`CROWDED`]).
    fn crowded(&self, keys: usize) -> bool {
        self.crowding > CROWDED * keys
    }

    /// The cell holding `p` (clamped to the grid) and the octant of `p` in it.
    #[inline(always)]
    fn locate(&self, p: [f64; 3]) -> ([i32; 3], usize) {
        let (mut c, mut octant) = ([0; 3], 0);
        for a in 0..3 {
            let u = (p[a] - self.origin[a]) * self.inv_h;
            // Truncation after max(0) is the floor; `as` saturates (and maps NaN to 0).
            c[a] = (u.max(0.0) as i32).min(self.dims[a] - 1);
            if u - f64::from(c[a]) >= 0.5 {
                octant |= 1 << a;
            }
        }
        (c, octant)
    }

    /// Linear index of cell `c` (grid coordinates, padding included: -[`NEAR`] to dims +
    /// [`NEAR`] - 1).
    #[inline(always)]
    fn linear(&self, c: [i32; 3]) -> usize {
        (((c[0] + NEAR) * self.padded[0] + c[1] + NEAR) * self.padded[1] + c[2] + NEAR) as usize
    }

    /// Offers the keys of cell `c` if it is inside the grid (see [`Grid::visit_linear`]).
    #[inline(always)]
    fn visit<C: Collector>(&self, c: [i32; 3], q: [f64; 3], col: &mut C) {
        if (0..3).all(|a| c[a] >= 0 && c[a] < self.dims[a]) {
            self.visit_linear(self.linear(c), q, col);
        }
    }

    /// Offers the keys of the cell of linear index `i`, unless its bounding box is too far.
    #[inline(always)]
    fn visit_linear<C: Collector>(&self, i: usize, q: [f64; 3], col: &mut C) {
        let cell = &self.cells[i];
        if cell.keys.is_empty() || cell.gap2(q) >= col.threshold() {
            return;
        }
        offer(&cell.keys, q, col);
    }

    /// Visits the cells at Chebyshev distance `r` > [`NEAR`] (in cells) from `cq`.
    fn visit_shell<C: Collector>(&self, r: i32, cq: [i32; 3], q: [f64; 3], col: &mut C) {
        let range = |a: usize| (cq[a] - r).max(0)..=(cq[a] + r).min(self.dims[a] - 1);
        for x in range(0) {
            let on_x = (x - cq[0]).abs() == r;
            for y in range(1) {
                if on_x || (y - cq[1]).abs() == r {
                    for z in range(2) {
                        self.visit_linear(self.linear([x, y, z]), q, col);
                    }
                } else {
                    self.visit([x, y, cq[2] - r], q, col);
                    self.visit([x, y, cq[2] + r], q, col);
                }
            }
        }
    }

    /// Whether the cells beyond Chebyshev radius `r` around `cq` cannot beat `threshold`
    /// \[m^2\] (or there are none).
    fn shells_done(&self, r: i32, cq: [i32; 3], q: [f64; 3], threshold: f64) -> bool {
        let mut bound = f64::INFINITY;
        for a in 0..3 {
            if cq[a] - r > 0 {
                bound = bound.min(q[a] - (self.origin[a] + f64::from(cq[a] - r) * self.h));
            }
            if cq[a] + r + 1 < self.dims[a] {
                bound = bound.min(self.origin[a] + f64::from(cq[a] + r + 1) * self.h - q[a]);
            }
        }
        if bound == f64::INFINITY {
            return true;
        }
        let bound = bound - self.margin;
        bound > 0.0 && bound * bound >= threshold
    }

    /// Visits the cells near `q` nearest first, then shell by shell outwards, until no farther
    /// key can be taken.
    fn search<C: Collector>(&self, q: [f64; 3], col: &mut C) {
        let (cq, octant) = self.locate(q);
        let base = self.linear(cq);
        for &(delta, bound2) in &self.near[octant] {
            if bound2 >= col.threshold() {
                break;
            }
            self.visit_linear(base.wrapping_add_signed(delta), q, col);
        }
        let mut r = NEAR;
        while !self.shells_done(r, cq, q, col.threshold()) {
            r += 1;
            self.visit_shell(r, cq, q, col);
        }
    }
}

/// Incremental index over the RRT* nodes (item = node index).
///
/// Every key is the node's position plus [`jitter`] (the node keeps its exact position, so
/// neighbour queries are exact up to 2e-9 m). The jitter was needed by kiddo, which splits a
/// full bucket on the level's axis and fails if all its points share that coordinate (steering
/// towards the goal along an axis-aligned line); it stays so that the results do not change.
///
/// The grid is fitted to the keys at [`FIRST_GRID`] keys and refitted whenever their number
/// has grown by [`REBUILD_FACTOR`] (amortised O(1) per key); nodes are never removed. A kiddo
/// k-d tree holds the same keys and answers when the grid is [`CROWDED`]: both give the same
/// neighbours (`node_index/test.rs`), so which one answers changes no result.
pub(crate) struct NodeIndex {
    keys: Vec<Key>,
    /// `None` below [`FIRST_GRID`] keys (they are scanned).
    grid: Option<Grid>,
    tree: MutableKdTree<f64, 3>,
    /// Number of keys at which the grid is (re)built next.
    rebuild_at: usize,
    buffer: Vec<Entry>,
    scratch: Vec<u32>,
}

/// Who answers a query.
enum Answer<'a> {
    Scan(&'a [Key]),
    Grid(&'a Grid),
    Tree(&'a MutableKdTree<f64, 3>),
}

impl NodeIndex {
    pub(crate) fn new() -> Self {
        Self {
            keys: Vec::new(),
            grid: None,
            tree: MutableKdTree::default(),
            rebuild_at: FIRST_GRID,
            buffer: Vec::new(),
            scratch: Vec::new(),
        }
    }

    pub(crate) fn add(&mut self, p: Vector, item: u32) {
        let key = Key { p: (p + jitter(item)).to_array(), item };
        self.keys.push(key);
        self.tree.add(&key.p, item).expect("k-d tree bucket split failed");
        if self.keys.len() >= self.rebuild_at {
            self.grid = Some(Grid::fit(&self.keys, &ORDERS));
            self.rebuild_at = self.keys.len() * REBUILD_FACTOR;
        } else if let Some(grid) = &mut self.grid {
            grid.push(key);
        }
    }

    fn answer(&self) -> Answer<'_> {
        match &self.grid {
            None => Answer::Scan(&self.keys),
            Some(grid) if grid.crowded(self.keys.len()) => Answer::Tree(&self.tree),
            Some(grid) => Answer::Grid(grid),
        }
    }

    /// Index of the nearest node to `p` (`u32::MAX` if there is none).
    ///
    /// Ties (two keys exactly as far, which the jitter makes practically impossible) go to the
    /// first one visited, not necessarily kiddo's pick.
    pub(crate) fn nearest(&self, p: Vector) -> u32 {
        let q = p.to_array();
        let mut col = Nearest { d2: f64::INFINITY, item: u32::MAX };
        match self.answer() {
            Answer::Scan(keys) => offer(keys, q, &mut col),
            Answer::Grid(grid) => grid.search(q, &mut col),
            Answer::Tree(tree) => {
                return tree.query(&q).nearest_one::<SquaredEuclidean<f64>>().execute().item;
            }
        }
        col.item
    }

    /// The `k` nearest node indices to `p`, in no particular order; all nodes if `k` is at
    /// least their number.
    ///
    /// Ties at the k-th distance (practically impossible with the jitter) are broken by the
    /// visiting order, not necessarily as kiddo did.
    pub(crate) fn k_nearest(&mut self, p: Vector, k: usize) -> &[u32] {
        let q = p.to_array();
        self.scratch.clear();
        let Some(k) = NonZeroUsize::new(k).filter(|k| k.get() < self.keys.len()) else {
            if k > 0 {
                self.scratch.extend(self.keys.iter().map(|key| key.item));
            }
            return &self.scratch;
        };
        let mut col = KBest::new(k.get(), std::mem::take(&mut self.buffer));
        match self.answer() {
            Answer::Scan(keys) => offer(keys, q, &mut col),
            Answer::Grid(grid) => grid.search(q, &mut col),
            Answer::Tree(tree) => {
                let near = tree.query(&q).nearest_n::<SquaredEuclidean<f64>>(k).unsorted().execute();
                self.scratch.extend(near.iter().map(|r| r.item));
            }
        }
        self.buffer = col.into_vec();
        self.scratch.extend(self.buffer.iter().map(|e| e.1));
        &self.scratch
    }
}

#[cfg(test)]
mod test;
