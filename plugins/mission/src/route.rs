//! A waypoint route flown at a speed limit.
//!
//! The reference moves from the start towards each waypoint in turn along a straight line at
//! `max_speed_mps` (or jumps to it at once when no speed limit is given: a step reference). Once
//! the reference is at a waypoint it stays there for the waypoint's `hold_s`, then moves on. Yaw
//! is held from one waypoint to the next and set when a waypoint gives one.
//!
//! A detour ([`RouteFollower::set_detour`], from the deadlock resolution) takes the reference
//! off the route: to the detour point at the same speed limit, where it holds; once the detour
//! is cleared the route goes on from there (back to its goal, if the route had ended).

use nalgebra::Vector3;
use safeflight_core::Reference;

const HOLD_TOLERANCE_S: f64 = 1e-9;

/// One waypoint.
#[derive(Clone, Debug, PartialEq)]
pub struct Waypoint {
    /// Position \[m\], world frame.
    pub position: Vector3<f64>,
    /// Yaw to hold from this waypoint on \[rad\]; `None` keeps the previous yaw.
    pub yaw: Option<f64>,
    /// Time the reference stays at this waypoint before moving on \[s\].
    pub hold_s: f64,
}

/// State of a route: which waypoint the reference is heading to, and where it is.
#[derive(Clone, Debug)]
pub struct RouteFollower {
    waypoints: Vec<Waypoint>,
    max_speed_mps: Option<f64>,
    target: usize,
    held_s: f64,
    reference: Reference,
    detour: Option<Vector3<f64>>,
}

impl RouteFollower {
    /// A route from `start` (with yaw `start_yaw`) through `waypoints`.
    pub fn new(
        start: Vector3<f64>,
        start_yaw: f64,
        waypoints: Vec<Waypoint>,
        max_speed_mps: Option<f64>,
    ) -> Self {
        Self {
            waypoints,
            max_speed_mps,
            target: 0,
            held_s: 0.0,
            reference: Reference::hover(start, start_yaw),
            detour: None,
        }
    }

    /// Flies the reference to `detour` \[m\] and holds it there instead of following the route
    /// (`Some`), or goes on with the route from where the reference is (`None`). A route that
    /// had ended flies back to its last waypoint, whose hold is not repeated.
    pub fn set_detour(&mut self, detour: Option<Vector3<f64>>) {
        if detour == self.detour {
            return;
        }
        if detour.is_none()
            && self.is_complete()
            && let Some(last) = self.waypoints.last()
        {
            self.target = self.waypoints.len() - 1;
            self.held_s = last.hold_s;
        }
        self.detour = detour;
    }

    /// The current reference.
    pub fn reference(&self) -> &Reference {
        &self.reference
    }

    /// The last waypoint's position (the goal), or the start for an empty route.
    pub fn goal(&self) -> Vector3<f64> {
        self.waypoints.last().map_or(self.reference.position, |w| w.position)
    }

    /// Whether the reference has reached the last waypoint and held it for its hold time.
    pub fn is_complete(&self) -> bool {
        self.target >= self.waypoints.len()
    }

    /// Whether the reference sits at the last waypoint (holding or complete).
    pub fn at_last_waypoint(&self) -> bool {
        self.is_complete()
            || (self.target + 1 == self.waypoints.len()
                && self.reference.position == self.waypoints[self.target].position)
    }

    /// Advances the reference by `dt` \[s\] and returns it.
    pub fn advance(&mut self, dt: f64) -> &Reference {
        let mut remaining = dt;
        self.reference.velocity = Vector3::zeros();
        if let Some(point) = self.detour {
            let to_go = point - self.reference.position;
            let distance = to_go.norm();
            match self.max_speed_mps {
                Some(speed) if speed * dt < distance => {
                    self.reference.position += to_go * (speed * dt / distance);
                    self.reference.velocity = to_go * (speed / distance);
                }
                _ => self.reference.position = point,
            }
            return &self.reference;
        }
        // Step references jump at once, so a jump due exactly at the end of `dt` still happens.
        while self.target < self.waypoints.len() {
            let wp = &self.waypoints[self.target];
            let to_go = wp.position - self.reference.position;
            let distance = to_go.norm();
            if distance > 0.0 {
                match self.max_speed_mps {
                    None => self.reference.position = wp.position,
                    Some(_) if remaining <= 0.0 => return &self.reference,
                    Some(speed) => {
                        let step = speed * remaining;
                        if step < distance {
                            let dir = to_go / distance;
                            self.reference.position += dir * step;
                            self.reference.velocity = dir * speed;
                            return &self.reference;
                        }
                        self.reference.position = wp.position;
                        remaining -= distance / speed;
                    }
                }
            }
            if let Some(yaw) = wp.yaw {
                self.reference.yaw = yaw;
            }
            let hold_left = wp.hold_s - self.held_s;
            // A tolerance far below any step length absorbs the rounding of summed steps.
            if remaining < hold_left - HOLD_TOLERANCE_S {
                self.held_s += remaining.max(0.0);
                return &self.reference;
            }
            remaining -= hold_left.max(0.0);
            self.held_s = 0.0;
            self.target += 1;
        }
        &self.reference
    }
}

