//! The filter on the fixture's 500 recorded problems (`tests/data/psf_replay_problems.csv`, the
//! paper's own IPOPT filter) with the shipped settings, as `safeflight replay-filter` runs it:
//! `cargo bench --bench replay` (release). Five replays, each fed the problems in order to a
//! fresh filter; prints each replay's step median / p99 / max and the median of each over the
//! five, and the certified count (the same every time: the filter is deterministic).

use safeflight::replay::{FIXTURE_SETTINGS, parse_problems, parse_settings, replay};
use safeflight_core::stats;

const PROBLEMS: &str = include_str!("../tests/data/psf_replay_problems.csv");
const REPLAYS: usize = 5;

fn main() {
    let settings =
        parse_settings(FIXTURE_SETTINGS, "assets/filter/psf_replay.ron").expect("the shipped settings");
    let problems = parse_problems(PROBLEMS, "psf_replay_problems.csv").expect("the fixture's problems");
    let (mut medians, mut p99s, mut maxes) = (Vec::new(), Vec::new(), Vec::new());
    for run in 1..=REPLAYS {
        let answers = replay(&problems, &settings).expect("a filter for the shipped settings");
        let times: Vec<f64> = answers.iter().map(|a| a.outcome.solve_time_us).collect();
        let certified = answers.iter().filter(|a| a.outcome.status.is_certified()).count();
        let (median, p99) =
            (stats::median(&times).unwrap_or(f64::NAN), stats::quantile(&times, 0.99).unwrap_or(f64::NAN));
        let max = times.iter().copied().fold(0.0, f64::max);
        println!(
            "replay {run}/{REPLAYS}: {certified} of {} certified; step median {median:.1} us, p99 {p99:.1} us, max {max:.1} us",
            problems.len()
        );
        medians.push(median);
        p99s.push(p99);
        maxes.push(max);
    }
    let mid = |v: &[f64]| stats::median(v).unwrap_or(f64::NAN);
    println!(
        "median of {REPLAYS} replays: step median {:.1} us, p99 {:.1} us, max {:.1} us (targets: median 100 us, p99 1000 us)",
        mid(&medians),
        mid(&p99s),
        mid(&maxes)
    );
}
