//! Tests: fixtures as functions; collision checked independently of parry.

use nalgebra::Vector3;
use rand::SeedableRng;
use rand::rngs::ChaCha8Rng;

use crate::{
    BoxObstacle, Budget, InvalidReason, PlanError, PlannerSettings, PlanningWorld, Room, StartState,
    Trajectory, TrajectoryError, TrajectorySettings, plan,
};

fn v(x: f64, y: f64, z: f64) -> Vector3<f64> {
    Vector3::new(x, y, z)
}

/// The public fixture [`crate::paper_maze`], for a valid margin \[m\].
fn paper_maze(margin: f64) -> PlanningWorld {
    crate::paper_maze(margin).unwrap()
}

const MAZE_START: [f64; 3] = crate::PAPER_MAZE_START;
const MAZE_GOAL: [f64; 3] = crate::PAPER_MAZE_GOAL;

/// A wall across the room with a 0.18 m wide, full-height slot (0.04 m of play for the
/// 0.07 m sphere).
fn narrow_gap() -> PlanningWorld {
    PlanningWorld::new(
        Room { min: [0.0, 0.0, 0.0], max: [2.0, 2.0, 1.0] },
        vec![
            BoxObstacle::new("left", [0.455, 1.0, 0.5], [0.455, 0.05, 0.5]),
            BoxObstacle::new("right", [1.545, 1.0, 0.5], [0.455, 0.05, 0.5]),
        ],
        0.07,
        0.0,
    )
    .unwrap()
}

/// A wall with one window high up (z in [0.7, 0.95]): a path from low to low must climb.
fn window_climb() -> PlanningWorld {
    PlanningWorld::new(
        Room { min: [0.0, 0.0, 0.0], max: [2.0, 2.0, 1.2] },
        vec![
            BoxObstacle::new("below", [1.0, 1.0, 0.35], [1.0, 0.05, 0.35]),
            BoxObstacle::new("above", [1.0, 1.0, 1.075], [1.0, 0.05, 0.125]),
            BoxObstacle::new("left", [0.4, 1.0, 0.825], [0.4, 0.05, 0.125]),
            BoxObstacle::new("right", [1.6, 1.0, 0.825], [0.4, 0.05, 0.125]),
        ],
        0.07,
        0.01,
    )
    .unwrap()
}

/// A hall with a grid of pillars and a few floating crates.
fn cluttered_hall() -> PlanningWorld {
    let mut obs = Vec::new();
    for i in 0..4 {
        for j in 0..4 {
            let (x, y) = (0.6 + 0.8 * i as f64, 0.6 + 0.8 * j as f64);
            obs.push(BoxObstacle::new(format!("pillar_{i}{j}"), [x, y, 0.75], [0.12, 0.12, 0.75]));
        }
    }
    for (k, c) in [[1.0, 1.0, 0.6], [2.2, 1.8, 0.9], [1.4, 2.6, 0.4]].into_iter().enumerate() {
        obs.push(BoxObstacle::new(format!("crate_{k}"), c, [0.15, 0.15, 0.15]));
    }
    PlanningWorld::new(Room { min: [0.0, 0.0, 0.0], max: [3.2, 3.2, 1.5] }, obs, 0.07, 0.02).unwrap()
}

/// Exact sphere-box distance, independent of parry.
fn box_distance(o: &BoxObstacle, p: &Vector3<f64>) -> f64 {
    let mut s = 0.0;
    for i in 0..3 {
        let d = ((p[i] - o.center[i]).abs() - o.half_extents[i]).max(0.0);
        s += d * d;
    }
    f64::sqrt(s)
}

/// Clearance of a robot centre: min over obstacles and room faces (independent of parry).
fn clearance(world: &PlanningWorld, p: &Vector3<f64>) -> f64 {
    let room = world.room();
    let walls = (0..3).map(|i| (p[i] - room.min[i]).min(room.max[i] - p[i])).fold(f64::INFINITY, f64::min);
    world.obstacles().iter().map(|o| box_distance(o, p)).fold(walls, f64::min)
}

/// Dense sampling every 1 mm of the segment.
fn edge_clearance(world: &PlanningWorld, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let n = ((b - a).norm() / 1e-3).ceil().max(1.0) as usize;
    (0..=n).map(|k| clearance(world, &(a + (b - a) * (k as f64 / n as f64)))).fold(f64::INFINITY, f64::min)
}

