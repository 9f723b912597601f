//! Seeded worlds to test on: `safeflight generate FAMILY --seed N`, written as ordinary
//! scenario files.
//!
//! Five families ([`Family`]): a forest of thin pillars, a wall with a small window above or
//! below the start height and a beam behind it, a slalom of walls, the paper's maze with
//! narrowed gaps, a clutter of boxes. The generator draws a world from its seed, writes it as
//! a scenario (the filter on, the shipped settings otherwise), loads it back through the same
//! parser and validation as `run` (so the start and the goal respect every clearance), and
//! checks that it is solvable for the planner's inflated sphere by planning from the start to
//! the goal with a large budget. A world that fails is drawn again from the next attempt's
//! stream, so the same seed always gives the same world, and a family and count that cannot be
//! solved is an error, not a file.

mod families;
pub mod suite;

use crate::scenario::LoadedScenario;
use nalgebra::Vector3;
use rand::SeedableRng;
use rand::rngs::ChaCha8Rng;
use safeflight_planner::{Budget, PlannerSettings, plan};
use std::fmt::Write;

pub use families::Family;

/// What to generate.
#[derive(Clone, Debug, PartialEq)]
pub struct GenerateOptions {
    /// The family.
    pub family: Family,
    /// Seed of the world (and of the scenario's runs).
    pub seed: u64,
    /// Pillars, walls or boxes (`None`: the family's default).
    pub count: Option<usize>,
    /// Smallest gap between two obstacles (or an obstacle and a wall) on the way \[m\] (`None`:
    /// the planner's inflated diameter plus 3 cm).
    pub min_gap_m: Option<f64>,
}

/// A drawn world: the room, the obstacles, the start and the goal.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct World {
    pub room: ([f64; 3], [f64; 3]),
    pub obstacles: Vec<(String, [f64; 3], [f64; 3])>,
    pub start: [f64; 3],
    pub goal: [f64; 3],
    /// Scenario duration \[s\].
    pub duration_s: f64,
    /// One line on what was drawn (the file's header).
    pub description: String,
}

/// The radius of the vehicle the worlds are made for (the Crazyflie 2.0) \[m\].
pub(crate) const VEHICLE_RADIUS_M: f64 = 0.07;

/// The planner's default margin \[m\] (see `PlannerSpec`).
pub(crate) const PLANNER_MARGIN_M: f64 = 0.04;

/// The smallest gap by default: the planner's inflated diameter plus 3 cm \[m\].
pub fn default_min_gap_m() -> f64 {
    2.0 * (VEHICLE_RADIUS_M + PLANNER_MARGIN_M) + 0.03
}

/// Attempts at drawing a solvable world before giving up.
const ATTEMPTS: u64 = 20;

/// RRT* iterations of the solvability check.
const SOLVE_ITERATIONS: u64 = 30_000;

/// Why no world was generated.
#[derive(Debug, thiserror::Error)]
pub enum GenerateError {
    /// An option is out of range.
    #[error("--{option} = {value}: {allowed}")]
    Option {
        /// The option.
        option: &'static str,
        /// Its value.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// No drawn world was solvable.
    #[error(
        "no solvable {family} world in {ATTEMPTS} attempts (seed {seed}): the last one failed with: {reason}; try fewer obstacles or a wider --min-gap"
    )]
    Unsolvable {
        /// The family.
        family: &'static str,
        /// The seed.
        seed: u64,
        /// Why the last attempt failed.
        reason: String,
    },
}

/// The scenario file text of a solvable world of `options`.
pub fn generate(options: &GenerateOptions) -> Result<String, GenerateError> {
    let min_gap = options.min_gap_m.unwrap_or_else(default_min_gap_m);
    let inflated = 2.0 * (VEHICLE_RADIUS_M + PLANNER_MARGIN_M);
    if !(min_gap.is_finite() && min_gap > inflated && min_gap <= 1.0) {
        return Err(GenerateError::Option {
            option: "min-gap",
            value: min_gap.to_string(),
            allowed: format!("must be above the planner's inflated diameter {inflated:.2} m and at most 1 m"),
        });
    }
    let (lo, hi) = options.family.count_range();
    let count = options.count.unwrap_or(options.family.default_count());
    if !(lo..=hi).contains(&count) {
        return Err(GenerateError::Option {
            option: "count",
            value: count.to_string(),
            allowed: format!("must be in {lo}..={hi} for {}", options.family.name()),
        });
    }
    let mut reason = String::new();
    for attempt in 0..ATTEMPTS {
        let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
        rng.set_stream(0x6e6e_0000 + attempt);
        let text = match options.family.draw(&mut rng, count, min_gap) {
            Ok(world) => scenario_text(options, &world, attempt),
            Err(e) => {
                reason = e;
                continue;
            }
        };
        match check_solvable(&text, options.seed) {
            Ok(()) => return Ok(text),
            Err(e) => reason = e,
        }
    }
    Err(GenerateError::Unsolvable { family: options.family.name(), seed: options.seed, reason })
}

