//! What one drone's filter is told about everything else that moves (pure, no ECS): the
//! scripted boxes' predictions and the other drones' plans, as one
//! [`safeflight_filter::MovingObstacles`].
//!
//! # Other drones, and why the applied inputs are jointly safe
//! The drones' filters run one after the other, in the order of `Drone::index` (the priority).
//! Drone `i` keeps its plan off
//! - the plans already certified (or fallen back to) in this step by the drones before it, and
//! - the plans of the drones after it from the previous step, shifted by one step,
//!
//! each drone's plan taken as a sphere of its collision radius, grown by its disturbance tube at
//! each plan step (and by its terminal law's excursion at the end, where it holds the plan's
//! last point forever: the backup's hover hold). The pairwise claim at the end of every step:
//! *every two drones' applied plans keep their spheres apart at every time.* It holds by
//! induction. Take drones `a` before `b`. At this step `b` either certifies a new plan, checked
//! against `a`'s final plan of this step, or falls back to its previous plan shifted, which is
//! what `a` was checked against; `a`'s final plan is either new (checked against `b`'s shifted
//! previous plan) or `a`'s own previous plan shifted, which by the claim of the previous step
//! kept off `b`'s previous plan. Either way the two applied plans were checked against each
//! other. At the first step nobody has a plan: a drone without one is taken as holding its
//! current position (drones start at rest).
//!
//! It assumes what each filter's own certificate assumes (the model and the disturbance box),
//! that every drone is filtered by the same rule, at the same rate, in the same order, and that
//! the plans are shared without loss or delay (one process here; a radio link would add its
//! latency to the shift). A drone stopped by a collision is taken as fixed where it is.

use nalgebra::Vector3;
use safeflight_core::ObstaclePrediction;
use safeflight_filter::{Aabb, MovingObstacles};
use safeflight_free_space::MovingBox;

/// One moving box as the filters predict it this step.
#[derive(Clone, Debug)]
pub struct BoxForecast {
    /// The box and its script.
    pub script: MovingBox,
    /// How it is predicted.
    pub prediction: ObstaclePrediction,
    /// Observed centre now \[m\] and observed velocity \[m/s\] (for the constant-velocity
    /// predictor: the last step's displacement over `dt`).
    pub observed: (Vector3<f64>, Vector3<f64>),
}

impl BoxForecast {
    /// The box at every time of `[now + t0, now + t1]` \[s\] as predicted.
    fn swept(&self, now_s: f64, t0: f64, t1: f64) -> Aabb {
        let half = Vector3::from(self.script.half_extents);
        match self.prediction {
            ObstaclePrediction::Script => self.script.swept(now_s + t0, now_s + t1),
            ObstaclePrediction::ConstantVelocity { accel_bound_mps2 } => {
                let (p, v) = self.observed;
                let error = 0.5 * accel_bound_mps2 * t1 * t1;
                let hull = Aabb::point(&(p + v * t0)).including(&(p + v * t1));
                hull.grown(&half.add_scalar(error))
            }
        }
    }
}

/// How wrong the constant-velocity forecasts were: each step, the forecast made `lag` steps
/// ago for now against where the box is, per box (scripted boxes are exact and not audited).
#[derive(Clone, Debug, Default)]
pub struct ForecastAudit {
    /// Per box (in forecast order): the last `lag + 1` observations `(centre, velocity)`.
    history: Vec<std::collections::VecDeque<(Vector3<f64>, Vector3<f64>)>>,
    /// Per box: the largest error seen \[m\] and whether it ever exceeded its bound.
    pub worst: Vec<(f64, bool)>,
}

/// One box's forecast that missed: its error beyond the bound it assumed.
#[derive(Clone, Debug, PartialEq)]
pub struct ForecastMiss {
    /// The box's name.
    pub name: String,
    /// How far ahead the forecast looked \[s\].
    pub ahead_s: f64,
    /// Distance between the forecast centre and the true one \[m\].
    pub error_m: f64,
    /// The error bound the forecast assumed, `0.5 a ahead^2` \[m\].
    pub bound_m: f64,
}