fn assert_path_free(world: &PlanningWorld, path: &[Vector3<f64>]) {
    for (i, e) in path.windows(2).enumerate() {
        let c = edge_clearance(world, &e[0], &e[1]);
        assert!(c >= world.inflation() - 1e-9, "edge {i} clearance {c} < {}", world.inflation());
    }
}

fn run(world: &PlanningWorld, s: [f64; 3], g: [f64; 3], iters: u64, seed: u64) -> crate::Plan {
    let settings = PlannerSettings::default().with_budget(Budget::Iterations(iters));
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    plan(world, s.into(), g.into(), &settings, &mut rng).expect("path")
}

fn check_plan(world: &PlanningWorld, p: &crate::Plan, s: [f64; 3], g: [f64; 3]) {
    assert_eq!(p.path[0], Vector3::from(s));
    assert_eq!(*p.path.last().unwrap(), Vector3::from(g));
    assert_path_free(world, &p.path);
    let len: f64 = p.path.windows(2).map(|e| (e[1] - e[0]).norm()).sum();
    assert!((len - p.cost).abs() < 1e-9);
    assert!(p.stats.tree_cost >= p.cost - 1e-9);
}

#[test]
fn world_rejects_bad_input() {
    let room = Room { min: [0.0; 3], max: [1.0, 1.0, 0.0] };
    assert!(PlanningWorld::new(room, vec![], 0.07, 0.0).is_err());
    let room = Room { min: [0.0; 3], max: [1.0; 3] };
    assert!(PlanningWorld::new(room, vec![], -0.1, 0.0).is_err());
    let bad = BoxObstacle::new("flat", [0.5; 3], [0.1, 0.0, 0.1]);
    assert!(PlanningWorld::new(room, vec![bad], 0.07, 0.0).is_err());
}

#[test]
fn point_validity_and_reasons() {
    let w = paper_maze(0.0);
    assert!(w.is_point_valid(MAZE_START.into()).is_ok());
    assert!(w.is_point_valid(MAZE_GOAL.into()).is_ok());
    match w.is_point_valid(v(0.0, 0.40, 0.5)) {
        Err(InvalidReason::InObstacle { name, distance, .. }) => {
            assert_eq!(name, "wall_a");
            assert_eq!(distance, 0.0);
        }
        other => panic!("{other:?}"),
    }
    // 0.05 m from wall_b's face: too close for 0.07 m.
    let e = w.is_point_valid(v(0.75, 0.85 - 0.025 - 0.05, 0.5)).unwrap_err();
    assert!(e.to_string().contains("too close to obstacle `wall_b`"), "{e}");
    let e = w.is_point_valid(v(1.4, 0.0, 0.0)).unwrap_err();
    assert_eq!(e, InvalidReason::OutsideRoom { axis: 'x', value: 1.4, limit: 1.3 - 0.07, above: true });
    assert!(e.to_string().starts_with("outside the room (x = 1.4 > 1.23"));
    assert_eq!(w.is_point_valid(v(f64::NAN, 0.0, 0.0)), Err(InvalidReason::NotFinite));
}

#[test]
fn capsule_check_agrees_with_dense_sampling() {
    use rand::RngExt;
    let worlds = [paper_maze(0.0), cluttered_hall(), window_climb()];
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut disagreements = 0;
    let mut counts = [0usize; 2];
    for w in &worlds {
        let (lo, hi) = w.free_box();
        for _ in 0..1500 {
            let a = lo + (hi - lo).component_mul(&v(rng.random(), rng.random(), rng.random()));
            let d = v(rng.random(), rng.random(), rng.random()) * 2.0 - v(1.0, 1.0, 1.0);
            let b = a + d * 0.4;
            let exact = w.is_segment_valid(a, b);
            let c = edge_clearance(w, &a, &b);
            counts[exact as usize] += 1;
            // Valid => dense clearance holds; dense clearance clearly short => invalid.
            if (exact && c < w.inflation() - 1e-9) || (!exact && c > w.inflation() + 1e-6) {
                disagreements += 1;
            }
        }
    }
    assert_eq!(disagreements, 0);
    assert!(counts[0] > 500 && counts[1] > 500, "{counts:?}");
}

