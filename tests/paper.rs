//! The paper's experiment end to end: planned, tracked and filtered flight through the maze.

mod common;

use safeflight::RunOptions;

#[test]
fn filtered_paper_maze_reaches_the_goal_with_no_violation_and_no_collision_over_several_seeds() {
    for seed in [1, 2, 3] {
        let s = common::run(
            common::builtin("paper_maze"),
            &RunOptions { seed: Some(seed), ..Default::default() },
        );
        let d = &s.drones[0];
        assert!(d.reached_goal, "seed {seed}: {}", s.to_text());
        assert_eq!(d.collisions, 0, "seed {seed}: {}", s.to_text());
        assert_eq!(d.violation_steps, 0, "seed {seed}: {}", s.to_text());
        let f = d.filter.as_ref().expect("the filter is on in paper_maze");
        assert_eq!(f.uncertified_steps, 0, "seed {seed}");
        assert!(d.planner.as_ref().unwrap().replans >= 10, "seed {seed}");
    }
}

#[test]
fn bare_lqr_on_the_paper_maze_leaves_the_pitch_bound() {
    let s = common::run(common::builtin("paper_maze"), &RunOptions { no_filter: true, ..Default::default() });
    let d = &s.drones[0];
    assert!(d.filter.is_none());
    assert!(d.max_violation_rad.pitch > 0.01 && d.violation_steps > 10, "{}", s.to_text());
}

#[test]
fn gusts_of_5_mn_and_a_3_mn_wind_are_certified_and_flown_inside_the_bounds() {
    for name in ["paper_maze_gusts", "paper_maze_wind"] {
        for seed in [1, 2] {
            let s =
                common::run(common::builtin(name), &RunOptions { seed: Some(seed), ..Default::default() });
            let d = &s.drones[0];
            assert!(d.reached_goal, "{name} seed {seed}: {}", s.to_text());
            assert_eq!((d.collisions, d.violation_steps), (0, 0), "{name} seed {seed}: {}", s.to_text());
            assert_eq!(d.filter.as_ref().unwrap().uncertified_steps, 0);
        }
    }
}
