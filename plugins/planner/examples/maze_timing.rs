//! Plan + trajectory timing on the paper maze (diagnostics; medians over seeds).
//!
//! `cargo run --release -p safeflight_planner --example maze_timing`
use std::time::Instant;

use nalgebra::Vector3;
use rand::SeedableRng;
use safeflight_planner::*;

fn median(v: Vec<f64>) -> f64 {
    safeflight_core::stats::median(&v).unwrap_or(f64::NAN)
}

fn main() {
    let world = paper_maze(0.02).expect("world");
    let (start, goal) = (Vector3::from(PAPER_MAZE_START), Vector3::from(PAPER_MAZE_GOAL));
    let limits = TrajectorySettings::new(0.5, 0.29);
    for iters in [300u64, 500, 1500, 3000] {
        let (mut tp, mut tt, mut cost, mut ratio, mut npts, mut short, mut checks) =
            (vec![], vec![], vec![], vec![], vec![], vec![], vec![]);
        for seed in 0..9 {
            let s = PlannerSettings::default().with_budget(Budget::Iterations(iters));
            let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(seed);
            let t = Instant::now();
            let p = plan(&world, start, goal, &s, &mut rng).expect("plan");
            tp.push(t.elapsed().as_secs_f64() * 1e3);
            let t = Instant::now();
            let tr = Trajectory::new(&world, &p.path, &StartState::at_rest(start), &limits).expect("traj");
            tt.push(t.elapsed().as_secs_f64() * 1e3);
            cost.push(p.cost);
            npts.push(p.path.len() as f64);
            short.push(p.stats.shortenings as f64);
            checks.push(p.stats.collision_checks as f64);
            ratio.push(tr.duration() / (p.cost / limits.v_max + limits.v_max / limits.a_max));
        }
        println!(
            "{iters:5} it: plan {:6.2} ms, cost {:.3}, {:3.0} pts, {:3.0} shortenings, {:7.0} checks | traj {:6.2} ms, ratio {:.2}",
            median(tp),
            median(cost),
            median(npts),
            median(short),
            median(checks),
            median(tt),
            median(ratio)
        );
    }
}