#[test]
fn distance_to_obstacles_matches_box_formula() {
    let w = cluttered_hall();
    for p in [v(0.1, 0.1, 0.1), v(0.6, 0.6, 0.2), v(1.0, 1.3, 0.6), v(3.0, 3.0, 1.4)] {
        let expect = w.obstacles().iter().map(|o| box_distance(o, &p)).fold(f64::INFINITY, f64::min);
        assert!((w.distance_to_obstacles(p) - expect).abs() < 1e-9);
    }
    assert!((w.distance_to_walls(v(0.1, 0.5, 0.7)) - 0.1).abs() < 1e-12);
}

#[test]
fn paper_maze_path() {
    let w = paper_maze(0.0);
    let p = run(&w, MAZE_START, MAZE_GOAL, 3000, 1);
    check_plan(&w, &p, MAZE_START, MAZE_GOAL);
    // The shortest path is 2.930 m; the straight line 1.640 m is blocked.
    assert!(p.cost > 2.90 && p.cost < 3.05, "cost {}", p.cost);
    assert!(p.stats.first_solution_iteration.is_some());
    assert!(p.stats.collision_checks > 0 && p.stats.tree_size > 100);
    check_counts(&p.stats);
}

/// The local segment count agrees with the world's counter (single thread): all that the
/// latter adds are the point checks, at most one an iteration plus the start and the goal.
fn check_counts(stats: &crate::PlannerStats) {
    let points = stats.collision_checks - stats.segment_checks;
    assert!(stats.segment_checks > 0 && (2..=stats.iterations + 2).contains(&points), "{stats:?}");
}

#[test]
fn paper_maze_rejects_a_bad_margin() {
    for margin in [-0.01, f64::NAN] {
        assert!(matches!(crate::paper_maze(margin), Err(crate::WorldError::InvalidRobot { .. })));
    }
}

#[test]
fn designed_worlds() {
    let cases = [
        (narrow_gap(), [1.0, 0.3, 0.5], [1.0, 1.7, 0.5]),
        (window_climb(), [0.5, 0.3, 0.2], [1.5, 1.7, 0.2]),
        (cluttered_hall(), [0.2, 0.2, 0.3], [2.6, 2.6, 1.2]),
    ];
    for (i, (w, s, g)) in cases.iter().enumerate() {
        for seed in 0..3 {
            let p = run(w, *s, *g, 3000, seed);
            check_plan(w, &p, *s, *g);
            if i == 1 {
                let top = p.path.iter().map(|q| q.z).fold(f64::MIN, f64::max);
                assert!(top >= 0.7 + 0.08 - 1e-9, "must climb through the window: {top}");
            }
            if i == 0 {
                // Through the slot, 1.4 m straight.
                assert!(p.cost < 1.41, "cost {}", p.cost);
            }
        }
    }
}

#[test]
fn cost_never_increases_with_iterations() {
    let w = paper_maze(0.0);
    for seed in 0..4 {
        let mut last = (f64::INFINITY, f64::INFINITY);
        for iters in [300, 600, 1200, 2400, 4800] {
            let settings = PlannerSettings::default().with_budget(Budget::Iterations(iters));
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let Ok(p) = plan(&w, MAZE_START.into(), MAZE_GOAL.into(), &settings, &mut rng) else {
                assert!(last.0.is_infinite(), "lost a solution with more iterations");
                continue;
            };
            assert!(p.cost <= last.0, "seed {seed}: {} > {}", p.cost, last.0);
            assert!(p.stats.tree_cost <= last.1, "seed {seed}: tree cost rose");
            last = (p.cost, p.stats.tree_cost);
        }
        assert!(last.0.is_finite());
    }
}

#[test]
fn same_seed_same_path() {
    let w = cluttered_hall();
    let a = run(&w, [0.2, 0.2, 0.3], [2.6, 2.6, 1.2], 2000, 42);
    let b = run(&w, [0.2, 0.2, 0.3], [2.6, 2.6, 1.2], 2000, 42);
    assert_eq!(a.path, b.path);
    assert_eq!(a.cost.to_bits(), b.cost.to_bits());
    assert_eq!(a.stats.collision_checks, b.stats.collision_checks);
    assert_eq!(a.stats.segment_checks, b.stats.segment_checks);
    let c = run(&w, [0.2, 0.2, 0.3], [2.6, 2.6, 1.2], 2000, 43);
    assert_ne!(a.path, c.path);
}

