use safeflight::scenario::LoadedScenario;
use safeflight::{RunOptions, build_app};
use safeflight_core::{AppliedControl, DesiredControl, MeasuredState, Reference, SimStep};
use safeflight_safety::{FilterStats, SafetyFilter};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let loaded = LoadedScenario::from_arg(&args[1]).unwrap();
    let from: u64 = args[2].parse().unwrap();
    let to: u64 = args[3].parse().unwrap();
    let name = &args[4];
    let space = safeflight::app::free_space(&loaded.scenario).unwrap();
    let oi = space.obstacles().iter().position(|o| &o.name == name).unwrap();
    let b = space.boxes()[oi];
    let mut app = build_app(&loaded, &RunOptions::default()).unwrap();
    for k in 0..to {
        app.world_mut().run_schedule(SimStep);
        if k >= from {
            let w = app.world_mut();
            let mut q = w.query::<(
                &MeasuredState,
                &Reference,
                &SafetyFilter,
                &FilterStats,
                &AppliedControl,
                &DesiredControl,
            )>();
            for (x, r, f, st, u, ud) in q.iter(w) {
                let p = nalgebra::Vector3::new(x.0[0], x.0[1], x.0[2]);
                println!(
                    "step {k}: p {:.4?} v {:.3?} ang {:.3?} dist {:.4} ref {:.3?} status {:?} du {:.2e}",
                    p.as_slice(),
                    &x.0.as_slice()[3..6],
                    &x.0.as_slice()[6..9],
                    b.distance(&p),
                    r.position.as_slice(),
                    st.last_status.map(|s| s.0),
                    (u.0 - ud.0).norm()
                );
                let _ = f;
            }
        }
    }
}
