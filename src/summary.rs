//! The run's summary: what a user reads at the end, and its JSON form.

use crate::scenario::LoadedScenario;
use crate::simulation::RunEnd;
use bevy_ecs::prelude::*;
use safeflight_core::{Collisions, Drone, MissionPhase, MissionStatus, SimClock};
use safeflight_mission::{
    AngleBounds, FlightStats, GapTrack, ProgressSettings, ProgressStats, ProximitySettings, ProximityStats,
};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::PathBuf;

/// Roll, pitch and yaw values \[rad\].
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Angles {
    /// Roll \[rad\].
    pub roll: f64,
    /// Pitch \[rad\].
    pub pitch: f64,
    /// Yaw \[rad\].
    pub yaw: f64,
}

impl Angles {
    fn from(v: &nalgebra::Vector3<f64>) -> Self {
        Self { roll: v.x, pitch: v.y, yaw: v.z }
    }
}

/// One collision.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct CollisionSummary {
    /// Simulation time \[s\].
    pub time_s: f64,
    /// What was hit.
    pub with: String,
}

/// Collisions by what was hit.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct CollisionsByKind {
    /// With another drone.
    pub drone: u64,
    /// With a wall, the floor, the ceiling or a static box.
    pub static_obstacle: u64,
    /// With a moving box.
    pub moving_obstacle: u64,
}

/// Near-miss episodes by what was near (see `safeflight_mission::proximity`).
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct NearMissesByKind {
    /// Separation episodes: another drone's sphere nearer than the threshold.
    pub drone: u64,
    /// Clearance episodes: a wall, a static or a moving box nearer than the threshold.
    pub obstacle: u64,
}

/// Distribution of planning times \[ms\].
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct PlanTimes {
    /// Median \[ms\].
    pub median: f64,
    /// Largest \[ms\].
    pub max: f64,
}

/// What the planner did for one drone.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct PlannerSummary {
    /// Successful plans.
    pub replans: u64,
    /// Successful plans that replaced the trajectory being flown.
    pub adopted: u64,
    /// Failed plans (the previous trajectory was kept).
    pub failures: u64,
    /// Failed plans by reason.
    pub failure_reasons: std::collections::BTreeMap<String, u64>,
    /// Wall time per plan (RRT* + trajectory) \[ms\].
    pub plan_ms: PlanTimes,
    /// Cost of the latest path \[m\].
    pub last_cost_m: f64,
    /// Replans at which the trajectory being flown would meet a moving box within the
    /// look-ahead (space-time conflicts).
    pub spacetime_conflicts: u64,
    /// Conflicts avoided by a clear replan without waiting.
    pub conflicts_avoided: u64,
    /// Waits begun short of a moving box.
    pub waits: u64,
    /// Time spent in finished waits \[s\].
    pub wait_s: f64,
}

impl PlannerSummary {
    fn from(log: &safeflight_replan::PlannerLog) -> Self {
        let ms = &log.plan_ms;
        let median = safeflight_core::stats::median(ms).unwrap_or(0.0);
        let max = safeflight_core::stats::quantile(ms, 1.0).unwrap_or(0.0);
        Self {
            replans: log.replans,
            adopted: log.adopted,
            failures: log.failures,
            failure_reasons: log.failure_reasons.iter().map(|(k, v)| ((*k).to_owned(), *v)).collect(),
            plan_ms: PlanTimes { median, max },
            last_cost_m: log.last_cost_m,
            spacetime_conflicts: log.spacetime_conflicts,
            conflicts_avoided: log.avoided,
            waits: log.waits,
            wait_s: log.wait_s,
        }
    }
}

/// Distribution of the filter's step times \[us\] (wall clock).
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct SolveTimes {
    /// Median \[us\].
    pub median: f64,
    /// 90th percentile \[us\].
    pub p90: f64,
    /// 99th percentile \[us\].
    pub p99: f64,
    /// Largest \[us\].
    pub max: f64,
}

