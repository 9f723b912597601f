//! The distance to a goal through the free space, not through the walls: what "getting closer
//! to the goal" means in a maze.
//!
//! # What is computed
//! The room is cut into cubic cells of edge `h` (the smallest edge of at least
//! [`MIN_CELL_M`] that keeps the grid within [`MAX_CELLS`] cells). A cell is *open* when its
//! centre is at least `h` from every obstacle box; with that clearance no two open neighbours
//! (26-connected, at most `sqrt(3) h` apart) lie on either side of a wall, however thin, so the
//! grid never leaks through one. A gap narrower than about `3 h` may close on the grid (at the
//! default cell of 5 cm: 15 cm, narrower than a Crazyflie's planning sphere needs).
//!
//! Open cells within `sqrt(3) h` of the goal ball start at their straight-line gap to it
//! (`max(0, |c - g| - r)`); Dijkstra over the 26-connected open cells, each step costing its
//! length, gives every reachable cell its distance to go `D(c)`, an overestimate of the true
//! geodesic distance by at most about 8 % (the grid's worst direction).
//!
//! The distance to go of a point `p` is `max(|p - g| - r, min_c D(c) + |p - c|)` over the
//! reachable cells `c` of the 3 x 3 x 3 block around `p`'s cell: never below the straight-line
//! gap, and continuous up to the cell's size. Where no cell of that block is reachable (a
//! closed gap, or `p` inside an obstacle's clearance band), it is the straight-line gap.
//!
//! Where the straight segment from `p` to the goal's centre touches no obstacle, it is the
//! shortest way, and the distance to go is the straight-line gap; the grid is built (once, at
//! the first step that needs it) only when an obstacle stands in the way. A room without
//! obstacles never builds one.
//!
//! ## Performance note
//! At most [`MAX_CELLS`] cells of 4 bytes and one Dijkstra per drone, about 20 ms for a
//! 4 m x 2 m x 1 m room and 70 ms for a 10 m x 10 m x 3 m one with 100 posts (quiet host);
//! then one segment test per obstacle and, behind one, a look-up of 27 cells per step.

use nalgebra::Vector3;
use safeflight_free_space::{FreeSpace, segment_box_closer_than};
use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::sync::Arc;

/// The finest cell edge \[m\].
pub const MIN_CELL_M: f64 = 0.05;

/// The most cells a grid may have.
pub const MAX_CELLS: usize = 200_000;

/// A goal's distance through a scene's free space (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct GoalDistance {
    center: Vector3<f64>,
    radius_m: f64,
    space: Option<Arc<FreeSpace>>,
    /// Built at the first look-up behind an obstacle; `None` inside until then.
    grid: Option<Option<Grid>>,
}

#[derive(Clone, Debug, PartialEq)]
struct Grid {
    /// Centre of cell (0, 0, 0) \[m\].
    origin: Vector3<f64>,
    h: f64,
    dims: [usize; 3],
    /// Distance to go per cell \[m\]; infinite for closed or unreachable cells.
    to_go: Vec<f32>,
}

/// An entry of Dijkstra's queue: smallest distance first, then the lowest index.
#[derive(Clone, Copy, PartialEq)]
struct Entry(f64, usize);

impl Eq for Entry {}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        other.0.total_cmp(&self.0).then_with(|| other.1.cmp(&self.1))
    }
}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Grid {
    fn index(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    fn centre(&self, c: [usize; 3]) -> Vector3<f64> {
        self.origin + Vector3::new(c[0] as f64, c[1] as f64, c[2] as f64) * self.h
    }

    /// The cell holding `p`, clamped into the grid.
    fn cell_of(&self, p: &Vector3<f64>) -> [usize; 3] {
        std::array::from_fn(|i| {
            let k = ((p[i] - self.origin[i]) / self.h).round();
            if k.is_nan() { 0 } else { k.clamp(0.0, (self.dims[i] - 1) as f64) as usize }
        })
    }

    fn coords(&self, index: usize) -> [usize; 3] {
        let (nx, ny) = (self.dims[0], self.dims[1]);
        [index % nx, (index / nx) % ny, index / (nx * ny)]
    }

    /// The cells of the block `[c - 1, c + 1]` (clamped), in order.
    fn block(&self, c: [usize; 3]) -> impl Iterator<Item = [usize; 3]> + '_ {
        let range = move |i: usize| c[i].saturating_sub(1)..=(c[i] + 1).min(self.dims[i] - 1);
        range(2).flat_map(move |z| range(1).flat_map(move |y| range(0).map(move |x| [x, y, z])))
    }
}

impl GoalDistance {
    /// The distance to the goal ball (`center`, `radius_m`) through `space`.
    pub fn new(space: Arc<FreeSpace>, center: Vector3<f64>, radius_m: f64) -> Self {
        let space = (!space.boxes().is_empty()).then_some(space);
        Self { center, radius_m, space, grid: None }
    }

