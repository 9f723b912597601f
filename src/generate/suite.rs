//! The generated-world suite: every family, a range of seeds, each world flown with the filter
//! and with the bare LQR, and the table of how they did (`safeflight bench --worlds`, and a
//! handful of them in the tests).

use super::{Family, GenerateOptions, generate};
use crate::app::RunOptions;
use crate::scenario::LoadedScenario;
use crate::simulation::Simulation;
use safeflight_core::stats::{median, quantile};
use serde::Serialize;
use std::fmt::Write;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Duration;

/// One flight of the suite.
#[derive(Clone, Debug, Serialize)]
pub struct WorldRun {
    /// The family.
    pub family: &'static str,
    /// The world's seed.
    pub seed: u64,
    /// Whether the filter was on.
    pub filtered: bool,
    /// When the drone first reached its goal \[s\], if it did.
    pub time_to_goal_s: Option<f64>,
    /// Collisions.
    pub collisions: usize,
    /// Steps with any angle bound exceeded.
    pub violation_steps: u64,
    /// Filter fallbacks (the last certified plan's next input, or a hover hold).
    pub fallbacks: u64,
    /// Steps on which the filter changed the command.
    pub interventions: u64,
    /// Fallback steps before any plan was certified.
    pub uncertified_steps: u64,
    /// Replans that failed.
    pub replan_failures: u64,
    /// Why the run ended.
    pub end: String,
    /// The filter's step times \[us\] (wall clock; empty for the bare LQR).
    #[serde(skip)]
    pub filter_step_us: Vec<f64>,
    /// An error that kept the world from being generated or flown.
    pub error: Option<String>,
}

impl WorldRun {
    /// What went wrong, in a few words, if the drone did not arrive safely.
    pub fn miss(&self) -> Option<String> {
        let mut why = Vec::new();
        if let Some(e) = &self.error {
            why.push(e.clone());
        }
        if self.time_to_goal_s.is_none() && self.error.is_none() {
            why.push(format!("did not reach the goal ({})", self.end));
        }
        if self.collisions > 0 {
            why.push(format!("{} collision(s)", self.collisions));
        }
        if self.filtered && self.violation_steps > 0 {
            why.push(format!("{} steps over an angle bound", self.violation_steps));
        }
        if self.uncertified_steps > 0 {
            why.push(format!("{} uncertified steps", self.uncertified_steps));
        }
        (!why.is_empty()).then(|| why.join(", "))
    }
}

/// Where a world of the suite comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WorldSource {
    /// Generated, of this family.
    Generated(Family),
    /// The built-in paper maze (the seed changes its disturbance and planner streams).
    PaperMaze,
    /// `paper_maze_gusts` (the maze with a terminal set sized for gusts) under a force box of
    /// this many millinewtons per axis.
    GustyMaze(u32),
}

impl WorldSource {
    /// The name in the table.
    pub fn name(self) -> &'static str {
        match self {
            WorldSource::Generated(f) => f.name(),
            WorldSource::PaperMaze => "paper_maze",
            WorldSource::GustyMaze(_) => "paper_maze_gusts",
        }
    }

    fn load(self, seed: u64) -> Result<LoadedScenario, String> {
        match self {
            WorldSource::Generated(family) => {
                let options = GenerateOptions { family, seed, count: None, min_gap_m: None };
                let text = generate(&options).map_err(|e| e.to_string())?;
                LoadedScenario::from_text(&text, &format!("{}-{seed}", family.name()), None)
                    .map_err(|e| e.to_string())
            }
            WorldSource::PaperMaze => {
                LoadedScenario::builtin("paper_maze").expect("a built-in scenario").map_err(|e| e.to_string())
            }
            WorldSource::GustyMaze(milli_newtons) => {
                let (_, text) = crate::scenario::BUILTIN_SCENARIOS
                    .iter()
                    .find(|(n, _)| *n == "paper_maze_gusts")
                    .expect("a built-in scenario");
                let f = f64::from(milli_newtons) * 1e-3;
                let shipped = "force_box_n: (0.005, 0.005, 0.005)";
                assert!(text.contains(shipped), "paper_maze_gusts states its force box as {shipped}");
                let text = text.replace(shipped, &format!("force_box_n: ({f:?}, {f:?}, {f:?})"));
                LoadedScenario::from_text(&text, &format!("paper_maze_gusts at {milli_newtons} mN"), None)
                    .map_err(|e| e.to_string())
            }
        }
    }
}

