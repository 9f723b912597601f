//! The pairwise pass, the clearance and the gap bookkeeping at known positions.

use super::*;
use safeflight_free_space::{BoxObstacle, Motion, MovingBox, Room, RoomFace};

const TOL: f64 = 1e-12;

fn at(x: f64, y: f64, z: f64, radius_m: f64) -> Sphere {
    Sphere { center: Vector3::new(x, y, z), radius_m }
}

/// A 4 m room from (-2, -2, 0) with a pillar at the origin (0.2 m half side).
fn room_with_pillar() -> FreeSpace {
    FreeSpace::new(
        Room { min: [-2.0, -2.0, 0.0], max: [2.0, 2.0, 4.0] },
        vec![BoxObstacle::new("pillar", [0.0, 0.0, 2.0], [0.2, 0.2, 2.0])],
    )
    .unwrap()
}

#[test]
fn two_drones_are_the_gap_between_their_spheres() {
    let spheres = [at(0.0, 0.0, 1.0, 0.07), at(0.3, 0.4, 1.0, 0.1)];
    let mut nearest = [None; 2];
    nearest_drones(&spheres, &mut nearest);
    // 0.5 m between the centres, less 0.07 and 0.1.
    for (i, other) in [(0, 1), (1, 0)] {
        let n = nearest[i].unwrap();
        assert_eq!(n.index, other);
        assert!((n.gap_m - 0.33).abs() < TOL, "{}", n.gap_m);
    }
}

#[test]
fn each_drone_finds_its_own_nearest_and_overlaps_are_negative() {
    // a and b overlap by 0.04 m; c is 1 m from b; d is far from all.
    let spheres =
        [at(0.0, 0.0, 1.0, 0.07), at(0.1, 0.0, 1.0, 0.07), at(1.1, 0.0, 1.0, 0.07), at(5.0, 5.0, 1.0, 0.07)];
    let mut nearest = [None; 4];
    nearest_drones(&spheres, &mut nearest);
    let got: Vec<(usize, f64)> = nearest.iter().map(|n| n.map(|n| (n.index, n.gap_m)).unwrap()).collect();
    assert_eq!(got.iter().map(|g| g.0).collect::<Vec<_>>(), [1, 0, 1, 2]);
    assert!((got[0].1 + 0.04).abs() < TOL && (got[1].1 + 0.04).abs() < TOL);
    assert!((got[2].1 - 0.86).abs() < TOL);
    let d = (Vector3::<f64>::new(5.0, 5.0, 0.0) - Vector3::new(1.1, 0.0, 0.0)).norm() - 0.14;
    assert!((got[3].1 - d).abs() < TOL);
}

#[test]
fn a_drone_alone_has_no_separation_and_a_lost_one_counts_for_nobody() {
    let mut nearest = [Some(Nearest { index: 7, gap_m: 0.0 })];
    nearest_drones(&[at(0.0, 0.0, 1.0, 0.07)], &mut nearest);
    assert_eq!(nearest, [None]);
    let mut nearest = [None; 3];
    nearest_drones(
        &[at(0.0, 0.0, 1.0, 0.07), at(f64::NAN, 0.0, 1.0, 0.07), at(2.0, 0.0, 1.0, 0.07)],
        &mut nearest,
    );
    assert_eq!(nearest[0].map(|n| n.index), Some(2));
    assert_eq!(nearest[1], None);
}

#[test]
fn next_to_a_wall_the_clearance_is_the_wall_distance_less_the_radius() {
    let space = room_with_pillar();
    let (what, gap) = nearest_obstacle(&at(-1.8, 1.0, 2.0, 0.07), Some(&space), &[]).unwrap();
    assert_eq!(what, Obstruction::Surface(Surface::Room(RoomFace { axis: 0, upper: false })));
    assert_eq!(space.surface_name(Surface::Room(RoomFace { axis: 0, upper: false })), "wall_x_min");
    assert!((gap - 0.13).abs() < TOL, "{gap}");
    // Near the pillar's corner: Euclidean distance to the corner edge.
    let (what, gap) = nearest_obstacle(&at(0.5, 0.6, 2.0, 0.07), Some(&space), &[]).unwrap();
    assert_eq!(what, Obstruction::Surface(Surface::Obstacle(0)));
    assert!((gap - (0.3f64.hypot(0.4) - 0.07)).abs() < TOL, "{gap}");
    // Beyond the floor: negative.
    let (_, gap) = nearest_obstacle(&at(1.0, 1.0, -0.1, 0.07), Some(&space), &[]).unwrap();
    assert!((gap + 0.17).abs() < TOL, "{gap}");
    assert_eq!(nearest_obstacle(&at(f64::INFINITY, 0.0, 1.0, 0.07), Some(&space), &[]), None);
    assert_eq!(nearest_obstacle(&at(0.0, 0.0, 1.0, 0.07), None, &[]), None);
}

