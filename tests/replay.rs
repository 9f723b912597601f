//! `replay-filter` on the recorded problems of the paper's own filter (CasADi + IPOPT, a copy
//! of `shared/fixtures/psf_replay/problems.csv` in `tests/data`): the exact eq. 7 with the
//! shipped settings of that problem. Nothing in the filter is fitted to these rows; this test
//! checks how close it comes.

use safeflight::replay::{FIXTURE_SETTINGS, parse_problems, parse_settings, replay, summary};

const PROBLEMS: &str = include_str!("data/psf_replay_problems.csv");

#[test]
fn the_filter_answers_the_recorded_problems_as_ipopt_does() {
    let settings = parse_settings(FIXTURE_SETTINGS, "assets/filter/psf_replay.ron").unwrap();
    let problems = parse_problems(PROBLEMS, "problems.csv").unwrap();
    assert_eq!(problems.len(), 500);
    let answers = replay(&problems, &settings).unwrap();
    let hover = settings.vehicle.hover_thrust_per_motor_n();
    println!("{}", summary(&problems, &answers, hover));
    let certified: Vec<_> =
        answers.iter().zip(&problems).filter(|(a, _)| a.outcome.status.is_certified()).collect();
    assert!(certified.len() >= 470, "only {} of 500 certified", certified.len());
    let intervenes =
        |u: &safeflight_vehicle::Input, p: &safeflight::replay::Problem| (u - p.u_des).amax() / hover > 1e-6;
    let same = answers
        .iter()
        .zip(&problems)
        .filter(|(a, p)| intervenes(&a.outcome.u_safe, p) == intervenes(&p.reference_u.unwrap(), p))
        .count();
    assert!(same >= 480, "the same decision as IPOPT on only {same} of 500");
    let close =
        certified.iter().filter(|(a, p)| (a.outcome.u_safe - p.reference_u.unwrap()).amax() <= 1e-3).count();
    assert!(close * 100 >= certified.len() * 99, "{close} of {} within 1e-3 N", certified.len());
}

#[test]
fn malformed_problem_files_name_the_line_and_the_column() {
    let e = parse_problems("k,x0\n1,2\n", "p.csv").unwrap_err().to_string();
    assert!(e.contains("p.csv:1: no column `x1`"), "{e}");
    let header = PROBLEMS.lines().next().unwrap();
    let row = PROBLEMS.lines().nth(1).unwrap().replacen(',', ",oops,", 1);
    let e = parse_problems(&format!("{header}\n{row}\n"), "p.csv").unwrap_err().to_string();
    assert!(e.starts_with("p.csv:2: `x0` = `oops` is not a number"), "{e}");
    let e = parse_settings("FilterReplay(vehicle: \"nope\")", "s.ron").unwrap_err().to_string();
    assert!(e.starts_with("s.ron:1:"), "{e}");
}