/// Flies one world of `family` and `seed`, filtered or bare.
pub fn fly(family: Family, seed: u64, filtered: bool) -> WorldRun {
    fly_source(WorldSource::Generated(family), seed, filtered)
}

/// Flies one world of `source` with `seed`, filtered or bare.
pub fn fly_source(source: WorldSource, seed: u64, filtered: bool) -> WorldRun {
    let mut run = WorldRun {
        family: source.name(),
        seed,
        filtered,
        time_to_goal_s: None,
        collisions: 0,
        violation_steps: 0,
        fallbacks: 0,
        interventions: 0,
        uncertified_steps: 0,
        replan_failures: 0,
        end: String::new(),
        filter_step_us: Vec::new(),
        error: None,
    };
    let loaded = source.load(seed);
    let loaded = match loaded {
        Ok(l) => l,
        Err(e) => {
            run.error = Some(e);
            return run;
        }
    };
    let run_options =
        RunOptions { seed: Some(seed), no_filter: !filtered, threads: Some(1), ..Default::default() };
    let mut sim = match Simulation::new(loaded, &run_options) {
        Ok(sim) => sim,
        Err(e) => {
            run.error = Some(e.to_string());
            return run;
        }
    };
    let summary = sim.run(&AtomicBool::new(false), Duration::from_secs(3600), &mut |_| {});
    let d = &summary.drones[0];
    run.time_to_goal_s = d.time_to_goal_s;
    run.collisions = d.collisions;
    run.violation_steps = d.violation_steps;
    run.end = summary.end.clone();
    run.replan_failures = d.planner.as_ref().map_or(0, |p| p.failures);
    if let Some(f) = &d.filter {
        run.fallbacks = f.fallbacks;
        run.interventions = f.interventions;
        run.uncertified_steps = f.uncertified_steps;
    }
    let world = sim.app_mut().world_mut();
    let mut stats = world.query::<&safeflight_safety::FilterStats>();
    run.filter_step_us = stats.iter(world).flat_map(|s| s.solve_times_us.iter().copied()).collect();
    run
}

/// Flies every source over its seeds, filtered and bare, on `threads` threads (the runs are
/// independent; the results come back in a fixed order whatever the thread count).
pub fn fly_all(sources: &[(WorldSource, std::ops::RangeInclusive<u64>)], threads: usize) -> Vec<WorldRun> {
    let jobs: Vec<(WorldSource, u64, bool)> = sources
        .iter()
        .flat_map(|(src, seeds)| seeds.clone().flat_map(move |s| [(*src, s, true), (*src, s, false)]))
        .collect();
    let results: Mutex<Vec<Option<WorldRun>>> = Mutex::new(vec![None; jobs.len()]);
    let next = AtomicUsize::new(0);
    std::thread::scope(|scope| {
        for _ in 0..threads.max(1) {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&(source, seed, filtered)) = jobs.get(i) else { break };
                    let run = fly_source(source, seed, filtered);
                    results.lock().expect("no panic while holding the lock")[i] = Some(run);
                }
            });
        }
    });
    results.into_inner().expect("threads joined").into_iter().map(|r| r.expect("every job ran")).collect()
}

