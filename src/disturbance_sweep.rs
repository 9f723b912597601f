//! `safeflight bench --disturbance N`: the paper maze under force boxes of 0, 2, 5 and 10 mN per
//! axis, seeds 1..=N, filtered and bare; the table (goal rate, steps over a bound, interventions)
//! and its figure. The filtered runs use `paper_maze_gusts`' terminal set (sized for gusts); a
//! level the filter cannot certify is refused at start-up, and the table says so.

use crate::generate::suite::{WorldRun, WorldSource, fly_all};
use crate::plot::style;
use plotters::prelude::*;
use std::fmt::Write;
use std::path::Path;

/// The force boxes of the sweep \[mN per axis\] (the levels; 10 mN is beyond what the
/// shipped terminal set certifies, 7.0 mN).
pub const LEVELS_MN: [u32; 4] = [0, 2, 5, 10];

/// One level's tally, filtered or bare.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LevelTally {
    /// Runs flown (not refused).
    pub flown: usize,
    /// Runs that reached the goal.
    pub goals: usize,
    /// Steps with an angle bound exceeded, summed over the runs.
    pub over_bound_steps: u64,
    /// Collisions, summed.
    pub collisions: usize,
    /// Interventions of the filter, summed.
    pub interventions: u64,
    /// Steps on which the filter certified nothing and applied its backup, summed.
    pub fallbacks: u64,
    /// Why the runs were refused, when they were.
    pub refused: Option<String>,
}

/// Flies every level over `seeds`, filtered and bare, on `threads` threads.
pub fn sweep(seeds: u64, threads: usize) -> Vec<WorldRun> {
    let sources: Vec<_> = LEVELS_MN.iter().map(|&l| (WorldSource::GustyMaze(l), 1..=seeds)).collect();
    fly_all(&sources, threads)
}

/// The tallies of `runs` per level: `(level, filtered, bare)`.
pub fn tally(runs: &[WorldRun], seeds: u64) -> Vec<(u32, LevelTally, LevelTally)> {
    let per_level = 2 * seeds as usize;
    LEVELS_MN
        .iter()
        .zip(runs.chunks(per_level))
        .map(|(&level, chunk)| {
            let count = |filtered: bool| {
                let mut t = LevelTally::default();
                for r in chunk.iter().filter(|r| r.filtered == filtered) {
                    if let Some(e) = &r.error {
                        t.refused.get_or_insert_with(|| e.clone());
                        continue;
                    }
                    t.flown += 1;
                    t.goals += usize::from(r.time_to_goal_s.is_some());
                    t.over_bound_steps += r.violation_steps;
                    t.collisions += r.collisions;
                    t.interventions += r.interventions;
                    t.fallbacks += r.fallbacks;
                }
                t
            };
            (level, count(true), count(false))
        })
        .collect()
}

/// The Markdown table of the tallies.
pub fn table(tallies: &[(u32, LevelTally, LevelTally)], seeds: u64) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "paper_maze_gusts' maze and terminal set, seeds 1..={seeds}, filtered / bare:\n");
    let _ = writeln!(
        out,
        "| force box [mN/axis] | goal, filtered | goal, bare | steps over a bound, filtered | steps over a bound, bare | collisions | interventions per run | fallbacks per run |"
    );
    let _ = writeln!(out, "|---|---|---|---|---|---|---|---|");
    for (level, f, b) in tallies {
        let filtered = |t: &LevelTally, text: String| {
            if t.refused.is_some() { "refused".to_owned() } else { text }
        };
        let per_run = |n: u64| if f.flown > 0 { n as f64 / f.flown as f64 } else { 0.0 };
        let _ = writeln!(
            out,
            "| {level} | {} | {}/{} | {} | {} | {} / {} | {} | {} |",
            filtered(f, format!("{}/{}", f.goals, f.flown)),
            b.goals,
            b.flown,
            filtered(f, f.over_bound_steps.to_string()),
            b.over_bound_steps,
            filtered(f, f.collisions.to_string()),
            b.collisions,
            filtered(f, format!("{:.0}", per_run(f.interventions))),
            filtered(f, format!("{:.1}", per_run(f.fallbacks))),
        );
    }
    if let Some((level, f, _)) = tallies.iter().find(|(_, f, _)| f.refused.is_some()) {
        let why = f.refused.as_deref().unwrap_or("");
        let _ = writeln!(out, "\nrefused at {level} mN: {why}");
    }
    out
}

