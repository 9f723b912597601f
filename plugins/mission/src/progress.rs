//! Whether each drone is still getting closer to its goal: stalls (deadlock, livelock) detected
//! and reported, not resolved.
//!
//! # What is measured
//! At each control step `t_k` a drone's **distance to go** `d_k` \[m\] is the length of the way
//! from its position `p` (world frame, the step's measured state) to its goal ball (centre `c`,
//! radius `r`) through the static free space, around the walls rather than through them
//! ([`crate::geodesic`]); in a room without obstacles it is the straight-line gap
//! `max(0, |p - c| - r)`. It is 0 inside the goal region.
//!
//! Let `b_k = min_{j <= k} d_j` be the best distance so far. The step makes **progress** when
//! the best distance improved by at least `min_progress_m` over the last `window_s`,
//! `b(t_k - window_s) - b_k >= min_progress_m` (`b` at the latest step at or before that time),
//! or when `d_k = 0` (a drone in its goal region is holding, not stuck). A drone whose mission is
//! still flying is **stalled** at every step without progress once a whole window has been
//! flown, until the next step with progress or until its mission is over (finished or stopped).
//! Each such interval is a [`StallEpisode`]; one still open at the end of the run is
//! *unresolved*: two drones stopped in front of each other in a corridor for good is the typical
//! case (a deadlock), and a pair that slides slowly along, one gaining a few centimetres while
//! the other loses them, stays stalled as long as the gain is slower than
//! `min_progress_m / window_s`. A drone going back and forth without getting closer (a livelock)
//! is stalled the same way, since only the best distance counts.
//!
//! A route whose waypoints lead away from the goal for longer than the window reads as a stall:
//! the measure is the distance to the goal, not to the route's next waypoint. So does a drone
//! waiting for a moving box to pass: the free space of the measure is the static one.
//!
//! A non-finite distance (a drone lost to a non-finite state) never counts as progress.
//!
//! ## Performance note
//! The tracker keeps the best distance of each step of the last window (150 samples at 50 Hz and
//! 3 s) in a ring buffer that stops growing once it holds a window.

use bevy_ecs::prelude::{Component, Resource};
use std::collections::VecDeque;

/// Progress below which a drone has not got closer \[m\], 0.05 m unless set.
pub const DEFAULT_MIN_PROGRESS_M: f64 = 0.05;

/// Time without progress after which a flying drone is stalled \[s\], 3 s unless set.
pub const DEFAULT_STALL_WINDOW_S: f64 = 3.0;

/// Slack on the window's comparison of simulation times \[s\], so that a window of 150 steps of
/// 0.02 s is 3.0 s whatever the rounding of `k dt`.
const WINDOW_TOLERANCE_S: f64 = 1e-9;

/// Settings of the progress monitor (see the module docs).
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct ProgressSettings {
    /// A step makes progress when the best distance to the goal improved at least this much
    /// over the last window \[m\] (default [`DEFAULT_MIN_PROGRESS_M`]).
    pub min_progress_m: f64,
    /// Time without progress after which a flying drone is stalled \[s\] (default
    /// [`DEFAULT_STALL_WINDOW_S`]).
    pub window_s: f64,
}

impl Default for ProgressSettings {
    fn default() -> Self {
        Self { min_progress_m: DEFAULT_MIN_PROGRESS_M, window_s: DEFAULT_STALL_WINDOW_S }
    }
}

/// One interval in which a drone was stalled.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StallEpisode {
    /// Simulation time of the step the stall was detected at \[s\] (a window without progress).
    pub start_s: f64,
    /// Simulation time it ended at: the step that made progress again, the step its mission was
    /// over, or (while it lasts) the latest step \[s\].
    pub end_s: f64,
    /// Whether it has ended (progress again or the mission over); `false` while it lasts.
    pub ended: bool,
}

impl StallEpisode {
    /// Its length \[s\].
    pub fn duration_s(&self) -> f64 {
        self.end_s - self.start_s
    }
}

/// What an update changed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ProgressEvent {
    /// A stall began: no progress over the last `since_s` \[s\], `to_go_m` \[m\] from the goal.
    StallBegan {
        /// The window looked back over \[s\].
        since_s: f64,
        /// Distance to go \[m\].
        to_go_m: f64,
    },
    /// A stall ended after `stalled_s` \[s\]: by progress, or because the mission is over.
    StallEnded {
        /// Length of the episode \[s\].
        stalled_s: f64,
        /// Distance to go \[m\].
        to_go_m: f64,
        /// Whether it ended by progress (else the mission is over).
        by_progress: bool,
    },
}

