//! Thin systems around [`crate::Plant`].

use crate::{DisturbanceStream, PlantBody, PlantResource};
use bevy_ecs::prelude::*;
use safeflight_core::{
    AppliedControl, CollisionRecord, Collisions, Drone, InitialState, Journal, MeasuredState, MissionPhase,
    MissionStatus, MovingObstacle, Obstacle, Room, RunState, Severity, SimClock, Vehicle,
};

/// Creates the room's walls once, a static box for each new obstacle, a kinematic box for each
/// new moving obstacle (where its script has it now, in spawn order) and a body for each new
/// drone (in the order of the drones' scenario index, so that runs are reproducible).
pub fn create_bodies(
    mut commands: Commands,
    mut plant: ResMut<PlantResource>,
    clock: Res<SimClock>,
    room: Option<Res<Room>>,
    obstacles: Query<&Obstacle, Added<Obstacle>>,
    moving: Query<&MovingObstacle, Added<MovingObstacle>>,
    drones: Query<(Entity, &Drone, &Vehicle, &InitialState), Without<PlantBody>>,
) {
    let plant = &mut *plant;
    if !plant.room_built {
        if let Some(room) = room {
            plant.plant.add_room(room.min, room.max);
        }
        plant.room_built = true;
    }
    for o in &obstacles {
        plant.plant.add_obstacle(&o.name, o.center, o.half_extents);
    }
    for m in &moving {
        plant.plant.add_moving_obstacle(m.script.clone(), clock.time_s());
    }
    let mut new: Vec<_> = drones.iter().collect();
    new.sort_by_key(|(_, d, _, _)| d.index);
    for (entity, drone, vehicle, x0) in new {
        let stream = plant
            .disturbance
            .is_active()
            .then(|| DisturbanceStream::new(plant.disturbance.clone(), plant.seed, drone.index));
        let id = plant.plant.add_drone(&drone.name, vehicle.0.clone(), &x0.0, stream);
        commands.entity(entity).insert((PlantBody { id, frozen: false }, MeasuredState(x0.0)));
    }
}

/// Reads every drone's state from the plant. A non-finite state ends the run with an error.
pub fn sense_states(
    plant: Res<PlantResource>,
    clock: Res<SimClock>,
    mut run: ResMut<RunState>,
    mut journal: ResMut<Journal>,
    mut drones: Query<(&Drone, &PlantBody, &mut MeasuredState)>,
) {
    for (drone, body, mut measured) in &mut drones {
        let x = plant.plant.state(body.id);
        if x.iter().all(|v| v.is_finite()) {
            measured.0 = x;
        } else {
            let msg = format!(
                "non-finite state of drone `{}` at step {}: {:?}",
                drone.name,
                clock.step,
                x.as_slice()
            );
            journal.push(clock.step, clock.time_s(), Some(&drone.name), Severity::Error, msg.clone());
            run.fail(msg);
        }
    }
}

/// Holds each drone's applied control over the physics substeps, then records the contacts that
/// began. Stopped drones are frozen in place. A non-finite command, or a body that rapier
/// quarantined (its pose or velocity went non-finite), is a fault: the drone is frozen, the
/// journal says why and the run ends with that error (never a drone that silently stops).
pub fn actuate_plant(
    mut plant: ResMut<PlantResource>,
    clock: Res<SimClock>,
    mut journal: ResMut<Journal>,
    mut run: ResMut<RunState>,
    mut drones: Query<(&Drone, &mut PlantBody, &AppliedControl, &mut Collisions, Option<&MissionStatus>)>,
) {
    let mut fault = |journal: &mut Journal, name: &str, msg: String| {
        journal.push(clock.step, clock.time_s(), Some(name), Severity::Error, msg.clone());
        run.fail(msg);
    };
    for (drone, mut body, u, _, status) in &mut drones {
        if !body.frozen && status.is_some_and(|s| matches!(s.phase, MissionPhase::Stopped(_))) {
            plant.plant.freeze(body.id);
            body.frozen = true;
        }
        if !body.frozen && !u.0.iter().all(|f| f.is_finite()) {
            let msg = format!(
                "non-finite command of drone `{}` at step {}: {:?} N; the drone is stopped",
                drone.name,
                clock.step,
                u.0.as_slice()
            );
            fault(&mut journal, &drone.name, msg);
            plant.plant.freeze(body.id);
            body.frozen = true;
            continue;
        }
        plant.plant.set_command(body.id, &u.0);
    }
    let contacts = plant.plant.step_from(clock.time_s(), clock.dt_s);
    for id in plant.plant.take_quarantined() {
        if let Some((drone, mut body, ..)) = drones.iter_mut().find(|d| d.1.id == id) {
            let msg = format!(
                "the physics engine quarantined drone `{}` at step {} (its pose or velocity went non-finite); the drone is stopped",
                drone.name, clock.step
            );
            fault(&mut journal, &drone.name, msg);
            body.frozen = true;
        }
    }
    if contacts.is_empty() {
        return;
    }
    for (drone, body, _, mut collisions, _) in &mut drones {
        for c in contacts.iter().filter(|c| c.drone == body.id) {
            let time_s =
                clock.time_s() + clock.dt_s * (c.substep + 1) as f64 / plant.plant.settings().substeps as f64;
            journal.push(
                clock.step,
                time_s,
                Some(&drone.name),
                Severity::Warning,
                format!("collision with `{}`", c.with),
            );
            collisions.0.push(CollisionRecord { time_s, with: c.with.clone() });
        }
    }
}