    /// The straight-line gap to the goal ball (no scene known).
    pub fn straight(center: Vector3<f64>, radius_m: f64) -> Self {
        Self { center, radius_m, space: None, grid: None }
    }

    /// Whether this is the distance to this goal ball.
    pub fn is_for(&self, center: &Vector3<f64>, radius_m: f64) -> bool {
        self.center == *center && self.radius_m == radius_m
    }

    /// Whether the grid has been built (an obstacle stood between the drone and its goal).
    pub fn has_grid(&self) -> bool {
        matches!(self.grid, Some(Some(_)))
    }

    /// The distance to go from `p` \[m\] (see the module docs): 0 inside the goal ball, NaN
    /// for a non-finite `p`.
    pub fn to_go(&mut self, p: &Vector3<f64>) -> f64 {
        if !p.iter().all(|v| v.is_finite()) {
            return f64::NAN;
        }
        let straight = ((p - self.center).norm() - self.radius_m).max(0.0);
        let Some(space) = &self.space else { return straight };
        let (a, b) = ([p.x, p.y, p.z], [self.center.x, self.center.y, self.center.z]);
        let blocked = space.boxes().iter().any(|o| {
            segment_box_closer_than(a, b, [o.min.x, o.min.y, o.min.z], [o.max.x, o.max.y, o.max.z], TOUCH_M2)
        });
        if straight <= 0.0 || !blocked {
            return straight;
        }
        let (center, radius_m) = (self.center, self.radius_m);
        let Some(g) = self.grid.get_or_insert_with(|| build(space, &center, radius_m)) else {
            return straight;
        };
        let through = g
            .block(g.cell_of(p))
            .map(|c| f64::from(g.to_go[g.index(c)]) + (p - g.centre(c)).norm())
            .fold(f64::INFINITY, f64::min);
        if through.is_finite() { straight.max(through) } else { straight }
    }
}

/// A segment closer than this to a box touches it \[m^2\].
const TOUCH_M2: f64 = 1e-18;

/// The grid and its Dijkstra, or `None` for a degenerate room.
fn build(space: &FreeSpace, goal: &Vector3<f64>, radius_m: f64) -> Option<Grid> {
    let room = space.room();
    let size = Vector3::from_fn(|i, _| room.max[i] - room.min[i]);
    let volume = size.iter().product::<f64>();
    let h = MIN_CELL_M.max((volume / MAX_CELLS as f64).cbrt());
    let mut dims = [0usize; 3];
    for i in 0..3 {
        dims[i] = ((size[i] / h).floor() as usize).max(1);
    }
    while dims.iter().product::<usize>() > MAX_CELLS {
        // Rounding of the cube root: shave the longest axis.
        let i = (0..3).max_by(|&a, &b| dims[a].cmp(&dims[b])).expect("three axes");
        dims[i] -= 1;
    }
    let origin = Vector3::from_fn(|i, _| room.min[i] + 0.5 * (size[i] - (dims[i] - 1) as f64 * h));
    let mut grid = Grid { origin, h, dims, to_go: vec![f32::INFINITY; dims.iter().product()] };
    let mut open = vec![true; grid.to_go.len()];
    for b in space.boxes() {
        let lo = grid.cell_of(&(b.min - Vector3::repeat(h)));
        let hi = grid.cell_of(&(b.max + Vector3::repeat(h)));
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                for x in lo[0]..=hi[0] {
                    let c = [x, y, z];
                    if b.distance(&grid.centre(c)) < h {
                        open[grid.index(c)] = false;
                    }
                }
            }
        }
    }
    let mut queue = BinaryHeap::new();
    let seed_reach = radius_m + 3f64.sqrt() * h;
    let lo = grid.cell_of(&(goal - Vector3::repeat(seed_reach)));
    let hi = grid.cell_of(&(goal + Vector3::repeat(seed_reach)));
    for z in lo[2]..=hi[2] {
        for y in lo[1]..=hi[1] {
            for x in lo[0]..=hi[0] {
                let c = [x, y, z];
                let d = (grid.centre(c) - goal).norm();
                let i = grid.index(c);
                if open[i] && d <= seed_reach {
                    let start = (d - radius_m).max(0.0);
                    grid.to_go[i] = start as f32;
                    queue.push(Entry(start, i));
                }
            }
        }
    }
    let mut best = vec![f64::INFINITY; grid.to_go.len()];
    for e in &queue {
        best[e.1] = e.0;
    }
    let steps: Vec<([isize; 3], f64)> = (-1isize..=1)
        .flat_map(|z| (-1isize..=1).flat_map(move |y| (-1isize..=1).map(move |x| [x, y, z])))
        .filter(|o| *o != [0, 0, 0])
        .map(|o| (o, h * f64::from(o.iter().map(|v| v.unsigned_abs() as u32).sum::<u32>()).sqrt()))
        .collect();
    let stride = [1isize, dims[0] as isize, (dims[0] * dims[1]) as isize];
    while let Some(Entry(d, i)) = queue.pop() {
        if d > best[i] {
            continue;
        }
        let c = grid.coords(i);
        for &(o, cost) in &steps {
            let inside = (0..3).all(|a| {
                let n = c[a] as isize + o[a];
                n >= 0 && n < dims[a] as isize
            });
            if !inside {
                continue;
            }
            let j = (i as isize + o[0] * stride[0] + o[1] * stride[1] + o[2] * stride[2]) as usize;
            let next = d + cost;
            if open[j] && next < best[j] {
                best[j] = next;
                queue.push(Entry(next, j));
            }
        }
    }
    for (v, b) in grid.to_go.iter_mut().zip(&best) {
        *v = *b as f32;
    }
    Some(grid)
}

