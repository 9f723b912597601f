//! Filter step time on two 10 s closed-loop runs (the paper's LQR, nominal RK4 plant):
//! - *active constraint*: step tracking (1.4 m steps and a 0.4 rad yaw step): the bare LQR
//!   leaves the angle bounds, so almost every step solves a QP with active rows;
//! - *safe u_des*: a slow 5 cm circle around hover: `u_des` is always safe, so the filter only
//!   certifies it (its rollout check), or, with the pre-check off, solves a QP with no active row;
//! - *forest*: a reference gliding at 0.3 m/s along a lane between two staggered rows of thin
//!   pillars (0.16 m square, 0.26 m diagonal gaps to the lane's other side): the corridor planes
//!   of the position constraint are active.
//!
//! `cargo bench -p safeflight_filter --bench filter_step` (release). Plain `std::time`; prints
//! median / p90 / p99 / max of the whole `PredictiveFilter::step` and where the time goes.
//! `FILTER_BENCH_ONLY="LTV, T=80"` runs only the case with that label. `-- --save-baseline NAME`
//! keeps each case's step median and p99, `-- --baseline NAME` prints each case's ratio to a
//! kept run (`safeflight_core::bench_baseline`).

use safeflight_core::bench_baseline::BenchBaseline;
use safeflight_filter::{
    BoxObstacle, CostKind, FilterRequest, FilterSettings, FreeSpace, Linearisation, PredictiveFilter, Room,
    discrete_lqr_gain,
};
use safeflight_vehicle::{QuadrotorModel, State, VehicleParams, wrap_angle};
use std::sync::Arc;
use std::time::Instant;

const DT: f64 = 0.02;

/// Which closed-loop run.
#[derive(Clone, Copy, PartialEq)]
enum Motion {
    StepTracking,
    GentleCircle,
    Forest,
}

/// The forest of [`Motion::Forest`]: pillars at y = ±0.23 m, staggered every 0.3 m.
fn forest() -> FreeSpace {
    let pillars = (0..20)
        .map(|k| {
            let (x, y) = (0.3 + 0.3 * k as f64, if k % 2 == 0 { 0.23 } else { -0.23 });
            BoxObstacle::new(format!("pillar_{k}"), [x, y, 1.0], [0.08, 0.08, 1.0])
        })
        .collect();
    FreeSpace::new(Room { min: [-1.0, -1.5, 0.0], max: [8.0, 1.5, 2.0] }, pillars).unwrap()
}

fn reference(motion: Motion, t: f64) -> State {
    if motion == Motion::Forest {
        let mut x = State::zeros();
        x[0] = (0.3 * t).min(6.0);
        x[2] = 1.0;
        return x;
    }
    if motion == Motion::GentleCircle {
        let mut x = State::zeros();
        let w = 2.0 * std::f64::consts::PI / 10.0;
        x[0] = 0.05 * (w * t).cos() - 0.05;
        x[1] = 0.05 * (w * t).sin();
        x[2] = 1.0;
        return x;
    }
    let mut x = State::zeros();
    let (p, yaw) = if t < 1.0 {
        ([0.0, 0.0, 1.0], 0.0)
    } else if t < 5.5 {
        ([1.0, 1.0, 1.0], 0.0)
    } else {
        ([0.5, 0.5, 1.2], 0.4)
    };
    x[0] = p[0];
    x[1] = p[1];
    x[2] = p[2];
    x[8] = yaw;
    x
}

fn quantile(v: &[f64], p: f64) -> f64 {
    let q = if p == 0.5 { safeflight_core::stats::median(v) } else { safeflight_core::stats::quantile(v, p) };
    q.unwrap_or(f64::NAN)
}

