use super::*;
use safeflight_free_space::Aabb;
use safeflight_vehicle::VehicleParams;

fn model() -> Arc<QuadrotorModel> {
    Arc::new(QuadrotorModel::new(VehicleParams::crazyflie2()))
}

fn hover_state(z: f64) -> State {
    let mut x = State::zeros();
    x[2] = z;
    x
}

#[test]
fn hover_thrust_holds_within_a_millimetre_for_ten_seconds() {
    let m = model();
    let mut plant = Plant::new(PlantSettings::default());
    plant.add_room(Vector3::new(-1.0, -1.0, -0.1), Vector3::new(1.0, 1.0, 2.0));
    let id = plant.add_drone("cf1", m.clone(), &hover_state(1.0), None);
    for _ in 0..500 {
        plant.set_command(id, &m.hover_input());
        assert!(plant.step(0.02).is_empty());
    }
    let x = plant.state(id);
    let drift = (x.fixed_rows::<3>(0) - Vector3::new(0.0, 0.0, 1.0)).norm();
    assert!(drift < 1e-3, "drift {drift} m");
}

/// The input sequence of the model-vs-plant test: hover, then small pulses on each motor, each
/// followed by the opposite pulse so that the attitude stays small.
fn pulse_sequence(m: &QuadrotorModel) -> Vec<Input> {
    let mut seq = vec![m.hover_input(); 10];
    for motor in 0..4 {
        for sign in [1.0, -1.0] {
            let mut u = m.hover_input();
            u[motor] += sign * 6e-4;
            seq.extend(std::iter::repeat_n(u, 3));
            seq.extend(std::iter::repeat_n(m.hover_input(), 2));
        }
    }
    seq.resize(50, m.hover_input());
    seq
}

#[test]
fn plant_agrees_with_the_rk4_model_within_a_millimetre_over_one_second() {
    let m = model();
    let mut plant = Plant::new(PlantSettings::default());
    plant.add_room(Vector3::new(-2.0, -2.0, -0.1), Vector3::new(2.0, 2.0, 3.0));
    let x0 = hover_state(1.0);
    let id = plant.add_drone("cf1", m.clone(), &x0, None);
    let mut x_model = x0;
    let mut max_err: f64 = 0.0;
    let mut max_angle: f64 = 0.0;
    for u in pulse_sequence(&m) {
        plant.set_command(id, &u);
        plant.step(0.02);
        // The model integrates the same 20 ms hold with 10 RK4 substeps.
        for _ in 0..10 {
            x_model = m.rk4_step(&x_model, &u, 0.002);
        }
        let x_plant = plant.state(id);
        max_err = max_err.max((x_plant.fixed_rows::<3>(0) - x_model.fixed_rows::<3>(0)).norm());
        max_angle = max_angle.max(x_model.fixed_rows::<3>(6).amax());
    }
    assert!(max_angle > 0.01, "the sequence must excite the attitude (max angle {max_angle})");
    assert!(max_err < 1e-3, "position error {max_err} m");
}

#[test]
fn commands_are_clamped_to_the_motor_bounds() {
    let m = model();
    let mut plant = Plant::new(PlantSettings::default());
    let id = plant.add_drone("cf1", m.clone(), &hover_state(1.0), None);
    let u = plant.set_command(id, &Input::new(-1.0, 0.0, 0.1, 5.0));
    assert_eq!(
        u,
        Input::new(
            m.params.motor_thrust_min_n,
            m.params.motor_thrust_min_n,
            0.1,
            m.params.motor_thrust_max_n
        )
    );
}

#[test]
fn falling_onto_an_obstacle_records_one_contact_with_its_name() {
    let m = model();
    let mut plant = Plant::new(PlantSettings::default());
    plant.add_room(Vector3::new(-1.0, -1.0, -0.1), Vector3::new(1.0, 1.0, 2.0));
    plant.add_obstacle("table", Vector3::new(0.0, 0.0, 0.25), Vector3::new(0.3, 0.3, 0.25));
    let id = plant.add_drone("cf1", m.clone(), &hover_state(1.0), None);
    let mut contacts = Vec::new();
    for _ in 0..100 {
        plant.set_command(id, &Input::repeat(m.params.motor_thrust_min_n));
        contacts.extend(plant.step(0.02));
    }
    assert!(!contacts.is_empty());
    assert_eq!(contacts[0].with, "table");
    assert_eq!(contacts[0].drone, id);
    let z = plant.state(id)[2];
    assert!(z > 0.5 && z < 0.6, "rests on the table top: z = {z}");
}