#[test]
fn invalid_start_and_goal() {
    let w = paper_maze(0.0);
    let s = PlannerSettings::default();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let e = plan(&w, v(0.0, 0.4, 0.5), MAZE_GOAL.into(), &s, &mut rng).unwrap_err();
    assert!(
        matches!(&e, PlanError::InvalidStart(InvalidReason::InObstacle { name, .. }) if name == "wall_a")
    );
    assert_eq!(e.to_string(), "invalid start: inside obstacle `wall_a`");
    let e = plan(&w, MAZE_START.into(), v(1.4, 1.2, 0.5), &s, &mut rng).unwrap_err();
    assert!(matches!(e, PlanError::InvalidGoal(InvalidReason::OutsideRoom { axis: 'x', .. })));
    let bad = PlannerSettings { goal_bias: 1.5, ..PlannerSettings::default() };
    assert!(matches!(
        plan(&w, MAZE_START.into(), MAZE_GOAL.into(), &bad, &mut rng),
        Err(PlanError::InvalidSettings(_))
    ));
}

#[test]
fn enclosed_goal_has_no_path() {
    let mut obs = vec![];
    let (c, h, t) = ([1.0, 1.0, 0.5], 0.3, 0.02);
    for (k, axis) in [0usize, 1, 2].into_iter().enumerate() {
        for sign in [-1.0, 1.0] {
            let mut centre = c;
            centre[axis] += sign * h;
            let mut half = [h + t; 3];
            half[axis] = t;
            obs.push(BoxObstacle::new(format!("cage_{k}_{sign}"), centre, half));
        }
    }
    let w = PlanningWorld::new(Room { min: [0.0; 3], max: [2.0, 2.0, 1.0] }, obs, 0.07, 0.0).unwrap();
    let s = PlannerSettings::default().with_budget(Budget::Iterations(1500));
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let e = plan(&w, v(0.2, 0.2, 0.2), c.into(), &s, &mut rng).unwrap_err();
    assert!(matches!(e, PlanError::NoPathWithinBudget { iterations: 1500, .. }), "{e}");
}

/// Checks every trajectory property on a 1 ms grid; returns the maximum speed seen.
fn check_trajectory(
    w: &PlanningWorld,
    traj: &Trajectory,
    start: &StartState,
    goal: Vector3<f64>,
    s: &TrajectorySettings,
) {
    let s0 = traj.sample(0.0);
    assert!((s0.pos - start.pos).norm() < 1e-9);
    assert!((s0.vel - start.vel).norm() < 1e-9);
    let dt = 1e-3;
    let n = (traj.duration() / dt).ceil() as usize + 50;
    let mut prev = traj.sample(0.0);
    for k in 1..=n {
        let cur = traj.sample(k as f64 * dt);
        assert!(cur.vel.norm() <= s.v_max * 1.005, "speed {}", cur.vel.norm());
        assert!(cur.acc.amax() <= s.a_max * 1.005, "acc {}", cur.acc.amax());
        // Continuity: steps bounded by the limits times dt (no jumps).
        assert!((cur.pos - prev.pos).norm() <= s.v_max * dt * 1.01);
        assert!((cur.vel - prev.vel).amax() <= s.a_max * dt * 1.01 + 1e-9);
        assert!(clearance(w, &cur.pos) >= w.inflation() - 1e-9, "collision at {}", k);
        assert_eq!(cur.yaw, s.yaw);
        prev = cur;
    }
    let end = traj.sample(traj.duration() + 1.0);
    assert!((end.pos - goal).norm() < 1e-12);
    assert_eq!(end.vel, Vector3::zeros());
    let just_before = traj.sample(traj.duration() - 1e-6);
    assert!((just_before.pos - goal).norm() < 1e-6);
    assert!(just_before.vel.norm() < 1e-4);
}

