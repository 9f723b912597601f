//! Figures from run logs: every figure is written for one and two drones, with and without an
//! overlay and with a filter channel; files that are not safeflight logs give their errors.
//!
//! Outputs go to `$TMPDIR/safeflight_plot_tests/<test>/` and are left there for inspection.

use nalgebra::Vector3;
use safeflight::plot::{Motor, PlotError, PlotOptions, RunData, Trace, plot_run, read_run};
use safeflight::plot_cli::options_for;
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
/// SVG that holds an `<svg` element. A run of the simulator has the proximity figure; a log
/// written through the recorder alone has none.
fn assert_figures(files: &[PathBuf], drones: &[&str], with_filter: bool, with_proximity: bool) {
    let mut stems =
        vec!["angles", "body_rates", "velocity_xy", "velocity_xz", "position_3d", "top_view", "inputs"];
    if with_filter {
        stems.push("solve_times");
    }
    if with_proximity {
        stems.push("proximity");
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
    assert_figures(&files, &["cf1"], true, true);
    // `compare`: the same scenario with the bare LQR as the overlay.
    let bare = read(&log_of("paper_maze", Variant { no_filter: true, ..Default::default() }, &d));
    assert!(bare.drone("cf1").unwrap().filter.is_none(), "no filter channel in the bare run");
    let files = plot_run(&run, Some(&bare), &d.join("compare"), &PlotOptions::default()).unwrap();
    assert_figures(&files, &["cf1"], true, true);
    // The bare run plotted alone has no solve-time figure.
    let files = plot_run(&bare, None, &d.join("bare"), &PlotOptions::default()).unwrap();
    assert_figures(&files, &["cf1"], false, true);
}

#[test]
fn waypoint_run_with_an_overlay_of_another_seed() {
    let d = dir("overlay");
    let run = read(&log_of("paper_maze_waypoints", Variant::default(), &d));
    let other = read(&log_of("paper_maze_waypoints", Variant { seed: Some(2), ..Default::default() }, &d));
    let files = plot_run(&run, Some(&other), &d.join("figures"), &PlotOptions::default()).unwrap();
    assert_figures(&files, &["cf1"], has_solve_times(&run, "cf1"), true);
}

#[test]
fn two_drones_get_their_own_figures_with_and_without_overlay() {
    let d = dir("two_drones");
    let run = read(&log_of("two_drones", Variant::default(), &d));
    let names: Vec<&str> = run.drones.iter().map(|d| d.name.as_str()).collect();
    assert_eq!(names.len(), 2, "{names:?}");
    let solve = names.iter().any(|n| has_solve_times(&run, n));
    let files = plot_run(&run, None, &d.join("alone"), &PlotOptions::default()).unwrap();
    assert_figures(&files, &names, solve, true);
    let bare = read(&log_of("two_drones", Variant { no_filter: true, ..Default::default() }, &d));
    let files = plot_run(&run, Some(&bare), &d.join("overlay"), &PlotOptions::default()).unwrap();
    assert_figures(&files, &names, solve, true);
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
    assert_figures(&files, &["cf1"], true, false);
    // The filtered run against a bare LQR run of the maze.
    let bare = read(&log_of("paper_maze_waypoints", Variant { no_filter: true, ..Default::default() }, &d));
    let files = plot_run(&run, Some(&bare), &d.join("compare"), &PlotOptions::default()).unwrap();
    assert_figures(&files, &["cf1"], true, false);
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
fn a_log_that_broke_off_is_plotted_up_to_where_it_ends() {
    let d = dir("truncated");
    let whole = log_of("paper_maze", Variant::default(), &d);
    let bytes = std::fs::read(&whole).unwrap();
    // Cut in the middle of the file, as a SIGKILL or a full disk leaves it (no summary, no
    // index, a torn record at the end).
    let cut = d.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 3 / 5]).unwrap();
    let full = read(&whole);
    let part = read_run(&cut).expect("a torn log is read up to where it breaks off");
    assert!(full.truncated.is_none());
    let (until_s, why) = part.truncated.clone().expect("the break is reported");
    assert!(!why.is_empty());
    let (t_full, t_part) = (&full.drones[0].state.time_s, &part.drones[0].state.time_s);
    assert!(t_part.len() > 10 && t_part.len() < t_full.len(), "{} of {}", t_part.len(), t_full.len());
    assert_eq!(t_part[..], t_full[..t_part.len()]);
    assert!((t_part.last().unwrap() - until_s).abs() < 0.1, "{until_s}");
    let files = plot_run(&part, None, &d.join("figures"), &PlotOptions::default()).unwrap();
    assert!(!files.is_empty());
    // The command says so.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_safeflight"))
        .args(["plot", cut.to_str().unwrap(), "--out", d.join("cli").to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("breaks off after"));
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

/// `topic -> field -> (time [s], value)` of every numeric JSON field, read straight from the
/// MCAP file: the oracle the figures' series are checked against.
type RawLog = BTreeMap<String, BTreeMap<String, Vec<(f64, f64)>>>;

fn raw_log(path: &Path) -> RawLog {
    let bytes = std::fs::read(path).unwrap();
    let mut out = RawLog::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        let Ok(serde_json::Value::Object(fields)) = serde_json::from_slice(&message.data) else { continue };
        let topic = out.entry(message.channel.topic.clone()).or_default();
        for (name, value) in fields {
            // Numbers, and flags as 0 or 1 (as the plot's reader reads them).
            if let Some(v) = value.as_f64().or_else(|| value.as_bool().map(|b| f64::from(u8::from(b)))) {
                topic.entry(name).or_default().push((message.log_time as f64 * 1e-9, v));
            }
        }
    }
    out
}

/// `trace` is exactly the raw log's `topic`/`field`, sample by sample, in `unit`.
fn assert_trace(trace: Trace<'_>, raw: &RawLog, topic: &str, field: &str, unit: &str) {
    let expected = &raw[topic][field];
    assert_eq!(trace.unit, unit, "{topic}.{field}");
    assert!(trace.field.ends_with(&format!(".{field}")), "{} for {field}", trace.field);
    assert_eq!(trace.values.len(), expected.len(), "{topic}.{field}");
    for ((t, v), (et, ev)) in trace.time_s.iter().zip(trace.values).zip(expected) {
        assert!((t - et).abs() < 1e-9 && (v - ev).abs() < 1e-12, "{topic}.{field} at {et}: {v} != {ev}");
    }
}

/// Root mean square of `a - b`, relative to that of `b`.
fn relative_rms(a: &[f64], b: &[f64]) -> f64 {
    let err: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
    let size: f64 = b.iter().map(|y| y * y).sum();
    (err / size.max(1e-300)).sqrt()
}

/// Central differences of `values` over `time_s` (the interior samples).
fn derivative(time_s: &[f64], values: &[f64]) -> Vec<f64> {
    (1..values.len() - 1).map(|i| (values[i + 1] - values[i - 1]) / (time_s[i + 1] - time_s[i - 1])).collect()
}

#[test]
fn every_figure_plots_the_logged_field_in_its_unit() {
    let d = dir("series");
    let path = log_of("paper_maze", Variant { wall_clock: true, ..Default::default() }, &d);
    let (run, raw) = (read(&path), raw_log(&path));
    let cf1 = run.drone("cf1").unwrap();
    // Angles and body rates (the angles and body-rate figures), velocities (the phase plots),
    // the reference's velocity, the motor thrusts (the input figure).
    for (i, axis) in ["roll", "pitch", "yaw"].into_iter().enumerate() {
        assert_trace(cf1.attitude(i), &raw, "/cf1/state", axis, "rad");
    }
    for (i, axis) in ["p", "q", "r"].into_iter().enumerate() {
        assert_trace(cf1.body_rate(i), &raw, "/cf1/state", axis, "rad/s");
    }
    for (i, axis) in ["vx", "vy", "vz"].into_iter().enumerate() {
        assert_trace(cf1.velocity(i), &raw, "/cf1/state", axis, "m/s");
        assert_trace(cf1.reference_velocity(i), &raw, "/cf1/reference", axis, "m/s");
    }
    for m in 0..4 {
        let f = format!("f{}", m + 1);
        assert_trace(cf1.motor_thrust(m, Motor::Desired), &raw, "/cf1/u_des", &f, "N");
        assert_trace(cf1.motor_thrust(m, Motor::Applied), &raw, "/cf1/u_safe", &f, "N");
    }
    // The units hold physically: the velocity is the derivative of the position, the body rates
    // those of the angles (small angles), the four thrusts carry the weight (27 g).
    let (t, positions) = cf1.positions();
    assert_eq!(positions.len(), raw["/cf1/state"]["x"].len());
    for axis in 0..3 {
        let p: Vec<f64> = positions.iter().map(|q| q[axis]).collect();
        assert!((p[7] - raw["/cf1/state"][["x", "y", "z"][axis]][7].1).abs() < 1e-12);
        let v = &cf1.velocity(axis).values[1..t.len() - 1];
        let rms = relative_rms(&derivative(&t, &p), v);
        assert!(rms < 0.1, "d{axis}/dt against v{axis}: relative rms {rms}");
    }
    // The angles are the integrals of their Euler rates, from the body rates (ZYX: roll, pitch,
    // yaw). Integrated, not differentiated: the filter can alternate the rate from one step to
    // the next while an angle rides its bound, which central differences cannot resolve.
    let (roll, pitch) = (cf1.attitude(0).values, cf1.attitude(1).values);
    let (p, q, r) = (cf1.body_rate(0).values, cf1.body_rate(1).values, cf1.body_rate(2).values);
    let euler_rate = |k: usize| {
        let (sf, cf, tt, ct) = (roll[k].sin(), roll[k].cos(), pitch[k].tan(), pitch[k].cos());
        [p[k] + sf * tt * q[k] + cf * tt * r[k], cf * q[k] - sf * r[k], (sf * q[k] + cf * r[k]) / ct]
    };
    for axis in 0..3 {
        let angle = cf1.attitude(axis).values;
        let mut integral = vec![angle[0]];
        for k in 1..t.len() {
            let step = 0.5 * (euler_rate(k - 1)[axis] + euler_rate(k)[axis]) * (t[k] - t[k - 1]);
            integral.push(integral[k - 1] + step);
        }
        let change: Vec<f64> = angle.iter().map(|a| a - angle[0]).collect();
        let integrated: Vec<f64> = integral.iter().map(|a| a - angle[0]).collect();
        let rms = relative_rms(&integrated, &change);
        assert!(rms < 0.1, "angle {axis} against its integrated rate: relative rms {rms}");
    }
    let total: Vec<f64> = (0..cf1.u_safe.len())
        .map(|k| (0..4).map(|m| cf1.motor_thrust(m, Motor::Applied).values[k]).sum())
        .collect();
    let mean = total.iter().sum::<f64>() / total.len() as f64;
    assert!((mean - 0.027 * 9.81).abs() < 0.03 * 0.027 * 9.81, "mean total thrust {mean} N");
    // The intervention panel: the filter's norm ‖u_safe − u_des‖ [N], step by step.
    let (field, it, norm) = cf1.intervention().unwrap();
    assert_eq!(field, "intervention_n");
    assert_eq!(it.len(), raw["/cf1/filter"]["intervention_n"].len());
    for (k, n) in norm.iter().enumerate() {
        let diff: f64 = (0..4)
            .map(|m| {
                cf1.motor_thrust(m, Motor::Applied).values[k] - cf1.motor_thrust(m, Motor::Desired).values[k]
            })
            .map(|x| x * x)
            .sum::<f64>()
            .sqrt();
        assert!((n - diff).abs() < 1e-9, "step {k}: intervention {n} N, ‖u_safe − u_des‖ = {diff} N");
    }
    // The solve-time figure: the wall-clock timing field, never a count.
    let (field, _, solve) = cf1.solve_time().unwrap();
    assert_eq!(field, "wall_solve_us");
    assert_eq!(solve.len(), raw["/cf1/filter"]["wall_solve_us"].len());
    // The plans of the top and 3D views: every adopted plan, the last one the last adopted.
    let planner = &raw["/cf1/planner"]["adopted"];
    let adopted: Vec<f64> = planner.iter().filter(|(_, a)| *a == 1.0).map(|(t, _)| *t).collect();
    assert_eq!(cf1.planned_paths.len(), adopted.len());
    let last = cf1.planned_paths.last().unwrap();
    assert!((last.time_s - adopted.last().unwrap()).abs() < 1e-9);
    let goal = last.points.last().unwrap();
    assert!(
        (goal[0] - 1.0).abs() < 0.06 && (goal[1] - 1.2).abs() < 0.06,
        "a plan ends at the goal: {goal:?}"
    );
}

/// The text of figure `name` of `dir` (its SVG).
fn svg_text(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(format!("{name}.svg"))).unwrap()
}