/// Skipping the solver passes of the steps that cannot have a contact changes nothing: a
/// tumbling drone bounces off the floor and the walls, a second one is frozen mid-air (from then
/// on one drone moves, and the gate applies), and every state and contact is bit-identical to
/// the plant that always runs the passes.
#[test]
fn skipping_idle_solver_passes_is_bit_identical_through_contacts() {
    let m = model();
    let run = |skip: bool| {
        let mut plant = Plant::new(PlantSettings::default());
        plant.skip_idle_solver_passes = skip;
        plant.add_room(Vector3::new(-0.6, -0.6, -0.1), Vector3::new(0.6, 0.6, 1.5));
        plant.add_obstacle("table", Vector3::new(0.0, 0.0, 0.25), Vector3::new(0.3, 0.3, 0.25));
        let mut x1 = hover_state(1.0);
        x1[3] = 0.4;
        x1[4] = 0.1;
        let mut x2 = hover_state(1.2);
        x2[0] = 0.4;
        x2[3] = -0.3;
        x2[11] = 2.0;
        let a = plant.add_drone("cf1", m.clone(), &x1, None);
        let b = plant.add_drone("cf2", m.clone(), &x2, None);
        let mut trace = Vec::new();
        let mut contacts = Vec::new();
        for step in 0..150 {
            let mut u = Input::repeat(m.params.motor_thrust_min_n);
            u[step % 4] = m.params.motor_thrust_max_n;
            plant.set_command(a, &u);
            plant.set_command(b, &m.hover_input());
            contacts.extend(plant.step(0.02));
            if step == 100 {
                plant.freeze(b);
            }
            trace.push((plant.state(a), plant.state(b)));
        }
        (trace, contacts)
    };
    let (trace, contacts) = run(true);
    let names: Vec<_> = contacts.iter().map(|c| c.with.as_str()).collect();
    assert!(names.contains(&"floor") && names.len() >= 3, "contacts: {names:?}");
    let (reference_trace, reference_contacts) = run(false);
    assert_eq!(contacts, reference_contacts);
    for (k, (s, r)) in trace.iter().zip(&reference_trace).enumerate() {
        let bits = |x: &State| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!((bits(&s.0), bits(&s.1)), (bits(&r.0), bits(&r.1)), "step {k}");
    }
}

/// A drone flying along a wall 0.2-5 mm from it, drifting towards it (or away) at various
/// speeds, spinning or not, with 1 to 10 physics substeps: whenever its state departs from the
/// same flight in the same plant without the wall, a contact with the wall was counted at or
/// before that step.
#[test]
fn no_force_reaches_a_drone_grazing_a_wall_without_a_counted_contact() {
    let m = model();
    let r = m.params.collision_radius_m;
    let (mut departures, mut cases) = (0, 0);
    for substeps in [1, 2, 10] {
        for gap_mm in [0.2, 2.0, 3.0, 4.0, 5.0] {
            for towards in [-0.05, 0.0, 0.01, 0.05, 0.2, 0.5, 1.0] {
                for spin in [0.0, 0.8, 5.0] {
                    cases += 1;
                    let settings = PlantSettings { substeps, ..Default::default() };
                    let (mut walled, mut free) = (Plant::new(settings.clone()), Plant::new(settings));
                    for p in [&mut walled, &mut free] {
                        p.add_room(Vector3::new(-2.0, -2.0, -0.1), Vector3::new(2.0, 2.0, 3.0));
                    }
                    // The wall's face at y = 0.5.
                    walled.add_obstacle("wall", Vector3::new(0.0, 0.6, 1.0), Vector3::new(1.9, 0.1, 1.0));
                    let mut x = hover_state(1.0);
                    x[0] = -1.0;
                    x[1] = 0.5 - r - gap_mm * 1e-3;
                    x[3] = 0.3;
                    x[4] = towards;
                    x[9] = spin;
                    x[11] = -0.5 * spin;
                    let a = walled.add_drone("cf1", m.clone(), &x, None);
                    let b = free.add_drone("cf1", m.clone(), &x, None);
                    let mut contact_seen = false;
                    for step in 0..25 {
                        walled.set_command(a, &m.hover_input());
                        free.set_command(b, &m.hover_input());
                        contact_seen |= walled.step(0.02).iter().any(|c| c.with == "wall");
                        free.step(0.02);
                        let (xa, xb) = (walled.state(a), free.state(b));
                        let rates = (xa.fixed_rows::<3>(9) - xb.fixed_rows::<3>(9)).amax();
                        let velocity = (xa.fixed_rows::<3>(3) - xb.fixed_rows::<3>(3)).amax();
                        if rates > 0.0 || velocity > 0.0 {
                            assert!(
                                contact_seen,
                                "{substeps} substeps, gap {gap_mm} mm, {towards} m/s towards the wall, spin {spin}, step {step}: rates off by {rates:.3e} rad/s, velocity by {velocity:.3e} m/s, and no contact counted"
                            );
                            departures += 1;
                            break;
                        }
                    }
                }
            }
        }
    }
    // The fast drifts do reach the wall: the test sees real contacts, not only free flight.
    assert!(departures > 20, "{departures} of {cases} cases touched the wall");
}

