//! Outputs that cannot be written: an error naming the path and the OS error on stderr, exit
//! status 1 (the OS refused, the input was fine), before the first step when it can be known.
#![cfg(target_os = "linux")]

mod common;

use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn safeflight(args: &[&str]) -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_safeflight"));
    command.args(args).stdin(Stdio::null());
    command
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn a_log_on_a_full_device_is_an_output_error_with_its_cause() {
    let out = safeflight(&["run", "hover", "--quiet", "--out", "/dev/full"]).output().unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains("/dev/full") && err.contains("No space left on device"), "{err}");
}

#[test]
fn an_uncreatable_summary_path_fails_before_the_run() {
    let dir = common::TempDir::new("output-summary");
    // Under a regular file: no folder can be created there, not even by root.
    std::fs::write(dir.path("file"), "").unwrap();
    let summary = dir.path("file/dir/x.json");
    let log = dir.path("run.mcap");
    let start = Instant::now();
    let out = safeflight(&["run", "paper_maze", "--quiet", "--summary-json"])
        .arg(&summary)
        .arg("--out")
        .arg(&log)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains(&summary.display().to_string()) && err.contains("Not a directory"), "{err}");
    assert!(!log.exists(), "refused before the run created its log");
    assert!(out.stdout.is_empty(), "no summary printed: nothing ran");
    assert!(start.elapsed() < Duration::from_secs(5), "{:?}", start.elapsed());
}

#[test]
fn a_summary_file_in_a_new_folder_is_written_with_its_folder() {
    let dir = common::TempDir::new("output-folder");
    let summary = dir.path("new/folder/s.json");
    let out = safeflight(&["run", "hover", "--quiet", "--no-log", "--summary-json"])
        .arg(&summary)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(json["scenario"], "hover");
}

#[test]
fn a_full_stdout_is_an_error_not_a_success() {
    let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
    let out = safeflight(&["run", "hover", "--quiet", "--no-log"]).stdout(full).output().unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains("cannot write to stdout") && err.contains("No space left on device"), "{err}");
}

#[test]
fn a_closed_pipe_on_stdout_is_not_an_error() {
    let mut child = safeflight(&["scenarios"]).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(out.stderr.is_empty(), "{}", stderr(&out));
}
