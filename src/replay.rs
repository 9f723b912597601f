//! `safeflight replay-filter PROBLEMS.csv [--settings FILE.ron] [--out ANSWERS.csv]`: feeds
//! recorded filter problems to the predictive filter, in order, and compares its answers with
//! another solver's, so that anyone can check the filter against their own.
//!
//! Input columns (by name, in any order, extra columns ignored): `k`, the state `x0..x11`
//! (position, velocity, ZYX angles, body rates) and the desired input `udes0_N..udes3_N`;
//! optionally another solver's answer `ipopt_u0_N..ipopt_u3_N` and how far its whole plan
//! leaves the bounds, `ipopt_excess` (both written by `tools/ipopt_reference.py`; the summary
//! then says on how many of the problems ours misses the reference itself only holds the
//! bounds within its solver's tolerance). Each row's state is also its
//! reference. Output columns: `k, certified, status, u0_N, u1_N, u2_N, u3_N, solve_us`
//! (`certified` is 1 when `u(0)` came with a certified plan). With `--plans`, each answer's
//! whole plan, stage by stage ([`plans_csv`]).
//!
//! The settings (`FilterReplay(vehicle: (...), filter: (...))`, RON) default to
//! `assets/filter/psf_replay.ron`, the problem of `shared/fixtures/psf_replay`. The filter runs
//! with no obstacle in a 2 km room: the fixture's problems leave the position free.

use safeflight_core::stats;
use safeflight_filter::{
    FilterOutcome, FilterRequest, FilterSettings, FilterStatus, FreeSpace, PredictiveFilter, Room,
};
use safeflight_vehicle::{Input, QuadrotorModel, State, VehicleParams};
use serde::Deserialize;
use std::fmt::Write;
use std::path::Path;
use std::sync::Arc;

/// The settings shipped for the fixture's problem.
pub const FIXTURE_SETTINGS: &str = include_str!("../assets/filter/psf_replay.ron");

/// What the replay runs: the vehicle (its model is the filter's prediction model) and the
/// filter's settings.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, rename = "FilterReplay")]
pub struct ReplaySettings {
    /// The vehicle.
    pub vehicle: VehicleParams,
    /// The filter.
    #[serde(default)]
    pub filter: FilterSettings,
}

/// Why a replay could not run.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The settings do not parse.
    #[error("{file}:{line}:{col}: {message}")]
    Settings {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        col: usize,
        /// What is wrong.
        message: String,
    },
    /// The settings parse but cannot build a filter.
    #[error("{file}: {message}")]
    Invalid {
        /// The file.
        file: String,
        /// What is wrong.
        message: String,
    },
    /// The problems file is malformed.
    #[error("{file}:{line}: {message}")]
    Csv {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
}

/// One recorded problem.
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    /// Step index.
    pub k: i64,
    /// The measured state.
    pub state: State,
    /// The controller's input \[N\].
    pub u_des: Input,
    /// Another solver's `u(0)` \[N\], if recorded.
    pub reference_u: Option<Input>,
    /// How far that solver's whole plan leaves the problem's bounds (`ipopt_excess`, written by
    /// `tools/ipopt_reference.py`; 0 when it keeps them), if recorded.
    pub reference_excess: Option<f64>,
}

/// The filter's answer to one problem.
#[derive(Clone, Debug)]
pub struct Answer {
    /// Step index.
    pub k: i64,
    /// The filter's outcome.
    pub outcome: FilterOutcome,
}

/// Reads the settings from RON text (`file` names it in errors).
pub fn parse_settings(text: &str, file: &str) -> Result<ReplaySettings, ReplayError> {
    let s: ReplaySettings = ron::from_str(text).map_err(|e| ReplayError::Settings {
        file: file.into(),
        line: e.span.start.line,
        col: e.span.start.col,
        message: e.code.to_string(),
    })?;
    s.vehicle.validate().map_err(|e| ReplayError::Invalid { file: file.into(), message: e.to_string() })?;
    s.filter.validate().map_err(|e| ReplayError::Invalid { file: file.into(), message: e.to_string() })?;
    Ok(s)
}

