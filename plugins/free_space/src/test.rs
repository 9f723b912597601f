use crate::*;
use nalgebra::Vector3;

/// Deterministic pseudo-random numbers in [0, 1) (an LCG: no RNG crate needed).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

fn room() -> Room {
    Room { min: [-2.0, -2.0, 0.0], max: [2.0, 2.0, 2.5] }
}

fn random_scene(rng: &mut Lcg, n: usize) -> FreeSpace {
    let obstacles = (0..n)
        .map(|k| {
            let c = [rng.range(-2.0, 2.0), rng.range(-2.0, 2.0), rng.range(0.0, 2.5)];
            let h = [rng.range(0.02, 0.5), rng.range(0.02, 0.5), rng.range(0.02, 0.8)];
            BoxObstacle::new(format!("o{k}"), c, h)
        })
        .collect();
    FreeSpace::new(room(), obstacles).unwrap()
}

fn all(space: &FreeSpace) -> Vec<u32> {
    (0..space.obstacles().len() as u32).collect()
}

#[test]
fn every_centre_of_a_corridor_is_free() {
    let mut rng = Lcg(3);
    let settings = CorridorSettings { max_planes: 3, trust_radius_m: 0.6 };
    let mut corridor = StepCorridor::default();
    let mut checked = 0;
    for _ in 0..300 {
        let space = random_scene(&mut rng, 12);
        let radius = rng.range(0.03, 0.12);
        let c = Vector3::new(rng.range(-2.0, 2.0), rng.range(-2.0, 2.0), rng.range(0.0, 2.5));
        space.corridor(&c, radius, &settings, &all(&space), &mut corridor);
        assert!(corridor.planes.len() <= 3);
        for _ in 0..200 {
            let b = &corridor.bounds;
            if b.is_empty() {
                break;
            }
            let p = Vector3::from_fn(|i, _| rng.range(b.min[i], b.max[i]));
            if !corridor.contains(&p) {
                continue;
            }
            checked += 1;
            for (i, o) in space.boxes().iter().enumerate() {
                assert!(o.distance(&p) >= radius - 1e-12, "centre {p:?} touches o{i}: {corridor:?}");
            }
            assert!(space.sphere_conflict(&p, radius - 1e-12).is_none());
        }
    }
    assert!(checked > 10_000, "only {checked} centres checked");
}

#[test]
fn a_free_point_lies_in_its_own_corridor() {
    let mut rng = Lcg(17);
    let mut corridor = StepCorridor::default();
    for _ in 0..2000 {
        let space = random_scene(&mut rng, 8);
        let radius = 0.075;
        let c = Vector3::new(rng.range(-2.0, 2.0), rng.range(-2.0, 2.0), rng.range(0.0, 2.5));
        if space.sphere_conflict(&c, radius).is_some() {
            continue;
        }
        space.corridor(&c, radius, &CorridorSettings::default(), &all(&space), &mut corridor);
        assert!(corridor.contains(&c), "{c:?} outside its corridor {corridor:?}");
    }
}

/// Two boxes offset in x and y whose nearest corners leave a diagonal gap `width` \[m\].
fn diagonal_gap(width: f64) -> (FreeSpace, Vector3<f64>, Vector3<f64>) {
    let s = width / 2.0 / 2f64.sqrt();
    // Corners at (-s, -s) and (s, s): 2 s sqrt(2) = width apart.
    let a = BoxObstacle::new("a", [-s - 0.5, -s - 0.5, 1.0], [0.5, 0.5, 1.0]);
    let b = BoxObstacle::new("b", [s + 0.5, s + 0.5, 1.0], [0.5, 0.5, 1.0]);
    let space = FreeSpace::new(Room { min: [-3.0, -3.0, 0.0], max: [3.0, 3.0, 2.0] }, vec![a, b]).unwrap();
    // The way through: along the gap's direction (1, -1).
    let dir = Vector3::new(1.0, -1.0, 0.0).normalize();
    (space, dir, Vector3::new(0.0, 0.0, 1.0))
}

#[test]
fn a_diagonal_gap_two_centimetres_wider_than_the_sphere_is_passable() {
    let radius = 0.075;
    let (space, dir, mid) = diagonal_gap(2.0 * radius + 0.02);
    let mut corridor = StepCorridor::default();
    // March through the gap in 5 mm steps: every next point lies in the corridor of the last.
    let mut p = mid - dir * 0.4;
    for _ in 0..160 {
        space.corridor(&p, radius, &CorridorSettings::default(), &all(&space), &mut corridor);
        let next = p + dir * 0.005;
        assert!(corridor.contains(&next), "stuck at {p:?}: {corridor:?}");
        p = next;
    }
    // At the narrowest point the corridor leaves the 2 cm across the gap.
    space.corridor(&mid, radius, &CorridorSettings::default(), &all(&space), &mut corridor);
    let across = Vector3::new(1.0, 1.0, 0.0).normalize();
    assert!(corridor.contains(&(mid + across * 0.0099)) && corridor.contains(&(mid - across * 0.0099)));
    assert!(!corridor.contains(&(mid + across * 0.0101)));
    // Each box inflated per axis by the radius closes that gap.
    let inflated: Vec<Aabb> = space.boxes().iter().map(|b| b.inflated(radius)).collect();
    assert!(inflated[0].overlaps(&inflated[1]) || inflated.iter().any(|b| b.contains(&mid)));
}