/// The figure: goal rate, steps over a bound per run and interventions per run against the force
/// box, filtered and bare (a refused filtered level is drawn as a cross on the axis), as PNG.
pub fn figure(tallies: &[(u32, LevelTally, LevelTally)], path: &Path) -> Result<(), String> {
    style::register_font();
    let root = BitMapBackend::new(path, (1500, 520)).into_drawing_area();
    let draw = || -> Result<(), Box<dyn std::error::Error + '_>> {
        root.fill(&WHITE)?;
        let (title, body) = root.split_vertically(50);
        title.titled("paper maze under gusts: the filter against the bare LQR", style::title_font())?;
        let panels = body.split_evenly((1, 3));
        let x_max = f64::from(*LEVELS_MN.last().expect("levels")) + 1.0;
        type Metric = fn(&LevelTally) -> f64;
        let rate: Metric = |t| if t.flown > 0 { 100.0 * t.goals as f64 / t.flown as f64 } else { 0.0 };
        let over: Metric = |t| if t.flown > 0 { t.over_bound_steps as f64 / t.flown as f64 } else { 0.0 };
        let inter: Metric = |t| if t.flown > 0 { t.interventions as f64 / t.flown as f64 } else { 0.0 };
        // (title, value, with the bare run, fixed top of the axis)
        let specs: [(&str, Metric, bool, Option<f64>); 3] = [
            ("goal reached [% of runs]", rate, true, Some(135.0)),
            ("steps over an angle bound per run", over, true, None),
            ("filter interventions per run", inter, false, None),
        ];
        for (area, (label, metric, with_bare, fixed_top)) in panels.iter().zip(specs) {
            let values =
                tallies.iter().flat_map(|(_, f, b)| [metric(f), if with_bare { metric(b) } else { 0.0 }]);
            // Head room above the data for the legend.
            let y_max = fixed_top.unwrap_or_else(|| values.fold(1.0_f64, f64::max) * 1.6);
            let mut chart = ChartBuilder::on(area)
                .caption(label, style::caption_font())
                .margin(15)
                .x_label_area_size(45)
                .y_label_area_size(60)
                .build_cartesian_2d(-0.5..x_max, 0.0..y_max)?;
            chart
                .configure_mesh()
                .x_desc("force box [mN per axis]")
                .x_label_style(style::axis_font())
                .y_label_style(style::axis_font())
                .draw()?;
            let series = |pick: fn(&(u32, LevelTally, LevelTally)) -> &LevelTally| {
                tallies
                    .iter()
                    .filter(|t| pick(t).refused.is_none())
                    .map(|t| (f64::from(t.0), metric(pick(t))))
                    .collect::<Vec<_>>()
            };
            // The bare run first and wider, so that equal values leave both lines visible.
            if with_bare {
                let bare = series(|t| &t.2);
                chart
                    .draw_series(LineSeries::new(bare.clone(), style::solid(style::BARE, 6)))?
                    .label("bare LQR")
                    .legend(|(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], style::solid(style::BARE, 6))
                    });
                chart.draw_series(bare.iter().map(|p| Circle::new(*p, 7, style::BARE.filled())))?;
            }
            let filtered = series(|t| &t.1);
            chart
                .draw_series(LineSeries::new(filtered.clone(), style::solid(style::FILTERED, 2)))?
                .label("filtered")
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], style::solid(style::FILTERED, 2))
                });
            chart.draw_series(filtered.iter().map(|p| Circle::new(*p, 4, style::FILTERED.filled())))?;
            let refused: Vec<f64> =
                tallies.iter().filter(|t| t.1.refused.is_some()).map(|t| f64::from(t.0)).collect();
            chart
                .draw_series(
                    refused.iter().map(|x| Cross::new((*x, 0.0), 8, style::solid(style::FILTERED, 3))),
                )?
                .label("filter refused (beyond its certified box)")
                .legend(|(x, y)| Cross::new((x + 10, y), 6, style::solid(style::FILTERED, 2)));
            style::legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
        }
        root.present()?;
        Ok(())
    };
    draw().map_err(|e| format!("{}: {e}", path.display()))
}

#[cfg(test)]
mod test {
    use super::*;

    fn run(level_seed: u64, filtered: bool, goal: bool, over: u64, error: Option<&str>) -> WorldRun {
        WorldRun {
            family: "paper_maze_gusts",
            seed: level_seed,
            filtered,
            time_to_goal_s: goal.then_some(12.0),
            collisions: 0,
            violation_steps: over,
            fallbacks: if filtered { 3 } else { 0 },
            interventions: if filtered { 100 } else { 0 },
            uncertified_steps: 0,
            replan_failures: 0,
            end: "every drone finished".into(),
            filter_step_us: Vec::new(),
            error: error.map(str::to_owned),
        }
    }

    #[test]
    fn tallies_count_per_level_and_say_which_were_refused() {
        // One seed: per level a filtered and a bare run, in `fly_all`'s order.
        let mut runs = Vec::new();
        for (k, _) in LEVELS_MN.iter().enumerate() {
            let refused = (k == 3).then_some("certifies force boxes up to 6.99 mN");
            runs.push(run(1, true, true, 0, refused));
            runs.push(run(1, false, k != 2, 50 + k as u64, None));
        }
        let t = tally(&runs, 1);
        assert_eq!(t.len(), 4);
        assert_eq!((t[0].1.flown, t[0].1.goals, t[0].1.interventions), (1, 1, 100));
        assert_eq!((t[2].2.goals, t[2].2.over_bound_steps), (0, 52));
        assert!(t[3].1.refused.is_some() && t[3].1.flown == 0 && t[3].2.flown == 1);
        let text = table(&t, 1);
        assert!(text.contains("| 10 | refused | 1/1 | refused | 53 |"), "{text}");
        assert!(text.contains("| 0 | 1/1 | 1/1 | 0 | 50 | 0 / 0 | 100 | 3.0 |"), "{text}");
        assert!(text.contains("refused at 10 mN: certifies force boxes up to 6.99 mN"), "{text}");
        let png = std::env::temp_dir().join(format!("safeflight-disturbance-{}.png", std::process::id()));
        figure(&t, &png).unwrap();
        assert!(std::fs::metadata(&png).unwrap().len() > 10_000);
        let _ = std::fs::remove_file(&png);
    }
}
