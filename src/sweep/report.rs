//! `safeflight sweep report DIR`: per configuration, the goal rate and the rate of flights over
//! an angle bound with 95 % Wilson intervals, collisions, time to goal, interventions, filter
//! and planner times; as Markdown, and figures of the rates against each swept field and of
//! the distributions, filtered against bare.

use super::journal::{self, Header, float};
use super::rows::{Row, SET_PREFIX};
use crate::summary::counted;
use safeflight_core::stats::{median, quantile};
use serde_json::Value;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The z of a two-sided 95 % interval.
const Z95: f64 = 1.959_963_984_540_054;

/// A proportion `k / n` with its 95 % Wilson score interval.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Rate {
    /// Successes.
    pub k: u64,
    /// Trials.
    pub n: u64,
}

impl Rate {
    /// The estimate `k / n` (0 when `n` is 0).
    pub fn p(self) -> f64 {
        if self.n == 0 { 0.0 } else { self.k as f64 / self.n as f64 }
    }

    /// The Wilson score interval at 95 %: `(low, high)`; `(0, 1)` when `n` is 0.
    pub fn wilson(self) -> (f64, f64) {
        if self.n == 0 {
            return (0.0, 1.0);
        }
        let (n, p, z2) = (self.n as f64, self.p(), Z95 * Z95);
        let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
        let half = Z95 / (1.0 + z2 / n) * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
        ((centre - half).max(0.0), (centre + half).min(1.0))
    }

    fn cell(self) -> String {
        if self.n == 0 {
            return "-".into();
        }
        let (lo, hi) = self.wilson();
        format!("{}/{} = {:.1} % [{:.1}, {:.1}]", self.k, self.n, 100.0 * self.p(), 100.0 * lo, 100.0 * hi)
    }
}

/// One configuration of one scenario, aggregated over its seeds.
#[derive(Clone, Debug, Default)]
pub struct Group {
    /// The scenario.
    pub scenario: String,
    /// The configuration (`path=value, ...`).
    pub config: String,
    /// The swept values (column name -> value).
    pub swept: Vec<(String, Value)>,
    /// Whether the filter was on.
    pub filter: bool,
    /// Runs.
    pub runs: u64,
    /// Runs that failed.
    pub failed: u64,
    /// Runs that could not be set up, and the first reason.
    pub refused: (u64, Option<String>),
    /// Drones that flew, that reached the goal.
    pub goals: Rate,
    /// Drones that flew, that exceeded an angle bound.
    pub over_bound: Rate,
    /// Drones that flew, that collided.
    pub collided: Rate,
    /// Times to goal \[s\].
    pub time_to_goal_s: Vec<f64>,
    /// Largest angle over its bound, per drone (max over roll, pitch, yaw).
    pub angle_over_bound: Vec<f64>,
    /// Interventions per drone.
    pub interventions: Vec<f64>,
    /// Filter step medians \[us\] (per drone).
    pub filter_us_median: Vec<f64>,
    /// Filter step p99s \[us\] (per drone).
    pub filter_us_p99: Vec<f64>,
    /// Plan time medians \[ms\] (per drone).
    pub plan_ms_median: Vec<f64>,
    /// The smallest distance between two drones over every run (`None`: one drone a run).
    pub min_separation_m: Option<f64>,
    /// The first [`MISSES_LISTED`] flights that missed (no goal, a collision, or with the
    /// filter on a bound exceeded or an uncertified input), as `key: why`; and how many in all.
    pub misses: (u64, Vec<String>),
}

/// Misses listed per configuration.
pub const MISSES_LISTED: usize = 5;

