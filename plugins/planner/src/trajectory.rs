//! Smooth timed reference through a geometric path: quintic Hermite pieces on a speed profile.
//!
//! ## Method
//! 1. *Waypoints*: the start position, then the path, after greedy vertex reduction (every
//!    kept edge passes the capsule check with 1 mm of extra clearance, or is an input edge).
//! 2. *Waypoint states*: at an interior waypoint `w_i` with unit edge directions `u_{i-1}`,
//!    `u_i`, turning angle `theta_i` and shorter adjacent edge `d_i`, the tangent is the
//!    bisector `unit(u_{i-1} + u_i)`, the discrete curvature `kappa_i = theta_i / d_i` and the
//!    normal `n_i = unit(u_i - u_{i-1})`. The speed cap is `min(v_max, sqrt(0.8 a_max /
//!    kappa_i))` (0 for turns above 100 deg: the robot stops there), the acceleration
//!    `v_i^2 kappa_i n_i` (the centripetal one). The last waypoint is a stop; the first carries
//!    the given start velocity and acceleration.
//! 3. *Speed profile*: a backward then forward pass over the edges bounds
//!    `|v_{i+1}^2 - v_i^2| <= d_i a_i / 0.75` with `a_i = 0.9 a_max / max_j |u_ij|` (per-axis
//!    limit along the edge direction); that is what a smooth ramp can do (below).
//! 4. *Pieces*: each edge is a ramp up to the cruise speed `v_c = min(0.99 v_max, ..)`, a cruise
//!    and a ramp down (ramps shorter than 10 % of the edge are merged). A piece between
//!    positions `s_a`, `s_b` with speeds `v_a`, `v_b` lasts `T = 2 (s_b - s_a) / (v_a + v_b)`
//!    and is the quintic Hermite interpolant of the two end states (position, velocity,
//!    acceleration). Inside an edge the states are `v u_i` with zero acceleration, so a ramp
//!    is `v(t) = v_a + (v_b - v_a)(3 x^2 - 2 x^3)`, `x = t / T`, on the straight edge: peak
//!    acceleration `1.5 |v_b - v_a| / T`, position exactly on the edge. Pieces touching a
//!    moving waypoint curve away from the edge. The curve is C^2: position, velocity and
//!    acceleration are continuous, so the LQR tracker sees no steps.
//! 5. *Limits*: every piece's peaks are computed over the whole piece, not sampled: the peak
//!    per-axis `|a_j|` exactly (a cubic per axis: its ends and the roots of the jerk), the peak
//!    `|v|` as a certified upper bound within `1e-6 v_max^2` of `max |v|^2` (Bernstein bounds of
//!    the degree-8 `|v|^2` with branch and bound). A piece over the limit by the ratio
//!    `q = max(v / v_max, sqrt(a / a_max)) > 0.995` lowers the speed caps of its edge's
//!    waypoints by `1.02 q` (speed scaling: velocities scale by `1/q`, accelerations by
//!    `1/q^2`, the shape stays), and the profile is rebuilt. A piece leaving
//!    a moving start (whose speed is fixed) is stretched in time instead.
//!
//! Closed form per piece, linear in the number of waypoints: no global linear system.
//!
//! ## Collision sweep and repair
//! A straight piece (both end states along the edge) lies on its polyline edge, which is
//! collision-free: one exact capsule check. A curved piece is swept with capsules between
//! samples every `h <= 0.05 s`, of radius `robot_radius + safety_margin + sqrt(3) a h^2 / 8`
//! (the chord-to-curve distance bound for the per-axis acceleration `a` over a step `h`, `a`
//! being 1.1 x the exact peak), so the sweep is conservative. Where a piece
//! collides, the edge's midpoint is inserted as a waypoint (edges longer than 5 cm, up to half of
//! `max_insertions`), otherwise the edge's waypoints become stops (which makes the pieces
//! next to them straight); after `max_insertions` repairs the build fails with
//! [`TrajectoryError::Collision`].

use nalgebra::Vector3;

use crate::error::TrajectoryError;
use crate::shortcut::reduce_vertices;
use crate::world::{PlanningWorld, to_glam, to_na};

