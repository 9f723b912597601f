//! Smooth timed reference through a geometric path: piecewise minimum-jerk polynomials.
//!
//! ## Method
//! Waypoints `w_0 .. w_n` (the start state's position, then the path) and segment durations
//! `T_0 .. T_{n-1}` define the minimum-jerk curve: on each segment a quintic
//! `p_i(tau) = sum_k c_ik tau^k`, `tau in [0, T_i]`, minimising `sum_i int |p_i'''|^2` subject
//! to `p_i(0) = w_i`, `p_i(T_i) = w_{i+1}`, the start velocity and acceleration, and zero
//! velocity and acceleration at the end. Its optimality conditions are continuity of the
//! derivatives 1 to 4 at the interior waypoints, which gives a square linear system of `6n`
//! unknowns (one LU, three right-hand sides). The curve is C^4: position, velocity and
//! acceleration are continuous, so the LQR tracker sees no steps.
//!
//! Why this method: it interpolates the (collision-free) waypoints exactly, honours an
//! arbitrary initial velocity and acceleration (for continuity when replanning mid-flight),
//! and its limits scale predictably with time (`v ~ 1/s`, `a ~ 1/s^2` for a time scale `s`),
//! which a corner-rounding + speed-profile scheme does not give as simply. Its weakness is
//! overshoot between waypoints, which is why the sweep below exists.
//!
//! ## Limits: time allocation and scaling
//! Initial durations are `d_i / v_max`, plus `v_max / (2 a_max)` on the first and last. Then, repeatedly,
//! each segment's peak speed `|v|` and peak per-axis `|a_j|` are measured on a dense grid
//! (`check_dt`); with `s = max_i max(v_peak / v_max, sqrt(a_peak / a_max))` all durations are
//! multiplied by `1.01 s` if `s > 1` (slower) or by `max(s / 0.95, 0.5)` if `s < 0.9`
//! (faster). Uniform scaling keeps the curve's shape; from rest it meets the limits exactly
//! in one step, from a moving start (fixed `v0`) it converges in a few. The fastest
//! trajectory seen with `s <= 0.999` (on the grid) is kept. Then a local refinement speeds up
//! the slack segments (ratio `s_i < 0.9`: duration times `max(s_i / 0.95, 0.7)`), rescales
//! globally if that broke a limit, and keeps the result while the total duration drops, so a
//! tight corner slows only its own neighbourhood. (Pure per-segment scaling diverges: with
//! short segments next to long ones the coupling moves the peaks.)
//!
//! ## Collision sweep and repair
//! The robot sphere is swept along the grid: a capsule between consecutive samples, of radius
//! `robot_radius + safety_margin + sqrt(3) a h^2 / 8` (the chord-to-curve distance bound for
//! per-axis acceleration `a` over a step `h`), so the sweep is conservative. Where a segment
//! collides, the midpoint of its (collision-free) polyline edge is inserted as a waypoint and
//! the limits loop runs again; after `max_insertions` the build fails with
//! [`TrajectoryError::Collision`].

use nalgebra::{DMatrix, Vector3};

use crate::error::TrajectoryError;
use crate::world::{PlanningWorld, to_glam};

/// Limits and options for [`Trajectory::new`].
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectorySettings {
    /// Speed limit `|v|` [m/s], > 0.
    pub v_max: f64,
    /// Acceleration limit per world axis `|a_x|, |a_y|, |a_z|` [m/s^2], > 0. The physical
    /// limit is `g tan(tilt bound)`; pass a margin below it.
    pub a_max: f64,
    /// Constant yaw reference [rad] (default 0: the nose does not follow the path).
    pub yaw: f64,
    /// Grid step for the limit checks and the collision sweep [s] (default 0.005).
    pub check_dt: f64,
    /// Maximum number of waypoints inserted to repair collisions (default 32).
    pub max_insertions: usize,
}

impl TrajectorySettings {
    /// Settings with the given speed [m/s] and per-axis acceleration [m/s^2] limits.
    pub fn new(v_max: f64, a_max: f64) -> Self {
        Self { v_max, a_max, yaw: 0.0, check_dt: 0.005, max_insertions: 32 }
    }
}

/// Where the trajectory starts: current reference position, velocity and acceleration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StartState {
    /// Position [m], world frame.
    pub pos: Vector3<f64>,
    /// Velocity [m/s], world frame.
    pub vel: Vector3<f64>,
    /// Acceleration [m/s^2], world frame.
    pub acc: Vector3<f64>,
}

impl StartState {
    /// At rest at `pos` [m].
    pub fn at_rest(pos: Vector3<f64>) -> Self {
        Self::moving(pos, Vector3::zeros())
    }

