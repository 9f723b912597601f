//! The five families of generated worlds.

use super::World;
use rand::RngExt;
use rand::rngs::ChaCha8Rng;

/// A family of generated worlds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Family {
    /// A 6 m x 3 m hall of thin full-height pillars (0.16 m square); the goal is 5 m away.
    Forest,
    /// A wall across the room with a small window above or below the start height, then a
    /// beam across the way at about the start height.
    Window,
    /// Full-height walls across the way, each leaving a gap at alternating sides.
    Slalom,
    /// The paper's maze (two walls, the start at the floor, the goal behind both) with both
    /// gaps narrowed.
    Maze,
    /// Boxes of many sizes, on the floor and floating, between the start and the goal.
    Clutter,
}

impl Family {
    /// All families, in order.
    pub const ALL: [Family; 5] =
        [Family::Forest, Family::Window, Family::Slalom, Family::Maze, Family::Clutter];

    /// The family's name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Family::Forest => "forest",
            Family::Window => "window",
            Family::Slalom => "slalom",
            Family::Maze => "maze",
            Family::Clutter => "clutter",
        }
    }

    /// The obstacle count when none is given (pillars, walls, boxes).
    pub fn default_count(self) -> usize {
        match self {
            Family::Forest => 40,
            Family::Window => 1,
            Family::Slalom => 5,
            Family::Maze => 2,
            Family::Clutter => 25,
        }
    }

    /// The counts this family accepts.
    pub fn count_range(self) -> (usize, usize) {
        match self {
            Family::Forest => (1, 120),
            Family::Window => (1, 1),
            Family::Slalom => (1, 12),
            Family::Maze => (2, 2),
            Family::Clutter => (1, 80),
        }
    }

    /// Draws a world with `count` obstacles and gaps of at least `min_gap` \[m\].
    pub(crate) fn draw(self, rng: &mut ChaCha8Rng, count: usize, min_gap: f64) -> Result<World, String> {
        match self {
            Family::Forest => forest(rng, count, min_gap),
            Family::Window => Ok(window(rng, min_gap)),
            Family::Slalom => Ok(slalom(rng, count, min_gap)),
            Family::Maze => Ok(maze(rng, min_gap)),
            Family::Clutter => clutter(rng, count, min_gap),
        }
    }
}

/// Euclidean distance between two boxes given by centre and half extents \[m\].
fn box_gap(c1: &[f64; 3], h1: &[f64; 3], c2: &[f64; 3], h2: &[f64; 3]) -> f64 {
    (0..3).map(|i| ((c1[i] - c2[i]).abs() - h1[i] - h2[i]).max(0.0).powi(2)).sum::<f64>().sqrt()
}

/// Distance from a point to a box \[m\].
fn point_gap(p: &[f64; 3], c: &[f64; 3], h: &[f64; 3]) -> f64 {
    box_gap(p, &[0.0; 3], c, h)
}

fn forest(rng: &mut ChaCha8Rng, count: usize, min_gap: f64) -> Result<World, String> {
    let (start, goal) = ([0.0, 0.0, 0.6], [5.0, 0.0, 0.6]);
    let half = [0.08, 0.08, 0.6];
    let keep_clear = min_gap.max(0.3);
    let mut pillars: Vec<[f64; 3]> = Vec::new();
    for _ in 0..count * 400 {
        if pillars.len() == count {
            break;
        }
        let c =
            [rng.random_range(0.5..4.5), rng.random_range(-1.5 + 0.08 + min_gap..1.5 - 0.08 - min_gap), 0.6];
        let free = pillars.iter().all(|p| box_gap(p, &half, &c, &half) >= min_gap)
            && point_gap(&start, &c, &half) >= keep_clear
            && point_gap(&goal, &c, &half) >= keep_clear;
        if free {
            pillars.push(c);
        }
    }
    if pillars.len() < count {
        return Err(format!(
            "only {} of {count} pillars fit with gaps of at least {min_gap} m",
            pillars.len()
        ));
    }
    let closest = pillars
        .iter()
        .enumerate()
        .flat_map(|(i, a)| pillars[i + 1..].iter().map(move |b| box_gap(a, &half, b, &half)))
        .fold(f64::INFINITY, f64::min);
    Ok(World {
        room: ([-0.5, -1.5, 0.0], [5.5, 1.5, 1.2]),
        obstacles: pillars.iter().enumerate().map(|(i, c)| (format!("pillar_{i}"), *c, half)).collect(),
        start,
        goal,
        duration_s: 60.0,
        description: format!(
            "A forest of {} pillars of 0.16 m square; the closest two are {closest:.3} m apart (at least {min_gap:.3})",
            pillars.len()
        ),
    })
}

fn window(rng: &mut ChaCha8Rng, min_gap: f64) -> World {
    let (start, goal) = ([0.0, 0.0, 1.0], [4.0, 0.0, 1.0]);
    let (x, t, room_y, room_z) = (1.5, 0.05, 1.0, 2.0);
    let size = min_gap.max(0.3);
    let above = rng.random_bool(0.5);
    let zc = if above { 1.0 + rng.random_range(0.35..0.6) } else { 1.0 - rng.random_range(0.35..0.6) };
    let yc = rng.random_range(-0.5..0.5);
    let (z0, z1, y0, y1) = (zc - size / 2.0, zc + size / 2.0, yc - size / 2.0, yc + size / 2.0);
    let span = |lo: f64, hi: f64| ((lo + hi) / 2.0, (hi - lo) / 2.0);
    let (bz, bh) = span(0.0, z0);
    let (az, ah) = span(z1, room_z);
    let (ly, lh) = span(y1, room_y);
    let (ry, rh) = span(-room_y, y0);
    let (wz, wh) = span(z0, z1);
    let beam_z = rng.random_range(0.8..1.2);
    World {
        room: ([-0.5, -room_y, 0.0], [4.5, room_y, room_z]),
        obstacles: vec![
            ("wall_below".into(), [x, 0.0, bz], [t, room_y, bh]),
            ("wall_above".into(), [x, 0.0, az], [t, room_y, ah]),
            ("wall_left".into(), [x, ly, wz], [t, lh, wh]),
            ("wall_right".into(), [x, ry, wz], [t, rh, wh]),
            ("beam".into(), [2.8, 0.0, beam_z], [0.05, room_y, 0.2]),
        ],
        start,
        goal,
        duration_s: 60.0,
        description: format!(
            "A wall at x = 1.5 m with a {size:.2} m window {} the start height (centre y = {yc:.2}, z = {zc:.2}), then a beam at z = {:.2}..{:.2}",
            if above { "above" } else { "below" },
            beam_z - 0.2,
            beam_z + 0.2
        ),
    }
}