/// Limits and options for [`Trajectory::new`].
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectorySettings {
    /// Speed limit `|v|` [m/s], > 0.
    pub v_max: f64,
    /// Acceleration limit per world axis `|a_x|, |a_y|, |a_z|` [m/s^2], > 0. The physical
    /// limit is `g tan(tilt bound)`; pass a margin below it.
    pub a_max: f64,
    /// Constant yaw reference \[rad\] (default 0: the nose does not follow the path).
    pub yaw: f64,
    /// Shortest step of the collision sweep of curved pieces \[s\] (default 0.005; the sweep
    /// step is `max(0.05, check_dt)`). The limits are checked exactly, not on a grid.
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
    /// Position \[m\], world frame.
    pub pos: Vector3<f64>,
    /// Velocity [m/s], world frame.
    pub vel: Vector3<f64>,
    /// Acceleration [m/s^2], world frame.
    pub acc: Vector3<f64>,
}

impl StartState {
    /// At rest at `pos` \[m\].
    pub fn at_rest(pos: Vector3<f64>) -> Self {
        Self::moving(pos, Vector3::zeros())
    }

    /// At `pos` \[m\] with velocity `vel` [m/s] and zero acceleration.
    pub fn moving(pos: Vector3<f64>, vel: Vector3<f64>) -> Self {
        Self { pos, vel, acc: Vector3::zeros() }
    }
}

/// One sample of the reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefSample {
    /// Position \[m\], world frame.
    pub pos: Vector3<f64>,
    /// Velocity [m/s], world frame.
    pub vel: Vector3<f64>,
    /// Acceleration [m/s^2], world frame.
    pub acc: Vector3<f64>,
    /// Yaw \[rad\] (constant).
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
    /// Quintic Hermite interpolant from `(p0, v0, a0)` to `(p1, v1, a1)` over `dur` \[s\].
    fn hermite(t0: f64, dur: f64, s0: [Vector3<f64>; 3], s1: [Vector3<f64>; 3]) -> Self {
        let t = dur;
        let (t2, t3) = (t * t, t * t * t);
        let c = std::array::from_fn(|ax| {
            let (p0, v0, a0) = (s0[0][ax], s0[1][ax], s0[2][ax]);
            let (p1, v1, a1) = (s1[0][ax], s1[1][ax], s1[2][ax]);
            let dp = p1 - p0;
            [
                p0,
                v0,
                0.5 * a0,
                (20.0 * dp - (8.0 * v1 + 12.0 * v0) * t - (3.0 * a0 - a1) * t2) / (2.0 * t3),
                (-30.0 * dp + (14.0 * v1 + 16.0 * v0) * t + (3.0 * a0 - 2.0 * a1) * t2) / (2.0 * t3 * t),
                (12.0 * dp - 6.0 * (v1 + v0) * t - (a0 - a1) * t2) / (2.0 * t3 * t2),
            ]
        });
        Self { t0, dur, c }
    }

    fn eval(&self, tau: f64, order: usize) -> Vector3<f64> {
        let row = deriv_row(tau, order);
        Vector3::from_fn(|a, _| (0..6).map(|k| row[k] * self.c[a][k]).sum())
    }
}

impl Poly {
    /// Per-axis lower and upper bounds of the position over `tau` in `[u0, u1]`: the extreme
    /// Bernstein coefficients of the piece restricted there (`tau = u0 + (u1 - u0) x`).
    fn bernstein_range(&self, u0: f64, u1: f64) -> (Vector3<f64>, Vector3<f64>) {
        const BINOM: [[f64; 6]; 6] = [
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [1.0, 1.0, 0.0, 0.0, 0.0, 0.0],
            [1.0, 2.0, 1.0, 0.0, 0.0, 0.0],
            [1.0, 3.0, 3.0, 1.0, 0.0, 0.0],
            [1.0, 4.0, 6.0, 4.0, 1.0, 0.0],
            [1.0, 5.0, 10.0, 10.0, 5.0, 1.0],
        ];
        let h = u1 - u0;
        let (mut lo, mut hi) = (Vector3::zeros(), Vector3::zeros());
        for (ax, c) in self.c.iter().enumerate() {
            // Power coefficients in x.
            let d: [f64; 6] = std::array::from_fn(|m| {
                (m..6).map(|k| c[k] * BINOM[k][m] * u0.powi((k - m) as i32)).sum::<f64>() * h.powi(m as i32)
            });
            let b = (0..6).map(|i| (0..=i).map(|m| BINOM[i][m] / BINOM[5][m] * d[m]).sum::<f64>());
            let (l, u) = b.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, u), v| (l.min(v), u.max(v)));
            lo[ax] = l;
            hi[ax] = u;
        }
        (lo, hi)
    }
}

/// A timed, smooth reference through a path (see the module docs).
///
/// ## Performance note
/// Building is linear in the number of waypoints (no linear system is solved, no grid is
/// sampled for the limits): tens of microseconds for the 3 m paper-maze path in release.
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

