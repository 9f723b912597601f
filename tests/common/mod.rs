//! Helpers shared by the system tests.
#![allow(dead_code)]

use safeflight::scenario::LoadedScenario;
use safeflight::{RunOptions, Simulation, Summary};
use safeflight_core::{Drone, MeasuredState};
use safeflight_vehicle::State;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

/// Loads a built-in scenario.
pub fn builtin(name: &str) -> LoadedScenario {
    LoadedScenario::builtin(name).expect("built-in exists").expect("built-in is valid")
}

/// Parses scenario text (panics with the error message if invalid).
pub fn from_text(text: &str) -> LoadedScenario {
    LoadedScenario::from_text(text, "test.ron", None).unwrap_or_else(|e| panic!("{e}"))
}

/// Two drones head on in a corridor too tight to pass (0.22 m wide, 0.24 m high, for two
/// spheres of 0.07 m), 8 s, collisions do not stop the run; `filter` is the scenario's filter
/// field, e.g. `(enabled: true)`.
pub fn head_on_corridor(filter: &str) -> String {
    format!(
        r#"Scenario(
    name: "head_on", seed: 1, duration_s: 8.0,
    room: (min: (-1.5, -0.11, 0.68), max: (1.5, 0.11, 0.92)),
    drones: [
        (name: "cf1", start: (-1.0, 0.0, 0.8),
            mission: Waypoints((max_speed_mps: Some(0.6), waypoints: [(position: (1.0, 0.0, 0.8), hold_s: 1.0)]))),
        (name: "cf2", start: (1.0, 0.0, 0.8),
            mission: Waypoints((max_speed_mps: Some(0.6), waypoints: [(position: (-1.0, 0.0, 0.8), hold_s: 1.0)]))),
    ],
    on_collision: Continue,
    filter: {filter},
)"#
    )
}

/// Runs a scenario to its end and returns the summary.
pub fn run(loaded: LoadedScenario, options: &RunOptions) -> Summary {
    let mut sim = Simulation::new(loaded, options).expect("builds");
    sim.run(&AtomicBool::new(false), Duration::from_secs(3600), &mut |_| {})
}

/// Steps a scenario for `steps` steps and returns each drone's state after every step
/// (indexed `[step][drone]`).
pub fn trace(loaded: LoadedScenario, steps: usize) -> Vec<Vec<State>> {
    let mut sim = Simulation::new(loaded, &RunOptions::default()).expect("builds");
    let mut out = Vec::with_capacity(steps);
    for _ in 0..steps {
        sim.step();
        let world = sim.app_mut().world_mut();
        let mut q = world.query::<(&Drone, &MeasuredState)>();
        let mut states: Vec<(usize, State)> = q.iter(world).map(|(d, x)| (d.index, x.0)).collect();
        states.sort_by_key(|(i, _)| *i);
        out.push(states.into_iter().map(|(_, x)| x).collect());
    }
    out
}

/// A temporary folder removed at drop.
pub struct TempDir(pub std::path::PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("safeflight-test-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Self(dir)
    }
    pub fn path(&self, name: &str) -> std::path::PathBuf {
        self.0.join(name)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