/// What the safety filter did for one drone.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct FilterSummary {
    /// Steps filtered.
    pub steps: u64,
    /// Steps where u_safe differed from u_des (beyond 1e-6 N).
    pub interventions: u64,
    /// Steps that applied a backup input (the last certified plan, or a hover hold).
    pub fallbacks: u64,
    /// Steps whose QP was infeasible.
    pub infeasible: u64,
    /// Steps whose solver failed or whose solution was rejected by the filter's own checks.
    pub solver_failures: u64,
    /// Fallback steps before any plan was certified (nothing guaranteed those inputs).
    pub uncertified_steps: u64,
    /// Steps certified by the filter's tightened retry: a certified plan, not the exact
    /// minimiser of eq. 7 (see `FilterSettings::tightened_retry`).
    pub tightened_steps: u64,
    /// Steps that solved a QP.
    pub qp_steps: u64,
    /// Step times \[us\].
    pub solve_us: SolveTimes,
    /// Frobenius norm of the applied input's rate of change, `sqrt(sum ||du f_ctrl||^2)` [N/s].
    pub chattering: f64,
}

impl FilterSummary {
    fn from(stats: &safeflight_safety::FilterStats) -> Self {
        let q = |p: f64| stats.solve_time_quantile_us(p).unwrap_or(0.0);
        Self {
            steps: stats.steps,
            interventions: stats.interventions,
            fallbacks: stats.fallbacks,
            infeasible: stats.infeasible,
            solver_failures: stats.solver_failures,
            uncertified_steps: stats.uncertified_steps,
            tightened_steps: stats.tightened,
            qp_steps: stats.qp_solves,
            solve_us: SolveTimes {
                median: safeflight_core::stats::median(&stats.solve_times_us).unwrap_or(0.0),
                p90: q(0.9),
                p99: q(0.99),
                max: q(1.0),
            },
            chattering: stats.chattering(),
        }
    }
}

/// How a drone's yields ended.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct YieldsEnded {
    /// The detour around a parked drone was reached.
    pub reached: u64,
    /// The blocker went by.
    pub passed: u64,
    /// The yield timed out.
    pub timeout: u64,
}

/// What happened to one drone.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct DroneSummary {
    /// Its name.
    pub name: String,
    /// Whether it reached its goal region.
    pub reached_goal: bool,
    /// When it first reached it \[s\].
    pub time_to_goal_s: Option<f64>,
    /// Mission state at the end: `flying`, `finished` or `stopped: REASON`.
    pub mission: String,
    /// Number of collisions.
    pub collisions: usize,
    /// The collisions.
    pub collision_events: Vec<CollisionSummary>,
    /// The collisions by kind.
    pub collisions_by_kind: CollisionsByKind,
    /// Smallest gap between this drone's collision sphere and another drone's over the run
    /// (centre distance minus both radii; 0 is touching) \[m\]; `None` for a drone alone.
    pub min_separation_m: Option<f64>,
    /// The drone it was to.
    pub min_separation_with: Option<String>,
    /// When \[s\].
    pub min_separation_time_s: Option<f64>,
    /// Smallest gap between this drone's collision sphere and a wall, a static box or a moving
    /// box over the run \[m\].
    pub min_clearance_m: Option<f64>,
    /// The surface it was to (an obstacle's name, `wall_x_min`, `floor`, ...).
    pub min_clearance_with: Option<String>,
    /// When \[s\].
    pub min_clearance_time_s: Option<f64>,
    /// Near-miss episodes (separation or clearance below `near_miss_threshold_m`).
    pub near_misses: u64,
    /// The near misses by kind.
    pub near_misses_by_kind: NearMissesByKind,
    /// Total time the drone was stalled: flying without getting `min_progress_m` closer to its
    /// goal for `stall_window_s` (see `safeflight_mission::progress`) \[s\].
    pub stalled_s: f64,
    /// Stall episodes.
    pub stall_episodes: usize,
    /// Whether it was still stalled at the end of the run (a deadlock, if the others are too).
    pub stalled_at_end: bool,
    /// Times it yielded to another drone with a detour goal (`mission.resolve_deadlocks`; see
    /// `safeflight_replan::detour`); 0 for a drone that does not plan its own way.
    pub yields: u64,
    /// Total time spent yielding \[s\].
    pub yield_s: f64,
    /// The yields ended, by why: `reached` (the detour around a parked drone), `passed` (the
    /// blocker went by), `timeout`.
    pub yields_ended: YieldsEnded,
    /// Whether it was still yielding at the end of the run.
    pub yielding_at_end: bool,
    /// Largest |roll|, |pitch|, |yaw| \[rad\].
    pub max_abs_angle_rad: Angles,
    /// Largest excess over each bound \[rad\].
    pub max_violation_rad: Angles,
    /// Steps at which any bound was exceeded.
    pub violation_steps: u64,
    /// Steps at which roll, pitch, yaw were exceeded.
    pub violation_steps_per_axis: [u64; 3],
    /// Largest speed [m/s].
    pub max_speed_mps: f64,
    /// Path length \[m\].
    pub distance_m: f64,
    /// The planner's statistics (drones with a `PlanTo` mission).
    pub planner: Option<PlannerSummary>,
    /// The safety filter's statistics (when the filter ran).
    pub filter: Option<FilterSummary>,
}