const MIN_PIECE_TIME: f64 = 0.02;
const LIMIT_ITERATIONS: usize = 60;
/// Fraction of `v_max` an edge cruises at: below the limit loop's acceptance (0.995), so that a
/// long straight edge is accepted at its cruise speed. At `v_max` itself every cruise was over
/// the limit, and the loop could only shrink the edge's ramps until the whole edge was one slow
/// ramp up and down below `v_max` (a 5.8 m edge at 0.06 m/s^2: twice the cruise time; 5.87 m
/// not at all).
const CRUISE_SHARE: f64 = 0.99;
/// Fraction of `a_max` used by the centripetal acceleration at a waypoint.
const LATERAL_SHARE: f64 = 0.8;
/// Fraction of the per-axis `a_max` used by the ramps along an edge.
const RAMP_SHARE: f64 = 0.9;
/// Turns sharper than this \[rad\] stop the robot at the waypoint.
const STOP_ANGLE: f64 = 100.0 * std::f64::consts::PI / 180.0;
/// Ramp and cruise knots stay this far from the edge ends \[m\] (shorter ramps are merged):
/// a piece leaving a turning waypoint needs room to align with the edge.
const SPLIT_MIN: f64 = 0.12;
/// Longest sweep step on curved pieces \[s\].
const SWEEP_STEP: f64 = 0.05;
/// Longest trajectory considered \[s\].
const MAX_DURATION: f64 = 3600.0;

/// Geometry of a waypoint: unit tangent, curvature [1/m] times unit normal.
#[derive(Clone, Copy)]
struct Knot {
    pos: Vector3<f64>,
    tangent: Vector3<f64>,
    curv: Vector3<f64>,
    /// Speed cap [m/s] (curvature, repairs, limit loop).
    cap: f64,
    /// Whether the edge from this knot is part of the way out of the margin (checked at the
    /// start's own clearance, not the inflation).
    lead: bool,
}

/// One piece, with its edge and whether it lies on the edge.
struct Piece {
    poly: Poly,
    edge: usize,
    straight: bool,
    /// Part of an edge split into ramps / cruise.
    ramp: bool,
    /// Peak per-axis acceleration over the piece [m/s^2] (exact).
    a_peak: f64,
}

fn unit(v: Vector3<f64>) -> Option<Vector3<f64>> {
    let n = v.norm();
    (n > 1e-12).then(|| v / n)
}

fn knots(w: &[Vector3<f64>], s: &TrajectorySettings) -> Vec<Knot> {
    let n = w.len();
    (0..n)
        .map(|i| {
            let mut k =
                Knot { pos: w[i], tangent: Vector3::zeros(), curv: Vector3::zeros(), cap: 0.0, lead: false };
            if i == 0 || i + 1 == n {
                if let Some(u) = unit(if i == 0 { w[(i + 1).min(n - 1)] - w[i] } else { w[i] - w[i - 1] }) {
                    k.tangent = u;
                }
                return k;
            }
            let (d0, d1) = ((w[i] - w[i - 1]).norm(), (w[i + 1] - w[i]).norm());
            let (u0, u1) = ((w[i] - w[i - 1]) / d0, (w[i + 1] - w[i]) / d1);
            let theta = u0.dot(&u1).clamp(-1.0, 1.0).acos();
            if theta > STOP_ANGLE {
                return k;
            }
            k.tangent = unit(u0 + u1).unwrap_or(u1);
            let kappa = theta / d0.min(d1);
            k.cap = s.v_max;
            if let Some(nrm) = unit(u1 - u0) {
                k.curv = nrm * kappa;
                if kappa > 0.0 {
                    k.cap = k.cap.min((LATERAL_SHARE * s.a_max / kappa).sqrt());
                }
            }
            k
        })
        .collect()
}

/// Outward push of the waypoints close to a surface \[m\] before vertex reduction.
const PUSH: f64 = 0.02;

/// Few waypoints with free edges (module docs, step 1): points closer than `PUSH` to a
/// surface are pushed out to clearance `inflation + PUSH` (an arc around a corner becomes
/// a wider concentric arc whose chords stay clear), pushes that break an edge are undone,
/// then greedy vertex reduction.
fn sparse_waypoints(world: &PlanningWorld, w: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
    let orig: Vec<_> = w.iter().map(to_glam).collect();
    let mut q = orig.clone();
    let want = world.inflation() + PUSH;
    for i in 1..q.len().saturating_sub(1) {
        if let Some((c, dir)) = world.nearest_surface(q[i])
            && c < want
        {
            q[i] += dir * (want - c);
        }
    }
    loop {
        let bad: Vec<usize> = (0..q.len() - 1).filter(|&i| !world.segment_valid(q[i], q[i + 1])).collect();
        if bad.is_empty() {
            break;
        }
        for i in bad {
            q[i] = orig[i];
            q[i + 1] = orig[i + 1];
        }
    }
    // The trajectory keeps no check statistics.
    reduce_vertices(world, &q, &mut 0).into_iter().map(to_na).collect()
}

