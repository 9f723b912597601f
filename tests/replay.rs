//! `replay-filter` on the recorded problems of the paper's own filter (CasADi + IPOPT, a copy
//! of `shared/fixtures/psf_replay/problems.csv` in `tests/data`): the exact eq. 7 with the
//! shipped settings of that problem. Nothing in the filter is fitted to these rows; this test
//! checks how close it comes.

use safeflight::problem_set::{Manoeuvre, problems_csv, record};
use safeflight::replay::{FIXTURE_SETTINGS, parse_problems, parse_settings, plans_csv, replay, summary};
use safeflight_filter::FilterStatus;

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
    assert!(certified.len() >= 495, "only {} of 500 certified", certified.len());
    let intervenes =
        |u: &safeflight_vehicle::Input, p: &safeflight::replay::Problem| (u - p.u_des).amax() / hover > 1e-6;
    let same = answers
        .iter()
        .zip(&problems)
        .filter(|(a, p)| intervenes(&a.outcome.u_safe, p) == intervenes(&p.reference_u.unwrap(), p))
        .count();
    assert!(same >= 480, "the same decision as IPOPT on only {same} of 500");
    // IPOPT's u(0) within 1e-3 N, or a certified u(0) closer to u_des than IPOPT's (its answer
    // is then a local optimum, not eq. 7's minimiser; the plan is checked below).
    let du = |a: &safeflight::replay::Answer, p: &safeflight::replay::Problem| {
        (a.outcome.u_safe - p.reference_u.unwrap()).amax()
    };
    let close = certified.iter().filter(|(a, p)| du(a, p) <= 1e-3).count();
    let closer = certified
        .iter()
        .filter(|(a, p)| {
            du(a, p) > 1e-3 && (a.outcome.u_safe - p.u_des).norm() < (p.reference_u.unwrap() - p.u_des).norm()
        })
        .count();
    let n = certified.len();
    assert!((close + closer) * 100 >= n * 99, "{close} of {n} within 1e-3 N, {closer} closer to u_des");
    assert!(close * 100 >= n * 98, "{close} of {n} within 1e-3 N");
    // Every certified plan, rolled out by a model written here from `shared/MODEL.md` alone,
    // meets the fixture's constraints: a plan whose u(0) is u_des where IPOPT intervenes is a
    // plan IPOPT did not find (a local optimum of its non-convex problem), not a bug of ours.
    for (a, p) in &certified {
        assert_eq!(a.outcome.planned_inputs[0], a.outcome.u_safe, "k = {}", p.k);
        let worst = fixture_violation(&p.state, &a.outcome.planned_inputs);
        assert!(worst <= 1e-7, "k = {}: the certified plan misses a bound by {worst:e}", p.k);
    }
}

