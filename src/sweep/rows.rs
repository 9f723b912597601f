//! One row per drone of each run: the run's configuration and every field of its summary,
//! flattened into typed columns (the same columns in the CSV, the Parquet file and the report).

use super::experiment::{Experiment, RunRef};
use crate::summary::{DroneSummary, Summary};
use serde_json::{Value, json};

/// The type of a column.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A count or an index (unsigned 64-bit).
    Int,
    /// A real number.
    Float,
    /// A flag.
    Bool,
    /// Text.
    Text,
}

/// A column of the table.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Column {
    /// Its name.
    pub name: String,
    /// Its type.
    pub kind: Kind,
    /// Whether it holds a wall-clock time (it differs between two runs of the same sweep).
    pub wall_clock: bool,
}

/// The columns every table has, after the swept fields' `set.PATH` columns (name, type, wall
/// clock). Units are in the names.
const FIXED: &[(&str, Kind, bool)] = &[
    ("status", Kind::Text, false),
    ("error", Kind::Text, false),
    ("end", Kind::Text, false),
    ("completed", Kind::Bool, false),
    ("filter_enabled", Kind::Bool, false),
    ("steps", Kind::Int, false),
    ("sim_time_s", Kind::Float, false),
    ("wall_time_s", Kind::Float, true),
    ("real_time_factor", Kind::Float, true),
    ("drones", Kind::Int, false),
    ("drone", Kind::Text, false),
    ("reached_goal", Kind::Bool, false),
    ("time_to_goal_s", Kind::Float, false),
    ("mission", Kind::Text, false),
    ("collisions", Kind::Int, false),
    ("first_collision_s", Kind::Float, false),
    ("first_collision_with", Kind::Text, false),
    ("max_abs_roll_rad", Kind::Float, false),
    ("max_abs_pitch_rad", Kind::Float, false),
    ("max_abs_yaw_rad", Kind::Float, false),
    ("bound_roll_rad", Kind::Float, false),
    ("bound_pitch_rad", Kind::Float, false),
    ("bound_yaw_rad", Kind::Float, false),
    ("max_excess_roll_rad", Kind::Float, false),
    ("max_excess_pitch_rad", Kind::Float, false),
    ("max_excess_yaw_rad", Kind::Float, false),
    ("violation_steps", Kind::Int, false),
    ("violation_steps_roll", Kind::Int, false),
    ("violation_steps_pitch", Kind::Int, false),
    ("violation_steps_yaw", Kind::Int, false),
    ("max_speed_mps", Kind::Float, false),
    ("distance_m", Kind::Float, false),
    ("min_separation_m", Kind::Float, false),
    ("min_clearance_m", Kind::Float, false),
    ("near_misses", Kind::Int, false),
    ("stalled_s", Kind::Float, false),
    ("stall_episodes", Kind::Int, false),
    ("stalled_at_end", Kind::Bool, false),
    ("yields", Kind::Int, false),
    ("yield_s", Kind::Float, false),
    ("yielding_at_end", Kind::Bool, false),
    ("replans", Kind::Int, false),
    ("replans_adopted", Kind::Int, false),
    ("replan_failures", Kind::Int, false),
    ("replan_failure_reasons", Kind::Text, false),
    ("last_plan_cost_m", Kind::Float, false),
    ("spacetime_conflicts", Kind::Int, false),
    ("waits", Kind::Int, false),
    ("wait_s", Kind::Float, false),
    ("plan_ms_median", Kind::Float, true),
    ("plan_ms_max", Kind::Float, true),
    ("filter_steps", Kind::Int, false),
    ("interventions", Kind::Int, false),
    ("fallbacks", Kind::Int, false),
    ("infeasible", Kind::Int, false),
    ("solver_failures", Kind::Int, false),
    ("uncertified_steps", Kind::Int, false),
    ("tightened_steps", Kind::Int, false),
    ("qp_steps", Kind::Int, false),
    ("chattering_n_per_s", Kind::Float, false),
    ("filter_us_median", Kind::Float, true),
    ("filter_us_p90", Kind::Float, true),
    ("filter_us_p99", Kind::Float, true),
    ("filter_us_max", Kind::Float, true),
    ("log", Kind::Text, false),
];

/// The columns before the swept fields.
const KEYS: &[(&str, Kind)] = &[
    ("run", Kind::Int),
    ("key", Kind::Text),
    ("scenario", Kind::Text),
    ("scenario_file", Kind::Text),
    ("config", Kind::Text),
    ("seed", Kind::Int),
];

