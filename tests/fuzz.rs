//! Fuzzing the scenario and vehicle files: seeded mutations of every shipped scenario (hostile
//! numbers in every numeric literal, deleted and duplicated lines, flipped bytes, truncations,
//! unknown fields). Every mutant must end in a one-line error that names the file, or in a run
//! that builds and steps; never a panic, never a hang (each case has a wall-clock limit).

mod common;

use safeflight::scenario::{BUILTIN_SCENARIOS, LoadedScenario};
use safeflight::{RunOptions, Simulation};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::process::Command;
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// Mutants per shipped scenario (seeded: the same cases every run).
const MUTANTS_PER_SCENARIO: usize = 500;
/// Mutants of a shipped scenario of more than [`MANY_DRONES`] drones: each that flies plans for
/// every drone at its first step, seconds a case; its fields are those of the smaller swarms,
/// repeated, which the 500 mutants of those cover.
const MUTANTS_OF_A_SWARM: usize = 40;
/// Drones above which a scenario is a swarm for [`MUTANTS_OF_A_SWARM`].
const MANY_DRONES: usize = 16;
/// Steps a mutant that builds is flown.
const STEPS: usize = 25;
/// Wall-clock limit of one case (parse, build, steps) on a slow shared machine.
const CASE_LIMIT: Duration = Duration::from_secs(30);

/// Values that broke parsers, geometry and solvers before (or could).
const HOSTILE: [&str; 18] = [
    "NaN",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "0",
    "0.0",
    "-0.0",
    "-1",
    "1e-320",
    "1e150",
    "1e10",
    "18446744073709551616",
    "4294967296",
    "1e-300",
    "0.5",
    "3",
    "1000000",
];

/// A small seeded generator (SplitMix64): the cases do not depend on any crate's RNG.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// Byte ranges of the numeric literals of `text` (outside comments).
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'/' && b.get(i + 1) == Some(&b'/') {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
            continue;
        }
        let starts =
            b[i].is_ascii_digit() && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_'));
        if starts {
            let s = if i > 0 && b[i - 1] == b'-' { i - 1 } else { i };
            let mut e = i;
            while e < b.len() && (b[e].is_ascii_alphanumeric() || matches!(b[e], b'.' | b'-' | b'+')) {
                e += 1;
            }
            out.push((s, e));
            i = e;
        } else {
            i += 1;
        }
    }
    out
}

fn mutate(text: &str, rng: &mut Rng) -> String {
    let lines: Vec<&str> = text.lines().collect();
    match rng.below(10) {
        // Most mutants replace numbers: that is where the ranges are.
        0..=5 => {
            let nums = numbers(text);
            let mut out = text.to_owned();
            for _ in 0..1 + rng.below(2) {
                let (s, e) = nums[rng.below(nums.len())];
                if e <= out.len() && out.is_char_boundary(s) && out.is_char_boundary(e) {
                    out.replace_range(s..e, HOSTILE[rng.below(HOSTILE.len())]);
                }
            }
            out
        }
        6 => {
            let k = rng.below(lines.len());
            lines.iter().enumerate().filter(|(i, _)| *i != k).map(|(_, l)| format!("{l}\n")).collect()
        }
        7 => {
            let k = rng.below(lines.len());
            lines
                .iter()
                .enumerate()
                .flat_map(|(i, l)| if i == k { vec![*l, *l] } else { vec![*l] })
                .map(|l| format!("{l}\n"))
                .collect()
        }
        8 => {
            let mut bytes = text.as_bytes().to_vec();
            let k = rng.below(bytes.len());
            bytes[k] = b" (),:\"0a-.\n"[rng.below(11)];
            String::from_utf8_lossy(&bytes).into_owned()
        }
        _ => text[..text.floor_char_boundary(rng.below(text.len()))].to_owned(),
    }
}

/// What happened to one mutant.
enum Outcome {
    Refused(String),
    BuildFailed(String),
    Flew,
}

/// Parses, builds and flies one mutant on a thread of its own, within [`CASE_LIMIT`]; vehicle
/// paths are relative to `base`.
fn run_case(text: String, base: Option<std::path::PathBuf>) -> Result<Outcome, String> {
    let (tx, rx) = mpsc::channel();
    let probe = text.clone();
    std::thread::spawn(move || {
        let result = catch_unwind(AssertUnwindSafe(|| {
            match LoadedScenario::from_text(&text, "fuzz.ron", base.as_deref()) {
                Err(e) => Outcome::Refused(e.to_string()),
                Ok(loaded) => {
                    match Simulation::new(loaded, &RunOptions { threads: Some(1), ..RunOptions::default() }) {
                        Err(e) => Outcome::BuildFailed(e.to_string()),
                        Ok(mut sim) => {
                            for _ in 0..STEPS.min(sim.total_steps() as usize) {
                                sim.step();
                            }
                            Outcome::Flew
                        }
                    }
                }
            }
        }));
        let _ = tx.send(result);
    });
    match rx.recv_timeout(CASE_LIMIT) {
        Ok(Ok(outcome)) => Ok(outcome),
        Ok(Err(_)) => Err(format!("panicked on:\n{probe}")),
        Err(_) => Err(format!("no end within {CASE_LIMIT:?} on:\n{probe}")),
    }
}