#[test]
fn the_limits_come_from_the_attached_scenario_and_are_drawn() {
    let d = dir("limits");
    let filtered = read(&log_of("paper_maze", Variant::default(), &d));
    let bare = read(&log_of("paper_maze", Variant { no_filter: true, ..Default::default() }, &d));
    let opts = options_for(&filtered);
    assert_eq!(opts.bounds_rad, [0.2, 0.05, 0.2]);
    let cf1 = &opts.drones["cf1"];
    assert_eq!(cf1.max_speed_mps, Some(0.5));
    assert!((cf1.vehicle_m - 0.07).abs() < 1e-12);
    assert!((cf1.planner_m.unwrap() - 0.11).abs() < 1e-12);
    let (lo, hi) = cf1.motor_thrust_n.unwrap();
    assert!(lo >= 0.0 && hi > 0.027 * 9.81 / 4.0, "{lo}..{hi} N");
    let terminal = opts.terminal_set.as_ref().expect("a filtered run has a terminal set");
    assert_eq!(terminal.body_rate_radps, [0.1; 3]);
    assert!(opts.body_rate_bounds_radps.is_none(), "paper_maze bounds no rate");
    let bare_opts = options_for(&bare);
    assert!(bare_opts.terminal_set.is_none() && bare_opts.drones["cf1"].filter_m.is_none());

    let out = d.join("figures");
    plot_run(&filtered, Some(&bare), &out, &opts).unwrap();
    let inputs = svg_text(&out, "cf1_inputs");
    assert!(inputs.contains(&format!("motor bounds (U) {lo:.4}..{hi:.4} N")), "motor bounds in the legend");
    assert!(svg_text(&out, "cf1_body_rates").contains("S_T: |q| ≤ 0.10 rad/s"));
    let velocity = svg_text(&out, "cf1_velocity_xy");
    assert!(
        velocity.contains("speed limit of the reference 0.5 m/s") && velocity.contains("terminal set S_T")
    );
    let top = svg_text(&out, "cf1_top_view");
    assert!(top.contains("vehicle, radius 0.07 m") && top.contains("0.110 m: planner radius"));
    let last = filtered.drone("cf1").unwrap().planned_paths.last().unwrap().time_s;
    assert!(top.contains(&format!("last plan, adopted at {last:.1} s")), "the last plan says what it is");
    assert!(svg_text(&out, "cf1_angles").contains("safety-filter intervention"));
}