/// Why a flight missed, in a few words (`None`: it did not).
fn miss(r: &Row, filter: bool) -> Option<String> {
    let count = |k: &str| r.get(k).and_then(Value::as_u64).unwrap_or(0);
    let mut why = Vec::new();
    if !r.get("reached_goal").and_then(Value::as_bool).unwrap_or(false) {
        let end = r.get("end").and_then(Value::as_str).unwrap_or("?");
        let mission = r.get("mission").and_then(Value::as_str).unwrap_or("?");
        let stalled = if r.get("stalled_at_end").and_then(Value::as_bool).unwrap_or(false) {
            ", stalled at the end"
        } else {
            ""
        };
        why.push(format!("goal not reached (run ended: {end}; mission {mission}{stalled})"));
    }
    if count("collisions") > 0 {
        let with = r.get("first_collision_with").and_then(Value::as_str).unwrap_or("?");
        why.push(format!("{}, first with `{with}`", counted(count("collisions"), "collision", "collisions")));
    }
    if filter && count("violation_steps") > 0 {
        why.push(format!("{} over an angle bound", counted(count("violation_steps"), "step", "steps")));
    }
    if filter && count("uncertified_steps") > 0 {
        why.push(counted(count("uncertified_steps"), "uncertified step", "uncertified steps"));
    }
    if filter && count("fallbacks") > 0 && !why.is_empty() {
        why.push(counted(count("fallbacks"), "filter fallback", "filter fallbacks"));
    }
    if count("replan_failures") > 0 && !why.is_empty() {
        let reasons = r.get("replan_failure_reasons").and_then(Value::as_str).unwrap_or("");
        why.push(format!(
            "{} ({reasons})",
            counted(count("replan_failures"), "failed replan", "failed replans")
        ));
    }
    (!why.is_empty()).then(|| why.join("; "))
}

impl Group {
    fn add(&mut self, rows: &[Row]) {
        self.runs += 1;
        let first = &rows[0];
        match first.get("status").and_then(Value::as_str) {
            Some("refused") => {
                self.refused.0 += 1;
                if self.refused.1.is_none() {
                    self.refused.1 = first.get("error").and_then(Value::as_str).map(str::to_owned);
                }
                return;
            }
            Some("failed") => self.failed += 1,
            _ => {}
        }
        for r in rows {
            let count = |k: &str| r.get(k).and_then(Value::as_u64).unwrap_or(0);
            self.goals.n += 1;
            self.over_bound.n += 1;
            self.collided.n += 1;
            self.goals.k += u64::from(r.get("reached_goal").and_then(Value::as_bool).unwrap_or(false));
            self.over_bound.k += u64::from(count("violation_steps") > 0);
            self.collided.k += u64::from(count("collisions") > 0);
            self.time_to_goal_s.extend(float(r, "time_to_goal_s"));
            let ratio = ["roll", "pitch", "yaw"]
                .iter()
                .filter_map(|a| {
                    Some(float(r, &format!("max_abs_{a}_rad"))? / float(r, &format!("bound_{a}_rad"))?)
                })
                .fold(f64::NAN, f64::max);
            if ratio.is_finite() {
                self.angle_over_bound.push(ratio);
            }
            self.interventions.extend(float(r, "interventions"));
            self.filter_us_median.extend(float(r, "filter_us_median"));
            self.filter_us_p99.extend(float(r, "filter_us_p99"));
            self.plan_ms_median.extend(float(r, "plan_ms_median"));
            if let Some(d) = float(r, "min_separation_m") {
                self.min_separation_m = Some(self.min_separation_m.map_or(d, |m| m.min(d)));
            }
            if let Some(why) = miss(r, self.filter) {
                self.misses.0 += 1;
                if self.misses.1.len() < MISSES_LISTED {
                    let key = r.get("key").and_then(Value::as_str).unwrap_or("?");
                    let drone = r.get("drone").and_then(Value::as_str).unwrap_or("?");
                    self.misses.1.push(format!("{key}, drone {drone}: {why}"));
                }
            }
        }
    }
}

/// A sweep folder's report.
#[derive(Clone, Debug)]
pub struct Report {
    /// The header.
    pub header: Header,
    /// Runs finished, of the runs the folder is for.
    pub finished: u64,
    /// Runs the folder is for.
    pub planned: u64,
    /// Per configuration, in run order.
    pub groups: Vec<Group>,
}