    /// At `pos` [m] with velocity `vel` [m/s] and zero acceleration.
    pub fn moving(pos: Vector3<f64>, vel: Vector3<f64>) -> Self {
        Self { pos, vel, acc: Vector3::zeros() }
    }
}

/// One sample of the reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefSample {
    /// Position [m], world frame.
    pub pos: Vector3<f64>,
    /// Velocity [m/s], world frame.
    pub vel: Vector3<f64>,
    /// Acceleration [m/s^2], world frame.
    pub acc: Vector3<f64>,
    /// Yaw [rad] (constant).
    pub yaw: f64,
}

#[derive(Debug, Clone, PartialEq)]
struct Poly {
    t0: f64,
    dur: f64,
    /// `c[axis][k]`: coefficient of `tau^k`.
    c: [[f64; 6]; 3],
}

impl Poly {
    fn eval(&self, tau: f64, order: usize) -> Vector3<f64> {
        let row = deriv_row(tau, order);
        Vector3::from_fn(|a, _| (0..6).map(|k| row[k] * self.c[a][k]).sum())
    }
}

/// A timed, smooth reference through a path (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    polys: Vec<Poly>,
    waypoints: Vec<Vector3<f64>>,
    end: Vector3<f64>,
    yaw: f64,
}

/// Row of `d^order/dtau^order [1, tau, .., tau^5]`.
fn deriv_row(tau: f64, order: usize) -> [f64; 6] {
    let mut row = [0.0; 6];
    for (j, r) in row.iter_mut().enumerate().skip(order) {
        let falling: f64 = ((j - order + 1)..=j).map(|x| x as f64).product();
        *r = falling * tau.powi((j - order) as i32);
    }
    row
}

fn solve(w: &[Vector3<f64>], times: &[f64], start: &StartState) -> Option<Vec<Poly>> {
    let n = times.len();
    let m = 6 * n;
    let mut a = DMatrix::<f64>::zeros(m, m);
    let mut b = DMatrix::<f64>::zeros(m, 3);
    let mut r = 0;
    let put = |a: &mut DMatrix<f64>, r: usize, seg: usize, row: [f64; 6], sign: f64| {
        for k in 0..6 {
            a[(r, 6 * seg + k)] += sign * row[k];
        }
    };
    for (order, value) in [(1, start.vel), (2, start.acc)] {
        put(&mut a, r, 0, deriv_row(0.0, order), 1.0);
        b.row_mut(r).copy_from(&value.transpose());
        r += 1;
    }
    for i in 0..n {
        put(&mut a, r, i, deriv_row(0.0, 0), 1.0);
        b.row_mut(r).copy_from(&w[i].transpose());
        put(&mut a, r + 1, i, deriv_row(times[i], 0), 1.0);
        b.row_mut(r + 1).copy_from(&w[i + 1].transpose());
        r += 2;
    }
    for j in 1..n {
        for order in 1..=4 {
            put(&mut a, r, j - 1, deriv_row(times[j - 1], order), 1.0);
            put(&mut a, r, j, deriv_row(0.0, order), -1.0);
            r += 1;
        }
    }
    for order in [1, 2] {
        put(&mut a, r, n - 1, deriv_row(times[n - 1], order), 1.0);
        r += 1;
    }
    debug_assert_eq!(r, m);
    let x = a.lu().solve(&b)?;
    if x.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let mut t0 = 0.0;
    let polys = (0..n)
        .map(|i| {
            let c = std::array::from_fn(|axis| std::array::from_fn(|k| x[(6 * i + k, axis)]));
            let p = Poly { t0, dur: times[i], c };
            t0 += times[i];
            p
        })
        .collect();
    Some(polys)
}

fn grid(dur: f64, dt: f64) -> usize {
    ((dur / dt).ceil() as usize).max(8)
}

/// Limit ratio `max(v_peak / v_max, sqrt(a_peak / a_max))` of each segment.
fn ratios(polys: &[Poly], s: &TrajectorySettings) -> Vec<f64> {
    polys
        .iter()
        .map(|p| {
            let n = grid(p.dur, s.check_dt);
            let (mut vp, mut ap) = (0.0f64, 0.0f64);
            for k in 0..=n {
                let tau = p.dur * k as f64 / n as f64;
                vp = vp.max(p.eval(tau, 1).norm());
                ap = ap.max(p.eval(tau, 2).amax());
            }
            (vp / s.v_max).max((ap / s.a_max).sqrt())
        })
        .collect()
}

const MIN_SEGMENT_TIME: f64 = 0.05;
const SCALING_ITERATIONS: usize = 40;
const REFINE_ITERATIONS: usize = 30;
/// Longest trajectory considered [s].
const MAX_DURATION: f64 = 3600.0;