#[test]
fn mutated_scenarios_end_in_a_named_error_or_a_run_never_a_panic_or_a_hang() {
    let started = Instant::now();
    let (mut refused, mut failed, mut flew) = (0, 0, 0);
    for (k, (name, text)) in BUILTIN_SCENARIOS.iter().enumerate() {
        let mut rng = Rng(0x5AFE_F11E + k as u64);
        let drones = LoadedScenario::from_text(text, name, None)
            .expect("a shipped scenario loads")
            .scenario
            .drones
            .len();
        let mutants = if drones > MANY_DRONES { MUTANTS_OF_A_SWARM } else { MUTANTS_PER_SCENARIO };
        for _ in 0..mutants {
            let mutant = mutate(text, &mut rng);
            match run_case(mutant.clone(), None).unwrap_or_else(|e| panic!("{name}: {e}")) {
                Outcome::Refused(e) => {
                    refused += 1;
                    assert!(
                        e.starts_with("fuzz.ron") || e.starts_with("builtin vehicle"),
                        "names no file: {e}"
                    );
                    assert!(!e.contains('\n'), "not one line: {e}");
                }
                Outcome::BuildFailed(e) => {
                    failed += 1;
                    assert!(!e.trim().is_empty() && !e.contains('\n'), "{name}: unclear setup error: {e:?}");
                }
                Outcome::Flew => flew += 1,
            }
        }
    }
    eprintln!("fuzz: {refused} refused, {failed} refused at setup, {flew} flew, in {:?}", started.elapsed());
    // The mutations must reach both sides of the validation, or the test proves little.
    assert!(refused > 50 && flew > 50, "refused {refused}, flew {flew}");
}

/// Mutated vehicle files behind a valid scenario: the error names the vehicle file and its field.
#[test]
fn mutated_vehicle_files_end_in_a_named_error_or_a_run() {
    let dir = common::TempDir::new("fuzz-vehicle");
    let vehicle = include_str!("../assets/vehicles/crazyflie2.ron");
    let (_, scenario) = BUILTIN_SCENARIOS.iter().find(|(n, _)| *n == "paper_maze").expect("built-in");
    let scenario = scenario.replacen("vehicle: \"crazyflie2\"", "vehicle: \"v.ron\"", 1);
    assert!(scenario.contains("v.ron"), "the scenario names its vehicle file");
    let mut rng = Rng(0xF1_1E);
    let (mut refused, mut flew) = (0, 0);
    for _ in 0..300 {
        std::fs::write(dir.path("v.ron"), mutate(vehicle, &mut rng)).unwrap();
        match run_case(scenario.clone(), Some(dir.0.clone())).unwrap_or_else(|e| panic!("{e}")) {
            Outcome::Refused(e) => {
                refused += 1;
                assert!(e.contains("v.ron") || e.starts_with("fuzz.ron"), "names no file: {e}");
                assert!(!e.contains('\n'), "not one line: {e}");
            }
            Outcome::BuildFailed(e) => assert!(!e.contains('\n'), "{e}"),
            Outcome::Flew => flew += 1,
        }
    }
    assert!(refused > 50 && flew > 20, "refused {refused}, flew {flew}");
}

/// The same mutants through the binary: `check` exits 0 or 2 with one line on stderr, and never
/// says ok where `run` then refuses.
#[test]
fn check_and_run_agree_on_mutants_and_exit_0_or_2() {
    let bin = env!("CARGO_BIN_EXE_safeflight");
    let dir = common::TempDir::new("fuzz-cli");
    let mut rng = Rng(0xC0FFEE);
    let (_, text) = BUILTIN_SCENARIOS.iter().find(|(n, _)| *n == "paper_maze").expect("built-in");
    for i in 0..24 {
        let file = dir.path(&format!("m{i}.ron"));
        std::fs::write(&file, mutate(text, &mut rng)).unwrap();
        let check = Command::new(bin).arg("check").arg(&file).output().unwrap();
        let code = check.status.code();
        let stderr = String::from_utf8_lossy(&check.stderr);
        assert!(matches!(code, Some(0) | Some(2)), "check exit {code:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
        if code == Some(2) {
            assert_eq!(stderr.trim().lines().count(), 1, "one line: {stderr}");
            assert!(stderr.contains(&*file.to_string_lossy()), "names the file: {stderr}");
        } else {
            let run =
                Command::new(bin).args(["run", "--no-log", "--duration", "0.1"]).arg(&file).output().unwrap();
            let stderr = String::from_utf8_lossy(&run.stderr);
            assert_eq!(run.status.code(), Some(0), "check said ok, run refused: {stderr}");
        }
    }
}