/// The prefix of a swept field's column.
pub const SET_PREFIX: &str = "set.";

/// The columns of an experiment's table, in order.
pub fn schema(experiment: &Experiment) -> Vec<Column> {
    let col = |name: &str, kind, wall_clock| Column { name: name.to_owned(), kind, wall_clock };
    let mut out: Vec<Column> = KEYS.iter().map(|(n, k)| col(n, *k, false)).collect();
    for (i, path) in experiment.swept.iter().enumerate() {
        let values: Vec<&ron::Value> = experiment.configs.iter().map(|c| &c[i]).collect();
        out.push(col(&format!("{SET_PREFIX}{path}"), swept_kind(&values), false));
    }
    out.extend(FIXED.iter().map(|(n, k, w)| col(n, *k, *w)));
    out
}

fn swept_kind(values: &[&ron::Value]) -> Kind {
    use ron::Number as N;
    let int = |v: &ron::Value| match v {
        ron::Value::Number(N::U8(_) | N::U16(_) | N::U32(_) | N::U64(_)) => true,
        ron::Value::Number(N::I8(x)) => *x >= 0,
        ron::Value::Number(N::I16(x)) => *x >= 0,
        ron::Value::Number(N::I32(x)) => *x >= 0,
        ron::Value::Number(N::I64(x)) => *x >= 0,
        _ => false,
    };
    if values.iter().all(|v| matches!(v, ron::Value::Bool(_))) {
        Kind::Bool
    } else if values.iter().all(|v| int(v)) {
        Kind::Int
    } else if values.iter().all(|v| matches!(v, ron::Value::Number(_))) {
        Kind::Float
    } else {
        Kind::Text
    }
}

/// A row: column name -> value (`null` where a field does not apply).
pub type Row = serde_json::Map<String, Value>;

/// How one run ended, for its rows.
pub enum Outcome {
    /// It ran (completed or not): its summary.
    Ran(Box<Summary>),
    /// It could not be set up (the filter refused the scenario, a panic): why.
    Refused(String),
}

/// The rows of one run: one per drone (one row with the reason for a refused run).
pub fn rows(experiment: &Experiment, run: RunRef, outcome: &Outcome, log: Option<&str>) -> Vec<Row> {
    let variant = &experiment.variants[run.variant];
    let mut base = Row::new();
    base.insert("run".into(), json!(run.index));
    base.insert("key".into(), json!(experiment.run_key(run)));
    base.insert("scenario".into(), json!(variant.scenario));
    base.insert(
        "scenario_file".into(),
        json!(variant.loaded.origin.split(" with ").next().unwrap_or_default()),
    );
    base.insert("config".into(), json!(experiment.config_label(variant.config)));
    base.insert("seed".into(), json!(run.seed));
    for (path, value) in experiment.swept.iter().zip(&experiment.configs[variant.config]) {
        base.insert(format!("{SET_PREFIX}{path}"), swept_value(value));
    }
    base.insert("filter_enabled".into(), json!(variant.loaded.scenario.filter.enabled));
    base.insert("log".into(), json!(log));
    let summary = match outcome {
        Outcome::Refused(why) => {
            base.insert("status".into(), json!("refused"));
            base.insert("error".into(), json!(why));
            base.insert("drones".into(), json!(variant.loaded.scenario.drones.len()));
            return vec![base];
        }
        Outcome::Ran(summary) => summary,
    };
    let failed = !summary.completed;
    base.insert("status".into(), json!(if failed { "failed" } else { "ok" }));
    base.insert("error".into(), if failed { json!(summary.end) } else { Value::Null });
    base.insert("end".into(), json!(summary.end));
    base.insert("completed".into(), json!(summary.completed));
    base.insert("steps".into(), json!(summary.steps));
    base.insert("sim_time_s".into(), json!(summary.sim_time_s));
    base.insert("wall_time_s".into(), json!(summary.wall_time_s));
    base.insert("real_time_factor".into(), finite(summary.real_time_factor));
    base.insert("drones".into(), json!(summary.drones.len()));
    let b = &summary.angle_bounds_rad;
    base.insert("bound_roll_rad".into(), json!(b.roll));
    base.insert("bound_pitch_rad".into(), json!(b.pitch));
    base.insert("bound_yaw_rad".into(), json!(b.yaw));
    summary.drones.iter().map(|d| drone_row(base.clone(), d)).collect()
}