#[test]
fn obstacles_behind_a_plane_need_none_and_the_rest_bound_the_trust_cube() {
    // A row of pillars along x at y = 0.5: the nearest one's plane holds the others.
    let pillars: Vec<BoxObstacle> = (0..6)
        .map(|k| BoxObstacle::new(format!("p{k}"), [k as f64 * 0.3, 0.6, 1.0], [0.1, 0.1, 1.0]))
        .collect();
    let space = FreeSpace::new(Room { min: [-3.0, -3.0, 0.0], max: [3.0, 3.0, 2.0] }, pillars).unwrap();
    let mut corridor = StepCorridor::default();
    let c = Vector3::new(0.0, 0.0, 1.0);
    space.corridor(&c, 0.075, &CorridorSettings::default(), &all(&space), &mut corridor);
    assert_eq!(corridor.planes.len(), 1, "{corridor:?}");
    assert_eq!(corridor.planes[0].obstacle, 0);
    // With no plane allowed at all, the trust cube stops short of every pillar.
    let none = CorridorSettings { max_planes: 0, trust_radius_m: 0.5 };
    space.corridor(&c, 0.075, &none, &all(&space), &mut corridor);
    assert!((corridor.bounds.max.y - (0.5 - 0.075)).abs() < 1e-12, "{corridor:?}");
}

#[test]
fn the_tube_check_is_sound_and_not_loose() {
    let mut rng = Lcg(5);
    let mut tight = 0;
    for _ in 0..3000 {
        let space = random_scene(&mut rng, 6);
        let p = Vector3::new(rng.range(-2.0, 2.0), rng.range(-2.0, 2.0), rng.range(0.0, 2.5));
        let tube = Vector3::new(rng.range(0.0, 0.05), rng.range(0.0, 0.05), rng.range(0.0, 0.05));
        let radius = 0.07;
        let clear = space.sphere_clear_in_box(&p, &tube, radius, &all(&space));
        // The corners of the tube box (where the distance to a box is smallest, or nearly).
        let worst = (0..8)
            .map(|k| {
                let e = Vector3::from_fn(|i, _| if k >> i & 1 == 1 { tube[i] } else { -tube[i] });
                space.boxes().iter().map(|b| b.distance(&(p + e))).fold(f64::INFINITY, f64::min)
            })
            .fold(f64::INFINITY, f64::min);
        if clear {
            assert!(worst >= radius - 1e-12, "unsound at {p:?}, tube {tube:?}: {worst}");
        } else if worst >= radius + 0.02 {
            tight += 1;
        }
    }
    assert!(tight < 100, "{tight} clear boxes refused with 2 cm to spare");
}

#[test]
fn conflicts_name_the_nearest_surface_and_its_distance() {
    let space =
        FreeSpace::new(room(), vec![BoxObstacle::new("wall", [1.0, 0.0, 1.0], [0.1, 2.0, 1.25])]).unwrap();
    let c = space.sphere_conflict(&Vector3::new(0.85, 0.0, 1.0), 0.075).unwrap();
    assert_eq!((c.name.as_str(), c.surface), ("wall", Surface::Obstacle(0)));
    assert!((c.distance_m - 0.05).abs() < 1e-12);
    assert!(c.to_string().contains("0.0500 m from obstacle `wall`"), "{c}");
    let c = space.sphere_conflict(&Vector3::new(0.0, 0.0, 0.05), 0.075).unwrap();
    assert_eq!(c.name, "floor");
    assert!(space.sphere_conflict(&Vector3::new(0.0, 0.0, 1.0), 0.075).is_none());
    let (s, d) = space.nearest_surface(&Vector3::new(0.5, 0.0, 1.0));
    assert_eq!((s, d), (Surface::Obstacle(0), 0.4));
}

#[test]
fn clearances_state_their_relations() {
    let c = Clearances { vehicle_radius_m: 0.07, filter_clearance_m: 0.005, planner_margin_m: 0.02 };
    assert!(c.validate().is_ok());
    assert!((c.filter_radius() - 0.075).abs() < 1e-15 && (c.planner_radius() - 0.09).abs() < 1e-15);
    assert!(c.check_tracking(0.015).is_ok());
    let e = c.check_tracking(0.02).unwrap_err();
    assert!(e.to_string().contains("at least 0.0250 m"), "{e}");
    let inside = Clearances { planner_margin_m: 0.001, ..c };
    assert!(matches!(inside.validate(), Err(ClearanceError::PlannerInsideFilter { .. })));
    let bad = Clearances { vehicle_radius_m: f64::NAN, ..c };
    assert!(matches!(bad.validate(), Err(ClearanceError::OutOfRange { field: "vehicle_radius_m", .. })));
}

#[test]
fn the_segment_test_matches_a_dense_sampling() {
    let mut rng = Lcg(9);
    for _ in 0..3000 {
        let lo = [rng.range(-1.0, 0.0), rng.range(-1.0, 0.0), rng.range(-1.0, 0.0)];
        let hi = [lo[0] + rng.range(0.01, 1.0), lo[1] + rng.range(0.01, 1.0), lo[2] + rng.range(0.01, 1.0)];
        let a = [rng.range(-2.0, 2.0), rng.range(-2.0, 2.0), rng.range(-2.0, 2.0)];
        let b = [rng.range(-2.0, 2.0), rng.range(-2.0, 2.0), rng.range(-2.0, 2.0)];
        let bx = Aabb::new(Vector3::from(lo), Vector3::from(hi));
        let dense = (0..=4000)
            .map(|k| {
                let t = k as f64 / 4000.0;
                bx.distance(&Vector3::from_fn(|i, _| a[i] + (b[i] - a[i]) * t))
            })
            .fold(f64::INFINITY, f64::min);
        let r = rng.range(0.0, 1.0);
        if (dense - r).abs() > 2e-3 {
            assert_eq!(
                segment_box_closer_than(a, b, lo, hi, r * r),
                dense < r,
                "{a:?} {b:?} {lo:?} {hi:?} {r}"
            );
        }
    }
}
