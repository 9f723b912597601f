//! `safeflight plan`: the planner alone, from each drone's start to its goal.

use crate::app::planning_world;
use crate::scenario::{LoadedScenario, MissionSpec};
use rand::SeedableRng;
use safeflight_planner::{Budget, PlannerSettings, plan};
use serde::Serialize;
use std::time::Duration;

/// The planner's result for one drone.
#[derive(Clone, Debug, Serialize)]
pub struct PlanReport {
    /// The drone.
    pub drone: String,
    /// Whether a path was found.
    pub found: bool,
    /// Why not, if not.
    pub error: Option<String>,
    /// Path length \[m\].
    pub cost_m: Option<f64>,
    /// Wall time to the first solution \[ms\].
    pub time_to_first_solution_ms: Option<f64>,
    /// Iterations run.
    pub iterations: u64,
    /// Nodes in the tree.
    pub tree_size: usize,
    /// Edge and point collision checks.
    pub collision_checks: u64,
    /// Wall time of the whole call \[ms\].
    pub planning_time_ms: f64,
    /// Legs planned: one to a `PlanTo` goal, one per waypoint of a route.
    pub legs: usize,
    /// The path, `[x, y, z]` \[m\].
    pub path: Vec<[f64; 3]>,
}

/// Plans for every drone of a scenario with the given budget (default: the scenario's
/// iteration budget) and seed (default: the scenario's).
pub fn plan_scenario(loaded: &LoadedScenario, budget: Option<Budget>, seed: Option<u64>) -> Vec<PlanReport> {
    let s = &loaded.scenario;
    let settings = crate::app::replan_settings(s).planner;
    let settings = PlannerSettings { budget: budget.unwrap_or(settings.budget), ..settings };
    let seed = seed.unwrap_or(s.seed);
    s.drones
        .iter()
        .zip(&loaded.vehicles)
        .enumerate()
        .map(|(i, (d, v))| {
            // A waypoint route is planned leg by leg, through every waypoint in order.
            let goals: Vec<[f64; 3]> = match &d.mission {
                MissionSpec::PlanTo(p) => vec![p.goal],
                MissionSpec::Waypoints(w) => w.waypoints.iter().map(|wp| wp.position).collect(),
            };
            let started = std::time::Instant::now();
            let world = crate::app::free_space(s)
                .map_err(|e| e.to_string())
                .and_then(|space| planning_world(s, &space, v.collision_radius_m).map_err(|e| e.to_string()));
            let mut report = PlanReport {
                drone: d.name.clone(),
                found: true,
                error: None,
                cost_m: Some(0.0),
                time_to_first_solution_ms: None,
                iterations: 0,
                tree_size: 0,
                collision_checks: 0,
                planning_time_ms: 0.0,
                legs: goals.len(),
                path: Vec::new(),
            };
            let mut from = d.start;
            for (leg, goal) in goals.iter().enumerate() {
                let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(seed);
                rng.set_stream(0x91a2_0000 + i as u64 + ((leg as u64) << 32));
                let leg_started = std::time::Instant::now();
                let outcome = world.as_ref().map_err(Clone::clone).and_then(|world| {
                    plan(world, from.into(), (*goal).into(), &settings, &mut rng).map_err(|e| e.to_string())
                });
                match outcome {
                    Ok(p) => {
                        if leg == 0 {
                            report.time_to_first_solution_ms = p
                                .stats
                                .time_to_first_solution
                                .map(|t| (t + (leg_started - started)).as_secs_f64() * 1e3);
                        }
                        report.cost_m = report.cost_m.map(|c| c + p.cost);
                        report.iterations += p.stats.iterations;
                        report.tree_size += p.stats.tree_size;
                        report.collision_checks += p.stats.collision_checks;
                        let skip = usize::from(!report.path.is_empty());
                        report.path.extend(p.path.iter().skip(skip).map(|q| [q.x, q.y, q.z]));
                    }
                    Err(error) => {
                        let error = if goals.len() > 1 {
                            format!("leg {} of {}: {error}", leg + 1, goals.len())
                        } else {
                            error
                        };
                        report = PlanReport {
                            found: false,
                            error: Some(error),
                            cost_m: None,
                            path: Vec::new(),
                            ..report
                        };
                        break;
                    }
                }
                from = *goal;
            }
            report.planning_time_ms = started.elapsed().as_secs_f64() * 1e3;
            report
        })
        .collect()
}

/// The reports as text.
pub fn to_text(reports: &[PlanReport]) -> String {
    let mut out = String::new();
    for r in reports {
        match (&r.error, r.cost_m) {
            (None, Some(cost)) => {
                out += &format!(
                    "drone {}: path of {:.3} m{}, {} points; first solution after {:.2} ms; {} iterations, {} nodes, {} collision checks in {:.1} ms\n",
                    r.drone,
                    cost,
                    if r.legs > 1 { format!(" through {} waypoints", r.legs) } else { String::new() },
                    r.path.len(),
                    r.time_to_first_solution_ms.unwrap_or(f64::NAN),
                    r.iterations,
                    r.tree_size,
                    r.collision_checks,
                    r.planning_time_ms
                );
                for p in &r.path {
                    out += &format!("  ({:.3}, {:.3}, {:.3})\n", p[0], p[1], p[2]);
                }
            }
            (e, _) => out += &format!("drone {}: NO PATH: {}\n", r.drone, e.as_deref().unwrap_or("?")),
        }
    }
    out
}

/// A `--time-ms` budget.
pub fn time_budget(ms: f64) -> Budget {
    Budget::Time(Duration::from_secs_f64(ms / 1e3))
}