#[test]
fn trajectory_through_maze_path() {
    let w = paper_maze(0.02);
    let p = run(&w, MAZE_START, MAZE_GOAL, 3000, 5);
    let goal = Vector3::from(MAZE_GOAL);
    for (v_max, a_max) in [(1.0, 1.5), (0.5, 0.45)] {
        let s = TrajectorySettings::new(v_max, a_max);
        let start = StartState::at_rest(p.path[0]);
        let traj = Trajectory::new(&w, &p.path, &start, &s).unwrap();
        check_trajectory(&w, &traj, &start, goal, &s);
        // Not absurdly slow: at least a third of the limit on average.
        eprintln!("v_max {v_max} a_max {a_max}: {} s for {} m", traj.duration(), p.cost);
        // Tight corners (radius ~0.09 m) cap the speed there at ~sqrt(a_max r).
        assert!(traj.duration() < 5.0 * (p.cost / v_max + v_max / a_max));
    }
}

#[test]
fn trajectory_starts_from_moving_state() {
    let w = cluttered_hall();
    let (s, g) = ([0.2, 0.2, 0.3], [2.6, 2.6, 1.2]);
    let p = run(&w, s, g, 2000, 9);
    let settings = TrajectorySettings::new(0.8, 1.2);
    let first = Trajectory::new(&w, &p.path, &StartState::at_rest(p.path[0]), &settings).unwrap();
    // Replan mid-flight: start at the first trajectory's reference, go to the same goal.
    let mid = first.sample(0.4 * first.duration());
    assert!(mid.vel.norm() > 0.1);
    let start = StartState { pos: mid.pos, vel: mid.vel, acc: mid.acc };
    let mut rng = ChaCha8Rng::seed_from_u64(10);
    let replan = plan(&w, mid.pos, g.into(), &PlannerSettings::default(), &mut rng).unwrap();
    let second = Trajectory::new(&w, &replan.path, &start, &settings).unwrap();
    check_trajectory(&w, &second, &start, g.into(), &settings);
    assert!((second.sample(0.0).acc - mid.acc).norm() < 1e-9);
}

#[test]
fn trajectory_errors() {
    let w = paper_maze(0.0);
    let s = TrajectorySettings::new(1.0, 1.5);
    let start = StartState::at_rest(MAZE_START.into());
    // Straight through wall_a.
    let e = Trajectory::new(&w, &[MAZE_START.into(), MAZE_GOAL.into()], &start, &s).unwrap_err();
    assert!(matches!(e, TrajectoryError::Collision { .. }), "{e}");
    let fast = StartState::moving(MAZE_START.into(), v(2.0, 0.0, 0.0));
    let e = Trajectory::new(&w, &[v(0.2, 0.0, 0.0)], &fast, &s).unwrap_err();
    assert!(matches!(e, TrajectoryError::InitialSpeedTooHigh { .. }));
    assert_eq!(Trajectory::new(&w, &[], &start, &s), Err(TrajectoryError::EmptyPath));
    // Staying put is a zero-length trajectory.
    let t = Trajectory::new(&w, &[MAZE_START.into()], &start, &s).unwrap();
    assert_eq!(t.duration(), 0.0);
    assert_eq!(t.sample(1.0).pos, Vector3::from(MAZE_START));
}

#[test]
fn overshoot_is_repaired_by_waypoints() {
    // A tight zig-zag close to a wall: the raw minimum-jerk curve overshoots into the wall's
    // margin unless waypoints are inserted; the result must still be free.
    let w = narrow_gap();
    let path = [v(1.0, 0.3, 0.5), v(1.0, 0.8, 0.5), v(1.0, 1.2, 0.5), v(0.3, 1.2, 0.5)];
    let s = TrajectorySettings::new(1.0, 2.0);
    let start = StartState::at_rest(path[0]);
    let traj = Trajectory::new(&w, &path, &start, &s).unwrap();
    check_trajectory(&w, &traj, &start, path[3], &s);
    // The curve interpolates its waypoints, which start and end at the path's ends (the
    // sweep above, not an insertion count, is what proves the overshoot harmless).
    let wp = traj.waypoints();
    assert_eq!(wp[0], path[0]);
    assert_eq!(*wp.last().unwrap(), path[3]);
}