/// The same problem on manoeuvres the fixture does not hold (`record-problems`: the fixture's
/// LQR, the filter in the loop, a disturbed RK4 plant), fed in order and, every tenth, to a
/// fresh filter: every answer has a status, nothing panics, and every certified plan meets
/// the fixture's constraints on a model written here.
#[test]
fn problems_of_other_manoeuvres_get_certified_plans_or_a_status() {
    let settings = parse_settings(FIXTURE_SETTINGS, "assets/filter/psf_replay.ron").unwrap();
    let mut exact_only = settings.clone();
    exact_only.filter.tightened_retry = 0.0;
    let mut tightened = 0;
    for manoeuvre in [Manoeuvre::DiagonalClimb, Manoeuvre::ZigZag, Manoeuvre::Circle] {
        let (problems, _) = record(&settings, manoeuvre, 1, 500).unwrap();
        let csv = problems_csv(&problems);
        assert_eq!(
            parse_problems(&csv, "recorded.csv").unwrap(),
            problems,
            "{manoeuvre:?}: the CSV round-trips"
        );
        let in_order = replay(&problems, &settings).unwrap();
        let fresh: Vec<_> = problems
            .iter()
            .step_by(10)
            .flat_map(|p| replay(std::slice::from_ref(p), &settings).unwrap())
            .collect();
        let certified = in_order.iter().filter(|a| a.outcome.status.is_certified()).count();
        // Without the tightened retry: where it certifies, the exact sequential QP fell back.
        let without = replay(&problems, &exact_only)
            .unwrap()
            .iter()
            .filter(|a| a.outcome.status.is_certified())
            .count();
        let by_retry = in_order.iter().filter(|a| a.outcome.status == FilterStatus::SolvedTightened).count();
        tightened += by_retry;
        println!(
            "{manoeuvre:?}: {certified} of 500 certified in order ({by_retry} by the tightened retry), \
             {without} without the retry"
        );
        assert!(certified >= 480, "{manoeuvre:?}: only {certified} of 500 certified");
        assert!(certified >= without, "{manoeuvre:?}: the retry lost plans ({certified} against {without})");
        for a in in_order.iter().chain(&fresh) {
            if a.outcome.status.is_certified() {
                let p = &problems[a.k as usize];
                assert_eq!(a.outcome.planned_inputs[0], a.outcome.u_safe, "{manoeuvre:?}, k = {}", a.k);
                let worst = fixture_violation(&p.state, &a.outcome.planned_inputs);
                assert!(
                    worst <= 1e-7,
                    "{manoeuvre:?}, k = {}: the certified plan misses a bound by {worst:e}",
                    a.k
                );
            } else {
                assert!(
                    a.outcome.fallback.is_some(),
                    "{manoeuvre:?}, k = {}: uncertified without a fallback",
                    a.k
                );
            }
        }
    }
    // The braking stretches of these manoeuvres hold problems the exact sequential QP misses.
    assert!(tightened > 0, "no plan came from the tightened retry");
}

/// The fixture's problem (its README), independently of the filter's model and checks: the
/// largest violation of the motor box, the angle bounds at steps 1..=20 and the terminal set
/// at step 20 by the plan `inputs` from `x`.
fn fixture_violation(x: &safeflight_vehicle::State, inputs: &[safeflight_vehicle::Input]) -> f64 {
    assert_eq!(inputs.len(), 20);
    let states = fixture_rollout(x, inputs);
    let mut worst = f64::NEG_INFINITY;
    for (input, s) in inputs.iter().zip(&states[1..]) {
        worst = input.iter().fold(worst, |w, f| w.max(-f).max(f - 0.148829));
        for (c, bound) in [(6, 0.2), (7, 0.05), (8, 0.2)] {
            worst = worst.max(s[c].abs() - bound);
        }
    }
    let s = states.last().expect("20 steps");
    for c in [3, 4, 5, 9, 10, 11] {
        worst = worst.max(s[c].abs() - 0.1);
    }
    worst
}

