//! The tracker on scripted distances: progress, a stall, a resumed stall, a mission over.

use super::*;

const DT_S: f64 = 0.02;
const TOL: f64 = 1e-9;

/// Feeds `to_go(t)` for steps `from..to` of 0.02 s and returns the events with their times.
fn feed(
    tracker: &mut ProgressTracker,
    steps: std::ops::Range<u32>,
    flying: bool,
    to_go: impl Fn(f64) -> f64,
) -> Vec<(f64, ProgressEvent)> {
    let settings = ProgressSettings::default();
    steps
        .filter_map(|k| {
            let t = f64::from(k) * DT_S;
            tracker.update(t, to_go(t), flying, &settings).map(|e| (t, e))
        })
        .collect()
}

#[test]
fn a_drone_closing_in_steadily_never_stalls() {
    let mut tracker = ProgressTracker::default();
    // 0.2 m/s from 2 m: 0.05 m every 0.25 s.
    let events = feed(&mut tracker, 0..500, true, |t| 2.0 - 0.2 * t);
    assert!(events.is_empty(), "{events:?}");
    assert!(!tracker.is_stalled());
    assert_eq!(tracker.stalled_s(), 0.0);
    assert!((tracker.best_m().unwrap() - (2.0 - 0.2 * 499.0 * DT_S)).abs() < TOL);
}

#[test]
fn a_drone_stuck_short_of_its_goal_stalls_after_the_window_and_is_unresolved() {
    let mut tracker = ProgressTracker::default();
    // Closes in for 1 s, then stops 1.23 m short (with a 1 cm jitter that is not progress).
    let to_go = |t: f64| if t < 1.0 { 2.0 - 0.77 * t } else { 1.23 + 0.01 * (10.0 * t).sin() };
    let events = feed(&mut tracker, 0..400, true, to_go);
    assert_eq!(events.len(), 1, "{events:?}");
    let (t, ProgressEvent::StallBegan { since_s, to_go_m }) = events[0] else { panic!("{events:?}") };
    // The best distance is 1.22 m from about t = 1.5 s, within 0.05 m of the best at 0.96 s.
    assert!((3.9..=4.0 + TOL).contains(&t), "stall detected at {t}");
    assert!((since_s - 3.0).abs() < DT_S, "{since_s}");
    assert!((to_go_m - 1.23).abs() < 0.011);
    assert!(tracker.is_stalled());
    let e = tracker.episodes()[0];
    assert!(!e.ended);
    assert!((e.end_s - 399.0 * DT_S).abs() < TOL);
    assert!((tracker.stalled_s() - (399.0 * DT_S - t)).abs() < TOL);
}

#[test]
fn a_stall_ends_when_the_drone_gets_closer_again() {
    let mut tracker = ProgressTracker::default();
    // Stuck at 1 m until t = 5 s, then closing at 0.3 m/s.
    let to_go = |t: f64| if t < 5.0 { 1.0 } else { (1.0 - 0.3 * (t - 5.0)).max(0.0) };
    let events = feed(&mut tracker, 0..600, true, to_go);
    assert_eq!(events.len(), 2, "{events:?}");
    assert!(matches!(events[0], (t, ProgressEvent::StallBegan { .. }) if (t - 3.0).abs() < TOL));
    let (t_end, ProgressEvent::StallEnded { stalled_s, by_progress, .. }) = events[1] else {
        panic!("{events:?}")
    };
    assert!(by_progress);
    // 0.05 m at 0.3 m/s is 1/6 s after t = 5 s, rounded up to a step.
    assert!(t_end > 5.0 + 0.05 / 0.3 - TOL && t_end < 5.0 + 0.05 / 0.3 + DT_S + TOL, "{t_end}");
    assert!((stalled_s - (t_end - 3.0)).abs() < TOL);
    assert!(!tracker.is_stalled());
    assert_eq!(tracker.episodes().len(), 1);
    assert!((tracker.stalled_s() - stalled_s).abs() < TOL);
}

#[test]
fn a_drone_creeping_slower_than_the_least_progress_per_window_stays_stalled() {
    let mut tracker = ProgressTracker::default();
    // Stuck at 1 m for 4 s, then 1.2 cm/s closer (0.036 m per window) for 6 s; then 0.03 m/s.
    let to_go = |t: f64| match t {
        t if t < 4.0 => 1.0,
        t if t < 10.0 => 1.0 - 0.012 * (t - 4.0),
        t => 1.0 - 0.072 - 0.03 * (t - 10.0),
    };
    let events = feed(&mut tracker, 0..800, true, to_go);
    assert_eq!(events.len(), 2, "{events:?}");
    // 0.05 m per 3 s again once the faster creep has made up the window's shortfall.
    let (t_end, ProgressEvent::StallEnded { by_progress: true, .. }) = events[1] else {
        panic!("{events:?}")
    };
    assert!(t_end > 10.0 && t_end < 12.0, "{t_end}");
}

