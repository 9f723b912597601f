//! Planner benchmark on the paper maze (plain `std::time`, medians of several runs).
//!
//! `cargo bench -p safeflight_planner --bench rrt`

use std::time::{Duration, Instant};

use nalgebra::Vector3;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use safeflight_planner::{
    Budget, PAPER_MAZE_GOAL, PAPER_MAZE_START, PlannerSettings, StartState, Trajectory, TrajectorySettings,
    paper_maze, plan, plan_warm,
};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let world = paper_maze(0.0).expect("world");
    let (start, goal) = (Vector3::from(PAPER_MAZE_START), Vector3::from(PAPER_MAZE_GOAL));

    // Time to first solution: stop right after it (iteration budget large enough).
    let mut first = Vec::new();
    let mut first_iters = Vec::new();
    for seed in 0..31 {
        let s = PlannerSettings {
            shorten: false,
            ..PlannerSettings::default().with_budget(Budget::Iterations(20_000))
        };
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let p = plan(&world, start, goal, &s, &mut rng).expect("path");
        first.push(p.stats.time_to_first_solution.expect("first").as_secs_f64() * 1e3);
        first_iters.push(p.stats.first_solution_iteration.expect("first") as f64);
    }
    println!(
        "first solution: median {:.3} ms, median iteration {} (31 seeds)",
        median(first),
        median(first_iters)
    );

    for budget_ms in [50u64, 200, 1000] {
        let mut costs = Vec::new();
        let mut tree_costs = Vec::new();
        let mut iters = Vec::new();
        for seed in 0..9 {
            let s = PlannerSettings::default().with_budget(Budget::Time(Duration::from_millis(budget_ms)));
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let p = plan(&world, start, goal, &s, &mut rng).expect("path");
            costs.push(p.cost);
            tree_costs.push(p.stats.tree_cost);
            iters.push(p.stats.iterations as f64);
        }
        let worst = costs.iter().copied().fold(0.0, f64::max);
        println!(
            "after {budget_ms} ms: cost median {:.4} m (worst {:.4}; shortest 2.930), \
             tree cost median {:.4}, {} iterations (9 seeds)",
            median(costs),
            worst,
            median(tree_costs),
            median(iters)
        );
    }

    // The replanning loop of the simulation (margin 0.02, v_max 0.5 m/s, a_max 0.29 m/s^2):
    // a 1500-iteration plan, its trajectory, then warm replans of 300 iterations from points
    // along the flight.
    let maze = paper_maze(0.02).expect("world");
    let limits = TrajectorySettings::new(0.5, 0.29);
    let (mut t_plan, mut t_traj, mut ratio, mut t_warm) = (vec![], vec![], vec![], vec![]);
    for seed in 0..9 {
        let s = PlannerSettings::default().with_budget(Budget::Iterations(1500));
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let t = Instant::now();
        let p = plan(&maze, start, goal, &s, &mut rng).expect("path");
        t_plan.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        let tr = Trajectory::new(&maze, &p.path, &StartState::at_rest(start), &limits).expect("trajectory");
        t_traj.push(t.elapsed().as_secs_f64() * 1e3);
        ratio.push(tr.duration() / (p.cost / limits.v_max + limits.v_max / limits.a_max));
        let warm = PlannerSettings::default().with_budget(Budget::Iterations(300));
        let mut prev = p.path.clone();
        for k in 1..8 {
            let at = tr.sample(tr.duration() * k as f64 / 8.0).pos;
            let t = Instant::now();
            let q = plan_warm(&maze, at, goal, &warm, &prev, &mut rng).expect("warm path");
            t_warm.push(t.elapsed().as_secs_f64() * 1e3);
            prev = q.path;
        }
    }
    println!(
        "maze margin 0.02: plan 1500 iterations median {:.2} ms; trajectory median {:.3} ms, \
         duration / (L/v_max + v_max/a_max) median {:.2} (worst {:.2}) (9 seeds)",
        median(t_plan),
        median(t_traj),
        median(ratio.clone()),
        ratio.iter().copied().fold(0.0, f64::max)
    );
    println!(
        "warm replan (300 iterations, 7 points along the flight x 9 seeds): median {:.2} ms",
        median(t_warm)
    );

    // Capsule edge check: random 0.5 m segments in the free box.
    let (lo, hi) = world.free_box();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let segs: Vec<_> = (0..10_000)
        .map(|_| {
            let a = lo + (hi - lo).component_mul(&Vector3::new(rng.random(), rng.random(), rng.random()));
            let d =
                Vector3::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5);
            (a, a + d)
        })
        .collect();
    let mut per = Vec::new();
    for _ in 0..7 {
        let t = Instant::now();
        let mut free = 0usize;
        for (a, b) in &segs {
            free += usize::from(world.is_segment_valid(*a, *b));
        }
        per.push(t.elapsed().as_secs_f64() * 1e9 / segs.len() as f64);
        std::hint::black_box(free);
    }
    println!("capsule edge check: median {:.0} ns per segment (10 000 segments, 7 runs)", median(per));
}
