//! Moving obstacles in closed loop on the nominal plant: a box that comes at a hovering drone,
//! a door that slides across the way, and two filters that keep their drones apart. Every
//! check of the gap uses the obstacles' true motion, computed here independently of the
//! filter's predictions.

mod common;

use common::{DT, controller_gain, hover_at, lqr_input, model, plant_step, space_with};
use nalgebra::Vector3;
use safeflight_filter::{Aabb, FilterRequest, FilterSettings, MovingObstacles, PredictiveFilter};
use safeflight_vehicle::{State, StateExt};

/// A box moving in x with constant speed, reflected between two centre limits: its true
/// centre at time `t`, and its hull over a window (exact for a reflected linear motion).
#[derive(Debug, Clone)]
struct BouncingBox {
    start: Vector3<f64>,
    half: Vector3<f64>,
    speed: f64,
    lo: f64,
    hi: f64,
    now: f64,
}

impl BouncingBox {
    fn x_at(&self, t: f64) -> f64 {
        let w = self.hi - self.lo;
        let u = (self.start.x - self.lo + self.speed * t).rem_euclid(2.0 * w);
        self.lo + if u <= w { u } else { 2.0 * w - u }
    }

    fn aabb_at(&self, t: f64) -> Aabb {
        let mut c = self.start;
        c.x = self.x_at(t);
        Aabb::from_center_half_extents(&c, &self.half)
    }
}

impl MovingObstacles for BouncingBox {
    fn count(&self) -> usize {
        1
    }
    fn swept(&self, _: usize, t0: f64, t1: f64) -> Aabb {
        let (a, b) = (self.now + t0, self.now + t1);
        // Dense samples plus the turning points: exact up to the sample spacing, covered by a
        // small growth (speed x spacing).
        let n = 200;
        let span = if b.is_finite() { b - a } else { 2.0 * (self.hi - self.lo) / self.speed };
        let mut hull = self.aabb_at(a);
        for k in 1..=n {
            let bx = self.aabb_at(a + span * k as f64 / n as f64);
            hull = hull.including(&bx.min).including(&bx.max);
        }
        hull.inflated(self.speed * span / n as f64)
    }
}

/// A box coming along x at 0.25 m/s at a drone hovering at (0, 0, 1) and turning back with its
/// near face at x = 0.02: 5 cm inside the sphere of a drone that stays where it hovers.
fn box_coming_at_the_hover_point() -> BouncingBox {
    BouncingBox {
        start: Vector3::new(1.2, 0.0, 1.0),
        half: Vector3::new(0.1, 0.3, 0.3),
        speed: -0.25,
        lo: 0.12,
        hi: 1.2,
        now: 0.0,
    }
}

/// The gap between a sphere of `r` at `p` and the box `b` \[m\].
fn gap(b: &Aabb, p: &Vector3<f64>, r: f64) -> f64 {
    b.distance(p) - r
}

/// A box comes at a hovering drone along x and turns back 5 cm in front of where the drone
/// hovers: the filter moves the drone out of its way, every applied step is certified, and the
/// true gap never closes.
#[test]
fn a_drone_backs_away_from_a_box_that_comes_at_it() {
    let model = model();
    let k = controller_gain(&model);
    let mut filter = PredictiveFilter::new(model.clone(), FilterSettings::default()).unwrap();
    let space = space_with(&[]);
    let r = model.params.collision_radius_m;
    let hover = hover_at(Vector3::new(0.0, 0.0, 1.0));
    let mut bx = box_coming_at_the_hover_point();
    let mut x = hover;
    let (mut min_gap, mut interventions, mut min_x) = (f64::INFINITY, 0, f64::INFINITY);
    for step in 0..500 {
        bx.now = step as f64 * DT;
        let u_des = lqr_input(&model, &k, &x, &hover);
        let out = filter.step(&FilterRequest {
            state: &x,
            u_des: &u_des,
            reference: &hover,
            free_space: &space,
            moving: Some(&bx),
        });
        assert!(out.status.is_certified() || out.fallback.is_some(), "step {step}: {:?}", out.status);
        assert!(out.fallback.is_none(), "step {step}: fell back ({:?})", out.status);
        interventions += usize::from(out.intervened);
        // Between two steps, at ten points.
        for s in 0..10 {
            let t = bx.now + DT * s as f64 / 10.0;
            min_gap = min_gap.min(gap(&bx.aabb_at(t), &x.position(), r));
        }
        x = plant_step(&model, &x, &out.u_safe, &[0.0; 6]);
        min_x = min_x.min(x[0]);
    }
    assert!(interventions > 10, "the filter had to move the drone: {interventions} interventions");
    assert!(min_x < -0.02, "the drone backed away: min x {min_x}");
    assert!(min_gap > 0.0, "the box touched the drone: gap {min_gap}");
}

