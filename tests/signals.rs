//! The binary stopped from outside: SIGTERM, SIGHUP and SIGINT finish the log and exit 128 + N
//! at any moment; SIGKILL loses at most a second of simulated time.
#![cfg(target_os = "linux")]

mod common;

use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The signals that stop a run, with their numbers and the exit status they give.
const STOP_SIGNALS: [(&str, u32, i32); 3] = [("TERM", 15, 143), ("HUP", 1, 129), ("INT", 2, 130)];
/// How long the runs wait after their handlers are in place before the signal [ms].
const MOMENTS_MS: [u64; 4] = [0, 3, 30, 200];
/// Simulated time a killed run may lose [s].
const MAX_LOSS_S: f64 = 1.0;

/// A hover that never ends by itself (in practice).
fn endless_hover(dir: &common::TempDir) -> PathBuf {
    let path = dir.path("endless.ron");
    let text = include_str!("../scenarios/hover.ron")
        .replace("hold_s: 10.0", "hold_s: 86400.0")
        .replace("duration_s: 10.0", "duration_s: 86400.0");
    std::fs::write(&path, text).unwrap();
    path
}

fn spawn_run(scenario: &Path, log: &Path, extra: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_safeflight"))
        .args(["run", "--duration", "86400", "--out"])
        .arg(log)
        .args(extra)
        .arg(scenario)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Waits until the process catches SIGINT, SIGTERM and SIGHUP (`SigCgt` in /proc): before
/// that (between `exec` and `main`) no program can handle a signal.
fn wait_for_handlers(pid: u32) {
    let wanted = STOP_SIGNALS.iter().fold(0u64, |m, (_, n, _)| m | 1 << (n - 1));
    let deadline = Instant::now() + Duration::from_secs(10);
    while Instant::now() < deadline {
        let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
        let caught = status
            .lines()
            .find_map(|l| l.strip_prefix("SigCgt:"))
            .and_then(|hex| u64::from_str_radix(hex.trim(), 16).ok())
            .unwrap_or(0);
        if caught & wanted == wanted {
            return;
        }
        std::thread::sleep(Duration::from_micros(100));
    }
    panic!("the handlers of process {pid} were not installed within 10 s");
}

fn send(signal: &str, pid: u32) {
    let status = Command::new("kill").args([&format!("-{signal}"), &pid.to_string()]).status().unwrap();
    assert!(status.success(), "kill -{signal} {pid}");
}

/// Reads every message through the summary's chunk index (a seeking reader); returns how many.
fn read_indexed(bytes: &[u8]) -> u64 {
    let summary = mcap::Summary::read(bytes).expect("a valid file").expect("a summary and an index");
    let mut n = 0;
    for index in &summary.chunk_indexes {
        for message in summary.stream_chunk(bytes, index).expect("an indexed chunk") {
            message.expect("a readable message");
            n += 1;
        }
    }
    assert_eq!(n, summary.stats.expect("statistics").message_count, "the index and the statistics agree");
    n
}

#[test]
fn stop_signals_at_any_moment_finish_the_log_and_exit_128_plus_the_signal() {
    let dir = common::TempDir::new("signals-stop");
    let scenario = endless_hover(&dir);
    for (name, _, code) in STOP_SIGNALS {
        for wait_ms in MOMENTS_MS {
            let log = dir.path(&format!("{name}-{wait_ms}.mcap"));
            let child = spawn_run(&scenario, &log, &["--quiet"]);
            wait_for_handlers(child.id());
            std::thread::sleep(Duration::from_millis(wait_ms));
            send(name, child.id());
            let out = child.wait_with_output().unwrap();
            let context = format!("SIG{name} after {wait_ms} ms: {}", String::from_utf8_lossy(&out.stderr));
            assert_eq!(out.status.code(), Some(code), "{context}");
            let text = String::from_utf8_lossy(&out.stdout);
            assert!(text.contains("ended: interrupted"), "{context}\n{text}");
            let messages = read_indexed(&std::fs::read(&log).unwrap());
            if wait_ms >= 200 {
                assert!(messages > 100, "{context}: {messages} messages");
            }
        }
    }
}

#[test]
fn sigkill_at_a_random_moment_leaves_a_log_readable_to_within_a_second() {
    let dir = common::TempDir::new("signals-kill");
    let scenario = endless_hover(&dir);
    let mut rng = ChaCha8Rng::seed_from_u64(14);
    for trial in 0..4 {
        let wait_ms = rng.random_range(20..600);
        let log = dir.path(&format!("kill-{trial}.mcap"));
        let child = spawn_run(&scenario, &log, &["--progress-every", "0.002"]);
        wait_for_handlers(child.id());
        std::thread::sleep(Duration::from_millis(wait_ms));
        send("KILL", child.id());
        let out = child.wait_with_output().unwrap();
        assert_eq!(out.status.code(), None, "killed by the signal");
        let stderr = String::from_utf8_lossy(&out.stderr);
        // `progress:   0.1 % (193.02 s simulated, 391x real time)`
        let progress_s = stderr
            .lines()
            .rev()
            .find_map(|l| {
                let (_, rest) = l.split_once('(')?;
                rest.split_once(" s simulated")?.0.trim().parse::<f64>().ok()
            })
            .unwrap_or_else(|| panic!("trial {trial}: no progress line before the kill: {stderr}"));
        let logged_s =
            safeflight_log::readable_until_s(&std::fs::read(&log).unwrap()).expect("an MCAP header");
        eprintln!(
            "trial {trial}: killed after {wait_ms} ms at >= {progress_s:.2} s, readable to {logged_s:.2} s"
        );
        assert!(
            logged_s >= progress_s - MAX_LOSS_S,
            "trial {trial} (killed after {wait_ms} ms): the log reaches {logged_s:.2} s, the run had \
             reached {progress_s:.2} s"
        );
    }
}

#[test]
fn compare_stops_on_sigterm_with_both_logs_finished() {
    let dir = common::TempDir::new("signals-compare");
    let scenario = endless_hover(&dir);
    // compare needs a filter to compare against the bare run.
    let text = std::fs::read_to_string(&scenario).unwrap();
    std::fs::write(&scenario, text.replacen("    drones:", "    filter: (enabled: true),\n    drones:", 1))
        .unwrap();
    let out_dir = dir.path("compare");
    let child = Command::new(env!("CARGO_BIN_EXE_safeflight"))
        .arg("compare")
        .arg(&scenario)
        .arg("--out")
        .arg(&out_dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for_handlers(child.id());
    std::thread::sleep(Duration::from_millis(100));
    send("TERM", child.id());
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(143), "{}", String::from_utf8_lossy(&out.stderr));
    for log in ["filtered.mcap", "bare.mcap"] {
        read_indexed(&std::fs::read(out_dir.join(log)).unwrap());
    }
}

#[test]
fn commands_that_cannot_stop_part_way_end_at_once_on_sigterm() {
    use std::os::unix::process::ExitStatusExt;
    let mut child = Command::new(env!("CARGO_BIN_EXE_safeflight"))
        .args(["bench", "--repetitions", "100000"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    wait_for_handlers(child.id());
    std::thread::sleep(Duration::from_millis(50));
    let sent = Instant::now();
    send("TERM", child.id());
    let status = child.wait().unwrap();
    // Killed by the signal, or (if it came before the command started) exit 143.
    assert!(status.signal() == Some(15) || status.code() == Some(143), "{status:?}");
    assert!(sent.elapsed() < Duration::from_secs(2), "ended {:?} after the signal", sent.elapsed());
}