/// Whether the scenario loads (parse, validation) and its planner finds a way.
fn check_solvable(text: &str, seed: u64) -> Result<(), String> {
    let loaded = LoadedScenario::from_text(text, "generated.ron", None).map_err(|e| e.to_string())?;
    let s = &loaded.scenario;
    let space = crate::app::free_space(s).map_err(|e| e.to_string())?;
    let d = &s.drones[0];
    let world = crate::app::planning_world(s, &space, loaded.vehicles[0].collision_radius_m)
        .map_err(|e| e.to_string())?;
    let goal = match &d.mission {
        crate::scenario::MissionSpec::PlanTo(p) => p.goal,
        crate::scenario::MissionSpec::Waypoints(_) => unreachable!("generated worlds plan"),
    };
    let settings = PlannerSettings::default().with_budget(Budget::Iterations(SOLVE_ITERATIONS));
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    plan(&world, Vector3::from(d.start), Vector3::from(goal), &settings, &mut rng)
        .map(|_| ())
        .map_err(|e| e.to_string())
}

fn v3(v: &[f64; 3]) -> String {
    format!("({}, {}, {})", num(v[0]), num(v[1]), num(v[2]))
}

/// A coordinate with at most 4 decimals (0.1 mm), as short as it goes.
fn num(x: f64) -> String {
    let s = format!("{:.4}", x);
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0.0".into()
    } else if s.contains('.') {
        s.into()
    } else {
        format!("{s}.0")
    }
}

/// The scenario file of a world.
fn scenario_text(options: &GenerateOptions, w: &World, attempt: u64) -> String {
    let family = options.family.name();
    let mut out = String::new();
    let _ = writeln!(
        out,
        "// Generated by `safeflight generate {family} --seed {}`{}.",
        options.seed,
        options_text(options)
    );
    let _ = writeln!(
        out,
        "// {} (attempt {attempt}; solvable for the planner's inflated sphere).",
        w.description
    );
    let _ = writeln!(out, "Scenario(");
    let _ = writeln!(out, "    name: \"{family}-seed{}\",", options.seed);
    let _ = writeln!(out, "    seed: {},", options.seed);
    let _ = writeln!(out, "    duration_s: {},", num(w.duration_s));
    let _ = writeln!(out, "    room: (min: {}, max: {}),", v3(&w.room.0), v3(&w.room.1));
    let _ = writeln!(out, "    obstacles: [");
    for (name, c, h) in &w.obstacles {
        let _ = writeln!(out, "        (name: \"{name}\", center: {}, half_extents: {}),", v3(c), v3(h));
    }
    let _ = writeln!(out, "    ],");
    let _ = writeln!(out, "    drones: [");
    let _ = writeln!(out, "        (");
    let _ = writeln!(out, "            name: \"cf1\",");
    let _ = writeln!(out, "            start: {},", v3(&w.start));
    let _ = writeln!(
        out,
        "            mission: PlanTo((goal: {}, goal_radius_m: 0.05, hold_s: 1.0)),",
        v3(&w.goal)
    );
    let _ = writeln!(out, "        ),");
    let _ = writeln!(out, "    ],");
    let _ = writeln!(out, "    filter: (enabled: true, horizon_steps: 20),");
    let _ = writeln!(out, "    planner: (safety_margin_m: {}),", num(PLANNER_MARGIN_M));
    let _ = writeln!(out, "    disturbance: (force_box_n: (0.002, 0.002, 0.002)),");
    let _ = writeln!(out, "    on_collision: StopRun,");
    let _ = writeln!(out, ")");
    out
}

fn options_text(o: &GenerateOptions) -> String {
    let mut s = String::new();
    if let Some(c) = o.count {
        let _ = write!(s, " --count {c}");
    }
    if let Some(g) = o.min_gap_m {
        let _ = write!(s, " --min-gap {g}");
    }
    s
}