/// Without the box in the request the same run hits it: the test above is not vacuous.
#[test]
fn a_filter_that_does_not_know_the_box_lets_it_hit() {
    let model = model();
    let k = controller_gain(&model);
    let mut filter = PredictiveFilter::new(model.clone(), FilterSettings::default()).unwrap();
    let space = space_with(&[]);
    let r = model.params.collision_radius_m;
    let hover = hover_at(Vector3::new(0.0, 0.0, 1.0));
    let bx = box_coming_at_the_hover_point();
    let mut x = hover;
    let mut min_gap = f64::INFINITY;
    for step in 0..500 {
        let t = step as f64 * DT;
        let u_des = lqr_input(&model, &k, &x, &hover);
        let out = filter.step(&FilterRequest::new(&x, &u_des, &hover, &space));
        min_gap = min_gap.min(gap(&bx.aabb_at(t), &x.position(), r));
        x = plant_step(&model, &x, &out.u_safe, &[0.0; 6]);
    }
    assert!(min_gap < 0.0, "the box reaches the hover point: gap {min_gap}");
}

/// Two drones, each holding its plan as a box track: the second filter keeps off the first
/// drone's certified plan, so two crossing drones pass each other.
#[derive(Debug)]
struct PlanOf(Vec<Vector3<f64>>, Vec<Vector3<f64>>);

impl MovingObstacles for PlanOf {
    fn count(&self) -> usize {
        1
    }
    fn swept(&self, _: usize, t0: f64, t1: f64) -> Aabb {
        let last = self.0.len() - 1;
        let k0 = ((t0 / DT + 1e-9).floor() as usize).min(last);
        let k1 = if t1.is_finite() { ((t1 / DT - 1e-9).ceil() as usize).min(last) } else { last };
        (k0..=k1).fold(Aabb::point(&self.0[k0]), |h, k| {
            let b = Aabb::from_center_half_extents(&self.0[k], &self.1[k]);
            h.including(&b.min).including(&b.max)
        })
    }
}

#[test]
fn two_filters_keep_crossing_drones_apart() {
    let model = model();
    let k = controller_gain(&model);
    let r = model.params.collision_radius_m;
    let space = space_with(&[]);
    let mut filters: Vec<PredictiveFilter> =
        (0..2).map(|_| PredictiveFilter::new(model.clone(), FilterSettings::default()).unwrap()).collect();
    let mut xs = [hover_at(Vector3::new(-0.8, 0.0, 1.0)), hover_at(Vector3::new(0.0, -0.8, 1.0))];
    let goals = [Vector3::new(0.8, 0.0, 1.0), Vector3::new(0.0, 0.8, 1.0)];
    // A reference moving at 0.3 m/s from start to goal: they meet at the origin at the same
    // time.
    let reference = |i: usize, t: f64| -> State {
        let start = if i == 0 { Vector3::new(-0.8, 0.0, 1.0) } else { Vector3::new(0.0, -0.8, 1.0) };
        let s = (0.3 * t / 1.6).min(1.0);
        hover_at(start + (goals[i] - start) * s)
    };
    let hold = |x: &State, f: &PredictiveFilter| {
        let widest = f.position_tube().iter().fold(Vector3::zeros(), |m: Vector3<f64>, t| m.sup(t));
        PlanOf(vec![x.position()], vec![widest.add_scalar(r)])
    };
    let mut tracks = [hold(&xs[0], &filters[0]), hold(&xs[1], &filters[1])];
    let mut min_dist = f64::INFINITY;
    for step in 0..400 {
        let t = step as f64 * DT;
        for i in 0..2 {
            let x_ref = reference(i, t);
            let u_des = lqr_input(&model, &k, &xs[i], &x_ref);
            let other = &tracks[1 - i];
            let out = filters[i].step(&FilterRequest {
                state: &xs[i],
                u_des: &u_des,
                reference: &x_ref,
                free_space: &space,
                moving: Some(other),
            });
            assert!(out.fallback.is_none() || filters[i].has_certified_plan(), "drone {i} step {step}");
            let tube = filters[i].position_tube();
            let plan: Vec<_> = out.predicted.iter().map(|s| s.position()).collect();
            let extent: Vec<_> = tube[..plan.len()].iter().map(|t| t.add_scalar(r)).collect();
            tracks[i] = PlanOf(plan, extent);
            xs[i] = plant_step(&model, &xs[i], &out.u_safe, &[0.0; 6]);
        }
        // Drone 0's track is this step's (shifted by one for the next step's drone 0); drop
        // its first point so that index 0 is the next step.
        for tr in tracks.iter_mut() {
            if tr.0.len() > 1 {
                tr.0.remove(0);
                tr.1.remove(0);
            }
        }
        min_dist = min_dist.min((xs[0].position() - xs[1].position()).norm());
    }
    assert!(min_dist > 2.0 * r, "the drones touched: centre distance {min_dist}");
    assert!((xs[0].position() - goals[0]).norm() < 0.1, "drone 0 reached its goal: {:?}", xs[0].position());
    assert!((xs[1].position() - goals[1]).norm() < 0.1, "drone 1 reached its goal: {:?}", xs[1].position());
}