#[cfg(test)]
mod test {
    use super::*;

    fn wp(x: f64, y: f64, z: f64, hold_s: f64) -> Waypoint {
        Waypoint { position: Vector3::new(x, y, z), yaw: None, hold_s }
    }

    #[test]
    fn step_route_switches_at_the_hold_times() {
        // The step_tracking scenario: (0,0,1) for 1 s, (1,1,1) until 5.5 s, then (0.5,0.5,1.2).
        let mut r = RouteFollower::new(
            Vector3::new(0.0, 0.0, 1.0),
            0.0,
            vec![
                wp(0.0, 0.0, 1.0, 1.0),
                wp(1.0, 1.0, 1.0, 4.5),
                Waypoint { yaw: Some(0.4), ..wp(0.5, 0.5, 1.2, 10.0) },
            ],
            None,
        );
        // Reference at time n * dt, i.e. after n advances.
        let mut advanced = 0;
        let mut at = |n: usize| {
            while advanced < n {
                r.advance(0.02);
                advanced += 1;
            }
            r.reference().clone()
        };
        assert_eq!(at(49).position, Vector3::new(0.0, 0.0, 1.0), "t = 0.98 s");
        assert_eq!(at(50).position, Vector3::new(1.0, 1.0, 1.0), "t = 1.00 s");
        assert_eq!(at(274).position, Vector3::new(1.0, 1.0, 1.0), "t = 5.48 s");
        let r3 = at(275);
        assert_eq!(r3.position, Vector3::new(0.5, 0.5, 1.2), "t = 5.50 s");
        assert_eq!(r3.yaw, 0.4);
    }

    #[test]
    fn speed_limited_route_moves_at_the_limit_and_completes() {
        let mut r = RouteFollower::new(
            Vector3::zeros(),
            0.0,
            vec![wp(1.0, 0.0, 0.0, 0.0), wp(1.0, 1.0, 0.0, 0.5)],
            Some(0.5),
        );
        let mut t: f64 = 0.0;
        let mut last = r.reference().position;
        while !r.is_complete() {
            let p = r.advance(0.02).position;
            assert!((p - last).norm() <= 0.5 * 0.02 + 1e-12);
            last = p;
            t += 0.02;
            assert!(t < 10.0);
        }
        // 2 m at 0.5 m/s, then a 0.5 s hold.
        assert!((t - 4.5).abs() < 0.021, "{t}");
        assert_eq!(r.goal(), Vector3::new(1.0, 1.0, 0.0));
    }

    #[test]
    fn a_detour_holds_its_point_and_an_ended_route_flies_back_to_its_goal() {
        let goal = Vector3::new(1.0, 0.0, 0.0);
        let mut r = RouteFollower::new(Vector3::zeros(), 0.0, vec![wp(1.0, 0.0, 0.0, 0.5)], Some(0.5));
        let mut steps = 0;
        while !r.is_complete() {
            r.advance(0.02);
            steps += 1;
        }
        assert_eq!(steps, 125, "2 s to the waypoint and a 0.5 s hold");
        let detour = Vector3::new(1.0, 0.3, 0.0);
        r.set_detour(Some(detour));
        let p = r.advance(0.02).position;
        assert!(((p - goal).norm() - 0.01).abs() < 1e-12, "at the speed limit: {p}");
        for _ in 0..100 {
            r.advance(0.02);
        }
        assert_eq!(r.reference().position, detour, "holds the detour point");
        assert_eq!(r.reference().velocity, Vector3::zeros());
        assert!(r.is_complete(), "a detour does not reopen the route by itself");
        r.set_detour(None);
        assert!(!r.is_complete() && !r.at_last_waypoint(), "on its way back to the goal");
        let mut back = 0;
        while !r.is_complete() {
            r.advance(0.02);
            back += 1;
            assert!(back < 100);
        }
        assert_eq!(r.reference().position, goal);
        assert_eq!(back, 30, "0.3 m at 0.5 m/s and no second hold");
    }

    #[test]
    fn a_step_route_jumps_to_its_detour_and_resumes_its_route() {
        let mut r = RouteFollower::new(
            Vector3::zeros(),
            0.0,
            vec![wp(1.0, 0.0, 0.0, 1.0), wp(2.0, 0.0, 0.0, 1.0)],
            None,
        );
        r.advance(0.02);
        let detour = Vector3::new(0.0, 1.0, 0.0);
        r.set_detour(Some(detour));
        assert_eq!(r.advance(0.02).position, detour);
        r.set_detour(None);
        assert_eq!(r.advance(0.02).position, Vector3::new(1.0, 0.0, 0.0), "back to the waypoint it was at");
    }
}