impl ForecastAudit {
    /// Adds this step's forecasts; returns the boxes whose forecast of `lag` steps of `dt_s`
    /// ago missed now by more than its bound, the first time each does.
    pub fn record(&mut self, forecasts: &[BoxForecast], lag: usize, dt_s: f64) -> Vec<ForecastMiss> {
        self.history.resize_with(forecasts.len(), Default::default);
        self.worst.resize(forecasts.len(), (0.0, false));
        let mut misses = Vec::new();
        for (k, f) in forecasts.iter().enumerate() {
            let ObstaclePrediction::ConstantVelocity { accel_bound_mps2 } = f.prediction else { continue };
            let h = &mut self.history[k];
            h.push_back(f.observed);
            if h.len() > lag + 1 {
                h.pop_front();
            }
            if h.len() < lag + 1 {
                continue;
            }
            let ahead_s = lag as f64 * dt_s;
            let (p, v) = h[0];
            let error_m = (p + v * ahead_s - f.observed.0).norm();
            let bound_m = 0.5 * accel_bound_mps2 * ahead_s * ahead_s;
            let worst = &mut self.worst[k];
            worst.0 = worst.0.max(error_m);
            if error_m > bound_m + 1e-9 && !worst.1 {
                worst.1 = true;
                misses.push(ForecastMiss { name: f.script.name.clone(), ahead_s, error_m, bound_m });
            }
        }
        misses
    }
}

/// A drone's plan as the others see it: positions at the plan's steps and how far the drone may
/// be from each (its radius plus its tube there).
///
/// ## Performance note
/// Every other drone's filter asks for the track's reach (the box holding it from now on) each
/// step, so the box from every step to the end is kept ([`Self::reach`] is one look-up): a new
/// plan costs one pass over its steps when it is published, not one per neighbour and step.
#[derive(Clone, Debug, Default)]
pub struct PlanTrack {
    /// Plan positions \[m\]; `positions[offset]` is now, one entry per `dt` after it.
    positions: Vec<Vector3<f64>>,
    /// Per-axis half size of the drone around each position \[m\] (its collision radius plus
    /// its disturbance tube; the last entry also holds the terminal law's excursion).
    extent: Vec<Vector3<f64>>,
    /// Index of now in `positions` (1 for a plan of the previous step).
    offset: usize,
    /// `reach[k]`: the box holding the drone at every step from `k` to the end (and after it).
    reach: Vec<Aabb>,
}

impl PlanTrack {
    /// A drone holding `p` \[m\] with a half size `extent` \[m\].
    pub fn hold(p: Vector3<f64>, extent: Vector3<f64>) -> Self {
        let mut track = Self::default();
        track.set_hold(p, extent);
        track
    }

    /// A plan starting now: `positions` \[m\] one per `dt`, with the drone's half size
    /// `extent` \[m\] around each (at least one position, as many extents).
    pub fn new(positions: Vec<Vector3<f64>>, extent: Vec<Vector3<f64>>) -> Self {
        let mut track = Self::default();
        track.set(positions.into_iter().zip(extent));
        track
    }

    /// Makes this the track of a drone holding `p` \[m\] with a half size `extent` \[m\]
    /// (reusing its buffers).
    pub fn set_hold(&mut self, p: Vector3<f64>, extent: Vector3<f64>) {
        self.set(std::iter::once((p, extent)));
    }

    /// Makes this the track of a plan starting now, from `(position, extent)` per plan step
    /// \[m\] (at least one; reusing its buffers).
    pub fn set(&mut self, steps: impl Iterator<Item = (Vector3<f64>, Vector3<f64>)>) {
        self.positions.clear();
        self.extent.clear();
        for (p, e) in steps {
            self.positions.push(p);
            self.extent.push(e);
        }
        assert!(!self.positions.is_empty(), "a plan track has at least one position");
        self.offset = 0;
        // The suffix hulls, from the end. For finite positions and non-negative extents the
        // union of the step boxes does not depend on the order (min and max are exact), so
        // `reach[k]` is the box `swept` folds from `k` to the end.
        let last = self.positions.len() - 1;
        self.reach.clear();
        self.reach.resize(last + 1, Aabb::point(&self.positions[last]));
        let mut hull = Aabb::point(&self.positions[last]);
        for k in (0..=last).rev() {
            let b = Aabb::from_center_half_extents(&self.positions[k], &self.extent[k]);
            hull = hull.including(&b.min).including(&b.max);
            self.reach[k] = hull;
        }
    }