/// Backward / forward speed passes (module docs, step 3). `v0` is the fixed start speed.
fn speed_profile(k: &[Knot], ramp: &[f64], v0: f64, s: &TrajectorySettings) -> Vec<f64> {
    let n = k.len();
    let acc: Vec<f64> = k.windows(2).zip(ramp).map(|(e, r)| r * edge_acc(e[1].pos - e[0].pos, s)).collect();
    let len: Vec<f64> = k.windows(2).map(|e| (e[1].pos - e[0].pos).norm()).collect();
    let mut v: Vec<f64> = k.iter().map(|q| q.cap).collect();
    v[0] = v0;
    v[n - 1] = 0.0;
    for i in (0..n - 1).rev() {
        let reach = (v[i + 1] * v[i + 1] + len[i] * acc[i] / 0.75).sqrt();
        if i > 0 {
            v[i] = v[i].min(reach);
        }
    }
    for i in 0..n - 1 {
        let reach = (v[i] * v[i] + len[i] * acc[i] / 0.75).sqrt();
        v[i + 1] = v[i + 1].min(reach);
    }
    v
}

/// Acceleration available along the direction `d` within the per-axis limit [m/s^2].
fn edge_acc(d: Vector3<f64>, s: &TrajectorySettings) -> f64 {
    let m = d.amax() / d.norm().max(1e-12);
    RAMP_SHARE * s.a_max / m.max(1e-3)
}

/// Limit ratio `max(v_peak / v_max, sqrt(a_peak / a_max))` of a polynomial, and its peak
/// per-axis acceleration [m/s^2] (both peaks over the whole piece, see [`Poly::peak_acc`] and
/// [`Poly::peak_speed_sq`]).
fn ratio(p: &Poly, s: &TrajectorySettings) -> (f64, f64) {
    let ap = p.peak_acc();
    let vp = p.peak_speed_sq(SPEED_TOL * s.v_max * s.v_max);
    ((vp.sqrt() / s.v_max).max((ap / s.a_max).sqrt()), ap)
}

/// Absolute tolerance of the certified peak speed, relative to `v_max^2`.
const SPEED_TOL: f64 = 1e-6;
/// Deepest bisection of the peak-speed search (intervals of `dur / 2^24`).
const SPEED_DEPTH: u32 = 24;

/// Bernstein coefficients of a degree-8 polynomial on `[0, 1]` from its power coefficients.
fn bernstein8(a: &[f64; 9]) -> [f64; 9] {
    const BINOM: [[f64; 9]; 9] = {
        let mut c = [[0.0; 9]; 9];
        let mut n = 0;
        while n < 9 {
            c[n][0] = 1.0;
            let mut k = 1;
            while k <= n {
                c[n][k] = c[n - 1][k - 1] + if k < n { c[n - 1][k] } else { 0.0 };
                k += 1;
            }
            n += 1;
        }
        c
    };
    std::array::from_fn(|i| (0..=i).map(|k| BINOM[i][k] / BINOM[8][k] * a[k]).sum())
}

/// De Casteljau split of Bernstein coefficients at the middle: (left, right) halves.
fn split8(b: &[f64; 9]) -> ([f64; 9], [f64; 9]) {
    let mut w = *b;
    let (mut l, mut r) = ([0.0; 9], [0.0; 9]);
    for j in 0..9 {
        l[j] = w[0];
        r[8 - j] = w[8 - j];
        for i in 0..8 - j {
            w[i] = 0.5 * (w[i] + w[i + 1]);
        }
    }
    (l, r)
}

