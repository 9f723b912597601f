//! The log systems: read the components, call the recorder. Drones are visited in the order of
//! [`Drone::index`] so that files are deterministic.

use crate::McapLog;
use crate::drone_marks::{DroneBody, GoalRegion};
use crate::recorder::{SceneDrone, ScenePath};
use crate::scene::MovingBoxPose;
use bevy_ecs::prelude::*;
use safeflight_core::TelemetryValue;
use safeflight_core::{
    AppliedControl, DesiredControl, Drone, InitialState, Journal, MeasuredState, MovingObstacle, Obstacle,
    Reference, Room, SimClock, Telemetry, Vehicle,
};
use safeflight_mission::Goal;
use safeflight_vehicle::StateExt;

/// Telemetry fields whose name starts with this prefix are wall-clock measurements (solve and
/// planning times); they are logged only with [`crate::LogSettings::wall_clock_fields`].
pub const WALL_CLOCK_PREFIX: &str = "wall_";

/// Fills `order` with the drones' entities sorted by [`Drone::index`].
fn sort_drones<'a>(order: &mut Vec<(usize, Entity)>, drones: impl Iterator<Item = (Entity, &'a Drone)>) {
    order.clear();
    order.extend(drones.map(|(e, d)| (d.index, e)));
    order.sort_by_key(|&(index, _)| index);
}

/// The per-drone components the log reads.
type DroneData = (
    Entity,
    &'static Drone,
    &'static MeasuredState,
    Option<&'static Reference>,
    Option<&'static DesiredControl>,
    Option<&'static AppliedControl>,
    Option<&'static Telemetry>,
);

