//! Generated worlds, end to end: one world of every family flown with the filter reaches its
//! goal without a collision, a step over a bound or an uncertified input; the generator is
//! deterministic and writes files that `check` accepts. (`safeflight bench --worlds N` flies
//! every family over seeds 1..=N, filtered and bare.)

mod common;

use safeflight::generate::suite::fly;
use safeflight::generate::{Family, GenerateOptions, generate};

#[test]
fn one_world_of_every_family_is_flown_safely_to_its_goal() {
    for family in Family::ALL {
        let run = fly(family, 1, true);
        assert!(run.miss().is_none(), "{} seed 1: {}", family.name(), run.miss().unwrap());
        assert!(run.time_to_goal_s.is_some() && run.collisions == 0 && run.violation_steps == 0);
        assert_eq!(run.uncertified_steps, 0);
    }
}

#[test]
fn the_same_seed_gives_the_same_world_and_other_seeds_other_worlds() {
    for family in Family::ALL {
        let options = |seed| GenerateOptions { family, seed, count: None, min_gap_m: None };
        let (a, b, c) =
            (generate(&options(4)).unwrap(), generate(&options(4)).unwrap(), generate(&options(5)).unwrap());
        assert_eq!(a, b, "{}", family.name());
        assert_ne!(a, c, "{}", family.name());
        // An ordinary scenario file, and the same run as `run` builds.
        let loaded = common::from_text(&a);
        let _app = safeflight::build_app(&loaded, &safeflight::RunOptions::default())
            .expect("a generated world builds");
    }
}

#[test]
fn a_forest_keeps_every_gap_at_least_the_minimum() {
    let min_gap = 0.26;
    let text = generate(&GenerateOptions {
        family: Family::Forest,
        seed: 7,
        count: Some(40),
        min_gap_m: Some(min_gap),
    })
    .unwrap();
    let s = common::from_text(&text).scenario;
    assert_eq!(s.obstacles.len(), 40);
    let mut closest = f64::INFINITY;
    for (i, a) in s.obstacles.iter().enumerate() {
        for b in &s.obstacles[i + 1..] {
            let gap = (0..2)
                .map(|k| {
                    ((a.center[k] - b.center[k]).abs() - a.half_extents[k] - b.half_extents[k])
                        .max(0.0)
                        .powi(2)
                })
                .sum::<f64>()
                .sqrt();
            closest = closest.min(gap);
        }
    }
    assert!(closest >= min_gap, "{closest}");
    assert!(closest < min_gap + 0.03, "no gap near the minimum: {closest}");
}

#[test]
fn bad_generator_options_are_refused_with_the_allowed_range() {
    let e = generate(&GenerateOptions { family: Family::Forest, seed: 1, count: None, min_gap_m: Some(0.1) })
        .unwrap_err();
    assert!(
        e.to_string().contains("--min-gap = 0.1: must be above the planner's inflated diameter 0.22 m"),
        "{e}"
    );
    let e = generate(&GenerateOptions { family: Family::Window, seed: 1, count: Some(3), min_gap_m: None })
        .unwrap_err();
    assert!(e.to_string().contains("--count = 3: must be in 1..=1 for window"), "{e}");
    // 120 pillars at 0.9 m gaps do not fit: no world, an error that says why.
    let e = generate(&GenerateOptions {
        family: Family::Forest,
        seed: 1,
        count: Some(120),
        min_gap_m: Some(0.9),
    })
    .unwrap_err();
    assert!(e.to_string().contains("of 120 pillars fit with gaps of at least 0.9 m"), "{e}");
}
