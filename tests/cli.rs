//! The binary, run as a user runs it.

mod common;

use std::process::{Command, Stdio};

fn safeflight() -> Command {
    Command::new(env!("CARGO_BIN_EXE_safeflight"))
}

/// `safeflight ARGS` in `dir`, to completion.
fn run_in(dir: &common::TempDir, args: &[&str]) -> std::process::Output {
    safeflight().current_dir(&dir.0).args(args).output().unwrap()
}

#[test]
fn run_without_arguments_flies_the_builtin_maze_from_any_folder() {
    let dir = common::TempDir::new("cli-default");
    let out = safeflight()
        .current_dir(&dir.0)
        .args(["run", "--quiet", "--summary-json", "s.json"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("scenario `paper_maze`") && text.contains("reached its goal"), "{text}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path("s.json")).unwrap()).unwrap();
    for field in ["scenario", "seed", "steps", "sim_time_s", "wall_time_s", "real_time_factor"] {
        assert!(!json[field].is_null(), "missing {field}");
    }
    let d = &json["drones"][0];
    for field in ["name", "reached_goal", "time_to_goal_s", "collisions", "violation_steps"] {
        assert!(!d[field].is_null(), "missing drones[0].{field}");
    }
    for axis in ["roll", "pitch", "yaw"] {
        assert!(d["max_abs_angle_rad"][axis].is_number() && d["max_violation_rad"][axis].is_number());
    }
    assert!(dir.path("out/paper_maze-seed1.mcap").exists(), "default log path");
}

#[test]
fn check_reports_bad_files_with_exit_status_two() {
    let dir = common::TempDir::new("cli-check");
    std::fs::write(dir.path("bad.ron"), "Scenario(\n  name: \"x\",\n  duration_s: -1.0,\n)\n").unwrap();
    let out = safeflight().current_dir(&dir.0).args(["check", "bad.ron"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.starts_with("error: bad.ron:"), "{err}");
    let ok = safeflight()
        .args(["check", concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/step_tracking.ron"), "hover"])
        .output()
        .unwrap();
    assert!(ok.status.success());
}

#[test]
fn run_and_check_name_the_file_when_a_scenario_cannot_be_set_up() {
    let dir = common::TempDir::new("cli-setup-error");
    // Valid field by field, but the planner's margin is below what the filter needs.
    let tight =
        include_str!("../scenarios/paper_maze.ron").replace("safety_margin_m: 0.04", "safety_margin_m: 0.01");
    std::fs::write(dir.path("tight.ron"), tight).unwrap();
    for command in ["run", "check"] {
        let out = run_in(&dir, &[command, "tight.ron"]);
        assert_eq!(out.status.code(), Some(2), "{command}");
        let err = String::from_utf8(out.stderr).unwrap();
        assert!(err.starts_with("error: tight.ron: drone `cf1`:"), "{command}: {err}");
        assert!(err.contains("raise `planner.safety_margin_m` to at least"), "{command}: {err}");
    }
    assert!(!dir.path("out").exists() || std::fs::read_dir(dir.path("out")).unwrap().next().is_none());
    // An LQR the DARE cannot be solved for in f64 says what to change.
    let stiff = include_str!("../scenarios/step_tracking.ron").replacen(
        "    seed: 0,",
        "    seed: 0, controller: (lqr: (motor: 1e-9)),",
        1,
    );
    std::fs::write(dir.path("stiff.ron"), stiff).unwrap();
    let out = run_in(&dir, &["check", "stiff.ron"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.starts_with("error: stiff.ron: drone `cf1`: the tracking LQR (`controller.lqr`)"), "{err}");
    assert!(err.contains("ill-conditioned"), "{err}");
}

#[test]
fn a_goal_walled_off_is_reported_as_no_plan_found() {
    let dir = common::TempDir::new("cli-walled-off");
    // A wall across the whole room between the start and the goal.
    let blocked = include_str!("../scenarios/paper_maze.ron").replace(
        "        (name: \"wall_b\"",
        "        (name: \"wall_c\", center: (0.5, 1.0, 0.45), half_extents: (0.8, 0.025, 0.6)),\n        (name: \"wall_b\"",
    );
    std::fs::write(dir.path("blocked.ron"), blocked).unwrap();
    let out = run_in(&dir, &["run", "blocked.ron", "--duration", "1", "--no-log", "--quiet"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("did NOT reach its goal"), "{text}");
    assert!(text.contains("planner: 0 plans (0 adopted), 50 failed: 50 no path within budget"), "{text}");
    assert!(text.contains("; no plan found") && !text.contains("to go"), "{text}");
}

#[test]
fn check_prints_the_filters_horizon_and_notes_a_short_one() {
    let dir = common::TempDir::new("cli-check-horizon");
    let fast = include_str!("../scenarios/paper_maze.ron")
        .replace("control_rate_hz: 50.0", "control_rate_hz: 250.0");
    std::fs::write(dir.path("fast.ron"), fast).unwrap();
    let out = safeflight().current_dir(&dir.0).args(["check", "fast.ron", "paper_maze"]).output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let (fast, usual) = text.split_once("paper_maze: ok").expect("both reports");
    assert!(fast.contains("filter horizon 20 steps (0.08 s)"), "{text}");
    assert!(fast.contains("raise `filter.horizon_steps` to about 100"), "{text}");
    assert!(fast.contains("(0.10 ms integration lead)"), "{text}");
    assert!(usual.contains("filter horizon 20 steps (0.40 s)") && !usual.contains("note:"), "{text}");
    assert!(usual.contains("(0.50 ms integration lead)"), "{text}");
    // paper_maze's 2 mN box: what its tube leaves of S_T, and how wide S_T could be.
    assert!(usual.contains("terminal speed box after the tube (0.029, 0.029, 0.017) of (0.050, 0.050, 0.030) m/s (this filter admits up to ("), "{text}");
}

#[test]
fn bad_options_are_errors_not_panics() {
    let out = safeflight().args(["run", "hover", "--no-log", "--duration", "-3"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--duration"));
    let out = safeflight().args(["run", "no_such_scenario.ron"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no_such_scenario.ron: cannot read"));
}

#[test]
fn ctrl_c_ends_the_run_with_a_readable_log_and_a_summary() {
    let dir = common::TempDir::new("cli-sigint");
    let log = dir.path("i.mcap");
    // A hover that never finishes by itself.
    let scenario = dir.path("long.ron");
    std::fs::write(
        &scenario,
        include_str!("../scenarios/hover.ron").replace("hold_s: 10.0", "hold_s: 86400.0"),
    )
    .unwrap();
    let child = safeflight()
        .args(["run", "--quiet", "--duration", "86400", "--out"])
        .arg(&log)
        .arg(&scenario)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the run is under way (the log exists), then interrupt it.
    for _ in 0..200 {
        if log.exists() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    std::thread::sleep(std::time::Duration::from_millis(300));
    let status = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(status.success());
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("ended: interrupted"), "{text}");
    let bytes = std::fs::read(&log).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("the interrupted log is finished and indexed");
    let n: u64 = summary.stats.unwrap().message_count;
    assert!(n > 100, "{n} messages");
}

#[test]
fn compare_writes_both_logs_both_summaries_and_the_figures() {
    let dir = common::TempDir::new("cli-compare");
    let out =
        safeflight().current_dir(&dir.0).args(["compare", "step_tracking", "--out", "cmp"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("filtered") && text.contains("bare LQR") && text.contains("violation steps"),
        "{text}"
    );
    for f in [
        "filtered.mcap",
        "bare.mcap",
        "filtered.json",
        "bare.json",
        "figures/cf1_angles.png",
        "figures/cf1_top_view.svg",
    ] {
        assert!(dir.path("cmp").join(f).exists(), "missing {f}");
    }
    let bare: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path("cmp/bare.json")).unwrap()).unwrap();
    assert!(bare["drones"][0]["filter"].is_null());
    let filtered: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path("cmp/filtered.json")).unwrap()).unwrap();
    assert!(filtered["drones"][0]["filter"]["interventions"].as_u64().unwrap() > 0);
}

#[test]
fn plot_refuses_a_file_that_is_not_a_safeflight_log() {
    let dir = common::TempDir::new("cli-plot");
    std::fs::write(dir.path("x.mcap"), b"not an mcap file").unwrap();
    let out = safeflight().current_dir(&dir.0).args(["plot", "x.mcap", "--out", "figs"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.starts_with("error: ") && err.contains("x.mcap"), "{err}");
}

#[test]
fn a_scaling_case_runs_in_its_own_process_and_reports_its_own_peak_memory() {
    let out = safeflight().args(["bench-case", "--drones", "1", "--threads", "1"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let point: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!((point["drones"].as_u64(), point["threads"].as_u64()), (Some(1), Some(1)));
    assert!(point["step_median_us"].as_f64().is_some_and(|t| t > 0.0), "{point}");
    assert!(point["per_drone_mean_us"].as_f64().is_some_and(|t| t > 0.0), "{point}");
    // One drone has no neighbour.
    assert_eq!(point["neighbours_mean"].as_f64(), Some(0.0), "{point}");
    if std::path::Path::new("/proc/self/stat").exists() {
        assert!(point["cpu_per_sim_s"].as_f64().is_some_and(|c| c >= 0.0), "{point}");
    }
    if std::path::Path::new("/proc/self/status").exists() {
        // Linux: the process's own high-water mark, a few MB at least.
        assert!(point["peak_rss_mb"].as_f64().is_some_and(|m| m > 1.0), "{point}");
    }
    // Hidden from the help: a user has no reason to type it.
    let help = safeflight().arg("--help").output().unwrap();
    assert!(!String::from_utf8_lossy(&help.stdout).contains("bench-case"));
}

#[test]
fn compare_refuses_a_scenario_whose_filter_is_off() {
    let dir = common::TempDir::new("cli-compare-off");
    let out = safeflight().current_dir(&dir.0).args(["compare", "hover", "--out", "cmp"]).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("filter.enabled"), "{stderr}");
    assert!(!dir.path("cmp").join("filtered.mcap").exists(), "nothing written");
}

#[test]
fn plan_follows_a_waypoint_route_leg_by_leg() {
    let out = safeflight().args(["plan", "paper_maze_waypoints", "--json"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let reports: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let r = &reports[0];
    let loaded = safeflight::scenario::LoadedScenario::builtin("paper_maze_waypoints").unwrap().unwrap();
    let safeflight::scenario::MissionSpec::Waypoints(route) = &loaded.scenario.drones[0].mission else {
        panic!("a waypoint scenario")
    };
    assert_eq!(r["legs"].as_u64(), Some(route.waypoints.len() as u64));
    let path: Vec<[f64; 3]> = serde_json::from_value(r["path"].clone()).unwrap();
    // Every waypoint is on the path, in order.
    let mut from = 0;
    for wp in &route.waypoints {
        let at = path[from..]
            .iter()
            .position(|p| (0..3).all(|i| (p[i] - wp.position[i]).abs() < 1e-9))
            .unwrap_or_else(|| panic!("waypoint {:?} not on the path after point {from}", wp.position));
        from += at;
    }
}

#[test]
fn small_outputs_say_what_they_mean() {
    // `--threads 0` is refused, not silently one.
    let out = safeflight().args(["run", "hover", "--no-log", "--threads", "0"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--threads"));
    // `scenarios` prints each description whole, not its first line.
    let out = safeflight().arg("scenarios").output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("This variant flies a hand-written waypoint route"), "{text}");
    // A run that ends before its duration ends its progress with where it ended.
    let out = safeflight().args(["run", "hover", "--no-log", "--duration", "60"]).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.trim_end().ends_with("ended: every drone finished"), "{stderr}");
}

#[test]
fn recorded_problems_replay_and_a_bad_manoeuvre_is_refused() {
    let dir = common::TempDir::new("cli-record-problems");
    let out = safeflight()
        .current_dir(&dir.0)
        .args(["record-problems", "--manoeuvre", "zig-zag", "--steps", "60", "--seed", "3", "--out", "p.csv"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.starts_with("recorded 60 problems to p.csv"), "{text}");
    let again = safeflight()
        .current_dir(&dir.0)
        .args(["record-problems", "--manoeuvre", "zig-zag", "--steps", "60", "--seed", "3", "--out", "q.csv"])
        .output()
        .unwrap();
    assert!(again.status.success());
    let (p, q) = (std::fs::read(dir.path("p.csv")).unwrap(), std::fs::read(dir.path("q.csv")).unwrap());
    assert_eq!(p, q, "the same seed gives the same file");
    let replayed = run_in(&dir, &["replay-filter", "p.csv", "--out", "a.csv", "--plans", "plans.csv"]);
    assert!(replayed.status.success(), "{}", String::from_utf8_lossy(&replayed.stderr));
    assert!(String::from_utf8(replayed.stdout).unwrap().starts_with("replayed 60 problems"));
    let answers = std::fs::read_to_string(dir.path("a.csv")).unwrap();
    assert_eq!(answers.lines().count(), 61);
    // A row per stage 0..=20 of each of the 60 plans.
    let plans = std::fs::read_to_string(dir.path("plans.csv")).unwrap();
    assert!(plans.starts_with("k,certified,stage,u0_N"), "{plans:.80}");
    assert_eq!(plans.lines().count(), 1 + 60 * 21);
    let unwritable = run_in(&dir, &["replay-filter", "p.csv", "--plans", "no/such/folder/plans.csv"]);
    assert_eq!(unwritable.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&unwritable.stderr).contains("cannot write no/such/folder/plans.csv"));
    let bad = safeflight()
        .current_dir(&dir.0)
        .args(["record-problems", "--manoeuvre", "loop", "--out", "r.csv"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&bad.stderr)
            .contains("possible values: steps, diagonal-climb, zig-zag, circle")
    );
}