#[test]
fn a_drone_holding_in_its_goal_region_or_finished_never_stalls() {
    let mut tracker = ProgressTracker::default();
    // In the goal region from the start, flying (holding) for 10 s.
    assert!(feed(&mut tracker, 0..500, true, |_| 0.0).is_empty());
    // Finished 1 m away: not flying, so not stalled however long.
    let mut tracker = ProgressTracker::default();
    assert!(feed(&mut tracker, 0..500, false, |_| 1.0).is_empty());
    assert_eq!(tracker.stalled_s(), 0.0);
    assert!(tracker.episodes().is_empty());
}

#[test]
fn a_stall_ends_when_the_mission_is_over() {
    let mut tracker = ProgressTracker::default();
    let mut events = feed(&mut tracker, 0..200, true, |_| 0.5);
    events.extend(feed(&mut tracker, 200..300, false, |_| 0.5));
    assert_eq!(events.len(), 2, "{events:?}");
    assert!(
        matches!(events[1], (t, ProgressEvent::StallEnded { by_progress: false, .. }) if (t - 4.0).abs() < TOL)
    );
    assert!(!tracker.is_stalled());
    assert!((tracker.stalled_s() - 1.0).abs() < TOL);
}

#[test]
fn a_drone_going_back_and_forth_is_stalled_and_a_lost_one_never_progresses() {
    let mut tracker = ProgressTracker::default();
    // Between 1 m and 1.5 m from the goal and back, for ever (a livelock).
    let events = feed(&mut tracker, 0..300, true, |t| 1.25 - 0.25 * (2.0 * t).cos());
    assert_eq!(events.len(), 1, "{events:?}");
    assert!(tracker.is_stalled());
    let mut tracker = ProgressTracker::default();
    let events = feed(&mut tracker, 0..200, true, |_| f64::NAN);
    assert_eq!(events.len(), 1, "{events:?}");
    assert_eq!(tracker.best_m(), None);
}

mod system {
    use super::*;
    use crate::{FlightStats, Goal, monitor_progress};
    use bevy_ecs::prelude::*;
    use nalgebra::Vector3;
    use safeflight_core::{
        Drone, Journal, MeasuredState, MissionPhase, MissionStatus, Severity, SimClock, Telemetry,
        TelemetryValue,
    };
    use safeflight_vehicle::State;

    /// A drone held 1.3 m from the centre of a 0.1 m goal ball, its mission `phase`.
    fn world(phase: MissionPhase) -> (World, Entity) {
        let mut world = World::new();
        world.insert_resource(SimClock { step: 0, dt_s: DT_S });
        world.init_resource::<ProgressSettings>();
        world.init_resource::<Journal>();
        let mut x = State::zeros();
        x.fixed_rows_mut::<3>(0).copy_from(&Vector3::new(-1.0, 0.0, 1.0));
        let e = world
            .spawn((
                Drone { name: "cf1".into(), index: 0 },
                MeasuredState(x),
                Goal { center: Vector3::new(0.3, 0.0, 1.0), radius_m: 0.1, hold_s: 0.0 },
                MissionStatus { phase, reached_goal_at_s: None },
                FlightStats::default(),
                Telemetry::default(),
            ))
            .id();
        (world, e)
    }

    /// Runs the monitor for `steps` steps of the clock.
    fn run(world: &mut World, steps: u64) {
        let mut schedule = Schedule::default();
        schedule.add_systems(monitor_progress);
        for _ in 0..steps {
            schedule.run(world);
            world.resource_mut::<SimClock>().step += 1;
        }
    }

    #[test]
    fn a_drone_held_short_of_its_goal_is_reported_stalled_in_the_journal_and_telemetry() {
        let (mut world, e) = world(MissionPhase::Flying);
        run(&mut world, 200);
        let stats = world.get::<ProgressStats>(e).expect("required by FlightStats");
        assert!(stats.tracker.is_stalled());
        assert!((stats.tracker.current_m().unwrap() - 1.2).abs() < TOL);
        let journal = world.resource::<Journal>();
        let warnings: Vec<_> = journal.entries.iter().filter(|j| j.severity == Severity::Warning).collect();
        assert_eq!(warnings.len(), 1, "{:?}", journal.entries);
        assert_eq!(warnings[0].message, "no progress towards the goal for 3.0 s (1.20 m to go)");
        assert_eq!(warnings[0].drone.as_deref(), Some("cf1"));
        let telemetry = world.get::<Telemetry>(e).unwrap();
        let (_, record) = telemetry.records.iter().find(|(t, _)| *t == "progress").expect("a record");
        assert_eq!(record.step, 199);
        assert_eq!(record.fields[1], ("stalled", TelemetryValue::Flag(true)));
        let TelemetryValue::Number(d) = record.fields[0].1 else { panic!("{record:?}") };
        assert!((d - 1.2).abs() < TOL);
    }

    #[test]
    fn a_finished_drone_is_never_stalled() {
        let (mut world, e) = world(MissionPhase::Finished);
        run(&mut world, 400);
        assert!(world.get::<ProgressStats>(e).unwrap().tracker.episodes().is_empty());
        assert!(world.resource::<Journal>().entries.is_empty());
    }
}
