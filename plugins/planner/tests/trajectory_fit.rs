//! Limit fitting from moving starts: states captured from paper-maze replans whose fits ran the
//! whole time-scaling loop before failing (about 40 ms each with the sampled limit checks).

use nalgebra::Vector3;
use safeflight_planner::{
    PAPER_MAZE_GOAL, PlanningWorld, StartState, Trajectory, TrajectoryError, TrajectorySettings, paper_maze,
};

/// The paper maze with the simulation's margin (0.02 m).
fn maze() -> PlanningWorld {
    paper_maze(0.02).expect("world")
}

const GOAL: [f64; 3] = PAPER_MAZE_GOAL;

/// The paper-maze limits: 0.5 m/s, 1 m/s^2 per axis.
fn limits() -> TrajectorySettings {
    TrajectorySettings::new(0.5, 1.0)
}

/// Replan start states (position, velocity, acceleration) on the last, straight edge.
fn start(case: usize) -> StartState {
    let v = Vector3::new;
    match case {
        // Fast and still accelerating towards the goal, 0.57 m away.
        0 => StartState {
            pos: v(0.4785065702613014, 1.065742936898631, 0.3288955154390703),
            vel: v(0.4398719084448057, 0.11375767899670275, 0.1444044349735274),
            acc: v(0.24958479470268458, 0.03965008644466006, 0.0780420290367898),
        },
        // Strong acceleration (0.82 m/s^2) 0.35 m before the goal.
        _ => StartState {
            pos: v(0.6586543711006378, 1.118740716097161, 0.449693895064071),
            vel: v(0.40195443903648453, 0.09394765713437284, 0.03472451577921015),
            acc: v(0.8170013889669865, 0.2112343097419267, 0.3562943672662042),
        },
    }
}

/// Largest speed [m/s] and per-axis acceleration [m/s^2] on a 1 ms grid.
fn peaks(t: &Trajectory) -> (f64, f64) {
    let n = (t.duration() / 1e-3).ceil() as usize;
    (0..=n).fold((0.0f64, 0.0f64), |(v, a), k| {
        let r = t.sample(t.duration() * k as f64 / n as f64);
        (v.max(r.vel.norm()), a.max(r.acc.amax()))
    })
}

/// Known limitation: neither start is fitted (the piece leaving the start overshoots the
/// speed limit for every stretch the loop tries), so these replans fail and the simulation keeps
/// the previous trajectory. What is checked: the failure is `LimitsNotMet`, never a trajectory
/// over the limits.
#[test]
fn moving_starts_near_the_goal_are_within_the_limits_or_limits_not_met() {
    let w = maze();
    for case in 0..2 {
        let s = start(case);
        assert!(w.is_segment_valid(s.pos, GOAL.into()));
        match Trajectory::new(&w, &[GOAL.into()], &s, &limits()) {
            Ok(t) => {
                let (v, a) = peaks(&t);
                assert!(v <= 0.5 && a <= 1.0, "case {case}: peaks {v} m/s, {a} m/s^2");
            }
            Err(TrajectoryError::LimitsNotMet { .. }) => {}
            Err(e) => panic!("case {case}: unexpected error {e}"),
        }
    }
}

#[test]
fn fitting_is_deterministic() {
    let w = maze();
    for case in 0..2 {
        let a = Trajectory::new(&w, &[GOAL.into()], &start(case), &limits());
        let b = Trajectory::new(&w, &[GOAL.into()], &start(case), &limits());
        assert_eq!(a, b);
    }
}