fn drone_row(mut row: Row, d: &DroneSummary) -> Row {
    let mut put = |k: &str, v: Value| {
        row.insert(k.to_owned(), v);
    };
    put("drone", json!(d.name));
    put("reached_goal", json!(d.reached_goal));
    put("time_to_goal_s", json!(d.time_to_goal_s));
    put("mission", json!(d.mission));
    put("collisions", json!(d.collisions));
    put("first_collision_s", json!(d.collision_events.first().map(|c| c.time_s)));
    put("first_collision_with", json!(d.collision_events.first().map(|c| c.with.clone())));
    let (m, x) = (&d.max_abs_angle_rad, &d.max_violation_rad);
    put("max_abs_roll_rad", json!(m.roll));
    put("max_abs_pitch_rad", json!(m.pitch));
    put("max_abs_yaw_rad", json!(m.yaw));
    put("max_excess_roll_rad", json!(x.roll));
    put("max_excess_pitch_rad", json!(x.pitch));
    put("max_excess_yaw_rad", json!(x.yaw));
    put("violation_steps", json!(d.violation_steps));
    put("violation_steps_roll", json!(d.violation_steps_per_axis[0]));
    put("violation_steps_pitch", json!(d.violation_steps_per_axis[1]));
    put("violation_steps_yaw", json!(d.violation_steps_per_axis[2]));
    put("max_speed_mps", json!(d.max_speed_mps));
    put("distance_m", json!(d.distance_m));
    put("min_separation_m", d.min_separation_m.map_or(Value::Null, finite));
    put("min_clearance_m", d.min_clearance_m.map_or(Value::Null, finite));
    put("near_misses", json!(d.near_misses));
    put("stalled_s", json!(d.stalled_s));
    put("stall_episodes", json!(d.stall_episodes));
    put("stalled_at_end", json!(d.stalled_at_end));
    put("yields", json!(d.yields));
    put("yield_s", json!(d.yield_s));
    put("yielding_at_end", json!(d.yielding_at_end));
    if let Some(p) = &d.planner {
        put("replans", json!(p.replans));
        put("replans_adopted", json!(p.adopted));
        put("replan_failures", json!(p.failures));
        let reasons: Vec<String> = p.failure_reasons.iter().map(|(k, v)| format!("{k}={v}")).collect();
        put("replan_failure_reasons", json!(reasons.join("; ")));
        put("last_plan_cost_m", finite(p.last_cost_m));
        put("spacetime_conflicts", json!(p.spacetime_conflicts));
        put("waits", json!(p.waits));
        put("wait_s", json!(p.wait_s));
        put("plan_ms_median", json!(p.plan_ms.median));
        put("plan_ms_max", json!(p.plan_ms.max));
    }
    if let Some(f) = &d.filter {
        put("filter_steps", json!(f.steps));
        put("interventions", json!(f.interventions));
        put("fallbacks", json!(f.fallbacks));
        put("infeasible", json!(f.infeasible));
        put("solver_failures", json!(f.solver_failures));
        put("uncertified_steps", json!(f.uncertified_steps));
        put("tightened_steps", json!(f.tightened_steps));
        put("qp_steps", json!(f.qp_steps));
        put("chattering_n_per_s", finite(f.chattering));
        put("filter_us_median", json!(f.solve_us.median));
        put("filter_us_p90", json!(f.solve_us.p90));
        put("filter_us_p99", json!(f.solve_us.p99));
        put("filter_us_max", json!(f.solve_us.max));
    }
    row
}

/// A number, or null when it is not finite (JSON has no infinity).
fn finite(v: f64) -> Value {
    if v.is_finite() { json!(v) } else { Value::Null }
}

/// A swept value in its column: a flag or a number as such, anything else as its RON text.
fn swept_value(value: &ron::Value) -> Value {
    match value {
        ron::Value::Bool(b) => json!(b),
        ron::Value::Number(n) => match n {
            ron::Number::F64(f) => finite(f.get()),
            ron::Number::F32(f) => finite(f64::from(f.get())),
            ron::Number::I64(i) => json!(i),
            ron::Number::U64(u) => json!(u),
            other => serde_json::to_value(other).unwrap_or(Value::Null),
        },
        other => json!(super::overrides::show(other)),
    }
}