/// One drone's progress towards its goal over a run (see the module docs): plain data, fed one
/// step at a time by [`ProgressTracker::update`].
///
/// ```
/// # use safeflight_mission::{ProgressEvent, ProgressSettings, ProgressTracker};
/// let settings = ProgressSettings::default();
/// let mut tracker = ProgressTracker::default();
/// // Stuck 1.2 m from the goal from t = 0.
/// for k in 0..=200 {
///     tracker.update(f64::from(k) * 0.02, 1.2, true, &settings);
/// }
/// assert!(tracker.is_stalled());
/// assert_eq!(tracker.episodes().len(), 1);
/// assert!((tracker.stalled_s() - 1.0).abs() < 1e-9);
/// ```
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ProgressTracker {
    current_m: Option<f64>,
    best_m: Option<f64>,
    /// `(t_j, b_j)` of the steps from the latest at or before `t_k - window_s` to `t_k`; `b_j`
    /// infinite before the first finite distance.
    history: VecDeque<(f64, f64)>,
    episodes: Vec<StallEpisode>,
}

impl ProgressTracker {
    /// Accounts the step at `time_s` \[s\]: the drone is `to_go_m` \[m\] from its goal region (0
    /// inside it), and its mission is `flying` (neither finished nor stopped). Returns the stall
    /// that began or ended at this step, if any.
    pub fn update(
        &mut self,
        time_s: f64,
        to_go_m: f64,
        flying: bool,
        settings: &ProgressSettings,
    ) -> Option<ProgressEvent> {
        self.current_m = Some(to_go_m);
        if to_go_m.is_finite() && self.best_m.is_none_or(|b| to_go_m < b) {
            self.best_m = Some(to_go_m);
        }
        let best_m = self.best_m.unwrap_or(f64::INFINITY);
        self.history.push_back((time_s, best_m));
        let window_start_s = time_s - settings.window_s + WINDOW_TOLERANCE_S;
        while self.history.get(1).is_some_and(|&(t, _)| t <= window_start_s) {
            self.history.pop_front();
        }
        let (then_s, then_m) = self.history[0];
        let window_flown = then_s <= window_start_s;
        let progress = to_go_m <= 0.0 || !window_flown || then_m - best_m >= settings.min_progress_m;
        if let Some(open) = self.episodes.last_mut().filter(|e| !e.ended) {
            open.end_s = time_s;
            if progress || !flying {
                open.ended = true;
                return Some(ProgressEvent::StallEnded {
                    stalled_s: open.duration_s(),
                    to_go_m,
                    by_progress: progress,
                });
            }
            return None;
        }
        let since_s = time_s - then_s;
        if flying && !progress {
            self.episodes.push(StallEpisode { start_s: time_s, end_s: time_s, ended: false });
            return Some(ProgressEvent::StallBegan { since_s, to_go_m });
        }
        None
    }

    /// The distance to go at the latest step \[m\]; `None` before the first.
    pub fn current_m(&self) -> Option<f64> {
        self.current_m
    }

    /// The smallest finite distance to go so far \[m\].
    pub fn best_m(&self) -> Option<f64> {
        self.best_m
    }

    /// Whether the drone is stalled at the latest step.
    pub fn is_stalled(&self) -> bool {
        self.episodes.last().is_some_and(|e| !e.ended)
    }

    /// The stall episodes, in order (the last may still be open).
    pub fn episodes(&self) -> &[StallEpisode] {
        &self.episodes
    }

    /// Total time stalled \[s\], an open episode up to the latest step.
    pub fn stalled_s(&self) -> f64 {
        self.episodes.iter().map(StallEpisode::duration_s).sum()
    }
}

/// A drone's progress towards its goal over the run. Every drone with [`crate::FlightStats`]
/// has one; [`crate::monitor_progress`] fills it.
#[derive(Component, Clone, Debug, Default, PartialEq)]
pub struct ProgressStats {
    /// The drone's tracker.
    pub tracker: ProgressTracker,
    /// The distance field of its goal, built at its first step (and again if the goal moves).
    pub field: Option<crate::GoalDistance>,
}

#[cfg(test)]
mod test;