/// Reads a problems file (see the module docs).
pub fn read_problems(path: &Path) -> Result<Vec<Problem>, ReplayError> {
    let text = std::fs::read_to_string(path)
        .map_err(|source| ReplayError::Io { path: path.display().to_string(), source })?;
    parse_problems(&text, &path.display().to_string())
}

/// Parses problems from CSV text.
pub fn parse_problems(text: &str, file: &str) -> Result<Vec<Problem>, ReplayError> {
    let err = |line: usize, message: String| ReplayError::Csv { file: file.into(), line, message };
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
    let Some((_, header)) = lines.next() else { return Err(err(1, "empty file: no header".into())) };
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let column = |name: &str| names.iter().position(|n| *n == name);
    let need = |name: &str| column(name).ok_or_else(|| err(1, format!("no column `{name}` in the header")));
    let k_col = need("k")?;
    let x_cols = (0..12).map(|i| need(&format!("x{i}"))).collect::<Result<Vec<_>, _>>()?;
    let u_cols = (0..4).map(|i| need(&format!("udes{i}_N"))).collect::<Result<Vec<_>, _>>()?;
    let ref_cols: Option<Vec<usize>> = (0..4).map(|i| column(&format!("ipopt_u{i}_N"))).collect();
    let excess_col = column("ipopt_excess");
    let mut out = Vec::new();
    for (i, line) in lines {
        let line_no = i + 1;
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        let cell = |c: usize, name: &str| -> Result<f64, ReplayError> {
            let s = cells.get(c).ok_or_else(|| err(line_no, format!("missing column `{name}`")))?;
            s.parse::<f64>().map_err(|_| err(line_no, format!("`{name}` = `{s}` is not a number")))
        };
        let k = cell(k_col, "k")?;
        // `k` counts steps: an integer (`3` or `3.0`), not a rounded or saturated float.
        if !(k.fract() == 0.0 && k.abs() < 2f64.powi(53)) {
            return Err(err(line_no, format!("`k` = `{}` is not a step number (an integer)", cells[k_col])));
        }
        let state = State::from_iterator(
            x_cols
                .iter()
                .enumerate()
                .map(|(j, &c)| cell(c, &format!("x{j}")))
                .collect::<Result<Vec<_>, _>>()?,
        );
        let u_des = Input::from_iterator(
            u_cols
                .iter()
                .enumerate()
                .map(|(j, &c)| cell(c, &format!("udes{j}_N")))
                .collect::<Result<Vec<_>, _>>()?,
        );
        let reference_u = match &ref_cols {
            Some(cols) => Some(Input::from_iterator(
                cols.iter()
                    .enumerate()
                    .map(|(j, &c)| cell(c, &format!("ipopt_u{j}_N")))
                    .collect::<Result<Vec<_>, _>>()?,
            )),
            None => None,
        };
        let reference_excess = excess_col.map(|c| cell(c, "ipopt_excess")).transpose()?;
        out.push(Problem { k: k as i64, state, u_des, reference_u, reference_excess });
    }
    if out.is_empty() {
        return Err(err(1, "no problems: the file holds only its header".into()));
    }
    Ok(out)
}

/// The empty 2 km room the replay's filter flies in.
fn open_room() -> FreeSpace {
    FreeSpace::new(Room { min: [-1e3; 3], max: [1e3; 3] }, Vec::new()).expect("a valid room")
}

/// Feeds the problems to one filter, in order, each state its own reference.
pub fn replay(problems: &[Problem], settings: &ReplaySettings) -> Result<Vec<Answer>, ReplayError> {
    let model = Arc::new(QuadrotorModel::new(settings.vehicle.clone()));
    let mut filter = PredictiveFilter::new(model, settings.filter.clone())
        .map_err(|e| ReplayError::Invalid { file: "settings".into(), message: e.to_string() })?;
    let space = open_room();
    Ok(problems
        .iter()
        .map(|p| Answer {
            k: p.k,
            outcome: filter.step(&FilterRequest::new(&p.state, &p.u_des, &p.state, &space)),
        })
        .collect())
}