/// The suite's table: per family, filtered against bare on the same worlds; the misses with
/// their causes; the filter's step time in the forest.
pub fn table(runs: &[WorldRun]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:<8} {:>6} {:>6} {:>15} {:>7} {:>10} {:>11} {:>11} {:>9} {:>8}",
        "family",
        "goal",
        "bare",
        "median time [s]",
        "ratio",
        "collisions",
        "over bound",
        "uncertified",
        "fallbacks",
        "replans"
    );
    let _ = writeln!(
        out,
        "{:<8} {:>6} {:>6} {:>15} {:>7} {:>10} {:>11} {:>11} {:>9} {:>8}",
        "", "", "", "filt / bare", "median", "filt/bare", "filt/bare", "", "", "failed"
    );
    let mut families: Vec<&str> = runs.iter().map(|r| r.family).collect();
    families.dedup();
    let (mut all_f, mut all_b, mut ratios_all) = (Vec::new(), Vec::new(), Vec::new());
    let mut misses: Vec<String> = Vec::new();
    for fam in families {
        let f: Vec<&WorldRun> = runs.iter().filter(|r| r.family == fam && r.filtered).collect();
        let b: Vec<&WorldRun> = runs.iter().filter(|r| r.family == fam && !r.filtered).collect();
        let reached = |v: &[&WorldRun]| v.iter().filter(|r| r.time_to_goal_s.is_some()).count();
        let times = |v: &[&WorldRun]| median(&v.iter().filter_map(|r| r.time_to_goal_s).collect::<Vec<_>>());
        let ratios: Vec<f64> = f
            .iter()
            .filter_map(|rf| {
                let rb = b.iter().find(|rb| rb.seed == rf.seed)?;
                Some(rf.time_to_goal_s? / rb.time_to_goal_s?)
            })
            .collect();
        let generated = fam != WorldSource::PaperMaze.name();
        if generated {
            ratios_all.extend(ratios.iter().copied());
        }
        let sum = |v: &[&WorldRun], g: fn(&WorldRun) -> u64| v.iter().map(|r| g(r)).sum::<u64>();
        let fmt_t = |t: Option<f64>| t.map_or("-".to_owned(), |t| format!("{t:.1}"));
        let _ = writeln!(
            out,
            "{:<8} {:>6} {:>6} {:>15} {:>7} {:>10} {:>11} {:>11} {:>9} {:>8}",
            fam,
            format!("{}/{}", reached(&f), f.len()),
            format!("{}/{}", reached(&b), b.len()),
            format!("{} / {}", fmt_t(times(&f)), fmt_t(times(&b))),
            median(&ratios).map_or("-".into(), |r| format!("{r:.2}")),
            format!("{}/{}", sum(&f, |r| r.collisions as u64), sum(&b, |r| r.collisions as u64)),
            format!("{}/{}", sum(&f, |r| r.violation_steps), sum(&b, |r| r.violation_steps)),
            sum(&f, |r| r.uncertified_steps),
            sum(&f, |r| r.fallbacks),
            sum(&f, |r| r.replan_failures),
        );
        if generated {
            all_f.extend(f);
            all_b.extend(b);
        } else {
            misses.extend(
                f.iter().filter_map(|r| {
                    r.miss().map(|m| format!("  {} seed {} (filtered): {m}", r.family, r.seed))
                }),
            );
        }
    }
    let reached = all_f.iter().filter(|r| r.time_to_goal_s.is_some()).count();
    let _ = writeln!(
        out,
        "generated worlds: goal {reached} of {} filtered ({:.1} %), {} of {} bare; median time ratio {}; {} collisions, {} steps over a bound, {} uncertified steps filtered",
        all_f.len(),
        100.0 * reached as f64 / all_f.len().max(1) as f64,
        all_b.iter().filter(|r| r.time_to_goal_s.is_some()).count(),
        all_b.len(),
        median(&ratios_all).map_or("-".into(), |r| format!("{r:.2}")),
        all_f.iter().map(|r| r.collisions).sum::<usize>(),
        all_f.iter().map(|r| r.violation_steps).sum::<u64>(),
        all_f.iter().map(|r| r.uncertified_steps).sum::<u64>(),
    );
    misses.splice(
        0..0,
        all_f
            .iter()
            .filter_map(|r| r.miss().map(|m| format!("  {} seed {} (filtered): {m}", r.family, r.seed))),
    );
    if misses.is_empty() {
        let _ = writeln!(out, "misses: none");
    } else {
        let _ = writeln!(out, "misses:");
        for m in misses {
            let _ = writeln!(out, "{m}");
        }
    }
    let forest: Vec<f64> =
        runs.iter().filter(|r| r.family == "forest").flat_map(|r| r.filter_step_us.iter().copied()).collect();
    if let (Some(m), Some(p99)) = (median(&forest), quantile(&forest, 0.99)) {
        let _ = writeln!(
            out,
            "filter step in the forest: median {m:.0} us, p99 {p99:.0} us over {} steps (wall clock)",
            forest.len()
        );
    }
    out
}
