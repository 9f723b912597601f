//! `safeflight sweep`: the table is one row per drone of each run with the right values; it is
//! the same bytes whatever the jobs, the shards (merged) and the interruptions (resumed); a run
//! that cannot be set up is a row, not the end; bad experiments name the place.

mod common;

use common::TempDir;
use parquet::file::reader::{FileReader, SerializedFileReader};
use safeflight::sweep::{Experiment, SweepOptions, report, sweep};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

/// A fast experiment: two scenarios, the filter on and off, 5 seeds, 2 s each (20 runs).
const FAST: &str = r#"(
    name: "fast",
    scenarios: ["hover", "step_tracking"],
    seeds: "1..=5",
    grid: {"filter.enabled": [true, false]},
    duration_s: Some(2.0),
)"#;

fn bin(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_safeflight")).args(args).output().expect("the binary runs")
}

fn write(dir: &TempDir, name: &str, text: &str) -> PathBuf {
    let p = dir.path(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn sweep_cli(file: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args =
        vec!["sweep", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--no-wall-clock", "--quiet"];
    args.extend_from_slice(extra);
    let o = bin(&args);
    assert!(o.status.success(), "sweep {extra:?}: {}", String::from_utf8_lossy(&o.stderr));
    o
}

fn csv(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("runs.csv")).unwrap()
}

#[test]
fn the_table_has_a_row_per_run_with_the_summary_of_that_run() {
    let dir = TempDir::new("sweep-table");
    let file = write(&dir, "fast.ron", FAST);
    let experiment = Experiment::from_path(&file).unwrap();
    assert_eq!(experiment.run_count(), 20);
    let options =
        SweepOptions { out: dir.path("out"), jobs: 2, shard: None, wall_clock: true, progress_every: None };
    let result = sweep(&experiment, &options, &AtomicBool::new(false)).unwrap();
    assert_eq!((result.planned, result.flown, result.resumed), (20, 20, 0));
    assert!(!result.interrupted);
    // Each row against a run flown on its own with the same scenario, settings and seed.
    let text = csv(&result.dir);
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col =
        |name: &str| header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name}"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 20);
    for (i, row) in rows.iter().enumerate() {
        assert_eq!(row[col("run")], i.to_string());
        let run = experiment.run(i as u64);
        let variant = &experiment.variants[run.variant];
        let options =
            safeflight::RunOptions { seed: Some(run.seed), duration_s: Some(2.0), ..Default::default() };
        let alone = common::run(variant.loaded.clone(), &options);
        let d = &alone.drones[0];
        assert_eq!(row[col("seed")], run.seed.to_string());
        assert_eq!(row[col("scenario")], variant.scenario);
        assert_eq!(row[col("set.filter.enabled")], variant.loaded.scenario.filter.enabled.to_string());
        assert_eq!(row[col("filter_enabled")], (d.filter.is_some()).to_string());
        assert_eq!(row[col("steps")], alone.steps.to_string());
        assert_eq!(row[col("violation_steps")], d.violation_steps.to_string());
        assert_eq!(row[col("max_abs_pitch_rad")].parse::<f64>().unwrap(), d.max_abs_angle_rad.pitch);
        assert_eq!(row[col("distance_m")].parse::<f64>().unwrap(), d.distance_m);
        let interventions = d.filter.as_ref().map_or(String::new(), |f| f.interventions.to_string());
        assert_eq!(row[col("interventions")], interventions);
        assert_eq!(row[col("status")], "ok");
    }
    // The Parquet file holds the same table.
    let reader =
        SerializedFileReader::new(std::fs::File::open(result.dir.join("runs.parquet")).unwrap()).unwrap();
    let meta = reader.metadata().file_metadata();
    assert_eq!(meta.num_rows(), 20);
    let names: Vec<String> = meta.schema_descr().columns().iter().map(|c| c.name().to_owned()).collect();
    assert_eq!(names, header);
    let first = reader.get_row_iter(None).unwrap().next().unwrap().unwrap();
    let pitch =
        first.get_column_iter().find(|(n, _)| *n == "max_abs_pitch_rad").map(|(_, f)| f.to_string()).unwrap();
    assert_eq!(pitch.parse::<f64>().unwrap(), rows[0][col("max_abs_pitch_rad")].parse::<f64>().unwrap());
    // The report: a group per scenario and configuration, five runs each.
    let r = report::read(&result.dir).unwrap();
    assert_eq!(r.groups.len(), 4);
    assert!(r.groups.iter().all(|g| g.runs == 5 && g.goals.n == 5));
    let md = report::markdown(&r);
    assert!(md.contains("| hover | filter.enabled=true | on | 5 |"), "{md}");
}

#[test]
fn the_table_is_the_same_bytes_for_any_jobs_shards_and_interruptions() {
    let dir = TempDir::new("sweep-shards");
    let file = write(&dir, "fast.ron", FAST);
    let one = dir.path("one");
    sweep_cli(&file, &one, &["--jobs", "1"]);
    let reference = csv(&one);
    assert_eq!(reference.lines().count(), 21);
    // Two jobs.
    let two = dir.path("two");
    sweep_cli(&file, &two, &["--jobs", "2"]);
    assert_eq!(csv(&two), reference);
    // Three shards in three processes at once (one from the --shard option, one as a Slurm
    // array task, one as a Kubernetes Indexed Job), then merged.
    let shards = dir.path("shards");
    let spawn = |extra: &[&str], env: &[(&str, &str)]| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_safeflight"));
        c.args([
            "sweep",
            file.to_str().unwrap(),
            "--out",
            shards.to_str().unwrap(),
            "--no-wall-clock",
            "--quiet",
        ]);
        c.args(extra).envs(env.iter().copied()).stdout(std::process::Stdio::null());
        c.spawn().unwrap()
    };
    let children = [
        spawn(&["--shard", "1/3"], &[]),
        spawn(
            &[],
            &[("SLURM_ARRAY_TASK_ID", "2"), ("SLURM_ARRAY_TASK_MIN", "1"), ("SLURM_ARRAY_TASK_COUNT", "3")],
        ),
        spawn(&[], &[("JOB_COMPLETION_INDEX", "2"), ("SAFEFLIGHT_SHARDS", "3")]),
    ];
    for mut c in children {
        assert!(c.wait().unwrap().success());
    }
    for i in 1..=3 {
        let part = csv(&shards.join(format!("shard-{i}-of-3")));
        assert_eq!(part.lines().count(), 1 + [7, 7, 6][i - 1], "shard {i}");
    }
    let merged = dir.path("merged");
    let o = bin(&[
        "sweep",
        "merge",
        shards.to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
        "--no-wall-clock",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("20 runs"));
    assert_eq!(csv(&merged), reference);
    // The shipped Slurm script, as two array tasks (ids 0 and 1), merged.
    let slurm = dir.path("slurm");
    for task in ["0", "1"] {
        let o = Command::new("bash")
            .arg("examples/slurm/sweep.sbatch")
            .envs([
                ("EXPERIMENT", file.to_str().unwrap()),
                ("OUT", slurm.to_str().unwrap()),
                ("SAFEFLIGHT", env!("CARGO_BIN_EXE_safeflight")),
                ("SLURM_ARRAY_TASK_ID", task),
                ("SLURM_ARRAY_TASK_MIN", "0"),
                ("SLURM_ARRAY_TASK_COUNT", "2"),
                ("SLURM_CPUS_PER_TASK", "1"),
            ])
            .output()
            .unwrap();
        assert!(o.status.success(), "task {task}: {}", String::from_utf8_lossy(&o.stderr));
    }
    let slurm_merged = dir.path("slurm-merged");
    let o = bin(&[
        "sweep",
        "merge",
        slurm.to_str().unwrap(),
        "--out",
        slurm_merged.to_str().unwrap(),
        "--no-wall-clock",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(csv(&slurm_merged), reference);
    // Merging only two of the shards says what is missing.
    let partial = dir.path("partial");
    let o = bin(&[
        "sweep",
        "merge",
        shards.join("shard-1-of-3").to_str().unwrap(),
        shards.join("shard-3-of-3").to_str().unwrap(),
        "--out",
        partial.to_str().unwrap(),
    ]);
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("7 MISSING"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    // A journal cut after 3 runs and half a line (a kill during a write) resumes to the same table.
    let cut = dir.path("cut");
    std::fs::create_dir_all(&cut).unwrap();
    std::fs::copy(one.join("sweep.json"), cut.join("sweep.json")).unwrap();
    let journal = std::fs::read_to_string(one.join("runs.jsonl")).unwrap();
    let lines: Vec<&str> = journal.split_inclusive('\n').collect();
    let torn = format!("{}{}", lines[..3].concat(), &lines[3][..lines[3].len() / 2]);
    std::fs::write(cut.join("runs.jsonl"), torn).unwrap();
    let o = sweep_cli(&file, &cut, &[]);
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("(17 flown now, 3 resumed)"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert_eq!(csv(&cut), reference);
    // Another experiment into the same folder is refused.
    let other = write(&dir, "other.ron", &FAST.replace("1..=5", "1..=4"));
    let o = bin(&["sweep", other.to_str().unwrap(), "--out", one.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("holds another sweep"));
}

#[test]
fn a_stop_signal_keeps_the_finished_runs_and_a_rerun_flies_the_rest() {
    let dir = TempDir::new("sweep-signal");
    let file = write(&dir, "slow.ron", &FAST.replace("1..=5", "1..=40").replace("2.0", "4.0"));
    let out = dir.path("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_safeflight"))
        .args(["sweep", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--jobs", "2"])
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let journal = out.join("runs.jsonl");
    let deadline = Instant::now() + Duration::from_secs(60);
    while std::fs::read_to_string(&journal).map_or(0, |t| t.lines().count()) < 5 {
        assert!(Instant::now() < deadline, "no run finished within 60 s");
        std::thread::sleep(Duration::from_millis(5));
    }
    let status = Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap();
    assert!(status.success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(143));
    let done = std::fs::read_to_string(&journal).unwrap().lines().count();
    assert!((5..160).contains(&done), "{done}");
    // The tables of what is done were written.
    assert_eq!(csv(&out).lines().count(), done + 1);
    let o = bin(&["sweep", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success());
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains(&format!("{} flown now, {done} resumed", 160 - done)), "{stdout}");
    assert_eq!(csv(&out).lines().count(), 161);
}

#[test]
fn a_run_that_cannot_be_set_up_is_a_row_with_its_reason() {
    let dir = TempDir::new("sweep-refused");
    // 10 mN per axis is more than the gusty maze's filter certifies: the filter refuses it.
    let file = write(
        &dir,
        "gusts.ron",
        r#"(name: "gusts", scenarios: ["paper_maze_gusts"], seeds: "1",
            grid: {"disturbance.force_box_n": [(0.0, 0.0, 0.0), (0.01, 0.01, 0.01)]}, duration_s: Some(1.0))"#,
    );
    let out = dir.path("out");
    let o = sweep_cli(&file, &out, &[]);
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("refused 1"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    let text = csv(&out);
    let refused = text.lines().nth(2).unwrap();
    assert!(refused.contains(",refused,") && refused.contains("disturbance"), "{refused}");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("Refused runs"), "{md}");
}

#[test]
fn bad_experiments_name_the_file_the_place_and_what_is_allowed() {
    let dir = TempDir::new("sweep-bad");
    let cases = [
        ("(name: \"x\",\n  scenarios: [\"hover\"],\n  sedes: \"1\")", "bad.ron:3:"),
        (r#"(name: "x", scenarios: ["hover"], seeds: "3..=1")"#, "`seeds`"),
        (r#"(name: "x", scenarios: ["nowhere"])"#, "`scenarios[0]`"),
        (r#"(name: "x", scenarios: ["generated:jungle:1"])"#, "unknown family `jungle`"),
        (r#"(name: "x", scenarios: ["hover"], grid: {"filter.horizon": [3]})"#, "horizon_steps"),
        (
            r#"(name: "x", scenarios: ["hover"], grid: {"filter.horizon_steps": [1000]})"#,
            "filter.horizon_steps",
        ),
        (r#"(name: "x", scenarios: ["hover"], grid: {"filter.enabled": []})"#, "lists no value"),
        (r#"(name: "../x", scenarios: ["hover"])"#, "`name`"),
    ];
    for (text, expected) in cases {
        let file = write(&dir, "bad.ron", text);
        let o = bin(&["sweep", file.to_str().unwrap(), "--out", dir.path("o").to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{text}: {err}");
        assert!(err.contains(expected) && err.contains("bad.ron"), "{text}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
    }
    let o = bin(&["sweep", "--shard", "4/3", "experiments/smoke.ron"]);
    assert_eq!(o.status.code(), Some(2));
    let o = bin(&["sweep", "report", dir.path("nothing").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("sweep folder"));
}

#[test]
fn the_shipped_smoke_experiment_runs_and_reports() {
    let dir = TempDir::new("sweep-smoke");
    let out = dir.path("out");
    let o = sweep_cli(Path::new("experiments/smoke.ron"), &out, &[]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("8 of 8 runs done"), "{stdout}");
    for f in ["runs.csv", "runs.parquet", "report.md", "rates.png", "distributions.png"] {
        assert!(out.join(f).exists(), "{f}");
    }
    // The experiments shipped for users expand and validate.
    for entry in std::fs::read_dir("experiments").unwrap() {
        let path = entry.unwrap().path();
        let e = Experiment::from_path(&path).unwrap_or_else(|e| panic!("{e}"));
        assert!(e.run_count() > 0);
    }
}

#[test]
fn the_readme_experiment_expands() {
    let readme = std::fs::read_to_string("README.md").unwrap();
    let section = readme.split("## Experiments at scale").nth(1).expect("the README's sweep section");
    let block = section.split("```ron\n").nth(1).and_then(|b| b.split("```").next()).expect("its ron block");
    let e = Experiment::from_text(block, "README.md", Path::new(".")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(e.swept.len(), 4);
    assert_eq!(e.run_count(), 2 * 3 * 20 * 100);
}