/// Reads a sweep folder and aggregates it.
pub fn read(dir: &Path) -> Result<Report, String> {
    let header = journal::read_header(dir)?;
    let index = journal::index_of(dir, 0)?;
    let planned = match header.shard {
        Some([i, n]) => (0..header.runs).filter(|r| r % n == i - 1).count() as u64,
        None => header.runs,
    };
    let mut groups: Vec<Group> = Vec::new();
    let mut position = std::collections::HashMap::new();
    let files = [dir.to_path_buf()];
    for batch in journal::batches(&files, &index, super::tables::ROW_GROUP) {
        let batch =
            batch.map_err(|e| format!("cannot read {}: {e}", dir.join(journal::RUNS_FILE).display()))?;
        for rows in super::run::group_by_run(&batch) {
            let text = |k: &str| rows[0].get(k).and_then(Value::as_str).unwrap_or_default().to_owned();
            let key = (text("scenario"), text("config"));
            let at = *position.entry(key.clone()).or_insert_with(|| {
                let swept = rows[0]
                    .iter()
                    .filter(|(k, _)| k.starts_with(SET_PREFIX))
                    .map(|(k, v)| (k.clone(), v.clone()))
                    .collect();
                let filter = rows[0].get("filter_enabled").and_then(Value::as_bool).unwrap_or(false);
                groups.push(Group {
                    scenario: key.0.clone(),
                    config: key.1.clone(),
                    swept,
                    filter,
                    ..Default::default()
                });
                groups.len() - 1
            });
            groups[at].add(rows);
        }
    }
    Ok(Report { header, finished: index.len() as u64, planned, groups })
}

fn spread(values: &[f64], digits: usize) -> String {
    match (median(values), quantile(values, 0.1), quantile(values, 0.9)) {
        (Some(m), Some(lo), Some(hi)) => format!("{m:.digits$} ({lo:.digits$}-{hi:.digits$})"),
        _ => "-".into(),
    }
}

/// The report as Markdown.
pub fn markdown(report: &Report) -> String {
    let h = &report.header;
    let mut out = String::new();
    let _ = writeln!(out, "# Sweep `{}`\n", h.experiment);
    let shard = h.shard.map_or(String::new(), |[i, n]| format!(", shard {i} of {n}"));
    let _ = writeln!(out, "Experiment file `{}`{shard}; fingerprint `{}`.", h.file, h.fingerprint);
    let missing = report.planned - report.finished.min(report.planned);
    let _ = writeln!(
        out,
        "{} of {} runs finished{}.\n",
        report.finished,
        report.planned,
        if missing > 0 {
            format!(" (**{missing} missing**: resume the sweep, or merge every shard)")
        } else {
            String::new()
        }
    );
    let _ = writeln!(
        out,
        "Rates are over the drones that flew (one per run for single-drone scenarios), with 95 % Wilson intervals. \
         Times are median (10th-90th percentile) over those drones; the separation is the smallest gap between two drones' collision spheres in any run (0 is touching); the filter's step is the median of the flights' medians and the largest of their 99th percentiles (wall clock, this machine).\n"
    );
    let _ = writeln!(
        out,
        "| scenario | configuration | filter | runs | goal reached | any angle bound exceeded | collided | time to goal [s] | interventions | min separation [m] | filter step median / worst p99 [us] | plan median [ms] | failed | refused |"
    );
    let _ = writeln!(out, "|---|---|---|---:|---|---|---|---|---|---|---|---|---:|---:|");
    for g in &report.groups {
        let filter_us = match (median(&g.filter_us_median), quantile(&g.filter_us_p99, 1.0)) {
            (Some(m), Some(p)) => format!("{m:.0} / {p:.0}"),
            _ => "-".into(),
        };
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            g.scenario,
            if g.config.is_empty() { "(as in the file)" } else { &g.config },
            if g.filter { "on" } else { "off" },
            g.runs,
            g.goals.cell(),
            g.over_bound.cell(),
            g.collided.cell(),
            spread(&g.time_to_goal_s, 2),
            spread(&g.interventions, 0),
            g.min_separation_m.map_or("-".into(), |m| format!("{m:.3}")),
            filter_us,
            median(&g.plan_ms_median).map_or("-".into(), |m| format!("{m:.2}")),
            g.failed,
            g.refused.0,
        );
    }
    let missed: Vec<&Group> = report.groups.iter().filter(|g| g.misses.0 > 0).collect();
    if !missed.is_empty() {
        let _ = writeln!(
            out,
            "\nFlights that missed (no goal, a collision; with the filter also a bound exceeded or an uncertified input), the first {MISSES_LISTED} of each configuration:\n"
        );
        for g in missed {
            let _ = writeln!(out, "- {} {} ({} of {}):", g.scenario, g.config, g.misses.0, g.goals.n);
            for m in &g.misses.1 {
                let _ = writeln!(out, "  - {m}");
            }
        }
    }
    let refusals: Vec<&Group> = report.groups.iter().filter(|g| g.refused.0 > 0).collect();
    if !refusals.is_empty() {
        let _ = writeln!(out, "\nRefused runs (the run could not be set up):\n");
        for g in refusals {
            let _ = writeln!(out, "- {} {}: {}", g.scenario, g.config, g.refused.1.as_deref().unwrap_or("?"));
        }
    }
    out
}