#[test]
fn trajectory_duration_near_time_optimal_on_maze() {
    // Goal 1: duration / (L / v_max + v_max / a_max) on the maze, every seed.
    let w = paper_maze(0.02);
    let s = TrajectorySettings::new(0.5, 0.29);
    for seed in 0..4 {
        let p = run(&w, MAZE_START, MAZE_GOAL, 1500, seed);
        let start = StartState::at_rest(p.path[0]);
        let traj = Trajectory::new(&w, &p.path, &start, &s).unwrap();
        check_trajectory(&w, &traj, &start, MAZE_GOAL.into(), &s);
        let ratio = traj.duration() / (p.cost / s.v_max + s.v_max / s.a_max);
        assert!(ratio < 1.85, "seed {seed}: ratio {ratio}");
        // The reduced waypoint set is small and every edge of it is free.
        let wp = traj.waypoints();
        assert!(wp.len() < 16, "{} waypoints", wp.len());
        assert_path_free(&w, wp);
    }
}

#[test]
fn trajectory_through_sharp_and_stopping_corners() {
    // A 150 deg hairpin (a stop) and a zero-length start edge from a moving state.
    let w = cluttered_hall();
    let path = [v(0.2, 0.2, 0.3), v(0.2, 1.0, 0.3), v(0.35, 0.3, 0.3)];
    let s = TrajectorySettings::new(0.8, 1.0);
    let start = StartState::at_rest(path[0]);
    let traj = Trajectory::new(&w, &path, &start, &s).unwrap();
    check_trajectory(&w, &traj, &start, path[2], &s);
    let moving = StartState::moving(v(0.2, 0.2, 0.3), v(0.0, 0.3, 0.0));
    let traj = Trajectory::new(&w, &[v(0.2, 0.2, 0.3)], &moving, &s).unwrap();
    check_trajectory(&w, &traj, &moving, v(0.2, 0.2, 0.3), &s);
}

/// Length of the warm-start seed bound: `start` to the nearest vertex, then the rest.
fn seed_bound(start: &Vector3<f64>, prev: &[Vector3<f64>]) -> f64 {
    let j = (0..prev.len())
        .min_by(|&a, &b| (prev[a] - start).norm().total_cmp(&(prev[b] - start).norm()))
        .unwrap();
    (prev[j] - start).norm() + prev[j..].windows(2).map(|e| (e[1] - e[0]).norm()).sum::<f64>()
}

#[test]
fn warm_start_never_worse_than_previous_path() {
    let w = paper_maze(0.02);
    let goal = Vector3::from(MAZE_GOAL);
    for seed in 0..3 {
        let cold = run(&w, MAZE_START, MAZE_GOAL, 1500, seed);
        let traj = Trajectory::new(
            &w,
            &cold.path,
            &StartState::at_rest(cold.path[0]),
            &TrajectorySettings::new(0.5, 0.29),
        )
        .unwrap();
        let mut prev = cold.path.clone();
        let mut rng = ChaCha8Rng::seed_from_u64(100 + seed);
        let settings = PlannerSettings::default().with_budget(Budget::Iterations(300));
        // Replan along the flight, each time from the path returned by the last replan.
        for k in 1..8 {
            let at = traj.sample(traj.duration() * k as f64 / 8.0).pos;
            let bound = seed_bound(&at, &prev);
            let p = crate::plan_warm(&w, at, goal, &settings, &prev, &mut rng).unwrap();
            check_plan(&w, &p, at.into(), MAZE_GOAL);
            assert!(p.cost <= bound + 1e-9, "seed {seed} step {k}: {} > {bound}", p.cost);
            assert_eq!(p.stats.first_solution_iteration, Some(0));
            check_counts(&p.stats);
            prev = p.path;
        }
    }
    // A blocked previous path (straight through wall_a) is ignored: a plain plan.
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let s = PlannerSettings::default().with_budget(Budget::Iterations(1500));
    let p = crate::plan_warm(&w, MAZE_START.into(), goal, &s, &[MAZE_START.into(), goal], &mut rng).unwrap();
    check_plan(&w, &p, MAZE_START, MAZE_GOAL);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let q = plan(&w, MAZE_START.into(), goal, &s, &mut rng).unwrap();
    assert_eq!(p.path, q.path);
}

/// A wall across the room with a 0.3 m wide, full-height slot at x in [0.85, 1.15], and a
/// 0.02 m margin: inflation 0.09 m.
fn narrow_gap_with_margin() -> PlanningWorld {
    PlanningWorld::new(
        Room { min: [0.0, 0.0, 0.0], max: [2.0, 2.0, 1.0] },
        vec![
            BoxObstacle::new("left", [0.425, 1.0, 0.5], [0.425, 0.05, 0.5]),
            BoxObstacle::new("right", [1.575, 1.0, 0.5], [0.425, 0.05, 0.5]),
        ],
        0.07,
        0.02,
    )
    .unwrap()
}