#[test]
fn a_moving_box_counts_where_it_is_at_the_step() {
    let space = room_with_pillar();
    // A door 0.2 m thick sliding along x: centre 1.0 + 0.5 sin(2 pi t / 4).
    let door = MovingBox {
        name: "door".into(),
        center: [1.0, 1.0, 2.0],
        half_extents: [0.1, 0.5, 2.0],
        motion: Motion::Sine { amplitude_m: [0.5, 0.0, 0.0], period_s: 4.0, phase_rad: 0.0 },
    };
    let drone = at(1.0, 1.7, 2.0, 0.07);
    // At t = 0 the door is under the drone: 0.2 m in y.
    let (what, gap) = nearest_obstacle(&drone, Some(&space), &[door.aabb_at(0.0)]).unwrap();
    assert_eq!(what, Obstruction::Moving(0));
    assert!((gap - 0.13).abs() < 1e-9, "{gap}");
    // At t = 1 s it is 0.5 m further along x: the nearest is the wall y = 2 (0.3 m away).
    let (what, gap) = nearest_obstacle(&drone, Some(&space), &[door.aabb_at(1.0)]).unwrap();
    assert_eq!(what, Obstruction::Surface(Surface::Room(RoomFace { axis: 1, upper: true })));
    assert!((gap - 0.23).abs() < 1e-9, "{gap}");
    // Inside the box: the whole radius.
    let (_, gap) = nearest_obstacle(&at(1.0, 1.0, 2.0, 0.07), Some(&space), &[door.aabb_at(0.0)]).unwrap();
    assert!((gap + 0.07).abs() < TOL, "{gap}");
}

#[test]
fn near_misses_are_episodes_and_the_minimum_keeps_its_name_and_time() {
    let mut track = GapTrack::default();
    let gaps = [0.3, 0.04, 0.01, 0.06, 0.05, 0.02, 0.2, -0.01, 0.1];
    for (k, g) in gaps.iter().enumerate() {
        track.record(*g, if k == 7 { "b" } else { "a" }, k as f64 * 0.02, 0.05);
    }
    // Below at 0.04..0.01, again at 0.02, again at -0.01: 0.05 itself is not below.
    assert_eq!(track.near_misses, 3);
    let min = track.min.as_ref().unwrap();
    assert_eq!((min.with.as_str(), min.gap_m), ("b", -0.01));
    assert!((min.time_s - 0.14).abs() < TOL);
    assert_eq!(track.current_m, Some(0.1));
    assert!(!track.in_near_miss());
    track.record(0.0, "a", 0.2, 0.05);
    track.record_none();
    track.record(0.0, "a", 0.24, 0.05);
    assert_eq!(track.near_misses, 5, "a step without a neighbour ends an episode");

    // A drone put down 3 cm from the floor has not approached it; leaving and coming back has.
    let mut start = GapTrack::default();
    start.record(0.03, "floor", 0.0, 0.05);
    start.record(0.04, "floor", 0.02, 0.05);
    assert_eq!((start.near_misses, start.in_near_miss()), (0, true));
    start.record(0.3, "floor", 0.04, 0.05);
    start.record(0.01, "floor", 0.06, 0.05);
    assert_eq!(start.near_misses, 1);
}

#[test]
fn collisions_are_classified_by_the_name_they_hit() {
    let drones = ["cf1", "cf2"];
    let moving = ["door"];
    let kind = |with| CollisionKind::of(with, drones.iter().copied(), moving.iter().copied());
    let mut counts = CollisionCounts::default();
    for with in ["cf2", "door", "pillar", "floor", "door"] {
        counts.add(kind(with));
    }
    assert_eq!(counts, CollisionCounts { drone: 1, static_obstacle: 2, moving_obstacle: 2 });
}

mod system {
    use super::*;
    use crate::{FlightStats, monitor_proximity};
    use bevy_ecs::prelude::*;
    use safeflight_core::{
        CollisionRecord, Collisions, Drone, MeasuredState, MovingObstacle, ObstaclePrediction,
        SceneFreeSpace, SimClock, Telemetry, TelemetryValue, Vehicle,
    };
    use safeflight_vehicle::{QuadrotorModel, State, VehicleParams};
    use std::sync::Arc;

    fn drone(world: &mut World, index: usize, p: [f64; 3], hit: &[&str]) -> Entity {
        let mut x = State::zeros();
        x.fixed_rows_mut::<3>(0).copy_from(&Vector3::from(p));
        let collisions = hit.iter().map(|w| CollisionRecord { time_s: 0.1, with: (*w).into() }).collect();
        world
            .spawn((
                Drone { name: format!("cf{index}"), index },
                Vehicle(Arc::new(QuadrotorModel::new(VehicleParams::crazyflie2()))),
                MeasuredState(x),
                Collisions(collisions),
                FlightStats::default(),
                Telemetry::default(),
            ))
            .id()
    }

