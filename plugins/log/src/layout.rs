//! The Foxglove layout of a run, generated for its drones.
//!
//! Foxglove's Plot and State Transitions panels name one topic per series (message paths have
//! no topic wildcards), so a layout that plots every drone must list every drone's topics: the
//! log writes one for the run's drones next to the log file (`run.mcap` -> `run.layout.json`,
//! *Layout -> Import from file*). The 3D panel shows `/scene` and `/tf` (every drone's body,
//! start, goal, trail and paths) and `/scene/moving` (the moving obstacles, when the run has
//! some), and the Log panel shows `/events` (every journal entry).

use crate::{EVENTS_TOPIC, LogError, MOVING_SCENE_TOPIC, SCENE_TOPIC, TF_TOPIC, WORLD_FRAME};
use serde_json::{Value, json};
use std::path::{Path, PathBuf};

/// A drone of the layout.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LayoutDrone {
    /// Name (the topic prefix).
    pub name: String,
    /// Whether it logs a safety-filter record (`/<drone>/filter`).
    pub filter: bool,
}

/// Series colours, one per drone (cycled).
const COLORS: [&str; 6] = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b"];

/// The layout file of the log at `log`: `run.mcap` -> `run.layout.json`.
pub fn layout_path(log: &Path) -> PathBuf {
    log.with_extension("layout.json")
}

/// Writes the layout for `drones` to `path` (pretty JSON).
pub fn write_layout(path: &Path, drones: &[LayoutDrone]) -> Result<(), LogError> {
    let mut text = serde_json::to_string_pretty(&foxglove_layout(drones)).expect("a Value serialises");
    text.push('\n');
    std::fs::write(path, text).map_err(|source| LogError::Layout { path: path.to_owned(), source })
}

/// A Plot panel of one series per `(path, label)`.
fn plot(title: &str, series: &[(String, String)]) -> Value {
    let paths: Vec<Value> = series
        .iter()
        .enumerate()
        .map(|(i, (value, label))| {
            json!({ "value": value, "enabled": true, "timestampMethod": "receiveTime", "label": label, "color": COLORS[i % COLORS.len()] })
        })
        .collect();
    json!({
        "title": title,
        "paths": paths,
        "showXAxisLabels": true,
        "showYAxisLabels": true,
        "showLegend": true,
        "legendDisplay": "floating",
        "showPlotValuesInLegend": true,
        "isSynced": true,
        "xAxisVal": "timestamp",
        "sidebarDimension": 240
    })
}

/// Panel ids stacked in `direction` with equal shares.
fn stack(ids: &[String], direction: &str) -> Value {
    match ids {
        [] => Value::Null,
        [only] => Value::from(only.as_str()),
        [first, rest @ ..] => json!({
            "direction": direction,
            "first": first,
            "second": stack(rest, direction),
            "splitPercentage": 100.0 / ids.len() as f64
        }),
    }
}

fn three_d() -> Value {
    json!({
        "cameraState": {
            "perspective": true, "distance": 9, "phi": 55, "thetaOffset": 45,
            "targetOffset": [0, 0, 0], "target": [0, 0, 0], "targetOrientation": [0, 0, 0, 1],
            "fovy": 45, "near": 0.05, "far": 500
        },
        "followMode": "follow-none",
        "followTf": WORLD_FRAME,
        "scene": { "enableStats": false, "transforms": { "showLabel": true, "axisScale": 0.15 } },
        "transforms": {},
        "topics": {
            SCENE_TOPIC: { "visible": true },
            MOVING_SCENE_TOPIC: { "visible": true },
            TF_TOPIC: { "visible": true }
        },
        "layers": {
            "grid": {
                "visible": true, "frameLocked": true, "label": "Grid", "instanceId": "grid",
                "layerId": "foxglove.Grid", "frameId": WORLD_FRAME, "size": 10, "divisions": 20,
                "lineWidth": 1, "color": "#248eff80", "position": [0, 0, 0], "rotation": [0, 0, 0]
            }
        }
    })
}

/// The layout: a 3D panel over the Log panel (`/events`) on the left; on the right roll, pitch
/// and yaw [rad], total thrust u_safe and u_des \[N\] of every drone, and for drones with a
/// filter its intervention \[N\] and its status over time.
pub fn foxglove_layout(drones: &[LayoutDrone]) -> Value {
    let series = |topic: &str, field: &str, label: &dyn Fn(&str) -> String| -> Vec<(String, String)> {
        drones.iter().map(|d| (format!("/{}/{topic}.{field}", d.name), label(&d.name))).collect()
    };
    let mut config = serde_json::Map::new();
    let mut right = Vec::new();
    let mut add = |id: String, panel: Value, right: &mut Vec<String>| {
        right.push(id.clone());
        config.insert(id, panel);
    };
    for angle in ["roll", "pitch", "yaw"] {
        let panel = plot(&format!("{angle} [rad]"), &series("state", angle, &|d| d.to_owned()));
        add(format!("Plot!{angle}"), panel, &mut right);
    }
    let mut thrust = series("u_safe", "total", &|d| format!("{d} u_safe"));
    thrust.extend(series("u_des", "total", &|d| format!("{d} u_des")));
    add("Plot!thrust".into(), plot("total thrust [N]: u_safe, u_des", &thrust), &mut right);
    let filtered: Vec<&LayoutDrone> = drones.iter().filter(|d| d.filter).collect();
    if !filtered.is_empty() {
        let intervention: Vec<(String, String)> =
            filtered.iter().map(|d| (format!("/{}/filter.intervention_n", d.name), d.name.clone())).collect();
        add(
            "Plot!intervention".into(),
            plot("filter intervention |u_safe - u_des| [N]", &intervention),
            &mut right,
        );
        let paths: Vec<Value> = filtered
            .iter()
            .map(|d| json!({ "value": format!("/{}/filter.status", d.name), "timestampMethod": "receiveTime", "label": format!("{} filter status", d.name) }))
            .collect();
        let transitions = json!({ "paths": paths, "isSynced": true, "showPoints": false });
        add("StateTransitions!filter".into(), transitions, &mut right);
    }
    config.insert("3D!safeflight".into(), three_d());
    config.insert(
        "RosOut!events".into(),
        json!({ "topicToRender": EVENTS_TOPIC, "minLogLevel": 1, "searchTerms": [], "nameFilter": {} }),
    );
    let left = json!({ "direction": "column", "first": "3D!safeflight", "second": "RosOut!events", "splitPercentage": 70 });
    json!({
        "configById": config,
        "layout": { "direction": "row", "first": left, "second": stack(&right, "column"), "splitPercentage": 50 },
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": { "speed": 1 }
    })
}