#[test]
fn a_start_inside_the_margin_is_planned_from_and_led_out_of_it() {
    let w = narrow_gap_with_margin();
    // 0.08 m from the wall `left` (face at y = 0.95): outside the vehicle's radius (0.07 m),
    // inside the planner's inflation (0.09 m), moving along the wall.
    let start = v(0.5, 0.95 - 0.08, 0.5);
    let goal = v(1.0, 1.6, 0.5);
    assert!(w.is_point_valid(start).is_err());
    let settings = PlannerSettings::default().with_budget(Budget::Iterations(1500));
    for seed in 0..5 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let p = plan(&w, start, goal, &settings, &mut rng)
            .expect("a start outside the hard radius is planned from");
        assert_eq!(p.path[0], start);
        let len: f64 = p.path.windows(2).map(|e| (e[1] - e[0]).norm()).sum();
        assert!((len - p.cost).abs() < 1e-9);
        // The way out never comes closer than the start; everything after it keeps the inflation.
        let first_free = p.path.iter().position(|q| w.is_point_valid(*q).is_ok()).unwrap();
        assert!(first_free >= 1);
        for (i, e) in p.path.windows(2).enumerate() {
            let c = edge_clearance(&w, &e[0], &e[1]);
            let need = if i < first_free { 0.08 } else { w.inflation() };
            assert!(c >= need - 1e-6, "seed {seed}, edge {i}: clearance {c} < {need}");
        }
        let start_state = StartState::moving(start, v(0.2, 0.0, 0.0));
        let limits = TrajectorySettings::new(0.5, 0.3);
        let traj =
            Trajectory::new(&w, &p.path, &start_state, &limits).expect("a trajectory out of the margin");
        let dt = 1e-3;
        for k in 0..=((traj.duration() / dt) as usize) {
            let t = k as f64 * dt;
            let c = clearance(&w, &traj.sample(t).pos);
            assert!(c >= w.robot_radius(), "seed {seed}: clearance {c} at {t} s");
            if t > 2.0 {
                assert!(c >= w.inflation() - 1e-9, "seed {seed}: still inside the margin at {t} s ({c} m)");
            }
        }
    }
}

#[test]
fn a_start_within_the_vehicle_radius_is_refused_with_that_radius() {
    let w = narrow_gap_with_margin();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let e = plan(&w, v(0.5, 0.95 - 0.06, 0.5), v(1.0, 1.6, 0.5), &PlannerSettings::default(), &mut rng)
        .unwrap_err();
    match e {
        PlanError::InvalidStart(InvalidReason::InObstacle { name, distance, required }) => {
            assert_eq!(name, "left");
            assert!((distance - 0.06).abs() < 1e-9 && required == 0.07, "{distance} {required}");
        }
        other => panic!("{other}"),
    }
}

/// A long straight flight from rest in an empty room (a grid_64 corner's diagonal): the edge
/// cruises near `v_max` between two ramps, instead of failing the limits (5.87 m) or crawling
/// up and down one slow ramp (5.80 m: 23 s).
#[test]
fn a_long_straight_edge_cruises_at_the_speed_limit() {
    let w = PlanningWorld::new(Room { min: [-2.6, -2.6, 0.0], max: [2.6, 2.6, 2.0] }, vec![], 0.07, 0.02)
        .unwrap();
    let s = TrajectorySettings::new(0.5, 1.0);
    for goal in [[2.05, 2.05, 1.0], [2.0, 2.0, 1.0], [2.1, -2.0, 1.5]] {
        let (a, b) = (Vector3::new(-2.1, -2.1, 1.0), Vector3::from(goal));
        let start = StartState::at_rest(a);
        let traj = Trajectory::new(&w, &[a, b], &start, &s).unwrap();
        check_trajectory(&w, &traj, &start, b, &s);
        let d = (b - a).norm();
        // The cruise at 0.99 v_max plus one ramp's worth of time (v / a at most each way).
        assert!(
            traj.duration() < d / (0.99 * s.v_max) + s.v_max / s.a_max * 2.0,
            "{} s for {d} m",
            traj.duration()
        );
    }
}