/// Writes `report.md` and the figures into `dir`; returns the files written.
pub fn write(dir: &Path) -> Result<(Report, Vec<PathBuf>), String> {
    let report = read(dir)?;
    let md = dir.join("report.md");
    journal::write_atomically(&md, markdown(&report).as_bytes())?;
    let mut files = vec![md];
    files.extend(super::figures::draw(&report, dir)?);
    Ok((report, files))
}

#[cfg(test)]
mod test {
    use super::*;
    use crate::sweep::rows::Row;

    #[test]
    fn wilson_intervals_match_published_values() {
        // Newcombe (1998), table I: 81/263 -> 0.2553 to 0.3662.
        let (lo, hi) = Rate { k: 81, n: 263 }.wilson();
        assert!((lo - 0.2553).abs() < 5e-4 && (hi - 0.3662).abs() < 5e-4, "{lo} {hi}");
        // 0 of 10 and 10 of 10: one-sided, never outside [0, 1].
        let (lo, hi) = Rate { k: 0, n: 10 }.wilson();
        assert!(lo.abs() < 1e-12 && (hi - 0.2775).abs() < 5e-4, "{hi}");
        let (lo, hi) = Rate { k: 10, n: 10 }.wilson();
        assert!((hi - 1.0).abs() < 1e-12 && (lo - 0.7225).abs() < 5e-4, "{lo}");
        assert_eq!(Rate { k: 0, n: 0 }.wilson(), (0.0, 1.0));
    }

    fn drone(name: &str, reached: bool, stalled: bool, separation: Option<f64>) -> Row {
        let mut r = Row::new();
        r.insert("key".into(), serde_json::json!("swap/1"));
        r.insert("drone".into(), serde_json::json!(name));
        r.insert("reached_goal".into(), serde_json::json!(reached));
        r.insert("stalled_at_end".into(), serde_json::json!(stalled));
        r.insert("end".into(), serde_json::json!("duration"));
        r.insert("mission".into(), serde_json::json!("flying"));
        r.insert("min_separation_m".into(), separation.map_or(Value::Null, |d| serde_json::json!(d)));
        r
    }

    #[test]
    fn a_swarm_group_reports_its_smallest_separation_and_its_stalled_drones() {
        let mut g = Group { filter: true, ..Default::default() };
        g.add(&[drone("cf1", true, false, Some(0.2)), drone("cf2", false, true, Some(0.04))]);
        g.add(&[drone("cf1", true, false, Some(0.1)), drone("cf2", true, false, Some(0.1))]);
        assert_eq!(g.min_separation_m, Some(0.04));
        assert_eq!((g.goals.k, g.goals.n), (3, 4));
        assert_eq!(g.misses.0, 1);
        assert!(
            g.misses.1[0].contains("cf2") && g.misses.1[0].contains("stalled at the end"),
            "{:?}",
            g.misses
        );
        let mut alone = Group::default();
        alone.add(&[drone("cf1", true, false, None)]);
        assert_eq!(alone.min_separation_m, None);
    }
}