#[test]
fn an_overlay_is_labelled_by_its_own_log() {
    let d = dir("labels");
    let filtered = read(&log_of("paper_maze", Variant::default(), &d));
    let other = read(&log_of(
        "paper_maze_waypoints",
        Variant { seed: Some(2), no_filter: true, ..Default::default() },
        &d,
    ));
    let out = d.join("bare_other_scenario");
    plot_run(&filtered, Some(&other), &out, &options_for(&filtered)).unwrap();
    for figure in ["cf1_angles", "cf1_velocity_xz", "cf1_top_view", "cf1_position_3d", "cf1_body_rates"] {
        let text = svg_text(&out, figure);
        assert!(text.contains("filtered (filter on)") && text.contains("paper_maze, seed 1"), "{figure}");
        assert!(text.contains("overlay: bare LQR (filter off)"), "{figure}");
        assert!(text.contains("paper_maze_waypoints, seed 2"), "{figure}");
    }
    // A filtered overlay of another scenario is not called "bare LQR".
    let other = read(&log_of("step_tracking", Variant::default(), &d));
    let out = d.join("filtered_other_scenario");
    plot_run(&filtered, Some(&other), &out, &options_for(&filtered)).unwrap();
    let text = svg_text(&out, "cf1_angles");
    assert!(text.contains("overlay: filtered (filter on)") && !text.contains("bare LQR"));
    assert!(text.contains("step_tracking, seed 0"));
}