/// The answers as CSV (see the module docs).
pub fn answers_csv(answers: &[Answer]) -> String {
    let mut out = String::from("k,certified,status,u0_N,u1_N,u2_N,u3_N,solve_us\n");
    for a in answers {
        let o = &a.outcome;
        let u = &o.u_safe;
        let _ = writeln!(
            out,
            "{},{},{:?},{:e},{:e},{:e},{:e},{:.1}",
            a.k,
            u8::from(o.status.is_certified()),
            o.status,
            u[0],
            u[1],
            u[2],
            u[3],
            o.solve_time_us
        );
    }
    out
}

/// How much solving the answers took: QPs a step, the active-set method's steps, Clarabel.
fn effort_line(answers: &[Answer]) -> String {
    let qps: Vec<f64> = answers.iter().map(|a| a.outcome.qp_solves as f64).collect();
    let steps: Vec<f64> = answers.iter().map(|a| f64::from(a.outcome.active_set_steps)).collect();
    let no_qp = answers.iter().filter(|a| a.outcome.qp_solves == 0).count();
    let clarabel = answers.iter().filter(|a| a.outcome.iterations > 0).count();
    format!(
        "solver effort: {no_qp} answered without a QP; QPs a step median {:.0}, p99 {:.0}, max {:.0}; \
         active-set steps a step median {:.0}, max {:.0}; Clarabel on {clarabel} steps\n",
        quantile(qps.clone(), 0.5),
        quantile(qps.clone(), 0.99),
        quantile(qps, 1.0),
        quantile(steps.clone(), 0.5),
        quantile(steps, 1.0),
    )
}

/// Each answer's whole plan as CSV, one row per stage: `k, certified, stage, u0_N..u3_N,
/// x0..x11`, stages `0..=T` (and the braking tail's, when the settings have one); the state is
/// the plan's prediction (`x(0)` the problem's state), the inputs those applied from that stage
/// on (empty where the plan has none: at `T` and in the tail). On a fallback (`certified` 0),
/// the backup's rollout; no rows for a problem whose state is not finite (nothing is predicted).
pub fn plans_csv(answers: &[Answer]) -> String {
    let mut out = String::from("k,certified,stage,u0_N,u1_N,u2_N,u3_N");
    for c in 0..12 {
        let _ = write!(out, ",x{c}");
    }
    out.push('\n');
    for a in answers {
        let o = &a.outcome;
        let certified = u8::from(o.status.is_certified());
        for (i, x) in o.predicted.iter().enumerate() {
            let _ = write!(out, "{},{certified},{i}", a.k);
            match o.planned_inputs.get(i) {
                Some(u) => u.iter().for_each(|v| {
                    let _ = write!(out, ",{v:e}");
                }),
                None => out.push_str(",,,,"),
            }
            x.iter().for_each(|v| {
                let _ = write!(out, ",{v:e}");
            });
            out.push('\n');
        }
    }
    out
}

/// [`safeflight_core::stats`], NaN for no samples (printed as such).
fn quantile(v: Vec<f64>, p: f64) -> f64 {
    let q = if p == 0.5 { stats::median(&v) } else { stats::quantile(&v, p) };
    q.unwrap_or(f64::NAN)
}