    /// One step later: what was the next step is now.
    pub fn advance(&mut self) {
        self.offset += 1;
    }

    /// The box holding the drone at every time from now on.
    pub fn reach(&self) -> Aabb {
        self.reach[self.offset.min(self.positions.len() - 1)]
    }

    /// The box holding the drone at every time of `[t0, t1]` \[s\] from now, steps of `dt_s`;
    /// after the plan's end it holds the last position.
    fn swept(&self, dt_s: f64, t0: f64, t1: f64) -> Aabb {
        let last = self.positions.len() - 1;
        let index = |t: f64, up: bool| -> usize {
            let k = if up { (t / dt_s - 1e-9).ceil() } else { (t / dt_s + 1e-9).floor() };
            if k.is_finite() { (k.max(0.0) as usize).saturating_add(self.offset).min(last) } else { last }
        };
        let (k0, k1) = (index(t0, false), index(t1, true));
        (k0..=k1).fold(Aabb::point(&self.positions[k0]), |hull, k| {
            let b = Aabb::from_center_half_extents(&self.positions[k], &self.extent[k]);
            hull.including(&b.min).including(&b.max)
        })
    }
}

/// Everything that moves, for the filter of drone `me` (see the module docs).
#[derive(Debug)]
pub struct Surroundings<'a> {
    /// Time now \[s\].
    pub now_s: f64,
    /// The control period \[s\].
    pub dt_s: f64,
    /// The moving boxes.
    pub boxes: &'a [BoxForecast],
    /// Every drone's plan track, by priority (the one of `me` is skipped).
    pub drones: &'a [PlanTrack],
    /// The drone asking.
    pub me: usize,
}