/// The states `x(0..=N)` of the fixture's model (`shared/MODEL.md`: the cf2x, one RK4 step of
/// 0.02 s per input) from `x` under `inputs`, written here independently of the filter's.
fn fixture_rollout(x: &safeflight_vehicle::State, inputs: &[safeflight_vehicle::Input]) -> Vec<[f64; 12]> {
    let (m, j, g, dt) = (0.027, [1.4e-5, 1.4e-5, 2.17e-5], 9.81, 0.02);
    let (arm, yaw_arm) = (0.0397 / 2f64.sqrt(), 7.94e-12 / 3.16e-10);
    let f = |x: &[f64; 12], u: &[f64; 4]| -> [f64; 12] {
        let thrust: f64 = u.iter().sum();
        let tau = [
            arm * (u[0] + u[1] - u[2] - u[3]),
            arm * (-u[0] + u[1] + u[2] - u[3]),
            yaw_arm * (-u[0] + u[1] - u[2] + u[3]),
        ];
        let (sf, cf, st, ct, ss, cs) =
            (x[6].sin(), x[6].cos(), x[7].sin(), x[7].cos(), x[8].sin(), x[8].cos());
        // R e3 with R = Rz(psi) Ry(theta) Rx(phi).
        let e3 = [cs * st * cf + ss * sf, ss * st * cf - cs * sf, ct * cf];
        let (p, q, r) = (x[9], x[10], x[11]);
        let jw = [j[0] * p, j[1] * q, j[2] * r];
        let gyro = [q * jw[2] - r * jw[1], r * jw[0] - p * jw[2], p * jw[1] - q * jw[0]];
        [
            x[3],
            x[4],
            x[5],
            e3[0] * thrust / m,
            e3[1] * thrust / m,
            e3[2] * thrust / m - g,
            p + sf * st / ct * q + cf * st / ct * r,
            cf * q - sf * r,
            (sf * q + cf * r) / ct,
            (tau[0] - gyro[0]) / j[0],
            (tau[1] - gyro[1]) / j[1],
            (tau[2] - gyro[2]) / j[2],
        ]
    };
    let axpy =
        |x: &[f64; 12], a: f64, k: &[f64; 12]| -> [f64; 12] { std::array::from_fn(|i| x[i] + a * k[i]) };
    let mut s: [f64; 12] = std::array::from_fn(|i| x[i]);
    let mut states = vec![s];
    for input in inputs {
        let u: [f64; 4] = std::array::from_fn(|i| input[i]);
        let k1 = f(&s, &u);
        let k2 = f(&axpy(&s, dt / 2.0, &k1), &u);
        let k3 = f(&axpy(&s, dt / 2.0, &k2), &u);
        let k4 = f(&axpy(&s, dt, &k3), &u);
        s = std::array::from_fn(|i| s[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        states.push(s);
    }
    states
}

#[test]
fn the_plans_file_holds_each_answers_whole_plan_stage_by_stage() {
    // The first 40 problems: passes of `u_des` and QP plans.
    let settings = parse_settings(FIXTURE_SETTINGS, "assets/filter/psf_replay.ron").unwrap();
    let text: Vec<&str> = PROBLEMS.lines().take(41).collect();
    let problems = parse_problems(&text.join("\n"), "p.csv").unwrap();
    let answers = replay(&problems, &settings).unwrap();
    let csv = plans_csv(&answers);
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[..7], ["k", "certified", "stage", "u0_N", "u1_N", "u2_N", "u3_N"]);
    assert_eq!(header.len(), 19);
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let number = |s: &str| s.parse::<f64>().unwrap();
    let mut checked = 0;
    for (p, a) in problems.iter().zip(&answers) {
        let plan: Vec<&Vec<&str>> = rows.iter().filter(|r| r[0] == p.k.to_string()).collect();
        assert_eq!(plan.len(), 21, "k = {}: stages 0..=20", p.k);
        let certified = a.outcome.status.is_certified();
        assert!(
            plan.iter()
                .enumerate()
                .all(|(i, r)| r[2] == i.to_string() && r[1] == (certified as u8).to_string())
        );
        assert!(plan[20][3..7].iter().all(|v| v.is_empty()), "no input at T");
        let inputs: Vec<safeflight_vehicle::Input> =
            plan[..20].iter().map(|r| safeflight_vehicle::Input::from_fn(|m, _| number(r[3 + m]))).collect();
        assert_eq!(inputs[0], a.outcome.u_safe, "k = {}: stage 0 is the answer", p.k);
        let states: Vec<[f64; 12]> = plan.iter().map(|r| std::array::from_fn(|c| number(r[7 + c]))).collect();
        assert!((0..12).all(|c| states[0][c] == p.state[c]), "k = {}: x(0) is the problem's state", p.k);
        if certified {
            // The plan as written: its inputs meet the fixture's constraints on a model written
            // here, and its states are that model's rollout of them.
            assert!(fixture_violation(&p.state, &inputs) <= 1e-7, "k = {}", p.k);
            let rolled = fixture_rollout(&p.state, &inputs);
            let gap = (0..=20)
                .flat_map(|i| (0..12).map(move |c| (i, c)))
                .fold(0.0f64, |g, (i, c)| g.max((rolled[i][c] - states[i][c]).abs()));
            assert!(gap <= 1e-9, "k = {}: the written states are {gap:e} off the rollout", p.k);
            checked += 1;
        }
    }
    assert!(checked >= 35, "{checked} certified plans checked");
}

#[test]
fn malformed_problem_files_name_the_line_and_the_column() {
    let e = parse_problems("k,x0\n1,2\n", "p.csv").unwrap_err().to_string();
    assert!(e.contains("p.csv:1: no column `x1`"), "{e}");
    let header = PROBLEMS.lines().next().unwrap();
    let row = PROBLEMS.lines().nth(1).unwrap().replacen(',', ",oops,", 1);
    let e = parse_problems(&format!("{header}\n{row}\n"), "p.csv").unwrap_err().to_string();
    assert!(e.starts_with("p.csv:2: `x0` = `oops` is not a number"), "{e}");
    let e = parse_problems(&format!("{header}\n"), "p.csv").unwrap_err().to_string();
    assert!(e.starts_with("p.csv:1: no problems"), "{e}");
    for k in ["1.5", "NaN", "1e300"] {
        let row = PROBLEMS.lines().nth(1).unwrap().replacen("0,", &format!("{k},"), 1);
        let e = parse_problems(&format!("{header}\n{row}\n"), "p.csv").unwrap_err().to_string();
        assert!(e.starts_with(&format!("p.csv:2: `k` = `{k}` is not a step number")), "{e}");
    }
    let row = PROBLEMS.lines().nth(1).unwrap().replacen("0,", "7.0,", 1);
    assert_eq!(parse_problems(&format!("{header}\n{row}\n"), "p.csv").unwrap()[0].k, 7);
    let e = parse_settings("FilterReplay(vehicle: \"nope\")", "s.ron").unwrap_err().to_string();
    assert!(e.starts_with("s.ron:1:"), "{e}");
}

#[test]
fn the_summary_says_where_the_reference_plan_itself_leaves_a_bound() {
    // Two of the fixture's rows with `ipopt_excess` added: one certified, one that no filter
    // can certify (a non-finite state), whose reference plan leaves a bound by 9e-9.
    let settings = parse_settings(FIXTURE_SETTINGS, "assets/filter/psf_replay.ron").unwrap();
    let mut lines = PROBLEMS.lines();
    let header = format!("{},ipopt_excess", lines.next().unwrap());
    let first = format!("{},0", lines.next().unwrap());
    let second = lines.next().unwrap();
    let (k, rest) = second.split_once(',').unwrap();
    let (_, tail) = rest.split_once(',').unwrap();
    let broken = format!("{k},NaN,{tail},9e-9");
    let problems = parse_problems(&format!("{header}\n{first}\n{broken}\n"), "p.csv").unwrap();
    assert_eq!(problems[1].reference_excess, Some(9e-9));
    let answers = replay(&problems, &settings).unwrap();
    let text = summary(&problems, &answers, settings.vehicle.hover_thrust_per_motor_n());
    assert!(
        text.contains(
            "the recorded plan leaves a bound (by up to 9.0e-9) on 1 of 2 problems, and on 1 of the 1 ours does not certify"
        ),
        "{text}"
    );
    assert!(
        text.lines()
            .nth(1)
            .unwrap()
            .starts_with("solver effort: 2 answered without a QP; QPs a step median 0"),
        "{text}"
    );
    // Without the column, no such clause.
    let plain = parse_problems(&PROBLEMS.lines().take(3).collect::<Vec<_>>().join("\n"), "p.csv").unwrap();
    assert!(plain.iter().all(|p| p.reference_excess.is_none()));
    let answers = replay(&plain, &settings).unwrap();
    assert!(
        !summary(&plain, &answers, settings.vehicle.hover_thrust_per_motor_n())
            .contains("recorded plan leaves")
    );
}