/// The summary of a run.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// Where the scenario came from.
    pub scenario_file: String,
    /// Seed.
    pub seed: u64,
    /// Program version.
    pub version: String,
    /// Steps run.
    pub steps: u64,
    /// Simulated time \[s\].
    pub sim_time_s: f64,
    /// Wall time of the step loop \[s\].
    pub wall_time_s: f64,
    /// Simulated time over wall time.
    pub real_time_factor: f64,
    /// Why the run ended.
    pub end: String,
    /// Whether the run completed (not interrupted, no internal failure).
    pub completed: bool,
    /// The angle bounds the violations refer to \[rad\].
    pub angle_bounds_rad: Angles,
    /// The gap below which a separation or clearance is a near miss \[m\].
    pub near_miss_threshold_m: f64,
    /// A drone flying this long without getting `min_progress_m` closer to its goal is stalled
    /// \[s\].
    pub stall_window_s: f64,
    /// The least progress that counts \[m\].
    pub min_progress_m: f64,
    /// The log file, if any.
    pub log_path: Option<PathBuf>,
    /// The Foxglove layout written next to the log, if any.
    pub layout_path: Option<PathBuf>,
    /// An error while writing the log, if any.
    pub log_error: Option<String>,
    /// Per drone, in scenario order.
    pub drones: Vec<DroneSummary>,
    /// The moving boxes whose constant-velocity forecast missed its error bound (the first
    /// time each did): from then on the filter's certificate does not hold for that box.
    pub forecast_misses: Vec<ForecastMissSummary>,
}

/// A moving box's forecast that missed its bound.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ForecastMissSummary {
    /// The box.
    pub obstacle: String,
    /// When the miss was seen \[s\].
    pub time_s: f64,
    /// How far ahead the forecast looked \[s\].
    pub ahead_s: f64,
    /// Its error \[m\].
    pub error_m: f64,
    /// The error bound its acceleration bound allows \[m\].
    pub bound_m: f64,
}