impl Poly {
    /// Peak per-axis acceleration `max_j max_tau |a_j(tau)|` [m/s^2], exact: per axis the
    /// acceleration is a cubic, whose extrema are at the ends and at the real roots of the
    /// jerk (a quadratic) inside the piece.
    fn peak_acc(&self) -> f64 {
        let mut peak = 0.0f64;
        for c in &self.c {
            let acc = |t: f64| 2.0 * c[2] + t * (6.0 * c[3] + t * (12.0 * c[4] + t * 20.0 * c[5]));
            peak = peak.max(acc(0.0).abs()).max(acc(self.dur).abs());
            // Jerk: qa t^2 + qb t + qc.
            let (qa, qb, qc) = (60.0 * c[5], 24.0 * c[4], 6.0 * c[3]);
            let mut roots = [f64::NAN; 2];
            if qa.abs() <= 1e-12 * (qb.abs() + qc.abs()) {
                if qb != 0.0 {
                    roots[0] = -qc / qb;
                }
            } else {
                let disc = qb * qb - 4.0 * qa * qc;
                if disc >= 0.0 {
                    // Stable form: no cancellation between -qb and the root of disc.
                    let h = -0.5 * (qb + qb.signum() * disc.sqrt());
                    roots[0] = h / qa;
                    if h != 0.0 {
                        roots[1] = qc / h;
                    }
                }
            }
            for t in roots {
                if t > 0.0 && t < self.dur {
                    peak = peak.max(acc(t).abs());
                }
            }
        }
        peak
    }

    /// Certified upper bound on the peak squared speed `max_tau |v(tau)|^2` [m^2/s^2], at most
    /// `tol` above it: `|v|^2` is a degree-8 polynomial; its Bernstein coefficients on an
    /// interval bound it there (and equal it at the ends), so a branch and bound by midpoint
    /// subdivision discards every interval whose bound is within `tol` of the best value seen.
    fn peak_speed_sq(&self, tol: f64) -> f64 {
        // Velocity per axis in x = tau / dur: sum_m (m + 1) c_{m+1} dur^m x^m.
        let mut pw = [0.0; 9];
        for c in &self.c {
            let mut d = 1.0;
            let mut b = [0.0; 5];
            for (m, bm) in b.iter_mut().enumerate() {
                *bm = (m + 1) as f64 * c[m + 1] * d;
                d *= self.dur;
            }
            for (m, bm) in b.iter().enumerate() {
                for (l, bl) in b.iter().enumerate() {
                    pw[m + l] += bm * bl;
                }
            }
        }
        let root = bernstein8(&pw);
        let mut lo = root[0].max(root[8]);
        let mut hi = f64::NEG_INFINITY;
        let mut stack = [([0.0; 9], 0u32); SPEED_DEPTH as usize + 2];
        stack[0] = (root, 0);
        let mut n = 1;
        while n > 0 {
            n -= 1;
            let (b, depth) = stack[n];
            let ub = b.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if ub <= lo + tol {
                continue;
            }
            if depth == SPEED_DEPTH {
                hi = hi.max(ub);
                continue;
            }
            let (l, r) = split8(&b);
            lo = lo.max(l[8]);
            stack[n] = (r, depth + 1);
            stack[n + 1] = (l, depth + 1);
            n += 2;
        }
        (lo + tol).max(hi)
    }
}

