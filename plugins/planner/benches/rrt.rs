//! Planner benchmark on the paper maze (plain `std::time`, medians and worst over seeds).
//!
//! `cargo bench -p safeflight_planner --bench rrt` (`-- --save-baseline NAME` keeps this run's
//! medians and worsts, `-- --baseline NAME` prints each measure's ratio to a kept run; see
//! `safeflight_core::bench_baseline`).
//!
//! One line per measure, `name median=.. worst=.. seeds=N | context`, so that
//! `grep '^cost_after_' ...` or `awk` picks a measure out of the output. Units are in the name.
//! "Worst" is the largest time or cost, or the lowest rate. Wall-clock budgets
//! ([`Budget::Time`]) make the costs and rates depend on machine load.

use std::time::{Duration, Instant};

use safeflight_core::bench_baseline::BenchBaseline;

use nalgebra::Vector3;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use safeflight_planner::{
    Budget, PAPER_MAZE_GOAL, PAPER_MAZE_SHORTEST_M, PAPER_MAZE_START, PlannerSettings, StartState,
    Trajectory, TrajectorySettings, paper_maze, plan, plan_warm,
};

fn median(v: Vec<f64>) -> f64 {
    safeflight_core::stats::median(&v).unwrap_or(f64::NAN)
}

/// Which end of the distribution is the worst.
#[derive(Clone, Copy)]
enum Worst {
    Highest,
    Lowest,
}

/// Prints one measure: `name median=.. worst=.. <over>=<n> | note`, `decimals` after the point.
fn report(
    base: &mut BenchBaseline,
    name: &str,
    values: &[f64],
    worst: Worst,
    decimals: usize,
    over: &str,
    note: &str,
) {
    let w = match worst {
        Worst::Highest => values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        Worst::Lowest => values.iter().copied().fold(f64::INFINITY, f64::min),
    };
    let m = median(values.to_vec());
    let vs = base.record(name, m, w);
    println!(
        "{name:<32} median={m:<10.decimals$} worst={w:<10.decimals$} {over}={} | {note}{vs}",
        values.len()
    );
}

fn main() {
    let mut base = BenchBaseline::from_env_or_exit("rrt");

    let world = paper_maze(0.0).expect("world");
    let (start, goal) = (Vector3::from(PAPER_MAZE_START), Vector3::from(PAPER_MAZE_GOAL));

    // Time to first solution, taken when it happens (the iteration budget is large enough for
    // every seed; the rest of the run does not change it).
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
    report(
        &mut base,
        "first_solution_ms",
        &first,
        Worst::Highest,
        3,
        "seeds",
        &format!("at iteration {} median", median(first_iters)),
    );

    // Anytime behaviour under wall-clock budgets; the 200 ms runs also give the rate of
    // segment (edge) checks, counted by the planner itself (`PlannerStats::segment_checks`).
    let mut rates = (Vec::new(), Vec::new());
    for budget_ms in [10u64, 50, 200, 1000] {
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
            if budget_ms == 200 {
                let secs = p.stats.planning_time.as_secs_f64();
                rates.0.push(p.stats.segment_checks as f64 / secs);
                rates.1.push(p.stats.collision_checks as f64 / secs);
            }
        }
        report(
            &mut base,
            &format!("cost_after_{budget_ms}ms_m"),
            &costs,
            Worst::Highest,
            4,
            "seeds",
            &format!(
                "shortest {PAPER_MAZE_SHORTEST_M:.3}; tree cost {:.4} median; {} iterations median",
                median(tree_costs),
                median(iters)
            ),
        );
    }
    report(
        &mut base,
        "segment_checks_per_s",
        &rates.0,
        Worst::Lowest,
        0,
        "seeds",
        &format!(
            "edge checks of planner + shortener, 200 ms runs; point + segment {:.0}/s median",
            median(rates.1)
        ),
    );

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
    report(
        &mut base,
        "replan_loop_plan_1500_iter_ms",
        &t_plan,
        Worst::Highest,
        2,
        "seeds",
        "maze margin 0.02, cold plan",
    );
    report(
        &mut base,
        "replan_loop_trajectory_ms",
        &t_traj,
        Worst::Highest,
        3,
        "seeds",
        "v_max 0.5 m/s, a_max 0.29 m/s^2",
    );
    report(
        &mut base,
        "replan_loop_duration_ratio",
        &ratio,
        Worst::Highest,
        2,
        "seeds",
        "duration / (L/v_max + v_max/a_max)",
    );
    report(
        &mut base,
        "replan_loop_warm_300_iter_ms",
        &t_warm,
        Worst::Highest,
        2,
        "replans",
        "7 points along the flight x 9 seeds",
    );

    // Capsule edge check: random segments from the free box, each coordinate moving by up to
    // 0.5 m (up to 0.87 m long).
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
    report(
        &mut base,
        "capsule_check_ns",
        &per,
        Worst::Highest,
        0,
        "runs",
        "per random segment, 10 000 a run",
    );
    base.finish_or_exit("rrt");
}