impl Summary {
    /// Reads the summary off a finished world.
    pub fn collect(
        world: &mut World,
        loaded: &LoadedScenario,
        seed: u64,
        end: RunEnd,
        wall_time_s: f64,
        log_path: Option<PathBuf>,
        log_error: Option<String>,
    ) -> Self {
        let clock = world.resource::<SimClock>().clone();
        let bounds = world.resource::<AngleBounds>().clone();
        let near_miss_m = world.get_resource::<ProximitySettings>().copied().unwrap_or_default().near_miss_m;
        let progress_settings = world.get_resource::<ProgressSettings>().copied().unwrap_or_default();
        let mut query = world.query::<(
            &Drone,
            &MissionStatus,
            &Collisions,
            &FlightStats,
            Option<&ProximityStats>,
            Option<&ProgressStats>,
            Option<&safeflight_replan::PlannedFlight>,
            Option<&safeflight_safety::FilterStats>,
            Option<&safeflight_replan::Yielding>,
        )>();
        let mut drones: Vec<(usize, DroneSummary)> = query
            .iter(world)
            .map(|(d, status, collisions, stats, proximity, progress, flight, filter, yielding)| {
                let proximity = proximity.cloned().unwrap_or_default();
                let closest = |g: &GapTrack| match &g.min {
                    Some(m) => (Some(m.gap_m), Some(m.with.clone()), Some(m.time_s)),
                    None => (None, None, None),
                };
                let (min_separation_m, min_separation_with, min_separation_time_s) =
                    closest(&proximity.separation);
                let (min_clearance_m, min_clearance_with, min_clearance_time_s) =
                    closest(&proximity.clearance);
                let c = proximity.collisions;
                let progress = progress.map(|p| &p.tracker);
                let summary = DroneSummary {
                    name: d.name.clone(),
                    reached_goal: status.reached_goal_at_s.is_some(),
                    time_to_goal_s: status.reached_goal_at_s,
                    mission: match &status.phase {
                        MissionPhase::Flying => "flying".into(),
                        MissionPhase::Finished => "finished".into(),
                        MissionPhase::Stopped(reason) => format!("stopped: {reason}"),
                    },
                    collisions: collisions.0.len(),
                    collision_events: collisions
                        .0
                        .iter()
                        .map(|c| CollisionSummary { time_s: c.time_s, with: c.with.clone() })
                        .collect(),
                    collisions_by_kind: CollisionsByKind {
                        drone: c.drone,
                        static_obstacle: c.static_obstacle,
                        moving_obstacle: c.moving_obstacle,
                    },
                    min_separation_m,
                    min_separation_with,
                    min_separation_time_s,
                    min_clearance_m,
                    min_clearance_with,
                    min_clearance_time_s,
                    near_misses: proximity.near_misses(),
                    near_misses_by_kind: NearMissesByKind {
                        drone: proximity.separation.near_misses,
                        obstacle: proximity.clearance.near_misses,
                    },
                    stalled_s: progress.map_or(0.0, |p| p.stalled_s()),
                    stall_episodes: progress.map_or(0, |p| p.episodes().len()),
                    stalled_at_end: progress.is_some_and(|p| p.is_stalled()),
                    yields: yielding.map_or(0, |y| y.yields),
                    yield_s: yielding.map_or(0.0, |y| y.yield_s),
                    yields_ended: yielding.map_or_else(YieldsEnded::default, |y| YieldsEnded {
                        reached: y.ended[0],
                        passed: y.ended[1],
                        timeout: y.ended[2],
                    }),
                    yielding_at_end: yielding.is_some_and(|y| y.is_yielding()),
                    max_abs_angle_rad: Angles::from(&stats.max_abs_angle_rad),
                    max_violation_rad: Angles::from(&stats.max_violation_rad),
                    violation_steps: stats.violation_steps,
                    violation_steps_per_axis: stats.violation_steps_per_axis,
                    max_speed_mps: stats.max_speed_mps,
                    distance_m: stats.distance_m,
                    planner: flight.map(|f| PlannerSummary::from(&f.log)),
                    filter: filter.map(FilterSummary::from),
                };
                (d.index, summary)
            })
            .collect();
        drones.sort_by_key(|(i, _)| *i);
        let forecast_misses = world
            .get_resource::<safeflight_safety::ForecastMisses>()
            .map(|m| {
                m.0.iter()
                    .map(|(time_s, miss)| ForecastMissSummary {
                        obstacle: miss.name.clone(),
                        time_s: *time_s,
                        ahead_s: miss.ahead_s,
                        error_m: miss.error_m,
                        bound_m: miss.bound_m,
                    })
                    .collect()
            })
            .unwrap_or_default();
        let sim_time_s = clock.time_s();
        Self {
            scenario: loaded.scenario.name.clone(),
            scenario_file: loaded.origin.clone(),
            seed,
            version: env!("CARGO_PKG_VERSION").into(),
            steps: clock.step,
            sim_time_s,
            wall_time_s,
            real_time_factor: if wall_time_s > 0.0 { sim_time_s / wall_time_s } else { f64::INFINITY },
            completed: !matches!(end, RunEnd::Interrupted | RunEnd::Failed(_)),
            end: end.describe(),
            angle_bounds_rad: Angles { roll: bounds.roll_rad, pitch: bounds.pitch_rad, yaw: bounds.yaw_rad },
            near_miss_threshold_m: near_miss_m,
            stall_window_s: progress_settings.window_s,
            min_progress_m: progress_settings.min_progress_m,
            layout_path: log_path.as_deref().map(safeflight_log::layout_path).filter(|p| p.exists()),
            log_path,
            log_error,
            drones: drones.into_iter().map(|(_, d)| d).collect(),
            forecast_misses,
        }
    }