/// Writes each drone's state, `/tf`, reference, u_des, u_safe and the telemetry records updated
/// this step (at the decimated steps only). Drones without a [`MeasuredState`] are skipped;
/// the other components are optional.
pub fn log_drones(
    clock: Res<SimClock>,
    log: Option<ResMut<McapLog>>,
    drones: Query<DroneData>,
    mut order: Local<Vec<(usize, Entity)>>,
    mut fields: Local<Vec<(&'static str, TelemetryValue)>>,
) {
    let Some(mut log) = log else { return };
    let keep_wall_clock = log.settings.wall_clock_fields;
    let step = clock.step;
    if !step.is_multiple_of(u64::from(log.settings.every_n_steps)) {
        return;
    }
    let t = clock.time_ns();
    sort_drones(&mut order, drones.iter().map(|(e, d, ..)| (e, d)));
    let rec = &mut log.recorder;
    for &(_, entity) in order.iter() {
        let Ok((_, drone, state, reference, u_des, u_safe, telemetry)) = drones.get(entity) else {
            continue;
        };
        let id = rec.drone(&drone.name);
        rec.write_state(id, t, &state.0);
        rec.write_transform(id, t, &state.0);
        if let Some(r) = reference {
            rec.write_reference(id, t, r);
        }
        if let Some(u) = u_des {
            rec.write_u_des(id, t, &u.0);
        }
        if let Some(u) = u_safe {
            rec.write_u_safe(id, t, &u.0);
        }
        for (topic, record) in telemetry.iter().flat_map(|t| &t.records) {
            if record.step == step {
                // Wall-clock measurements would make two runs of one seed differ.
                fields.clear();
                fields.extend(
                    record
                        .fields
                        .iter()
                        .filter(|(name, _)| keep_wall_clock || !name.starts_with(WALL_CLOCK_PREFIX)),
                );
                rec.write_record(id, t, topic, &fields);
            }
        }
    }
}

/// The per-drone components the scene reads (all optional but [`Drone`]).
type SceneData = (
    Entity,
    &'static Drone,
    Option<&'static Telemetry>,
    Option<&'static MeasuredState>,
    Option<&'static InitialState>,
    Option<&'static Goal>,
    Option<&'static Vehicle>,
);

/// Writes `/scene`: everything every `scene_period_s` (and at step 0): the room, the obstacles,
/// the paths, each drone's body, start, goal and trail; in between the paths whose `step` is the
/// current step. Every `trail_period_s` (and at step 0) each drone's measured position is added to
/// its trail (at most `trail_max_points`, the oldest dropped).
pub fn log_scene(
    clock: Res<SimClock>,
    log: Option<ResMut<McapLog>>,
    room: Option<Res<Room>>,
    obstacles: Query<&Obstacle>,
    drones: Query<SceneData>,
    mut order: Local<Vec<(usize, Entity)>>,
) {
    let Some(mut log) = log else { return };
    let log = &mut *log;
    let step = clock.step;
    let periodic = step.is_multiple_of(log.settings.scene_period_steps(clock.dt_s));
    if step.is_multiple_of(log.settings.trail_period_steps(clock.dt_s)) {
        for (entity, .., measured, _, _, _) in &drones {
            if let Some(x) = measured {
                log.trails.add(entity, x.0.position(), log.settings.trail_max_points);
            }
        }
    }
    sort_drones(&mut order, drones.iter().map(|(e, d, ..)| (e, d)));
    let rec = &mut log.recorder;
    let mut paths = Vec::new();
    let mut marks = Vec::new();
    for &(_, entity) in order.iter() {
        let Ok((_, drone, telemetry, _, initial, goal, vehicle)) = drones.get(entity) else {
            continue;
        };
        let id = rec.drone(&drone.name);
        for (name, path) in telemetry.iter().flat_map(|t| &t.paths) {
            if periodic || path.step == step {
                paths.push(ScenePath { drone: id, name, path });
            }
        }
        if periodic {
            marks.push(SceneDrone {
                drone: id,
                start: initial.map(|x| x.0.position()),
                goal: goal.map(|g| GoalRegion { center: g.center, radius_m: g.radius_m }),
                body: vehicle.map(|v| DroneBody {
                    collision_radius_m: v.0.params.collision_radius_m,
                    arm_length_m: v.0.params.arm_length_m,
                }),
                trail: log.trails.points(entity),
            });
        }
    }
    if periodic {
        let mut boxes: Vec<&Obstacle> = obstacles.iter().collect();
        boxes.sort_by(|a, b| a.name.cmp(&b.name));
        rec.write_scene_with_drones(clock.time_ns(), room.as_deref(), &boxes, &paths, &marks);
    } else if !paths.is_empty() {
        rec.write_scene(clock.time_ns(), None, &[], &paths);
    }
}

/// Writes `/scene/moving` at each logged step: every moving obstacle where its script has it at
/// the start of the step (the drones' logged states are of that time too), sorted by name.
/// Nothing without moving obstacles.
pub fn log_moving_obstacles(
    clock: Res<SimClock>,
    log: Option<ResMut<McapLog>>,
    moving: Query<&MovingObstacle>,
) {
    let Some(mut log) = log else { return };
    if moving.is_empty() || !clock.step.is_multiple_of(u64::from(log.settings.every_n_steps)) {
        return;
    }
    let t = clock.time_s();
    let mut boxes: Vec<MovingBoxPose> = moving
        .iter()
        .map(|m| MovingBoxPose {
            name: &m.script.name,
            center: m.script.center_at(t),
            half_extents: m.script.half_extents.into(),
        })
        .collect();
    boxes.sort_by(|a, b| a.name.cmp(b.name));
    log.recorder.write_moving_obstacles(clock.time_ns(), &boxes);
}

/// Writes the Foxglove layout of the drones logged so far, once, after the first logged step
/// (see [`crate::LogSettings::write_layout`]).
pub fn write_layout_once(log: Option<ResMut<McapLog>>) {
    if let Some(mut log) = log
        && log.layout.is_some()
    {
        log.write_pending_layout();
    }
}

/// Writes the journal entries added this step on `/events`.
pub fn log_events(clock: Res<SimClock>, log: Option<ResMut<McapLog>>, journal: Option<Res<Journal>>) {
    if let (Some(mut log), Some(journal)) = (log, journal) {
        log.write_new_events(&journal, clock.time_ns());
    }
}

/// Closes the current chunk after the last step of each `chunk_period_s` of simulation time
/// (steps `N-1, 2N-1, ...`), so that a killed run leaves its file readable up to at most two
/// periods before its end.
pub fn close_chunk_on_period(clock: Res<SimClock>, log: Option<ResMut<McapLog>>) {
    let Some(mut log) = log else { return };
    if (clock.step + 1).is_multiple_of(log.settings.chunk_period_steps(clock.dt_s)) {
        log.recorder.close_chunk();
    }
}
