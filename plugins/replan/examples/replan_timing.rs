//! Times one RRT* plan and one trajectory on the paper maze (diagnostics).
use nalgebra::Vector3;
use rand::SeedableRng;
use safeflight_planner::*;
use std::time::Instant;

fn main() {
    let world = PlanningWorld::new(
        Room { min: [-0.3, -0.3, -0.1], max: [1.3, 1.5, 1.0] },
        vec![
            BoxObstacle::new("wall_a", [0.25, 0.40, 0.45], [0.55, 0.025, 0.55]),
            BoxObstacle::new("wall_b", [0.75, 0.85, 0.45], [0.55, 0.025, 0.55]),
        ],
        0.07,
        0.02,
    )
    .unwrap();
    let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(1);
    for iters in [500u64, 1500, 3000] {
        let s = PlannerSettings::default().with_budget(Budget::Iterations(iters));
        let t = Instant::now();
        let p = plan(&world, Vector3::zeros(), Vector3::new(1.0, 1.2, 0.5), &s, &mut rng).unwrap();
        let plan_ms = t.elapsed().as_secs_f64() * 1e3;
        let t = Instant::now();
        let tr = Trajectory::new(
            &world,
            &p.path,
            &StartState::at_rest(Vector3::zeros()),
            &TrajectorySettings::new(0.5, 0.29),
        )
        .unwrap();
        let traj_ms = t.elapsed().as_secs_f64() * 1e3;
        println!(
            "{iters} iterations: plan {plan_ms:.1} ms (cost {:.3}, {} points), trajectory {traj_ms:.1} ms ({:.1} s)",
            p.cost,
            p.path.len(),
            tr.duration()
        );
    }
}