/// Agreement with the recorded answers and the step times, in a few lines. An input intervenes
/// when it differs from `u_des` by more than 1e-6 hover thrusts on some motor (the fixture's
/// definition); `hover_n` is the hover thrust per motor \[N\].
pub fn summary(problems: &[Problem], answers: &[Answer], hover_n: f64) -> String {
    let mut out = String::new();
    let n = answers.len();
    let certified = answers.iter().filter(|a| a.outcome.status.is_certified()).count();
    let tightened = answers.iter().filter(|a| a.outcome.status == FilterStatus::SolvedTightened).count();
    let times: Vec<f64> = answers.iter().map(|a| a.outcome.solve_time_us).collect();
    let _ = writeln!(
        out,
        "replayed {n} problems: {certified} certified ({}; {tightened} of the certified by the tightened retry, \
         not eq. 7's exact minimiser); step median {:.0} us, p99 {:.0} us, max {:.0} us",
        crate::summary::counted((n - certified) as u64, "fallback", "fallbacks"),
        quantile(times.clone(), 0.5),
        quantile(times.clone(), 0.99),
        quantile(times, 1.0),
    );
    out.push_str(&effort_line(answers));
    let intervenes = |u: &Input, u_des: &Input| (u - u_des).amax() / hover_n > 1e-6;
    let pairs: Vec<(&Problem, &Answer, Input)> =
        problems.iter().zip(answers).filter_map(|(p, a)| Some((p, a, p.reference_u?))).collect();
    if pairs.is_empty() {
        return out;
    }
    let same = |(p, a, r): &&(&Problem, &Answer, Input)| {
        intervenes(&a.outcome.u_safe, &p.u_des) == intervenes(r, &p.u_des)
    };
    let same_decision = pairs.iter().filter(same).count();
    let ours = pairs.iter().filter(|(p, a, _)| intervenes(&a.outcome.u_safe, &p.u_des)).count();
    let theirs = pairs.iter().filter(|(p, _, r)| intervenes(r, &p.u_des)).count();
    let du: Vec<f64> = pairs
        .iter()
        .filter(|(_, a, _)| a.outcome.status.is_certified())
        .map(|(_, a, r)| (a.outcome.u_safe - r).amax())
        .collect();
    let within = du.iter().filter(|d| **d <= 1e-3).count();
    // Beyond 1e-3 N with a certified u(0) closer to u_des than the recorded one: that one is
    // then not eq. 7's minimiser (a local optimum of its solver).
    let closer = pairs
        .iter()
        .filter(|(p, a, r)| {
            a.outcome.status.is_certified()
                && (a.outcome.u_safe - r).amax() > 1e-3
                && (a.outcome.u_safe - p.u_des).norm() < (r - p.u_des).norm()
        })
        .count();
    // Where ours certified: the same decision, or ours passes u_des where theirs intervenes
    // (a certified plan with u(0) = u_des, cost zero: theirs is not eq. 7's minimiser there).
    let certified_pairs: Vec<_> = pairs.iter().filter(|(_, a, _)| a.outcome.status.is_certified()).collect();
    let same_certified = certified_pairs.iter().copied().filter(same).count();
    let ours_pass = certified_pairs
        .iter()
        .filter(|(p, a, r)| !intervenes(&a.outcome.u_safe, &p.u_des) && intervenes(r, &p.u_des))
        .count();
    let _ = writeln!(
        out,
        "against the recorded answers: the same intervene / pass decision on {:.1} % ({same_decision} of {}; ours intervene on {ours}, theirs on {theirs}; \
         on the {} ours certify: {same_certified} the same, {ours_pass} where ours passes u_des and theirs intervenes); \
         |u0 - u_ref| on the {} certified: median {:.1e} N, p99 {:.1e} N, max {:.1e} N ({:.1} % within 1e-3 N; \
         of the {} further away, {closer} closer to u_des than the recorded answer){}",
        100.0 * same_decision as f64 / pairs.len() as f64,
        pairs.len(),
        certified_pairs.len(),
        du.len(),
        quantile(du.clone(), 0.5),
        quantile(du.clone(), 0.99),
        quantile(du.clone(), 1.0),
        100.0 * within as f64 / du.len().max(1) as f64,
        du.len() - within,
        excess_note(problems, answers),
    );
    out
}

/// With the reference plans' excess recorded: on how many problems the reference plan itself
/// leaves a bound (within its solver's tolerance), by how much at most, and how many of them
/// are among the problems ours does not certify.
fn excess_note(problems: &[Problem], answers: &[Answer]) -> String {
    let recorded: Vec<(f64, bool)> = problems
        .iter()
        .zip(answers)
        .filter_map(|(p, a)| Some((p.reference_excess?, a.outcome.status.is_certified())))
        .collect();
    if recorded.is_empty() {
        return String::new();
    }
    let over = recorded.iter().filter(|(e, _)| *e > 0.0).count();
    let worst = recorded.iter().map(|(e, _)| *e).fold(0.0, f64::max);
    let missed = recorded.iter().filter(|(_, certified)| !certified).count();
    let missed_over = recorded.iter().filter(|(e, certified)| !certified && *e > 0.0).count();
    format!(
        "; the recorded plan leaves a bound (by up to {worst:.1e}) on {over} of {} problems, and on {missed_over} of the {missed} ours does not certify",
        recorded.len()
    )
}