/// A drone sliding 3-6 mm over the top of a beam and descending once past its edge never
/// touches it: it flies exactly as without the beam (rapier's recycled contacts once pushed it
/// up past the edge, at a true gap of 5.7 mm).
#[test]
fn a_drone_passing_the_edge_of_a_beam_feels_no_stale_contact() {
    let m = model();
    let r = m.params.collision_radius_m;
    let descend = m.hover_input() * 0.9;
    for gap_mm in [3.0, 4.5, 6.0] {
        for substeps in [1, 10] {
            let settings = PlantSettings { substeps, ..Default::default() };
            let (mut beamed, mut free) = (Plant::new(settings.clone()), Plant::new(settings));
            for p in [&mut beamed, &mut free] {
                p.add_room(Vector3::new(-2.0, -2.0, -0.1), Vector3::new(2.0, 2.0, 3.0));
            }
            // The beam's top face at z = 1.0, its edge at x = 0.
            let beam = Aabb::new(Vector3::new(-0.4, -1.5, 0.6), Vector3::new(0.0, 1.5, 1.0));
            beamed.add_obstacle("beam", (beam.min + beam.max) / 2.0, (beam.max - beam.min) / 2.0);
            let mut x = hover_state(1.0 + r + gap_mm * 1e-3);
            x[0] = -0.06;
            x[3] = 0.25;
            let a = beamed.add_drone("cf1", m.clone(), &x, None);
            let b = free.add_drone("cf1", m.clone(), &x, None);
            for step in 0..30 {
                let past_edge = free.state(b)[0] > 0.0;
                let u = if past_edge { descend } else { m.hover_input() };
                beamed.set_command(a, &u);
                free.set_command(b, &u);
                let contacts = beamed.step(0.02);
                free.step(0.02);
                let (xa, xb) = (beamed.state(a), free.state(b));
                let gap = beam.distance(&xb.fixed_rows::<3>(0).into_owned()) - r;
                assert!(gap > 1e-3, "the free flight itself comes within {gap} m of the beam");
                assert!(contacts.is_empty(), "{gap_mm} mm, {substeps} substeps, step {step}: {contacts:?}");
                let pushed = (xa - xb).amax();
                assert!(
                    pushed == 0.0,
                    "{gap_mm} mm, {substeps} substeps, step {step}: pushed by {pushed:.3e} at a gap of {gap:.4} m"
                );
            }
        }
    }
}

/// A box of half extents (0.1, 0.2, 0.2) that starts at x = -0.6 and slides along +x at 0.5 m/s
/// (bouncing at x = 0.6), its centre at height 1 m and `y` \[m\].
fn sliding_box(y: f64) -> MovingBox {
    use safeflight_free_space::Motion;
    MovingBox {
        name: "door".into(),
        center: [-0.6, y, 1.0],
        half_extents: [0.1, 0.2, 0.2],
        motion: Motion::Bounce { velocity_mps: [0.5, 0.0, 0.0], min: [-0.6, y, 1.0], max: [0.6, y, 1.0] },
    }
}

/// A hovering drone at (0, 0, 1) next to `script` for `steps` control steps: its states and the
/// contacts that began, after each step, with or without the idle gate.
fn hover_next_to(
    script: Option<MovingBox>,
    steps: usize,
    skip: bool,
) -> (Vec<State>, Vec<Vec<ContactStart>>) {
    let m = model();
    let mut plant = Plant::new(PlantSettings::default());
    plant.skip_idle_solver_passes = skip;
    plant.add_room(Vector3::new(-1.0, -1.0, -0.1), Vector3::new(1.0, 1.0, 2.0));
    if let Some(script) = script {
        plant.add_moving_obstacle(script, 0.0);
    }
    let id = plant.add_drone("cf1", m.clone(), &hover_state(1.0), None);
    let (mut states, mut contacts) = (Vec::new(), Vec::new());
    for _ in 0..steps {
        plant.set_command(id, &m.hover_input());
        contacts.push(plant.step(0.02));
        states.push(plant.state(id));
    }
    (states, contacts)
}