impl Trajectory {
    /// Builds a trajectory from `start` through `path` \[m\] (world frame) ending at rest at the
    /// last point, within `settings`' limits and collision-free in `world`.
    ///
    /// `path[0]` may equal `start.pos` (it is then skipped); otherwise `start.pos` is joined
    /// to it. Every polyline edge (from `start.pos` on) must be collision-free. The curve
    /// passes through a subset of the path's points (greedy vertex reduction, module docs)
    /// plus any waypoints inserted by collision repair ([`Trajectory::waypoints`]).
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
        // A start inside the margin (the filter may let the drone hold closer to a surface than
        // the planner plans): the edges up to the first admissible point are its way out (see
        // `PlanningWorld::escape_from_margin`), and the curve along them is checked against the
        // vehicle's own radius: a moving start may have to brake towards the surface first.
        let (lead, lead_radius) = if world.is_point_valid(w[0]).is_ok() {
            (0, world.inflation())
        } else {
            let d0 = world.clearance(to_glam(&w[0]));
            if d0.is_nan() || d0 <= world.robot_radius() {
                let reason = format!(
                    "the start is {d0:.4} m from a surface, within the vehicle's radius {} m",
                    world.robot_radius()
                );
                return Err(TrajectoryError::Collision { t: 0.0, position: w[0].into(), reason });
            }
            let first_free = w.iter().position(|p| world.is_point_valid(*p).is_ok()).unwrap_or(w.len() - 1);
            (first_free, world.robot_radius())
        };
        let edge_radius = |i: usize| if i < lead { lead_radius } else { world.inflation() };
        if let Some(i) =
            (0..w.len() - 1).find(|&i| !world.is_segment_valid_radius(w[i], w[i + 1], edge_radius(i)))
        {
            let reason = match world.is_point_valid(w[i + 1]).and(world.is_point_valid(w[i])) {
                Err(r) => r.to_string(),
                Ok(()) => "path edge collides".to_owned(),
            };
            return Err(TrajectoryError::Collision { t: 0.0, position: w[i].into(), reason });
        }
        let end = w[w.len() - 1];
        let moving = start.vel.norm() > 0.0 || start.acc.norm() > 0.0;
        if w.len() == 1 {
            if !moving {
                return Ok(Self { polys: Vec::new(), waypoints: w, end, yaw: s.yaw });
            }
            // Moving at the goal: a stop-and-return piece.
            w.push(end);
        } else {
            let rest = sparse_waypoints(world, &w[lead..]);
            w.truncate(lead);
            w.extend(rest);
        }
        let mut k = knots(&w, s);
        for q in &mut k[..lead] {
            q.lead = true;
        }
        let mut stretch0 = 1.0;
        let mut repairs = 0;
        loop {
            let pieces = Self::fit_limits(&mut k, start, &mut stretch0, s)?;
            match Self::sweep(world, &pieces, &k, lead_radius, s) {
                None => {
                    let polys = pieces.into_iter().map(|p| p.poly).collect();
                    let waypoints = k.iter().map(|q| q.pos).collect();
                    return Ok(Self { polys, waypoints, end, yaw: s.yaw });
                }
                Some((e, t, pos)) => {
                    if repairs >= s.max_insertions {
                        let reason = match world.is_point_valid(pos) {
                            Err(r) => r.to_string(),
                            Ok(()) => "swept sphere collides between samples".to_owned(),
                        };
                        return Err(TrajectoryError::Collision { t, position: pos.into(), reason });
                    }
                    repairs += 1;
                    let (a, b) = (k[e].pos, k[e + 1].pos);
                    let stopped = k[e].cap == 0.0 && k[e + 1].cap == 0.0;
                    if (b - a).norm() > 0.05 && repairs <= s.max_insertions / 2 || stopped {
                        let mut mid = Knot { pos: (a + b) * 0.5, ..k[e] };
                        mid.tangent = unit(b - a).unwrap_or(k[e].tangent);
                        mid.curv = Vector3::zeros();
                        mid.cap = s.v_max.min(k[e].cap.max(k[e + 1].cap));
                        k.insert(e + 1, mid);
                        if stopped {
                            k[e + 1].cap = 0.0;
                        }
                    } else {
                        k[e].cap = 0.0;
                        k[e + 1].cap = 0.0;
                    }
                }
            }
        }
    }

    /// The pieces of the current profile (module docs, step 4).
    fn pieces(
        k: &[Knot],
        v: &[f64],
        ramp: &[f64],
        start: &StartState,
        stretch0: f64,
        s: &TrajectorySettings,
    ) -> Vec<Piece> {
        let state = |i: usize| -> [Vector3<f64>; 3] {
            if i == 0 {
                [k[0].pos, start.vel, start.acc]
            } else {
                [k[i].pos, k[i].tangent * v[i], k[i].curv * (v[i] * v[i])]
            }
        };
        let mut out = Vec::with_capacity(k.len() * 2);
        let mut t0 = 0.0;
        for e in 0..k.len() - 1 {
            let (a, b) = (k[e].pos, k[e + 1].pos);
            let d = (b - a).norm();
            let u = if d > 0.0 { (b - a) / d } else { Vector3::zeros() };
            let (v0, v1) = (v[e], v[e + 1]);
            let acc = ramp[e] * edge_acc(b - a, s);
            let vc = (CRUISE_SHARE * s.v_max)
                .min(((d * acc / 0.75 + v0 * v0 + v1 * v1) * 0.5).sqrt())
                .max(v0.max(v1));
            let up = 0.75 * (vc * vc - v0 * v0) / acc;
            let down = 0.75 * (vc * vc - v1 * v1) / acc;
            let along_edge = |st: &[Vector3<f64>; 3]| {
                st[1].cross(&u).norm() < 1e-12 && st[1].dot(&u) >= 0.0 && st[2].norm() < 1e-12
            };
            // A piece leaving (reaching) a turning waypoint needs room to align with the edge.
            let (st_a, st_b) = (state(e), state(e + 1));
            let lead_a = if along_edge(&st_a) { 0.0 } else { SPLIT_MIN };
            let lead_b = if along_edge(&st_b) { 0.0 } else { SPLIT_MIN };
            let fits = |x: f64| x > lead_a.max(1e-9) && x < d - lead_b.max(1e-9);
            // Knots along the edge: (arc position [m], speed [m/s]).
            let mut along = vec![(0.0, v0)];
            if up + down >= d - 1e-9 {
                if fits(up) && vc > v0.max(v1) {
                    along.push((up, vc));
                }
            } else {
                if fits(up) && up > 1e-3 {
                    along.push((up, vc));
                }
                if fits(d - down) && down > 1e-3 {
                    along.push((d - down, vc));
                }
            }
            along.push((d, v1));
            let m = along.len();
            for j in 0..m - 1 {
                let ((sa, va), (sb, vb)) = (along[j], along[j + 1]);
                let s0 = if j == 0 { st_a } else { [a + u * sa, u * va, Vector3::zeros()] };
                let s1 = if j + 2 == m { st_b } else { [a + u * sb, u * vb, Vector3::zeros()] };
                let mut dur = if va + vb > 0.0 { 2.0 * (sb - sa) / (va + vb) } else { 0.0 };
                let fixed_start = e == 0 && j == 0;
                if fixed_start {
                    dur *= stretch0;
                }
                dur = dur.max(MIN_PIECE_TIME * if fixed_start { stretch0 } else { 1.0 });
                let straight = d > 0.0 && along_edge(&s0) && along_edge(&s1);
                let poly = Poly::hermite(t0, dur, s0, s1);
                t0 += dur;
                out.push(Piece { poly, edge: e, straight, ramp: m > 2, a_peak: 0.0 });
            }
        }
        out
    }

    /// Speed-cap iteration until every piece is within the limits (module docs, step 5).
    fn fit_limits(
        k: &mut [Knot],
        start: &StartState,
        stretch0: &mut f64,
        s: &TrajectorySettings,
    ) -> Result<Vec<Piece>, TrajectoryError> {
        let v0 = start.vel.norm();
        let mut ramp = vec![1.0; k.len() - 1];
        for it in 0..LIMIT_ITERATIONS {
            if it == LIMIT_ITERATIONS / 2 {
                // Fallback: stop at every waypoint; every piece but one leaving a moving start
                // is then a straight ramp, within the limits by construction.
                k.iter_mut().for_each(|q| q.cap = 0.0);
            }
            let v = speed_profile(k, &ramp, v0, s);
            let mut pieces = Self::pieces(k, &v, &ramp, start, *stretch0, s);
            let mut ok = true;
            for p in &mut pieces {
                let (q, a_peak) = ratio(&p.poly, s);
                p.a_peak = a_peak;
                if q <= 0.995 {
                    continue;
                }
                ok = false;
                let f = 1.0 / (1.02 * q);
                let e = p.edge;
                if e == 0 && v0 > 0.0 && p.poly.t0 == 0.0 {
                    *stretch0 *= 1.05 * q.sqrt().min(1.5);
                }
                if p.ramp {
                    ramp[e] = (ramp[e] * f * f).max(0.05);
                }
                k[e].cap = k[e].cap.min(v[e] * f);
                k[e + 1].cap = k[e + 1].cap.min(v[e + 1] * f);
            }
            let total = pieces.last().map_or(0.0, |p| p.poly.t0 + p.poly.dur);
            if total > MAX_DURATION {
                return Err(TrajectoryError::LimitsNotMet { iterations: it + 1, duration_capped: true });
            }
            if ok {
                return Ok(pieces);
            }
        }
        Err(TrajectoryError::LimitsNotMet { iterations: LIMIT_ITERATIONS, duration_capped: false })
    }

    /// Edge, time and position of the first collision of the conservative sweep, if any.
    fn sweep(
        world: &PlanningWorld,
        pieces: &[Piece],
        knots: &[Knot],
        lead_radius: f64,
        s: &TrajectorySettings,
    ) -> Option<(usize, f64, Vector3<f64>)> {
        for pc in pieces {
            let p = &pc.poly;
            let clearance = if knots[pc.edge].lead { lead_radius } else { world.inflation() };
            if pc.straight {
                let (a, b) = (p.eval(0.0, 0), p.eval(p.dur, 0));
                if !world.segment_valid_radius(to_glam(&a), to_glam(&b), clearance) {
                    return Some((pc.edge, p.t0, a));
                }
                continue;
            }
            let a = 1.1 * pc.a_peak + 1e-6;
            let n = ((p.dur / SWEEP_STEP.max(s.check_dt)).ceil() as usize).max(2);
            let h = p.dur / n as f64;
            let radius = clearance + 3f64.sqrt() * a * h * h / 8.0;
            let mut prev = p.eval(0.0, 0);
            for j in 1..=n {
                let tau = h * j as f64;
                let cur = p.eval(tau, 0);
                if !world.segment_valid_radius(to_glam(&prev), to_glam(&cur), radius) {
                    return Some((pc.edge, p.t0 + tau, cur));
                }
                prev = cur;
            }
        }
        None
    }

    /// Total duration \[s\]; 0 for a trajectory that stays at its only point.
    pub fn duration(&self) -> f64 {
        self.polys.last().map_or(0.0, |p| p.t0 + p.dur)
    }

    /// Waypoints the curve interpolates \[m\], including those inserted by collision repair.
    pub fn waypoints(&self) -> &[Vector3<f64>] {
        &self.waypoints
    }

    /// The smallest box the Bernstein bounds give for the positions over `[t0, t1]` \[s\] from
    /// the start (the hold before 0 and after [`Trajectory::duration`] included): it holds
    /// every position of the interval, and tends to their exact hull as the interval shrinks
    /// (the convex-hull property of a quintic's Bernstein coefficients on each piece's part).
    pub fn position_hull(&self, t0: f64, t1: f64) -> safeflight_free_space::Aabb {
        let (t0, t1) = (t0.min(t1), t0.max(t1));
        let mut hull =
            safeflight_free_space::Aabb::point(&self.sample(t0).pos).including(&self.sample(t1).pos);
        if self.polys.is_empty() || t1 <= 0.0 || t0 >= self.duration() {
            return hull;
        }
        let first = self.polys.partition_point(|p| p.t0 + p.dur <= t0.max(0.0));
        for p in self.polys[first..].iter().take_while(|p| p.t0 < t1) {
            let (u0, u1) = ((t0 - p.t0).max(0.0), (t1 - p.t0).min(p.dur));
            if u1 > u0 {
                let (lo, hi) = p.bernstein_range(u0, u1);
                hull = hull.including(&lo).including(&hi);
            }
        }
        hull
    }

    /// The reference at time `t` \[s\] from the start. Before 0 it holds the start sample;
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

