//! The shipped Foxglove layout refers to channels and fields the log writes.

use safeflight_log::schemas;
use serde_json::Value;

fn layout() -> Value {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/foxglove/safeflight_layout.json");
    serde_json::from_str(&std::fs::read_to_string(path).expect("layout file")).expect("layout is JSON")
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

#[test]
fn layout_has_the_expected_panels_and_valid_paths() {
    let l = layout();
    for key in ["configById", "layout", "globalVariables", "userNodes", "playbackConfig"] {
        assert!(l.get(key).is_some(), "{key}");
    }
    let config = l["configById"].as_object().unwrap();
    let mut ids = Vec::new();
    panels(&l["layout"], &mut ids);
    let mut configured: Vec<&String> = config.keys().collect();
    configured.sort();
    ids.sort();
    assert_eq!(ids.iter().collect::<Vec<_>>(), configured);

    let three_d = &config["3D!safeflight"];
    assert_eq!(three_d["followTf"], "world");
    assert_eq!(three_d["topics"]["/scene"]["visible"], true);
    assert_eq!(three_d["topics"]["/tf"]["visible"], true);
    assert_eq!(config["RawMessages!cf1status"]["topicPath"], "/cf1/status");

    let schema_of = |topic: &str| match topic {
        "/cf1/state" => schemas::state(),
        "/cf1/u_des" | "/cf1/u_safe" => schemas::motor_thrusts(),
        other => panic!("layout plots unknown topic {other}"),
    };
    let mut plotted = Vec::new();
    for (id, panel) in config.iter().filter(|(id, _)| id.starts_with("Plot!")) {
        for p in panel["paths"].as_array().unwrap() {
            let value = p["value"].as_str().unwrap();
            let (topic, field) = value.split_once('.').unwrap();
            assert!(schema_of(topic)["properties"].get(field).is_some(), "{id}: {value}");
            plotted.push(value.to_owned());
        }
    }
    for want in ["/cf1/state.roll", "/cf1/state.pitch", "/cf1/state.yaw", "/cf1/u_safe.f4", "/cf1/u_des.f1"] {
        assert!(plotted.iter().any(|p| p == want), "{want}");
    }
}