    /// Three drones in the pillar's room with a door moving past the third; the step at
    /// t = 1 s (step 50 at 50 Hz).
    fn world() -> (World, [Entity; 3]) {
        let mut world = World::new();
        world.insert_resource(SimClock { step: 50, dt_s: 0.02 });
        world.insert_resource(SceneFreeSpace(Arc::new(room_with_pillar())));
        world.init_resource::<ProximitySettings>();
        // Centre x = 1.0 + 0.5 sin(pi t / 2): at 1.5 at t = 1 s.
        world.spawn(MovingObstacle {
            script: MovingBox {
                name: "door".into(),
                center: [1.0, 1.0, 2.0],
                half_extents: [0.1, 0.5, 2.0],
                motion: Motion::Sine { amplitude_m: [0.5, 0.0, 0.0], period_s: 4.0, phase_rad: 0.0 },
            },
            prediction: ObstaclePrediction::Script,
        });
        let a = drone(&mut world, 0, [-1.0, -1.0, 1.0], &[]);
        let b = drone(&mut world, 1, [-1.0, -0.5, 1.0], &["cf0", "pillar", "door"]);
        let c = drone(&mut world, 2, [1.5, 1.6, 1.0], &[]);
        (world, [a, b, c])
    }

    #[test]
    fn the_monitor_fills_the_stats_and_the_telemetry_of_every_drone() {
        let (mut world, [a, b, c]) = world();
        let mut schedule = Schedule::default();
        schedule.add_systems(monitor_proximity);
        schedule.run(&mut world);
        let r = VehicleParams::crazyflie2().collision_radius_m;
        let stats = |world: &World, e: Entity| {
            world.get::<ProximityStats>(e).expect("required by FlightStats").clone()
        };

        let sa = stats(&world, a);
        let sep = sa.separation.min.as_ref().unwrap();
        assert_eq!(sep.with, "cf1");
        assert!((sep.gap_m - (0.5 - 2.0 * r)).abs() < TOL && (sep.time_s - 1.0).abs() < TOL);
        // 1 m from wall_x_min and wall_y_min, 1 m above the floor: the first face wins the tie.
        let clear = sa.clearance.min.as_ref().unwrap();
        assert_eq!(clear.with, "wall_x_min");
        assert!((clear.gap_m - (1.0 - r)).abs() < TOL);

        // The door at t = 1 s spans y up to 1.5: 0.1 m below the drone.
        let sc = stats(&world, c);
        let clear = sc.clearance.min.as_ref().unwrap();
        assert_eq!(clear.with, "door");
        assert!((clear.gap_m - (0.1 - r)).abs() < 1e-9, "{}", clear.gap_m);
        assert!(sc.clearance.in_near_miss(), "{} m is below 0.05 m", clear.gap_m);
        assert_eq!(sc.clearance.near_misses, 0, "below at its first measurement: where it was put");

        let sb = stats(&world, b);
        assert_eq!(sb.collisions, CollisionCounts { drone: 1, static_obstacle: 1, moving_obstacle: 1 });
        assert_eq!(sb.collisions_counted, 3);

        let record = &world.get::<Telemetry>(c).unwrap().records[0];
        assert_eq!((record.0, record.1.step), ("proximity", 50));
        let names: Vec<&str> = record.1.fields.iter().map(|f| f.0).collect();
        assert_eq!(names, ["separation_m", "clearance_m"]);
        assert_eq!(record.1.fields[1].1, TelemetryValue::Number(sc.clearance.current_m.unwrap()));

        // A second step counts the collisions once and keeps the episode going.
        world.resource_mut::<SimClock>().step = 51;
        schedule.run(&mut world);
        assert_eq!(stats(&world, b).collisions.drone, 1);
        assert_eq!(stats(&world, c).clearance.near_misses, 0);
    }

    #[test]
    fn a_drone_alone_logs_only_its_clearance() {
        let mut world = World::new();
        world.insert_resource(SimClock::new(0.02));
        world.insert_resource(SceneFreeSpace(Arc::new(room_with_pillar())));
        world.init_resource::<ProximitySettings>();
        let a = drone(&mut world, 0, [1.0, 1.0, 1.0], &[]);
        let mut schedule = Schedule::default();
        schedule.add_systems(monitor_proximity);
        schedule.run(&mut world);
        let stats = world.get::<ProximityStats>(a).unwrap();
        assert_eq!((stats.separation.min.as_ref(), stats.separation.current_m), (None, None));
        assert!(stats.clearance.min.is_some());
        let record = &world.get::<Telemetry>(a).unwrap().records[0].1;
        assert_eq!(record.fields.iter().map(|f| f.0).collect::<Vec<_>>(), ["clearance_m"]);
    }
}