    /// The summary as pretty JSON.
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).expect("a summary serialises");
        s.push('\n');
        s
    }

    /// The summary as text for the terminal.
    pub fn to_text(&self) -> String {
        let mut out = String::new();
        let b = &self.angle_bounds_rad;
        let _ = writeln!(
            out,
            "safeflight {}: scenario `{}` ({}), seed {}",
            self.version, self.scenario, self.scenario_file, self.seed
        );
        let _ = writeln!(
            out,
            "  {} steps, {:.2} s simulated in {:.3} s wall ({} real time); ended: {}",
            self.steps,
            self.sim_time_s,
            self.wall_time_s,
            real_time(self.real_time_factor),
            self.end
        );
        match (&self.log_path, &self.log_error) {
            (Some(p), None) => {
                let layout = self
                    .layout_path
                    .as_ref()
                    .map_or(String::new(), |l| format!(" (Foxglove layout: {})", l.display()));
                let _ = writeln!(out, "  log: {}{layout}", p.display());
            }
            (p, Some(e)) => {
                let _ = writeln!(
                    out,
                    "  log: {} -- ERROR: {e}",
                    p.as_ref().map_or("-".into(), |p| p.display().to_string())
                );
            }
            (None, None) => {
                let _ = writeln!(out, "  log: none");
            }
        }
        for m in &self.forecast_misses {
            let _ = writeln!(
                out,
                "  moving box `{}`: its constant-velocity forecast missed by {:.3} m at {:.2} s ahead (its acceleration bound allows {:.3} m), first at {:.2} s: from then on the filter's certificate does not hold for it",
                m.obstacle, m.error_m, m.ahead_s, m.bound_m, m.time_s
            );
        }
        let yields: u64 = self.drones.iter().map(|d| d.yields).sum();
        let stalled = self.drones.iter().filter(|d| d.stalled_at_end).count();
        if yields > 0 || stalled > 0 {
            let yielders = self.drones.iter().filter(|d| d.yields > 0).count();
            let _ = writeln!(
                out,
                "  deadlocks: {} by {}; {} still stalled at the end",
                counted(yields, "yield", "yields"),
                counted(yielders as u64, "drone", "drones"),
                counted(stalled as u64, "drone", "drones"),
            );
        }
        for d in &self.drones {
            let goal = match d.time_to_goal_s {
                Some(t) => format!("reached its goal at {t:.2} s"),
                None => "did NOT reach its goal".into(),
            };
            let collisions = if d.collisions == 0 {
                "no collision".to_owned()
            } else {
                let list: Vec<String> =
                    d.collision_events.iter().map(|c| format!("`{}` at {:.2} s", c.with, c.time_s)).collect();
                format!("{} COLLISION(S): {}", d.collisions, list.join(", "))
            };
            let _ = writeln!(out, "\ndrone {}: {goal}; {collisions}; mission {}", d.name, d.mission);
            let _ = writeln!(
                out,
                "  {:<6} {:>10} {:>8} {:>12} {:>11}",
                "angle", "max |.|", "bound", "max excess", "steps over"
            );
            let rows = [
                (
                    "roll",
                    d.max_abs_angle_rad.roll,
                    b.roll,
                    d.max_violation_rad.roll,
                    d.violation_steps_per_axis[0],
                ),
                (
                    "pitch",
                    d.max_abs_angle_rad.pitch,
                    b.pitch,
                    d.max_violation_rad.pitch,
                    d.violation_steps_per_axis[1],
                ),
                (
                    "yaw",
                    d.max_abs_angle_rad.yaw,
                    b.yaw,
                    d.max_violation_rad.yaw,
                    d.violation_steps_per_axis[2],
                ),
            ];
            for (name, max, bound, excess, steps) in rows {
                let flag = if excess > 0.0 { "  VIOLATED" } else { "" };
                let _ =
                    writeln!(out, "  {name:<6} {max:>10.4} {bound:>8.3} {excess:>12.4} {steps:>11}{flag}");
            }
            let _ = writeln!(
                out,
                "  steps with any bound exceeded: {} of {}; max speed {:.2} m/s; flown {:.2} m",
                d.violation_steps, self.steps, d.max_speed_mps, d.distance_m
            );
            let _ = writeln!(out, "  {}", proximity_line(d, self.near_miss_threshold_m));
            if let Some(line) = progress_line(d) {
                let _ = writeln!(out, "  {line}");
            }
            if let Some(line) = yield_line(d) {
                let _ = writeln!(out, "  {line}");
            }
            if let Some(f) = &d.filter {
                let _ = writeln!(
                    out,
                    "  filter: {} in {} steps; {} ({} infeasible, {}, {} uncertified); {} certified by the tightened retry; step {:.0} us median, {:.0} us p90, {:.0} us p99, {:.0} us max; chattering {:.2} N/s",
                    counted(f.interventions, "intervention", "interventions"),
                    f.steps,
                    counted(f.fallbacks, "fallback", "fallbacks"),
                    f.infeasible,
                    counted(f.solver_failures, "solver failure", "solver failures"),
                    f.uncertified_steps,
                    f.tightened_steps,
                    f.solve_us.median,
                    f.solve_us.p90,
                    f.solve_us.p99,
                    f.solve_us.max,
                    f.chattering
                );
            } else {
                let _ = writeln!(out, "  filter: off (bare LQR)");
            }
            if let Some(p) = &d.planner {
                let reasons = if p.failure_reasons.is_empty() {
                    String::new()
                } else {
                    let list: Vec<String> =
                        p.failure_reasons.iter().map(|(k, v)| format!("{v} {k}")).collect();
                    format!(": {}", list.join(", "))
                };
                let last = if p.replans == 0 {
                    "no plan found".to_owned()
                } else {
                    format!("last plan {:.3} m to go", p.last_cost_m)
                };
                let _ = writeln!(
                    out,
                    "  planner: {} ({} adopted), {} failed{reasons}; {:.1} ms median, {:.1} ms max; {last}",
                    counted(p.replans, "plan", "plans"),
                    p.adopted,
                    p.failures,
                    p.plan_ms.median,
                    p.plan_ms.max,
                );
                if p.spacetime_conflicts > 0 || p.waits > 0 {
                    let _ = writeln!(
                        out,
                        "  in time: {} space-time conflicts, {} avoided by a replan, {} waits ({:.1} s waited)",
                        p.spacetime_conflicts, p.conflicts_avoided, p.waits, p.wait_s
                    );
                }
            }
        }
        out
    }
}

