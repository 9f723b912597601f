//! What a user sees in Foxglove: every message of real runs' logs valid against its channel's
//! JSON Schema, every journal entry on `/events` once and in order, and a layout whose plotted
//! fields are in the log.

mod common;
#[path = "foxglove/validate.rs"]
mod validate;

use safeflight::{RunOptions, Simulation, Summary};
use safeflight_core::{Journal, JournalEntry, Severity};
use serde_json::Value;
use std::collections::{BTreeMap, HashMap};
use std::sync::atomic::AtomicBool;
use std::time::Duration;

/// Two drones fly head-on in a corridor too tight to pass (0.22 m wide and 0.24 m high for two
/// spheres of 0.07 m): the filters are told not to keep the drones apart
/// (`separate_drones: false`), so they meet whichever way
/// each filter makes its drone swerve; the hit throws them past their body-rate bound, where
/// no input is certified and the filters fall back.
fn head_on() -> String {
    common::head_on_corridor(
        "(enabled: true, body_rate_bound_radps: Some((1.0, 1.0, 1.0)), separate_drones: false)",
    )
}

struct LoggedRun {
    summary: Summary,
    journal: Vec<JournalEntry>,
    bytes: Vec<u8>,
    layout: Value,
}

fn logged_run(loaded: safeflight::scenario::LoadedScenario, tag: &str, duration_s: Option<f64>) -> LoggedRun {
    let dir = common::TempDir::new(tag);
    let path = dir.path("run.mcap");
    let options = RunOptions { log_path: Some(path.clone()), duration_s, ..Default::default() };
    let mut sim = Simulation::new(loaded, &options).expect("builds");
    let summary = sim.run(&AtomicBool::new(false), Duration::from_secs(3600), &mut |_| {});
    assert!(summary.log_error.is_none(), "{:?}", summary.log_error);
    let journal = sim.app().world().resource::<Journal>().entries.clone();
    let layout_text =
        std::fs::read_to_string(safeflight_log::layout_path(&path)).expect("layout next to the log");
    LoggedRun {
        summary,
        journal,
        bytes: std::fs::read(&path).unwrap(),
        layout: serde_json::from_str(&layout_text).unwrap(),
    }
}

/// Validates every message against its channel's schema; returns the messages by topic.
fn validate_every_message(bytes: &[u8]) -> BTreeMap<String, Vec<(u64, Value)>> {
    let mut schemas: HashMap<u16, Value> = HashMap::new();
    let mut by_topic: BTreeMap<String, Vec<(u64, Value)>> = BTreeMap::new();
    for msg in mcap::MessageStream::new(bytes).unwrap() {
        let msg = msg.unwrap();
        let schema = msg.channel.schema.as_ref().expect("every channel has a schema");
        assert_eq!((schema.encoding.as_str(), msg.channel.message_encoding.as_str()), ("jsonschema", "json"));
        let schema =
            schemas.entry(schema.id).or_insert_with(|| serde_json::from_slice(&schema.data).unwrap());
        let value: Value = serde_json::from_slice(&msg.data).unwrap();
        if let Err(e) = validate::validate(schema, &value) {
            panic!("{} at {} ns: {e}\n{value}", msg.channel.topic, msg.log_time);
        }
        by_topic.entry(msg.channel.topic.clone()).or_default().push((msg.log_time, value));
    }
    by_topic
}

fn level(s: Severity) -> u64 {
    match s {
        Severity::Info => 2,
        Severity::Warning => 3,
        Severity::Error => 4,
    }
}

/// `/events` holds every journal entry once, in order, as a `foxglove.Log`, at its step.
fn assert_events_are_the_journal(by_topic: &BTreeMap<String, Vec<(u64, Value)>>, journal: &[JournalEntry]) {
    let events = by_topic.get("/events").map_or(&[][..], Vec::as_slice);
    assert_eq!(events.len(), journal.len(), "{events:?}\nvs {journal:?}");
    for ((log_time, e), entry) in events.iter().zip(journal) {
        assert_eq!(e["message"], entry.message.as_str());
        assert_eq!(e["name"], entry.drone.as_deref().unwrap_or("safeflight"));
        assert_eq!(e["level"], level(entry.severity));
        let ns = e["timestamp"]["sec"].as_u64().unwrap() * 1_000_000_000
            + e["timestamp"]["nsec"].as_u64().unwrap();
        assert_eq!(ns, (entry.time_s * 1e9).round() as u64, "{}", entry.message);
        assert_eq!(*log_time, entry.step * 20_000_000, "logged at the step it happened: {}", entry.message);
        assert!(!entry.message.contains('{'), "debug text: {}", entry.message);
    }
}

/// Every series of the layout names a topic of the log and a field of the topic's messages.
fn assert_layout_fields_exist(layout: &Value, by_topic: &BTreeMap<String, Vec<(u64, Value)>>) {
    let config = layout["configById"].as_object().unwrap();
    let mut n = 0;
    for (id, panel) in
        config.iter().filter(|(id, _)| id.starts_with("Plot!") || id.starts_with("StateTransitions!"))
    {
        for p in panel["paths"].as_array().unwrap() {
            let value = p["value"].as_str().unwrap();
            let (topic, field) = value.split_once('.').unwrap();
            let msgs = by_topic.get(topic).unwrap_or_else(|| panic!("{id}: no topic {topic}"));
            assert!(msgs[0].1.get(field).is_some(), "{id}: {value}");
            n += 1;
        }
    }
    assert!(n >= 7, "{n} series: 5 a drone, 2 more with a filter");
}