fn slalom(rng: &mut ChaCha8Rng, count: usize, min_gap: f64) -> World {
    let room_y = 1.2;
    let length = count as f64 + 1.0;
    let (start, goal) = ([0.0, 0.0, 0.6], [length - 0.5, 0.0, 0.6]);
    let mut obstacles = Vec::new();
    let mut gaps = Vec::new();
    let first_left = rng.random_bool(0.5);
    for k in 0..count {
        let gap = rng.random_range(min_gap..min_gap + 0.25);
        gaps.push(gap);
        let x = 0.5 + k as f64 + 0.5;
        let open_left = (k % 2 == 0) == first_left;
        // The wall spans the room but for `gap` at one side.
        let (y0, y1) = if open_left { (-room_y, room_y - gap) } else { (-room_y + gap, room_y) };
        obstacles.push((format!("wall_{k}"), [x, (y0 + y1) / 2.0, 0.6], [0.05, (y1 - y0) / 2.0, 0.6]));
    }
    World {
        room: ([-0.5, -room_y, 0.0], [length, room_y, 1.2]),
        obstacles,
        start,
        goal,
        duration_s: 30.0 + 10.0 * count as f64,
        description: format!(
            "A slalom of {count} walls with gaps of {} m",
            gaps.iter().map(|g| format!("{g:.2}")).collect::<Vec<_>>().join(", ")
        ),
    }
}

fn maze(rng: &mut ChaCha8Rng, min_gap: f64) -> World {
    let (x0, x1) = (-0.3, 1.3);
    let g1 = rng.random_range(min_gap..min_gap.max(0.5) + 1e-9);
    let g2 = rng.random_range(min_gap..min_gap.max(0.5) + 1e-9);
    let a = (x0, x1 - g1);
    let b = (x0 + g2, x1);
    World {
        room: ([x0, -0.3, -0.1], [x1, 1.5, 1.0]),
        obstacles: vec![
            ("wall_a".into(), [(a.0 + a.1) / 2.0, 0.40, 0.45], [(a.1 - a.0) / 2.0, 0.025, 0.55]),
            ("wall_b".into(), [(b.0 + b.1) / 2.0, 0.85, 0.45], [(b.1 - b.0) / 2.0, 0.025, 0.55]),
        ],
        start: [0.0, 0.0, 0.0],
        goal: [1.0, 1.2, 0.5],
        duration_s: 40.0,
        description: format!(
            "The paper's maze with gaps of {g1:.3} m (wall_a) and {g2:.3} m (wall_b), 0.5 m in the paper"
        ),
    }
}

fn clutter(rng: &mut ChaCha8Rng, count: usize, min_gap: f64) -> Result<World, String> {
    let (start, goal) = ([0.0, 0.0, 1.0], [4.0, 0.0, 1.0]);
    let (lo, hi) = ([-0.5, -1.5, 0.0], [4.5, 1.5, 2.0]);
    let keep_clear = min_gap.max(0.3);
    let mut boxes: Vec<([f64; 3], [f64; 3])> = Vec::new();
    for _ in 0..count * 400 {
        if boxes.len() == count {
            break;
        }
        let h = [rng.random_range(0.05..0.3), rng.random_range(0.05..0.3), rng.random_range(0.05..0.5)];
        let on_floor = rng.random_bool(0.4);
        let z = if on_floor { h[2] } else { rng.random_range(h[2]..hi[2] - h[2]) };
        let c = [rng.random_range(0.5..3.5), rng.random_range(lo[1] + h[1]..hi[1] - h[1]), z];
        // Gaps are either closed (boxes that overlap or stand on the floor) or wide enough.
        let wall_gaps = [c[1] - h[1] - lo[1], hi[1] - c[1] - h[1], c[2] - h[2] - lo[2], hi[2] - c[2] - h[2]];
        let free = boxes.iter().all(|(d, e)| {
            let g = box_gap(d, e, &c, &h);
            g == 0.0 || g >= min_gap
        }) && wall_gaps.iter().all(|&g| g <= 1e-9 || g >= min_gap)
            && point_gap(&start, &c, &h) >= keep_clear
            && point_gap(&goal, &c, &h) >= keep_clear;
        if free {
            boxes.push((c, h));
        }
    }
    if boxes.len() < count {
        return Err(format!("only {} of {count} boxes fit with gaps of at least {min_gap} m", boxes.len()));
    }
    Ok(World {
        room: (lo, hi),
        obstacles: boxes.iter().enumerate().map(|(i, (c, h))| (format!("box_{i}"), *c, *h)).collect(),
        start,
        goal,
        duration_s: 60.0,
        description: format!(
            "A clutter of {} boxes, gaps between them closed or at least {min_gap:.3} m",
            boxes.len()
        ),
    })
}