impl Trajectory {
    /// Builds a trajectory from `start` through `path` [m] (world frame) ending at rest at the
    /// last point, within `settings`' limits and collision-free in `world`.
    ///
    /// `path[0]` may equal `start.pos` (it is then skipped); otherwise `start.pos` is joined
    /// to it. Every polyline edge (from `start.pos` on) must be collision-free.
    pub fn new(
        world: &PlanningWorld,
        path: &[Vector3<f64>],
        start: &StartState,
        settings: &TrajectorySettings,
    ) -> Result<Self, TrajectoryError> {
        let s = settings;
        if path.is_empty() {
            return Err(TrajectoryError::EmptyPath);
        }
        let ok = |x: f64| x.is_finite() && x > 0.0;
        if !(ok(s.v_max) && ok(s.a_max) && ok(s.check_dt) && s.yaw.is_finite()) {
            return Err(TrajectoryError::InvalidInput(
                "v_max, a_max, check_dt must be finite and > 0, yaw finite",
            ));
        }
        let finite = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
        let start_finite = finite(&start.pos) && finite(&start.vel) && finite(&start.acc);
        if !(start_finite && path.iter().all(finite)) {
            return Err(TrajectoryError::InvalidInput("non-finite start or path"));
        }
        if start.vel.norm() > s.v_max {
            return Err(TrajectoryError::InitialSpeedTooHigh { speed: start.vel.norm(), v_max: s.v_max });
        }
        if start.acc.amax() > s.a_max {
            return Err(TrajectoryError::InvalidInput("initial acceleration above a_max"));
        }
        let mut w = vec![start.pos];
        for p in path {
            if (p - w[w.len() - 1]).norm() > 1e-9 {
                w.push(*p);
            }
        }
        if let Some(i) = w.windows(2).position(|e| !world.is_segment_valid(e[0], e[1])) {
            let reason = match world.is_point_valid(w[i + 1]).and(world.is_point_valid(w[i])) {
                Err(r) => r.to_string(),
                Ok(()) => "path edge collides".to_owned(),
            };
            return Err(TrajectoryError::Collision { t: 0.0, position: w[i].into(), reason });
        }
        let end = w[w.len() - 1];
        if w.len() == 1 {
            if start.vel.norm() == 0.0 && start.acc.norm() == 0.0 {
                return Ok(Self { polys: Vec::new(), waypoints: w, end, yaw: s.yaw });
            }
            // Moving at the goal: a stop-and-return segment.
            w.push(end);
        }
        // Cruise at v_max, plus the acceleration / braking time on the first / last segment.
        let mut times: Vec<f64> =
            w.windows(2).map(|e| ((e[1] - e[0]).norm() / s.v_max).max(MIN_SEGMENT_TIME)).collect();
        let nseg = times.len();
        times[0] += 0.5 * s.v_max / s.a_max;
        times[nseg - 1] += 0.5 * s.v_max / s.a_max;
        let mut insertions = 0;
        loop {
            let polys = Self::fit_limits(&w, &mut times, start, s)?;
            match Self::sweep(world, &polys, s) {
                None => {
                    return Ok(Self { polys, waypoints: w, end, yaw: s.yaw });
                }
                Some((seg, t, pos)) => {
                    if insertions >= s.max_insertions {
                        let reason = match world.is_point_valid(pos) {
                            Err(r) => r.to_string(),
                            Ok(()) => "swept sphere collides between samples".to_owned(),
                        };
                        return Err(TrajectoryError::Collision { t, position: pos.into(), reason });
                    }
                    insertions += 1;
                    let mid = (w[seg] + w[seg + 1]) * 0.5;
                    w.insert(seg + 1, mid);
                    let half = (times[seg] * 0.5).max(MIN_SEGMENT_TIME);
                    times[seg] = half;
                    times.insert(seg + 1, half);
                }
            }
        }
    }

