//! The yielding rule on small fixtures: who yields, where to, and when it returns.

use super::*;
use safeflight_planner::Room;

/// An empty room 4 m x 4 m x 2 m around the origin, a Crazyflie's radius and a 0.04 m margin.
fn open_room() -> PlanningWorld {
    PlanningWorld::new(Room { min: [-2.0, -2.0, 0.0], max: [2.0, 2.0, 2.0] }, Vec::new(), 0.07, 0.04)
        .expect("valid room")
}

/// Two hovering drones head on along x at 1 m height, 0.3 m apart (a gap of 0.16 m), each
/// flying to the other's side.
fn head_on(world: &PlanningWorld) -> [Agent<'_>; 2] {
    let a = |x: f64, goal: f64| Agent {
        position: Vector3::new(x, 0.0, 1.0),
        velocity: Vector3::zeros(),
        radius_m: 0.07,
        goal: Vector3::new(goal, 0.0, 1.0),
        route: &[],
        parked: false,
        parked_only: false,
        world: Some(world),
    };
    [a(-0.15, 1.5), a(0.15, -1.5)]
}

#[test]
fn only_the_lower_priority_drone_yields_and_only_after_the_wait() {
    let world = open_room();
    let agents = head_on(&world);
    let settings = YieldSettings::default();
    assert!(must_yield(&agents, 1, 0, &settings));
    assert!(!must_yield(&agents, 0, 1, &settings));
    let mut states = [YieldState::Free; 2];
    let mut began = None;
    for k in 0..=60 {
        let t = f64::from(k) * 0.02;
        for (i, e) in step_yields(&agents, &mut states, t, &settings) {
            assert_eq!(i, 1, "drone 0 has priority");
            if let YieldEvent::Began(d) = e {
                began.get_or_insert((t, d));
            }
        }
    }
    let (t, detour) = began.expect("drone 1 yields");
    assert!((t - settings.blocked_for_s).abs() < 1e-9, "yields after {t} s");
    assert_eq!(detour.to, 0);
    // Off the other drone's route by both radii and the clearance.
    assert!(to_route(&detour.point, &agents[0]) >= 0.14 + settings.clear_m - 1e-12);
    assert!(world.is_point_valid(detour.point).is_ok());
}

#[test]
fn a_detour_is_chosen_the_same_way_every_time() {
    let world = open_room();
    let agents = head_on(&world);
    let settings = YieldSettings::default();
    let a = choose_detour(&agents, 1, 0, &settings).expect("free space to the side");
    let b = choose_detour(&agents, 1, 0, &settings).expect("free space to the side");
    assert_eq!(a, b);
}

#[test]
fn moving_drones_do_not_yield() {
    let world = open_room();
    let mut agents = head_on(&world);
    agents[1].velocity = Vector3::new(-0.3, 0.0, 0.0);
    assert!(!must_yield(&agents, 1, 0, &YieldSettings::default()));
}

#[test]
fn a_drone_yields_to_a_parked_one_of_lower_priority_and_leads_around_it() {
    let world = open_room();
    let mut agents = head_on(&world);
    agents[1].parked = true;
    let settings = YieldSettings::default();
    assert!(must_yield(&agents, 0, 1, &settings));
    assert!(!must_yield(&agents, 1, 0, &settings), "a parked drone never yields");
    let d = choose_detour(&agents, 0, 1, &settings).expect("a way around");
    assert!(to_segment(&agents[1].position, &d, &agents[0].goal) >= 0.14 + settings.clear_m - 1e-12);
}

#[test]
fn a_waypoint_route_yields_to_a_parked_drone_only() {
    let world = open_room();
    let mut agents = head_on(&world);
    agents[1].parked_only = true;
    let settings = YieldSettings::default();
    assert!(!must_yield(&agents, 1, 0, &settings), "it keeps its line against a flying drone");
    agents[0].parked = true;
    assert!(must_yield(&agents, 1, 0, &settings), "a parked one on its line: it goes around");
    let d = choose_detour(&agents, 1, 0, &settings).expect("a way around");
    assert!(to_segment(&agents[0].position, &d, &agents[1].goal) >= 0.14 + settings.clear_m - 1e-12);
}

#[test]
fn a_yield_ends_when_the_blocker_has_passed_or_at_the_timeout() {
    let world = open_room();
    let mut agents = head_on(&world);
    let settings = YieldSettings::default();
    let detour = Detour {
        to: 0,
        point: Vector3::new(0.15, 0.5, 1.0),
        from: agents[1].position,
        since_s: 0.0,
        parked_blocker: false,
    };
    assert_eq!(release(&agents, 1, &detour, 0.5, &settings), None);
    assert_eq!(release(&agents, 1, &detour, settings.timeout_s, &settings), Some(Release::Timeout));
    // Drone 0 past where drone 1 was blocked now.
    agents[0].position = Vector3::new(0.6, 0.0, 1.0);
    assert_eq!(release(&agents, 1, &detour, 0.5, &settings), None, "held for min_hold_s");
    assert_eq!(release(&agents, 1, &detour, 1.5, &settings), Some(Release::Passed));
}

#[test]
fn nothing_yields_when_the_resolution_is_off() {
    let world = open_room();
    let agents = head_on(&world);
    let settings = YieldSettings { enabled: false, ..YieldSettings::default() };
    let mut states = [YieldState::Free; 2];
    for k in 0..200 {
        assert!(step_yields(&agents, &mut states, f64::from(k) * 0.02, &settings).is_empty());
    }
}