fn run(base: &mut BenchBaseline, label: &str, motion: Motion, settings: FilterSettings) {
    // `FILTER_BENCH_ONLY="LTV, T=80"` runs only the case with that label (profiling).
    if std::env::var("FILTER_BENCH_ONLY").is_ok_and(|only| label != only) {
        return;
    }
    let model = Arc::new(QuadrotorModel::new(VehicleParams::crazyflie2()));
    let (a, b) = model.hover_discrete_jacobians(DT);
    let k = discrete_lqr_gain(&a, &b, &[5.0, 5.0, 5.0, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1], 0.1)
        .unwrap();
    let build = Instant::now();
    let mut filter = PredictiveFilter::new(model.clone(), settings).unwrap();
    let build_ms = build.elapsed().as_secs_f64() * 1e3;
    let space = if motion == Motion::Forest {
        forest()
    } else {
        FreeSpace::new(Room { min: [-3.07, -3.07, 0.0], max: [3.07, 3.07, 2.97] }, Vec::new()).unwrap()
    };
    let mut x = State::zeros();
    x[2] = 1.0;
    let (mut step_us, mut qp_step_us, mut clarabel_us) = (Vec::new(), Vec::new(), Vec::new());
    let (mut qp_steps, mut qps, mut iters, mut fallbacks, mut shortcut) =
        (0usize, 0usize, 0u32, 0usize, 0usize);
    let (mut as_steps, mut as_max) = (0u64, 0u32);
    let (mut rate_sq, mut last_u): (f64, Option<safeflight_vehicle::Input>) = (0.0, None);
    for s in 0..500 {
        let x_ref = reference(motion, s as f64 * DT);
        let mut e = x - x_ref;
        e[8] = wrap_angle(e[8]);
        let u_des = model.clamp_input(&(model.hover_input() - k * e));
        let o = filter.step(&FilterRequest::new(&x, &u_des, &x_ref, &space));
        step_us.push(o.solve_time_us);
        if o.qp_solved {
            qp_steps += 1;
            qps += o.qp_solves;
            iters += o.iterations;
            as_steps += u64::from(o.active_set_steps);
            as_max = as_max.max(o.active_set_steps);
            qp_step_us.push(o.solve_time_us);
            if o.qp_time_us > 0.0 {
                clarabel_us.push(o.qp_time_us);
            }
        }
        fallbacks += usize::from(o.fallback.is_some());
        shortcut += usize::from(o.status == safeflight_filter::FilterStatus::SolvedByActiveSet);
        if let Some(prev) = last_u {
            rate_sq += ((o.u_safe - prev) / DT).norm_squared();
        }
        last_u = Some(o.u_safe);
        x = model.rk4_step(&x, &o.u_safe, DT);
    }
    let (n, m, p) = filter.qp_size();
    let q = |v: &[f64], p: f64| if v.is_empty() { 0.0 } else { quantile(v, p) };
    let vs = base.record(label, q(&step_us, 0.5), q(&step_us, 0.99));
    println!(
        "{label:<40} QP {n}x({m}+{p}) build {build_ms:6.1} ms | step median {:7.1} p90 {:7.1} p99 {:7.1} max {:7.1} us | \
         QP on {qp_steps}/500 steps, {:.2} QPs/step, {:.1} it/QP, QP-step median {:7.1} us, Clarabel median {:7.1} us | active set on {shortcut}, {:.1} steps/QP step (max {as_max}) | fallbacks {fallbacks} | chattering {:.1} N/s{vs}",
        q(&step_us, 0.5),
        q(&step_us, 0.9),
        q(&step_us, 0.99),
        q(&step_us, 1.0),
        qps as f64 / qp_steps.max(1) as f64,
        iters as f64 / qps.max(1) as f64,
        q(&qp_step_us, 0.5),
        q(&clarabel_us, 0.5),
        as_steps as f64 / qp_steps.max(1) as f64,
        rate_sq.sqrt(),
    );
}

fn main() {
    let mut base = BenchBaseline::from_env_or_exit("filter_step");
    use Motion::{Forest, GentleCircle, StepTracking};
    run(&mut base, "forest, T=20", Forest, FilterSettings::default());
    for t in [10, 20, 40, 80] {
        run(
            &mut base,
            &format!("LTV, T={t}"),
            StepTracking,
            FilterSettings { horizon: t, ..Default::default() },
        );
    }
    for t in [10, 20, 40, 80] {
        run(
            &mut base,
            &format!("safe u_des, T={t}"),
            GentleCircle,
            FilterSettings { horizon: t, ..Default::default() },
        );
    }
    for t in [10, 20, 40, 80] {
        run(
            &mut base,
            &format!("safe u_des, QP (no pre-check), T={t}"),
            GentleCircle,
            FilterSettings { horizon: t, certify_desired_first: false, ..Default::default() },
        );
    }
    run(
        &mut base,
        "LTV, T=20, Clarabel refinement on",
        StepTracking,
        FilterSettings { solver_refinement: true, ..Default::default() },
    );
    run(
        &mut base,
        "LTV, T=20, no active-set method",
        StepTracking,
        FilterSettings { active_set_shortcut: false, ..Default::default() },
    );
    run(
        &mut base,
        "LTV, T=20, no u_des pre-check",
        StepTracking,
        FilterSettings { certify_desired_first: false, ..Default::default() },
    );
    run(
        &mut base,
        "LTV, T=20, multi-step cost M=10",
        StepTracking,
        FilterSettings { cost: CostKind::MultiStep { steps: 10, decay: 0.85 }, ..Default::default() },
    );
    run(
        &mut base,
        "hover model, T=20",
        StepTracking,
        FilterSettings { linearisation: Linearisation::Hover, ..Default::default() },
    );
    base.finish_or_exit("filter_step");
}