    /// Time scaling until every segment is within the limits (module docs); returns the
    /// fastest feasible solution seen and leaves its durations in `times`.
    fn fit_limits(
        w: &[Vector3<f64>],
        times: &mut Vec<f64>,
        start: &StartState,
        s: &TrajectorySettings,
    ) -> Result<Vec<Poly>, TrajectoryError> {
        let mut best: Option<(f64, Vec<f64>, Vec<Poly>)> = None;
        for _ in 0..SCALING_ITERATIONS {
            let polys = solve(w, times, start)
                .ok_or(TrajectoryError::InvalidInput("singular minimum-jerk system"))?;
            let q = ratios(&polys, s).into_iter().fold(0.0, f64::max);
            let factor = if q <= 0.999 {
                let total: f64 = times.iter().sum();
                if best.as_ref().is_none_or(|(b, _, _)| total < *b) {
                    best = Some((total, times.clone(), polys));
                }
                if q >= 0.9 {
                    break;
                }
                (q / 0.95).max(0.5)
            } else {
                (q * 1.01).min(4.0)
            };
            for t in times.iter_mut() {
                *t = (*t * factor).max(MIN_SEGMENT_TIME);
            }
            if times.iter().sum::<f64>() > MAX_DURATION {
                break;
            }
        }
        // Local refinement: speed up the slack segments, rescale globally if that broke a
        // limit, keep the result if the total is shorter.
        if let Some((mut best_total, mut best_times, mut best_polys)) = best.take() {
            for _ in 0..REFINE_ITERATIONS {
                let polys = solve(w, &best_times, start)
                    .ok_or(TrajectoryError::InvalidInput("singular minimum-jerk system"))?;
                let r = ratios(&polys, s);
                if r.iter().all(|&q| q >= 0.9) {
                    break;
                }
                let mut cand: Vec<f64> = best_times
                    .iter()
                    .zip(&r)
                    .map(|(&t, &q)| if q < 0.9 { (t * (q / 0.95).max(0.7)).max(MIN_SEGMENT_TIME) } else { t })
                    .collect();
                let mut accepted = None;
                for _ in 0..4 {
                    let polys = solve(w, &cand, start)
                        .ok_or(TrajectoryError::InvalidInput("singular minimum-jerk system"))?;
                    let q = ratios(&polys, s).into_iter().fold(0.0, f64::max);
                    if q <= 0.999 {
                        accepted = Some(polys);
                        break;
                    }
                    for t in cand.iter_mut() {
                        *t *= q * 1.01;
                    }
                }
                let total: f64 = cand.iter().sum();
                match accepted {
                    Some(polys) if total < best_total * 0.999 => {
                        best_total = total;
                        best_times = cand;
                        best_polys = polys;
                    }
                    _ => break,
                }
            }
            best = Some((best_total, best_times, best_polys));
        }
        match best {
            Some((_, t, polys)) => {
                *times = t;
                Ok(polys)
            }
            None => Err(TrajectoryError::LimitsNotMet { iterations: SCALING_ITERATIONS }),
        }
    }

    /// First colliding segment, time and position of the conservative sweep, if any.
    fn sweep(
        world: &PlanningWorld,
        polys: &[Poly],
        s: &TrajectorySettings,
    ) -> Option<(usize, f64, Vector3<f64>)> {
        for (i, p) in polys.iter().enumerate() {
            let n = grid(p.dur, s.check_dt);
            let h = p.dur / n as f64;
            let mut prev = p.eval(0.0, 0);
            let mut prev_a = p.eval(0.0, 2).amax();
            for k in 1..=n {
                let tau = h * k as f64;
                let cur = p.eval(tau, 0);
                let cur_a = p.eval(tau, 2).amax();
                // Peak acceleration over the step, padded for the grid, bounds the sagitta.
                let a = 1.1 * prev_a.max(cur_a) + 1e-6;
                let radius = world.inflation() + 3f64.sqrt() * a * h * h / 8.0;
                if !world.segment_valid_radius(to_glam(&prev), to_glam(&cur), radius) {
                    return Some((i, p.t0 + tau, cur));
                }
                prev = cur;
                prev_a = cur_a;
            }
        }
        None
    }

    /// Total duration [s]; 0 for a trajectory that stays at its only point.
    pub fn duration(&self) -> f64 {
        self.polys.last().map_or(0.0, |p| p.t0 + p.dur)
    }

    /// Waypoints the curve interpolates [m], including those inserted by collision repair.
    pub fn waypoints(&self) -> &[Vector3<f64>] {
        &self.waypoints
    }

    /// The reference at time `t` [s] from the start. Before 0 it holds the start sample;
    /// after [`Trajectory::duration`] it holds the final point with zero velocity and
    /// acceleration.
    pub fn sample(&self, t: f64) -> RefSample {
        let hold = RefSample { pos: self.end, vel: Vector3::zeros(), acc: Vector3::zeros(), yaw: self.yaw };
        if self.polys.is_empty() || t.is_nan() || t >= self.duration() {
            return hold;
        }
        let t = t.max(0.0);
        let i = self.polys.partition_point(|p| p.t0 <= t).saturating_sub(1);
        let p = &self.polys[i];
        let tau = (t - p.t0).clamp(0.0, p.dur);
        RefSample { pos: p.eval(tau, 0), vel: p.eval(tau, 1), acc: p.eval(tau, 2), yaw: self.yaw }
    }
}