impl MovingObstacles for Surroundings<'_> {
    fn count(&self) -> usize {
        self.boxes.len() + self.drones.len().saturating_sub(1)
    }

    fn swept(&self, j: usize, t0_s: f64, t1_s: f64) -> Aabb {
        if j < self.boxes.len() {
            return self.boxes[j].swept(self.now_s, t0_s, t1_s);
        }
        let mut d = j - self.boxes.len();
        if d >= self.me {
            d += 1;
        }
        self.drones[d].swept(self.dt_s, t0_s, t1_s)
    }

    fn reach(&self, j: usize) -> Aabb {
        if j < self.boxes.len() {
            return self.boxes[j].swept(self.now_s, 0.0, f64::INFINITY);
        }
        let mut d = j - self.boxes.len();
        if d >= self.me {
            d += 1;
        }
        self.drones[d].reach()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use safeflight_free_space::Motion;

    #[test]
    fn a_plan_track_covers_its_steps_and_holds_its_end() {
        let positions: Vec<_> = (0..5).map(|k| Vector3::new(0.1 * k as f64, 0.0, 1.0)).collect();
        let extent = vec![Vector3::repeat(0.07); 5];
        let now = PlanTrack::new(positions, extent);
        let b = now.swept(0.02, 0.02, 0.04);
        assert!((b.min.x - (0.1 - 0.07)).abs() < 1e-12 && (b.max.x - (0.2 + 0.07)).abs() < 1e-12);
        let mut shifted = now.clone();
        shifted.advance();
        let b = shifted.swept(0.02, 0.0, 0.0);
        assert!((b.min.x - (0.1 - 0.07)).abs() < 1e-12 && (b.max.x - (0.1 + 0.07)).abs() < 1e-12);
        let end = now.swept(0.02, 1.0, f64::INFINITY);
        assert!((end.min.x - (0.4 - 0.07)).abs() < 1e-12 && (end.max.x - (0.4 + 0.07)).abs() < 1e-12);
    }

    #[test]
    fn a_plan_tracks_reach_is_its_swept_box_from_now_on_bit_for_bit() {
        let positions: Vec<_> = (0..9)
            .map(|k| Vector3::new((0.3 * k as f64).sin(), 0.1 * k as f64 - 0.35, 1.0 - 0.02 * k as f64))
            .collect();
        let extent: Vec<_> = (0..9).map(|k| Vector3::new(0.07, 0.08, 0.07 + 0.001 * k as f64)).collect();
        let mut track = PlanTrack::new(positions, extent);
        for _ in 0..12 {
            let swept = track.swept(0.02, 0.0, f64::INFINITY);
            assert_eq!((track.reach().min, track.reach().max), (swept.min, swept.max));
            track.advance();
        }
        track.set_hold(Vector3::new(1.0, 2.0, 3.0), Vector3::repeat(0.1));
        let swept = track.swept(0.02, 0.0, f64::INFINITY);
        assert_eq!((track.reach().min, track.reach().max), (swept.min, swept.max));
    }

    #[test]
    fn surroundings_skip_the_drone_asking() {
        let forecast = BoxForecast {
            script: MovingBox {
                name: "door".into(),
                center: [0.0, 0.0, 1.0],
                half_extents: [0.1, 0.5, 0.5],
                motion: Motion::Sine { amplitude_m: [0.0, 1.0, 0.0], period_s: 4.0, phase_rad: 0.0 },
            },
            prediction: ObstaclePrediction::Script,
            observed: (Vector3::new(0.0, 0.0, 1.0), Vector3::zeros()),
        };
        let tracks: Vec<_> =
            (0..3).map(|k| PlanTrack::hold(Vector3::new(k as f64, 0.0, 1.0), Vector3::repeat(0.1))).collect();
        let s = Surroundings {
            now_s: 1.0,
            dt_s: 0.02,
            boxes: std::slice::from_ref(&forecast),
            drones: &tracks,
            me: 1,
        };
        assert_eq!(s.count(), 3);
        // At t = 1 s the door is at its +1 m extreme.
        assert!((s.swept(0, 0.0, 0.0).max.y - 1.5).abs() < 1e-9);
        assert!((s.swept(1, 0.0, 0.0).min.x - (0.0 - 0.1)).abs() < 1e-12);
        assert!((s.swept(2, 0.0, 0.0).min.x - (2.0 - 0.1)).abs() < 1e-12);
    }

    #[test]
    fn the_audit_names_a_forecast_that_misses_its_bound_once() {
        let bounce = MovingBox {
            name: "b".into(),
            center: [0.0; 3],
            half_extents: [0.1; 3],
            motion: Motion::Bounce {
                velocity_mps: [0.5, 0.0, 0.0],
                min: [-0.2, 0.0, 0.0],
                max: [0.2, 0.0, 0.0],
            },
        };
        let forecast = |t: f64, a: f64| BoxForecast {
            script: bounce.clone(),
            prediction: ObstaclePrediction::ConstantVelocity { accel_bound_mps2: a },
            observed: (bounce.center_at(t), bounce.velocity_at(t)),
        };
        for (a, missed) in [(0.1, true), (1e6, false)] {
            let mut audit = ForecastAudit::default();
            let mut misses = Vec::new();
            for k in 0..100 {
                misses.extend(audit.record(&[forecast(k as f64 * 0.02, a)], 20, 0.02));
            }
            assert_eq!(misses.len(), usize::from(missed), "{misses:?}");
            assert!(audit.worst[0].0 > 0.1, "the bounce turns within the look-ahead");
        }
    }

    #[test]
    fn a_constant_velocity_forecast_grows_with_the_look_ahead() {
        let forecast = BoxForecast {
            script: MovingBox {
                name: "b".into(),
                center: [0.0; 3],
                half_extents: [0.1; 3],
                motion: Motion::Bounce { velocity_mps: [0.5, 0.0, 0.0], min: [-1.0; 3], max: [1.0; 3] },
            },
            prediction: ObstaclePrediction::ConstantVelocity { accel_bound_mps2: 2.0 },
            observed: (Vector3::zeros(), Vector3::new(0.5, 0.0, 0.0)),
        };
        let b = forecast.swept(0.0, 0.0, 1.0);
        // Centre from 0 to 0.5, error 0.5 * 2 * 1 = 1 m, half extent 0.1.
        assert!((b.max.x - 1.6).abs() < 1e-12 && (b.min.x + 1.1).abs() < 1e-12);
    }
}
