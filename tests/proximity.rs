//! Separation and clearance of whole runs: the summary's minima against a recomputation from
//! the drones' trace, and the log's per-step `proximity` records.

mod common;

use safeflight::RunOptions;
use safeflight::plot::Gap;

/// The built-in two-drone swap: its steps, and the summary of the run.
#[test]
fn two_drones_min_separation_is_the_traced_minimum_of_the_sphere_gap() {
    let loaded = common::builtin("two_drones");
    let radii: Vec<f64> = loaded.vehicles.iter().map(|v| v.collision_radius_m).collect();
    let dt = 1.0 / loaded.scenario.control_rate_hz;
    let s = common::run(loaded.clone(), &RunOptions::default());
    assert!(s.completed, "{}", s.to_text());
    let trace = common::trace(loaded, s.steps as usize);
    // Gap between the spheres at each step, at the step's measured state (time k dt).
    let (k_min, gap_min) = trace
        .iter()
        .map(|x| (x[0].fixed_rows::<3>(0) - x[1].fixed_rows::<3>(0)).norm() - radii[0] - radii[1])
        .enumerate()
        .fold((0, f64::INFINITY), |best, (k, g)| if g < best.1 { (k, g) } else { best });
    for (d, other) in s.drones.iter().zip(["cf2", "cf1"]) {
        let sep = d.min_separation_m.expect("two drones have a separation");
        assert!(sep.is_finite() && sep > 0.0, "{}", s.to_text());
        assert!((sep - gap_min).abs() < 1e-9, "{}: {sep} m, traced {gap_min} m", d.name);
        assert_eq!(d.min_separation_with.as_deref(), Some(other));
        assert!((d.min_separation_time_s.unwrap() - k_min as f64 * dt).abs() < 1e-9);
        let clear = d.min_clearance_m.expect("the room is always there");
        assert!(clear.is_finite() && clear > 0.0, "{}", s.to_text());
        assert!(d.min_clearance_with.is_some() && d.min_clearance_time_s.is_some());
        assert_eq!((d.near_misses, d.collisions_by_kind.drone), (0, 0), "{}", s.to_text());
    }
    assert!((s.near_miss_threshold_m - 0.05).abs() < 1e-12);
    let text = s.to_text();
    assert!(text.contains(&format!("min separation {gap_min:.3} m (cf2 at")), "{text}");
}

#[test]
fn a_drone_alone_has_no_separation_in_the_summary() {
    let s =
        common::run(common::builtin("hover"), &RunOptions { duration_s: Some(0.5), ..Default::default() });
    let d = &s.drones[0];
    assert_eq!((d.min_separation_m, d.min_separation_with.as_deref()), (None, None));
    // Hovering at (0, 0, 1) in a room 2 m wide: 1 m from four walls less the radius.
    let clear = d.min_clearance_m.unwrap();
    assert!(clear > 0.8 && clear < 1.0, "{clear}");
    let json: serde_json::Value = serde_json::from_str(&s.to_json()).unwrap();
    assert!(json["drones"][0]["min_separation_m"].is_null());
    assert!(json["drones"][0]["min_clearance_m"].is_number());
    assert_eq!(json["drones"][0]["near_misses"], 0);
    assert!(s.to_text().contains("min separation -; min clearance 0."), "{}", s.to_text());
}

#[test]
fn the_log_has_each_drones_gaps_at_every_step() {
    let dir = common::TempDir::new("proximity");
    let path = dir.path("run.mcap");
    let s = common::run(
        common::builtin("two_drones"),
        &RunOptions { log_path: Some(path.clone()), duration_s: Some(4.0), ..Default::default() },
    );
    let bytes = std::fs::read(&path).unwrap();
    for d in &s.drones {
        let topic = format!("/{}/proximity", d.name);
        let mut min_sep = f64::INFINITY;
        let mut min_clear = f64::INFINITY;
        let mut n = 0;
        for msg in mcap::MessageStream::new(&bytes).unwrap() {
            let msg = msg.unwrap();
            if msg.channel.topic != topic {
                continue;
            }
            let v: serde_json::Value = serde_json::from_slice(&msg.data).unwrap();
            min_sep = min_sep.min(v["separation_m"].as_f64().expect("a number"));
            min_clear = min_clear.min(v["clearance_m"].as_f64().expect("a number"));
            n += 1;
        }
        assert_eq!(n, s.steps, "{topic}: one record per step");
        assert!((min_sep - d.min_separation_m.unwrap()).abs() < 1e-12, "{topic}");
        assert!((min_clear - d.min_clearance_m.unwrap()).abs() < 1e-12, "{topic}");
    }
    // What the proximity figure draws.
    let run = safeflight::plot::read_run(&path).unwrap();
    let cf1 = run.drone("cf1").unwrap();
    let sep = cf1.gap(Gap::Separation).expect("two drones: a separation");
    assert_eq!(sep.values.len() as u64, s.steps);
    let min = sep.values.iter().copied().fold(f64::INFINITY, f64::min);
    assert!((min - s.drones[0].min_separation_m.unwrap()).abs() < 1e-12);
}