#[cfg(test)]
mod peak_tests {
    use super::*;

    /// Pieces with curved, overshooting and degenerate shapes.
    fn fixtures() -> Vec<Poly> {
        let v = Vector3::new;
        let z = Vector3::zeros();
        vec![
            Poly::hermite(0.0, 1.3, [z, v(0.4, 0.1, -0.2), v(0.8, 0.2, 0.4)], [v(0.3, 0.2, 0.1), z, z]),
            Poly::hermite(
                0.0,
                2.5,
                [z, v(0.44, 0.11, 0.14), v(0.25, 0.04, 0.08)],
                [v(0.52, 0.13, 0.17), z, z],
            ),
            Poly::hermite(
                0.0,
                0.7,
                [z, v(0.3, 0.0, 0.0), z],
                [v(0.5, 0.4, 0.0), v(0.0, 0.3, 0.0), v(-0.2, 0.1, 0.0)],
            ),
            Poly::hermite(0.0, 0.9, [z, v(0.3, 0.0, 0.0), z], [v(0.27, 0.0, 0.0), v(0.3, 0.0, 0.0), z]),
            Poly::hermite(0.0, 0.02, [z, z, z], [z, z, z]),
            Poly::hermite(0.0, 40.0, [z, v(0.1, -0.3, 0.2), v(0.5, 0.0, -0.3)], [v(0.1, 0.0, 0.0), z, z]),
        ]
    }

    /// Dense-grid peaks: (max |v|^2, max per-axis |a|).
    fn sampled(p: &Poly) -> (f64, f64) {
        let n = 200_000;
        (0..=n).fold((0.0f64, 0.0f64), |(v, a), k| {
            let tau = p.dur * k as f64 / n as f64;
            let (vel, acc) = (p.eval(tau, 1), p.eval(tau, 2));
            (v.max(vel.norm_squared()), a.max(acc.amax()))
        })
    }

    #[test]
    fn exact_peaks_bound_and_match_dense_sampling() {
        for (i, p) in fixtures().iter().enumerate() {
            let (v_grid, a_grid) = sampled(p);
            let a = p.peak_acc();
            let tol = 1e-6;
            let v = p.peak_speed_sq(tol);
            // Upper bounds of the true peaks, close to the dense grid's lower bounds.
            assert!(a >= a_grid - 1e-12 && a <= a_grid * (1.0 + 1e-6) + 1e-12, "piece {i}: {a} vs {a_grid}");
            assert!(v >= v_grid - 1e-12 && v <= v_grid + 2.0 * tol, "piece {i}: {v} vs {v_grid}");
        }
    }
}