#[test]
fn a_paper_maze_log_is_valid_and_its_events_are_the_journal() {
    let run = logged_run(common::builtin("paper_maze"), "fox_maze", None);
    let by_topic = validate_every_message(&run.bytes);
    for topic in ["/tf", "/scene", "/events", "/cf1/state", "/cf1/u_safe", "/cf1/filter", "/cf1/planner"] {
        assert!(by_topic.contains_key(topic), "{topic}: {:?}", by_topic.keys());
    }
    assert!(!run.journal.is_empty());
    assert_events_are_the_journal(&by_topic, &run.journal);
    assert_layout_fields_exist(&run.layout, &by_topic);

    // Names and flags, not codes.
    let filter = &by_topic["/cf1/filter"][0].1;
    assert!(filter["status"].is_string() && filter["fallback"] == "None", "{filter}");
    assert!(filter["intervened"].is_boolean() && filter["certified"].is_boolean(), "{filter}");
    assert!(by_topic["/cf1/planner"][0].1["found"].is_boolean());

    // The drone's body, start, goal and trail, at the scene period only.
    let scenes = &by_topic["/scene"];
    assert_eq!(scenes.len(), by_topic["/tf"].len().div_ceil(50) + count_path_updates(scenes));
    let last = &scenes.iter().rev().find(|(_, s)| has_entity(s, "cf1/trail")).unwrap().1;
    for id in ["cf1/body", "cf1/start", "cf1/goal", "cf1/trail"] {
        assert!(has_entity(last, id), "{id}");
    }
    // A point every 0.1 s (5 steps) up to the last periodic scene (every 50 steps).
    let steps = by_topic["/tf"].len();
    let trail = entity(last, "cf1/trail")["lines"][0]["points"].as_array().unwrap().len();
    assert_eq!(trail, (steps - 1) / 50 * 10 + 1, "{steps} steps");
}

fn entity<'a>(scene: &'a Value, id: &str) -> &'a Value {
    scene["entities"].as_array().unwrap().iter().find(|e| e["id"] == id).unwrap()
}

fn has_entity(scene: &Value, id: &str) -> bool {
    scene["entities"].as_array().unwrap().iter().any(|e| e["id"] == id)
}

/// Scene updates that carry only paths (no room).
fn count_path_updates(scenes: &[(u64, Value)]) -> usize {
    scenes.iter().filter(|(_, s)| !has_entity(s, "room")).count()
}

#[test]
fn a_collision_and_a_filter_fallback_reach_events_in_words() {
    let run = logged_run(common::from_text(&head_on()), "fox_head_on", None);
    let s = &run.summary;
    // Head on, neither knowing of the other: they meet, at least once.
    assert!(s.drones[0].collisions >= 1 && s.drones[1].collisions >= 1, "{}", s.to_text());
    assert!(s.drones[1].filter.as_ref().unwrap().fallbacks > 0, "{}", s.to_text());
    let by_topic = validate_every_message(&run.bytes);
    assert_events_are_the_journal(&by_topic, &run.journal);
    assert_layout_fields_exist(&run.layout, &by_topic);
    let events: Vec<(&str, &str)> = by_topic["/events"]
        .iter()
        .map(|(_, e)| (e["name"].as_str().unwrap(), e["message"].as_str().unwrap()))
        .collect();
    assert!(events.contains(&("cf1", "collision with `cf2`")), "{events:?}");
    assert!(
        events.iter().any(|(d, m)| *d == "cf2" && m.starts_with("safety filter fell back to ")),
        "{events:?}"
    );
    let fallback = by_topic["/cf2/filter"].iter().find(|(_, f)| f["fallback"] != "None").unwrap();
    assert!(fallback.1["status"] == "Infeasible" && fallback.1["certified"] == false, "{}", fallback.1);
}

#[test]
fn the_validator_rejects_what_the_schemas_forbid() {
    let log = safeflight_log::schemas::log();
    let good = serde_json::json!({
        "timestamp": { "sec": 1, "nsec": 2 }, "level": 3, "message": "m", "name": "cf1", "file": "", "line": 0
    });
    assert_eq!(validate::validate(&log, &good), Ok(()));
    let broken = |edit: &dyn Fn(&mut Value)| {
        let mut v = good.clone();
        edit(&mut v);
        validate::validate(&log, &v).expect_err(&v.to_string())
    };
    assert!(broken(&|v| v["level"] = 9.into()).contains("oneOf"));
    assert!(broken(&|v| v["level"] = "warning".into()).contains("oneOf"));
    assert!(broken(&|v| v["timestamp"]["nsec"] = 1_000_000_000u64.into()).contains("maximum"));
    assert!(
        broken(&|v| drop(v.as_object_mut().unwrap().remove("name"))).contains("missing required field name")
    );
    assert!(broken(&|v| v["line"] = 0.5.into()).contains("integer"));
    assert!(broken(&|v| v["extra"] = 1.into()).contains("not in the schema"));
    let state = safeflight_log::schemas::state();
    let no_yaw = serde_json::json!({ "timestamp": { "sec": 0, "nsec": 0 }, "x": 1.0 });
    assert!(validate::validate(&state, &no_yaw).unwrap_err().contains("missing required"));
    let unknown = serde_json::json!({ "type": "object", "patternProperties": {} });
    assert!(validate::validate(&unknown, &good).unwrap_err().contains("unsupported keyword"));
}