/// `n` and the noun in its number: `1 fallback`, `0 fallbacks`, `2 fallbacks`.
/// A real-time factor with the digits that matter: `23x`, `4.2x`, `0.49x`.
pub(crate) fn real_time(factor: f64) -> String {
    if factor >= 10.0 {
        format!("{factor:.0}x")
    } else if factor >= 1.0 {
        format!("{factor:.1}x")
    } else {
        format!("{factor:.2}x")
    }
}

pub(crate) fn counted<N: Into<u64> + Copy>(n: N, one: &str, many: &str) -> String {
    let n: u64 = n.into();
    format!("{n} {}", if n == 1 { one } else { many })
}

/// `min separation 0.412 m (cf2 at 7.30 s); min clearance 0.128 m (pillar at 3.12 s); 0 near
/// misses below 0.050 m`, `-` for what was not measured, and the collisions by kind if any.
fn proximity_line(d: &DroneSummary, near_miss_m: f64) -> String {
    let gap = |m: Option<f64>, with: &Option<String>, t: Option<f64>| match (m, with, t) {
        (Some(m), Some(with), Some(t)) => format!("{m:.3} m ({with} at {t:.2} s)"),
        _ => "-".to_owned(),
    };
    let n = &d.near_misses_by_kind;
    let mut line = format!(
        "min separation {}; min clearance {}; {} below {near_miss_m:.3} m ({} drone, {} obstacle)",
        gap(d.min_separation_m, &d.min_separation_with, d.min_separation_time_s),
        gap(d.min_clearance_m, &d.min_clearance_with, d.min_clearance_time_s),
        counted(d.near_misses, "near miss", "near misses"),
        n.drone,
        n.obstacle
    );
    if d.collisions > 0 {
        let c = &d.collisions_by_kind;
        let _ = write!(
            line,
            "; collisions: {} drone, {} static, {} moving",
            c.drone, c.static_obstacle, c.moving_obstacle
        );
    }
    line
}

/// `yielded 2 times for 5.10 s (1 detour reached, 1 blocker passed, 0 timeouts)`, with `, still
/// yielding at the end`, or `None` for a drone that never yielded.
fn yield_line(d: &DroneSummary) -> Option<String> {
    if d.yields == 0 {
        return None;
    }
    let times = if d.yields == 1 { "time" } else { "times" };
    let e = &d.yields_ended;
    let end = if d.yielding_at_end { ", still yielding at the end" } else { "" };
    Some(format!(
        "yielded {} {times} for {:.2} s ({} detour reached, {} blocker passed, {} timeouts){end}",
        d.yields, d.yield_s, e.reached, e.passed, e.timeout
    ))
}

/// `stalled 4.20 s in 1 episode without progress towards the goal, still stalled at the end
/// (deadlock?)`, or `None` for a drone that never stalled.
fn progress_line(d: &DroneSummary) -> Option<String> {
    if d.stall_episodes == 0 {
        return None;
    }
    let episodes = if d.stall_episodes == 1 { "episode" } else { "episodes" };
    let end = if d.stalled_at_end { ", still stalled at the end (deadlock?)" } else { "" };
    Some(format!(
        "stalled {:.2} s in {} {episodes} without progress towards the goal{end}",
        d.stalled_s, d.stall_episodes
    ))
}