#[test]
fn a_moving_box_follows_its_script_in_simulation_time() {
    let script = sliding_box(0.5);
    let mut plant = Plant::new(PlantSettings::default());
    plant.add_moving_obstacle(script.clone(), 0.0);
    for step in 1..=150 {
        plant.step(0.02);
        let c = plant.moving_obstacle_centers()[0];
        let want = script.center_at(step as f64 * 0.02);
        assert!((c - want).norm() < 1e-12, "step {step}: {c} vs {want}");
    }
    // The step's start time comes from the caller (the simulation clock).
    plant.step_from(10.0, 0.02);
    assert!((plant.moving_obstacle_centers()[0] - script.center_at(10.02)).norm() < 1e-12);
}

#[test]
fn a_box_sliding_into_a_hovering_drone_pushes_it_with_a_contact_named_after_the_box() {
    let (states, contacts) = hover_next_to(Some(sliding_box(0.0)), 100, true);
    let contacts = contacts.concat();
    assert!(!contacts.is_empty(), "no contact");
    assert_eq!(contacts[0].with, "door");
    assert_eq!(contacts[0].drone, DroneId(0));
    // The box's face meets the drone's sphere at x = -0.07 after (0.6 - 0.1 - 0.07) / 0.5 s.
    let first = states.iter().position(|x| x[3] > 0.1).expect("the drone is pushed along +x");
    assert!((40..=46).contains(&first), "pushed from step {first}");
    let x = states.last().unwrap();
    assert!(x[0] > 0.1, "carried along by the box: x = {}", x[0]);
}

/// A box passing a hovering drone 5 mm clear leaves it exactly as without the box; at every
/// gap, closer ones included, the drone's state departs from the free flight only after a
/// contact with the box was counted.
#[test]
fn no_force_reaches_a_drone_from_a_passing_box_without_a_counted_contact() {
    let r = model().params.collision_radius_m;
    let (free, _) = hover_next_to(None, 150, true);
    let mut touched = 0;
    for gap_mm in [-1.0, 0.0, 0.05, 0.2, 1.0, 3.0, 5.0] {
        // The box's face passes at `gap_mm` from the sphere's side at y = -r.
        let (passed, contacts) = hover_next_to(Some(sliding_box(-(r + gap_mm * 1e-3 + 0.2))), 150, true);
        let first_contact = contacts.iter().position(|c| c.iter().any(|c| c.with == "door"));
        let departure = passed.iter().zip(&free).position(|(a, b)| (a - b).amax() > 0.0);
        if let Some(k) = departure {
            assert!(
                first_contact.is_some_and(|c| c <= k),
                "gap {gap_mm} mm: pushed at step {k}, contact {first_contact:?}"
            );
            touched += 1;
        }
        if gap_mm >= 3.0 {
            assert!(first_contact.is_none() && departure.is_none(), "gap {gap_mm} mm: {contacts:?}");
        }
    }
    assert!(touched >= 2, "the overlapping passes push the drone ({touched})");
}

/// The idle gate sees moving boxes: a box sliding into a drone gives bit for bit the states and
/// contacts of the plant that always runs the solver passes, and the same run twice the same.
#[test]
fn skipping_idle_solver_passes_is_bit_identical_with_a_moving_box() {
    let bits = |xs: &[State]| xs.iter().flat_map(|x| x.iter().map(|v| v.to_bits())).collect::<Vec<_>>();
    for y in [0.0, -0.277, 0.25] {
        let (skipped, contacts) = hover_next_to(Some(sliding_box(y)), 150, true);
        let (reference, reference_contacts) = hover_next_to(Some(sliding_box(y)), 150, false);
        assert_eq!(contacts, reference_contacts, "y = {y}");
        assert!(bits(&skipped) == bits(&reference), "y = {y}");
        let (again, again_contacts) = hover_next_to(Some(sliding_box(y)), 150, true);
        assert_eq!(contacts, again_contacts, "y = {y}");
        assert!(bits(&skipped) == bits(&again), "y = {y}");
    }
}

#[test]
fn the_attitude_integration_step_is_the_worlds() {
    // The filter predicts the lead from this step: it must be what the plant's world uses.
    let settings = PlantSettings { substeps: 10, ..Default::default() };
    let plant = Plant::new(settings.clone());
    let ip = &plant.world.integration_parameters;
    let h = settings.attitude_integration_step_s(0.02);
    assert_eq!(h, 0.02 / (10 * ip.num_solver_iterations) as f64);
    assert!((h - 5e-4).abs() < 1e-15);
}
