//! Figures from run logs: every figure is written for one and two drones, with and without an
//! overlay and with a filter channel; files that are not safeflight logs give their errors.
//!
//! Outputs go to `$TMPDIR/safeflight_plot_tests/<test>/` and are left there for inspection.

use nalgebra::Vector3;
use safeflight::plot::{PlotError, PlotOptions, RunData, plot_run, read_run};
use safeflight::{RunOptions, Simulation, scenario::LoadedScenario};
use safeflight_core::{Obstacle, Reference, Room, TelemetryPath};
use safeflight_log::{LogSettings, McapRecorder, RunInfo, ScenePath};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Duration;

const PNG_SIGNATURE: &[u8] = b"\x89PNG\r\n\x1a\n";

/// A fresh folder for one test.
fn dir(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join("safeflight_plot_tests").join(test);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// How a fixture run differs from the builtin scenario.
#[derive(Clone, Copy, Default)]
struct Variant {
    seed: Option<u64>,
    /// The bare LQR (`--no-filter`).
    no_filter: bool,
    /// Log the wall-clock fields too (the filter's solve time).
    wall_clock: bool,
}

/// Runs builtin `scenario` as `variant` and returns its log.
fn log_of(scenario: &str, variant: Variant, dir: &Path) -> PathBuf {
    let Variant { seed, no_filter, wall_clock } = variant;
    let path = dir.join(format!("{scenario}-{}-{no_filter}-{wall_clock}.mcap", seed.unwrap_or(0)));
    let mut loaded = LoadedScenario::builtin(scenario).expect("builtin").expect("valid");
    loaded.scenario.log.wall_clock_fields = wall_clock;
    let options = RunOptions { log_path: Some(path.clone()), seed, no_filter, ..Default::default() };
    let mut sim = Simulation::new(loaded, &options).unwrap();
    let summary = sim.run(&AtomicBool::new(false), Duration::from_secs(3600), &mut |_| {});
    assert!(summary.log_error.is_none(), "{:?}", summary.log_error);
    drop(sim);
    path
}

/// Whether the solve-time figure is expected for the drone.
fn has_solve_times(run: &RunData, drone: &str) -> bool {
    run.drone(drone).and_then(|d| d.solve_time()).is_some_and(|(_, _, v)| v.iter().any(|v| *v > 0.0))
}

/// A log written through the recorder with a `filter` record (intervention norm, solve time) and
/// two distinct planned paths: what a filtered run logs.
fn filtered_log(dir: &Path) -> PathBuf {
    let path = dir.join("filtered.mcap");
    let info = RunInfo {
        scenario_name: "synthetic_filtered".into(),
        seed: 3,
        program_version: "test".into(),
        ..Default::default()
    };
    let mut rec = McapRecorder::create(&path, &info, &LogSettings::default()).unwrap();
    let cf1 = rec.drone("cf1");
    let room = Room { min: Vector3::new(-0.3, -0.3, -0.1), max: Vector3::new(1.3, 1.5, 1.0) };
    let wall = Obstacle {
        name: "wall_a".into(),
        center: Vector3::new(0.25, 0.4, 0.45),
        half_extents: Vector3::new(0.55, 0.025, 0.55),
    };
    let path_at = |points: Vec<Vector3<f64>>| TelemetryPath {
        step: 0,
        points,
        rgba: [0.1, 0.4, 1.0, 1.0],
        ..Default::default()
    };
    let first =
        path_at(vec![Vector3::new(0.0, 0.0, 0.3), Vector3::new(1.0, 0.2, 0.4), Vector3::new(1.0, 1.2, 0.5)]);
    let second = path_at(vec![Vector3::new(0.9, 0.2, 0.4), Vector3::new(1.0, 1.2, 0.5)]);
    for step in 0..500u64 {
        let t = step as f64 * 0.02;
        let time_ns = step * 20_000_000;
        let s = t / 10.0;
        let mut x = safeflight_vehicle::State::zeros();
        x[0] = s;
        x[1] = 1.2 * s * s;
        x[2] = 0.3 + 0.2 * s;
        x[3] = 0.1;
        x[4] = 0.24 * s;
        x[5] = 0.02;
        x[6] = 0.1 * (0.7 * t).sin();
        x[7] = 0.06 * t.sin();
        x[8] = 0.01 * (0.3 * t).cos();
        rec.write_state(cf1, time_ns, &x);
        let reference = Reference {
            position: Vector3::new(x[0], x[1], x[2]),
            velocity: Vector3::new(0.1, 0.24 * s, 0.02),
            acceleration: Vector3::zeros(),
            yaw: 0.0,
        };
        rec.write_reference(cf1, time_ns, &reference);
        let u_des =
            safeflight_vehicle::Input::repeat(0.066) + safeflight_vehicle::Input::repeat(0.01 * t.sin());
        let intervention = (x[7].abs() - 0.045).max(0.0);
        let u_safe = u_des - safeflight_vehicle::Input::repeat(intervention);
        rec.write_u_des(cf1, time_ns, &u_des);
        rec.write_u_safe(cf1, time_ns, &u_safe);
        let solve_us = 900.0 + 400.0 * (3.0 * t).sin().abs() + if step % 50 == 0 { 3000.0 } else { 0.0 };
        rec.write_record(
            cf1,
            time_ns,
            "filter",
            &[("intervention_n", intervention), ("status", 0.0), ("iterations", 9.0), ("solve_us", solve_us)],
        );
        let planned = if step < 250 { &first } else { &second };
        let paths = [ScenePath { drone: cf1, name: "planned_path", path: planned }];
        if step % 50 == 0 {
            rec.write_scene(time_ns, Some(&room), &[&wall], &paths);
        }
    }
    rec.finish().unwrap();
    path
}

/// Every written file: a PNG that starts with the PNG signature and is not trivially small, an
/// SVG that holds an `<svg` element.
fn assert_figures(files: &[PathBuf], drones: &[&str], with_filter: bool) {
    let mut stems = vec!["angles", "velocity_xy", "velocity_xz", "position_3d", "top_view", "inputs"];
    if with_filter {
        stems.push("solve_times");
    }
    for drone in drones {
        for stem in &stems {
            for ext in ["png", "svg"] {
                let name = format!("{drone}_{stem}.{ext}");
                assert!(
                    files.iter().any(|f| f.file_name().is_some_and(|n| n == name.as_str())),
                    "{name} missing"
                );
            }
        }
    }
    assert_eq!(files.len(), drones.len() * stems.len() * 2, "{files:?}");
    for f in files {
        let bytes = std::fs::read(f).unwrap();
        match f.extension().and_then(|e| e.to_str()) {
            Some("png") => {
                assert!(bytes.starts_with(PNG_SIGNATURE), "{}", f.display());
                assert!(bytes.len() > 20_000, "{}: {} bytes", f.display(), bytes.len());
            }
            Some("svg") => {
                let text = String::from_utf8(bytes).unwrap();
                assert!(text.contains("<svg"), "{}", f.display());
                assert!(text.contains("<polyline") || text.contains("<path"), "{}: no lines", f.display());
            }
            other => panic!("unexpected file {} ({other:?})", f.display()),
        }
    }
}

fn read(path: &Path) -> RunData {
    read_run(path).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn filtered_planner_run_is_decoded_and_every_figure_is_written() {
    let d = dir("planner");
    let run = read(&log_of("paper_maze", Variant { wall_clock: true, ..Default::default() }, &d));
    assert_eq!(run.scenario, "paper_maze");
    assert_eq!(run.seed, "1");
    assert!(run.version.starts_with("safeflight"));
    let text = run.scenario_text.as_deref().expect("scenario attachment");
    assert!(text.contains("angle_bounds_rad") || text.contains("paper_maze"), "{text}");
    assert_eq!(run.drones.len(), 1);
    let cf1 = run.drone("cf1").expect("drone cf1");
    let n = cf1.state.len();
    assert!(n > 100, "{n} states");
    for (series, fields) in [
        (&cf1.state, &["x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw", "p", "q", "r"][..]),
        (&cf1.reference, &["x", "y", "z", "vx", "vy", "vz", "yaw"][..]),
        (&cf1.u_des, &["f1", "f2", "f3", "f4", "total"][..]),
        (&cf1.u_safe, &["f1", "f2", "f3", "f4", "total"][..]),
    ] {
        assert_eq!(series.len(), n);
        for f in fields {
            let column = series.column(f).unwrap_or_else(|| panic!("field {f}"));
            assert!(column.iter().all(|v| v.is_finite()), "{f}");
        }
    }
    // Times are simulation seconds, 20 ms apart from 0.
    assert!(cf1.state.time_s[0].abs() < 1e-12);
    assert!((cf1.state.time_s[1] - 0.02).abs() < 1e-9);
    let planner = cf1.planner.as_ref().expect("planner channel");
    assert!(planner.column("cost_m").is_some());
    assert!(!cf1.planned_paths.is_empty());
    let (_, t, norm) = cf1.intervention().expect("filter channel with an intervention norm");
    assert_eq!(t.len(), n);
    assert!(norm.iter().all(|v| v.is_finite() && *v >= 0.0));
    assert!(has_solve_times(&run, "cf1"), "wall-clock solve time logged on request");
    let (lo, hi) = run.scene.room.expect("room");
    assert!((lo[0] + 0.3).abs() < 1e-9 && (hi[2] - 1.0).abs() < 1e-9, "{lo:?} {hi:?}");
    assert!(run.scene.obstacles.len() >= 2);
    let wall = run.scene.obstacles.iter().find(|o| o.name == "wall_a").expect("wall_a");
    assert!((wall.size[1] - 0.05).abs() < 1e-9, "full size: {:?}", wall.size);

    let files = plot_run(&run, None, &d.join("alone"), &PlotOptions::default()).unwrap();
    assert_figures(&files, &["cf1"], true);
    // `compare`: the same scenario with the bare LQR as the overlay.
    let bare = read(&log_of("paper_maze", Variant { no_filter: true, ..Default::default() }, &d));
    assert!(bare.drone("cf1").unwrap().filter.is_none(), "no filter channel in the bare run");
    let files = plot_run(&run, Some(&bare), &d.join("compare"), &PlotOptions::default()).unwrap();
    assert_figures(&files, &["cf1"], true);
    // The bare run plotted alone has no solve-time figure.
    let files = plot_run(&bare, None, &d.join("bare"), &PlotOptions::default()).unwrap();
    assert_figures(&files, &["cf1"], false);
}

#[test]
fn waypoint_run_with_an_overlay_of_another_seed() {
    let d = dir("overlay");
    let run = read(&log_of("paper_maze_waypoints", Variant::default(), &d));
    let other = read(&log_of("paper_maze_waypoints", Variant { seed: Some(2), ..Default::default() }, &d));
    let files = plot_run(&run, Some(&other), &d.join("figures"), &PlotOptions::default()).unwrap();
    assert_figures(&files, &["cf1"], has_solve_times(&run, "cf1"));
}

#[test]
fn two_drones_get_their_own_figures_with_and_without_overlay() {
    let d = dir("two_drones");
    let run = read(&log_of("two_drones", Variant::default(), &d));
    let names: Vec<&str> = run.drones.iter().map(|d| d.name.as_str()).collect();
    assert_eq!(names.len(), 2, "{names:?}");
    let solve = names.iter().any(|n| has_solve_times(&run, n));
    let files = plot_run(&run, None, &d.join("alone"), &PlotOptions::default()).unwrap();
    assert_figures(&files, &names, solve);
    let bare = read(&log_of("two_drones", Variant { no_filter: true, ..Default::default() }, &d));
    let files = plot_run(&run, Some(&bare), &d.join("overlay"), &PlotOptions::default()).unwrap();
    assert_figures(&files, &names, solve);
}

#[test]
fn filter_channel_gives_interventions_and_solve_times() {
    let d = dir("filter");
    let run = read(&filtered_log(&d));
    let cf1 = run.drone("cf1").unwrap();
    let (name, t, norm) = cf1.intervention().expect("intervention field");
    assert_eq!(name, "intervention_n");
    assert_eq!(t.len(), 500);
    assert!(norm.iter().any(|n| *n > 1e-6));
    let (name, _, solve) = cf1.solve_time().expect("solve field");
    assert_eq!(name, "solve_us");
    assert!(solve.iter().all(|s| *s >= 900.0));
    assert_eq!(cf1.planned_paths.len(), 2, "distinct planned paths only");
    assert_eq!(cf1.latest_paths["planned_path"].points.len(), 2);
    let files = plot_run(&run, None, &d.join("alone"), &PlotOptions::default()).unwrap();
    assert_figures(&files, &["cf1"], true);
    // The filtered run against a bare LQR run of the maze.
    let bare = read(&log_of("paper_maze_waypoints", Variant { no_filter: true, ..Default::default() }, &d));
    let files = plot_run(&run, Some(&bare), &d.join("compare"), &PlotOptions::default()).unwrap();
    assert_figures(&files, &["cf1"], true);
}

#[test]
fn a_file_that_is_not_mcap_is_rejected() {
    let d = dir("not_mcap");
    let path = d.join("notes.mcap");
    std::fs::write(&path, "just some text, not a log\n").unwrap();
    match read_run(&path) {
        Err(PlotError::NotMcap { path: p, reason }) => {
            assert_eq!(p, path);
            assert!(!reason.is_empty());
        }
        other => panic!("expected NotMcap, got {other:?}"),
    }
    let missing = d.join("missing.mcap");
    assert!(matches!(read_run(&missing), Err(PlotError::Read { .. })));
}

#[test]
fn an_mcap_without_safeflight_metadata_is_not_a_safeflight_log() {
    let d = dir("foreign_mcap");
    for with_other_metadata in [false, true] {
        let path = d.join(format!("foreign-{with_other_metadata}.mcap"));
        let file = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
        let mut w = mcap::WriteOptions::new().create(file).unwrap();
        if with_other_metadata {
            let metadata = BTreeMap::from([("scenario".to_owned(), "x".to_owned())]);
            w.write_metadata(&mcap::records::Metadata { name: "other_tool".into(), metadata }).unwrap();
        }
        let channel = w.add_channel(0, "/cf1/state", "json", &BTreeMap::new()).unwrap();
        let header =
            mcap::records::MessageHeader { channel_id: channel, sequence: 0, log_time: 0, publish_time: 0 };
        w.write_to_known_channel(&header, br#"{"x": 1.0}"#).unwrap();
        w.finish().unwrap();
        drop(w);
        match read_run(&path) {
            Err(PlotError::NotASafeflightLog { path: p }) => assert_eq!(p, path),
            other => panic!("expected NotASafeflightLog, got {other:?}"),
        }
    }
}

#[test]
fn plotting_into_a_file_path_is_an_error_not_a_panic() {
    let d = dir("bad_out_dir");
    let run = read(&filtered_log(&d));
    let blocker = d.join("a_file");
    std::fs::write(&blocker, "x").unwrap();
    let err = plot_run(&run, None, &blocker.join("figures"), &PlotOptions::default()).unwrap_err();
    assert!(matches!(err, PlotError::CreateDir { .. }), "{err}");
}