#[cfg(test)]
mod test {
    use super::*;
    use safeflight_free_space::{BoxObstacle, Room};

    fn room() -> Room {
        Room { min: [0.0, 0.0, 0.0], max: [4.0, 2.0, 1.0] }
    }

    #[test]
    fn an_empty_room_is_the_straight_line() {
        let space = Arc::new(FreeSpace::new(room(), vec![]).unwrap());
        let mut field = GoalDistance::new(space, Vector3::new(3.5, 1.0, 0.5), 0.1);
        assert!(!field.has_grid());
        let d = field.to_go(&Vector3::new(0.5, 1.0, 0.5));
        assert!((d - 2.9).abs() < 1e-12, "{d}");
        assert_eq!(field.to_go(&Vector3::new(3.5, 1.05, 0.5)), 0.0);
    }

    /// A thin wall across the room at x = 2 with one gap at y in [1.6, 2.0]: from (1, 0.3) to
    /// (3, 0.3) the way leads round the wall's end, 2 sqrt(1 + 1.3^2) = 3.28 m, not 2 m.
    #[test]
    fn a_wall_is_gone_around_not_through() {
        let wall = BoxObstacle::new("wall", [2.0, 0.8, 0.5], [0.005, 0.8, 0.6]);
        let space = Arc::new(FreeSpace::new(room(), vec![wall]).unwrap());
        let mut field = GoalDistance::new(space, Vector3::new(3.0, 0.3, 0.5), 0.05);
        let start = Vector3::new(1.0, 0.3, 0.5);
        let d = field.to_go(&start);
        let shortest = 2.0 * (1.0f64 + 1.5 * 1.5).sqrt() - 0.05;
        assert!(d >= shortest - 0.1 && d <= 1.1 * shortest, "{d} against {shortest}");
        // Flying towards the gap, away from the goal's straight line, is progress.
        let towards_gap = Vector3::new(1.0, 1.2, 0.5);
        assert!(field.to_go(&towards_gap) < d - 0.4, "{}", field.to_go(&towards_gap));
        assert!((towards_gap - field.center).norm() > (start - field.center).norm());
        assert!(field.has_grid());
    }

    #[test]
    fn a_closed_wall_leaves_the_straight_line() {
        let wall = BoxObstacle::new("wall", [2.0, 1.0, 0.5], [0.005, 1.2, 0.6]);
        let space = Arc::new(FreeSpace::new(room(), vec![wall]).unwrap());
        let mut field = GoalDistance::new(space, Vector3::new(3.0, 0.3, 0.5), 0.05);
        let p = Vector3::new(1.0, 0.3, 0.5);
        assert!((field.to_go(&p) - 1.95).abs() < 1e-12);
        assert!(field.to_go(&Vector3::new(f64::NAN, 0.0, 0.0)).is_nan());
    }

    #[test]
    fn the_distance_falls_steadily_along_a_straight_flight() {
        let post = BoxObstacle::new("post", [2.0, 1.6, 0.5], [0.1, 0.4, 0.6]);
        let space = Arc::new(FreeSpace::new(room(), vec![post]).unwrap());
        let mut field = GoalDistance::new(space, Vector3::new(3.6, 0.5, 0.5), 0.1);
        let mut last = f64::INFINITY;
        for k in 0..=60 {
            let p = Vector3::new(0.4 + 0.05 * f64::from(k), 0.5, 0.5);
            let d = field.to_go(&p);
            assert!(d < last || d == 0.0, "{k}: {d} after {last}");
            last = d;
        }
        // The post never stands between the drone and its goal: no grid.
        assert!(!field.has_grid());
    }
}
