//! The Foxglove layout: generated for any number of drones, its panels and tree consistent, its
//! plotted fields in the schemas; the shipped one-drone layout is the generated one.

mod common;

use common::*;
use safeflight_log::{LayoutDrone, LogSettings, finish_log, foxglove_layout, layout_path, schemas};
use serde_json::Value;

const SHIPPED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/foxglove/safeflight_layout.json");

fn drones(names: &[&str], filter: bool) -> Vec<LayoutDrone> {
    names.iter().map(|n| LayoutDrone { name: (*n).into(), filter }).collect()
}

fn panels(node: &Value, out: &mut Vec<String>) {
    match node {
        Value::String(id) => out.push(id.clone()),
        Value::Object(split) => {
            panels(&split["first"], out);
            panels(&split["second"], out);
        }
        other => panic!("bad layout node {other}"),
    }
}

/// Every panel in the tree is configured and every configured panel is in the tree.
fn check_tree(l: &Value) {
    for key in ["configById", "layout", "globalVariables", "userNodes", "playbackConfig"] {
        assert!(l.get(key).is_some(), "{key}");
    }
    let mut ids = Vec::new();
    panels(&l["layout"], &mut ids);
    let mut configured: Vec<&String> = l["configById"].as_object().unwrap().keys().collect();
    configured.sort();
    ids.sort();
    assert_eq!(ids.iter().collect::<Vec<_>>(), configured);
}

/// The `topic.field` message paths of the Plot and State Transitions panels.
fn plotted(l: &Value) -> Vec<String> {
    let config = l["configById"].as_object().unwrap();
    let series =
        config.iter().filter(|(id, _)| id.starts_with("Plot!") || id.starts_with("StateTransitions!"));
    series
        .flat_map(|(_, p)| p["paths"].as_array().unwrap())
        .map(|p| p["value"].as_str().unwrap().to_owned())
        .collect()
}

#[test]
fn the_generated_layout_plots_every_drone_with_fields_of_the_schemas() {
    let l = foxglove_layout(&drones(&["a", "b", "c"], false));
    check_tree(&l);
    let config = &l["configById"];
    assert_eq!(config["3D!safeflight"]["followTf"], "world");
    assert_eq!(config["3D!safeflight"]["topics"]["/scene"]["visible"], true);
    assert_eq!(config["3D!safeflight"]["topics"]["/scene/moving"]["visible"], true);
    assert_eq!(config["RosOut!events"]["topicToRender"], "/events");
    assert!(config.get("Plot!intervention").is_none(), "no filter, no filter panels");
    let paths = plotted(&l);
    for d in ["a", "b", "c"] {
        for want in ["state.roll", "state.pitch", "state.yaw", "u_safe.total", "u_des.total"] {
            assert!(paths.contains(&format!("/{d}/{want}")), "/{d}/{want} in {paths:?}");
        }
    }
    for value in &paths {
        let (topic, field) = value.split_once('.').unwrap();
        let schema = match topic.rsplit('/').next().unwrap() {
            "state" => schemas::state(),
            "u_des" | "u_safe" => schemas::motor_thrusts(),
            other => panic!("layout plots unknown topic {other}"),
        };
        assert!(schema["properties"].get(field).is_some(), "{value}");
    }
}

#[test]
fn drones_with_a_filter_get_its_intervention_and_status() {
    let l = foxglove_layout(&drones(&["cf1", "cf2"], true));
    check_tree(&l);
    let paths = plotted(&l);
    for want in ["/cf1/filter.intervention_n", "/cf2/filter.status"] {
        assert!(paths.iter().any(|p| p == want), "{want} in {paths:?}");
    }
}

/// Regenerate with `SAFEFLIGHT_WRITE_LAYOUT=1 cargo test --release -p safeflight_log --test layout`.
#[test]
fn the_shipped_layout_is_the_generated_one_for_cf1() {
    let generated = drones(&["cf1"], true);
    if std::env::var_os("SAFEFLIGHT_WRITE_LAYOUT").is_some() {
        safeflight_log::write_layout(std::path::Path::new(SHIPPED), &generated).unwrap();
    }
    let shipped: Value = serde_json::from_str(&std::fs::read_to_string(SHIPPED).unwrap()).unwrap();
    assert_eq!(shipped, foxglove_layout(&generated), "regenerate {SHIPPED} (see above)");
}

#[test]
fn a_logged_run_writes_the_layout_of_its_drones_next_to_the_log() {
    let path = temp_path("layout");
    let mut app = build_app(Some((&path, LogSettings::default())));
    run_steps(&mut app, 3);
    finish_log(app.world_mut()).unwrap();
    let layout_file = layout_path(&path);
    assert_eq!(layout_file.extension().unwrap(), "json");
    let l: Value = serde_json::from_str(&std::fs::read_to_string(&layout_file).unwrap()).unwrap();
    // The fixture's `filter` record stands for the filter's.
    assert_eq!(l, foxglove_layout(&drones(&["cf1", "cf2"], true)));
    std::fs::remove_file(&path).unwrap();
    std::fs::remove_file(&layout_file).unwrap();

    let quiet = temp_path("no_layout");
    let mut app = build_app(Some((&quiet, LogSettings { write_layout: false, ..Default::default() })));
    run_steps(&mut app, 3);
    finish_log(app.world_mut()).unwrap();
    assert!(!layout_path(&quiet).exists());
    std::fs::remove_file(&quiet).unwrap();
}
