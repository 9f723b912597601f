//! The rapier world of one run.

use crate::convert::{from_glam, quat_from_glam, quat_to_glam, to_glam};
use crate::disturbance::DisturbanceStream;
use nalgebra::{UnitQuaternion, Vector3};
use rapier3d_f64::glamx::DPose3;
use rapier3d_f64::prelude::*;
use safeflight_free_space::MovingBox;
use safeflight_vehicle::{Input, QuadrotorModel, State};
use std::sync::Arc;

/// Settings of the plant.
#[derive(Clone, Debug, PartialEq)]
pub struct PlantSettings {
    /// Gravitational acceleration [m/s^2], along world -z.
    pub gravity_mps2: f64,
    /// Physics steps per control step (>= 1).
    pub substeps: u32,
    /// Thickness of the room's walls, floor and ceiling \[m\].
    pub wall_thickness_m: f64,
}

impl Default for PlantSettings {
    fn default() -> Self {
        Self { gravity_mps2: 9.81, substeps: 10, wall_thickness_m: 0.1 }
    }
}

impl PlantSettings {
    /// The step \[s\] with which the plant integrates the attitude over a control step of
    /// `dt` \[s\]: rapier moves each body with its velocity at the end of every solver
    /// iteration of every substep (semi-implicit Euler), so the attitude leads the exact flow
    /// by half this step times the change of body rate (see `safeflight_filter::IntegratorLead`).
    pub fn attitude_integration_step_s(&self, dt: f64) -> f64 {
        let iterations = IntegrationParameters::default().num_solver_iterations;
        dt / (self.substeps.max(1) as usize * iterations.max(1)) as f64
    }
}

/// Index of a drone in the plant.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct DroneId(pub usize);

/// A contact that began during a step.
#[derive(Clone, Debug, PartialEq)]
pub struct ContactStart {
    /// The drone.
    pub drone: DroneId,
    /// What it touched: an obstacle's name, a room side (`floor`, `ceiling`, `wall_x_min`, ...)
    /// or another drone's name.
    pub with: String,
    /// Substep within the control step at which it began (0-based).
    pub substep: u32,
}

/// Gap below which two shapes are in contact \[m\].
pub const CONTACT_TOLERANCE_M: f64 = 1e-4;

/// The largest impulse (normal or friction) [N s] the solver applied through a contact pair in
/// the last rapier step.
///
/// rapier keeps speculative contacts up to its prediction distance (2 cm) from a surface, but
/// its solver gives a separated point an impulse only when the bodies would otherwise cross
/// within the step, and its position correction may push a body that touched back out to a
/// positive gap within the same step. So a contact is a gap below [`CONTACT_TOLERANCE_M`] *or*
/// any non-zero impulse: no force reaches a drone that the plant does not count.
fn applied_impulse(pair: &ContactPair) -> f64 {
    let PairContacts::Rigid(rigid) = &pair.contacts else { return 0.0 };
    rigid
        .solver_manifolds()
        .iter()
        .flat_map(|m| &m.points)
        .map(|p| p.data.impulse.abs().max(p.data.tangent_impulse.abs().max()))
        .fold(0.0, f64::max)
}

struct DroneBody {
    body: RigidBodyHandle,
    collider: ColliderHandle,
    model: Arc<QuadrotorModel>,
    command: Input,
    disturbance: Option<DisturbanceStream>,
    /// This control step's disturbance sample: force \[N\] world frame, torque [N m] body frame.
    sample: (Vector3<f64>, Vector3<f64>),
    touching: Vec<u32>,
    frozen: bool,
}

/// A box moved along its script: a kinematic position-based body whose next pose is set at
/// every physics substep, so that rapier gives it the velocity that reaches it.
struct MovingBody {
    body: RigidBodyHandle,
    script: MovingBox,
    /// The script's top speed [m/s] (for [`Plant::no_solver_contact_possible`]).
    max_speed_mps: f64,
}

/// Most moving drones for which [`Plant::step`] looks for steps that cannot have a contact: the
/// test is pairwise, and with more drones it costs what the skipped passes save (callgrind of
/// `bench-case`: 4 drones 461.7 M instructions with it, 461.4 M without; 16 drones 1820 M and
/// 1802 M; one drone on paper_maze saves about 10 M).
const IDLE_GATE_MAX_DRONES: usize = 1;

/// The physics world: drones, obstacles, moving obstacles and the room, stepped at the control
/// rate.
///
/// Moving obstacles are kinematic bodies that follow their scripts in simulation time: a step
/// from `t0` moves each to `center_at(t0 + (k + 1) dt / substeps)` over substep `k`, pushing
/// the drones in their way (with the box's velocity) and counting those contacts like any
/// other.
///
/// ## Performance note
/// All drones share one rapier world and one step, so contacts between drones are found too.
/// A control step costs `substeps` rapier steps.
pub struct Plant {
    world: PhysicsWorld,
    settings: PlantSettings,
    /// Collider names, indexed by the collider's `user_data`.
    names: Vec<String>,
    drones: Vec<DroneBody>,
    touching_now: Vec<u32>,
    /// The static boxes (centre, half extents) [m], for [`Self::no_solver_contact_possible`].
    boxes: Vec<(Vector3<f64>, Vector3<f64>)>,
    /// The moving boxes, in the order they were added.
    moving: Vec<MovingBody>,
    /// Control steps taken by [`Self::step`] (its clock: `steps * dt`).
    steps: u64,
    /// rapier's (PGS, stabilization) iterations per internal substep when a contact is possible.
    solver_passes: (usize, usize),
    /// Skip the solver passes of the steps that cannot have a contact (off only in tests).
    skip_idle_solver_passes: bool,
    /// Drones quarantined by rapier, not yet taken by [`Self::take_quarantined`].
    quarantined: Vec<DroneId>,
}

impl Plant {
    /// An empty world with gravity along -z.
    pub fn new(settings: PlantSettings) -> Self {
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, 0.0, -settings.gravity_mps2);
        // rapier's benchmark counters are on by default; nothing reads them, and keeping them
        // costs a walk over every solver color bucket per step (the simulation is unchanged).
        world.physics_pipeline.counters.disable();
        // rapier reuses ("recycles") a pair's contact points while the bodies move less than 5 cm
        // relative to each other. A drone sliding over the top of a beam keeps the top face's
        // contact after it has passed the edge, and the stale plane pushes it up at a true gap of
        // several millimetres (seen: 5.7 mm). Contacts are recomputed every step instead: the
        // solver then only acts on the exact geometry, which the contact accounting checks.
        world.integration_parameters.contact_recycling = false;
        let ip = &world.integration_parameters;
        let solver_passes = (ip.num_internal_pgs_iterations, ip.num_internal_stabilization_iterations);
        Self {
            world,
            settings,
            names: Vec::new(),
            drones: Vec::new(),
            touching_now: Vec::new(),
            boxes: Vec::new(),
            moving: Vec::new(),
            steps: 0,
            solver_passes,
            skip_idle_solver_passes: true,
            quarantined: Vec::new(),
        }
    }

    /// The plant's settings.
    pub fn settings(&self) -> &PlantSettings {
        &self.settings
    }

    fn add_static_box(&mut self, name: &str, center: Vector3<f64>, half_extents: Vector3<f64>) {
        let id = self.names.len() as u128;
        self.names.push(name.to_owned());
        self.boxes.push((center, half_extents));
        let collider = ColliderBuilder::cuboid(half_extents.x, half_extents.y, half_extents.z)
            .translation(to_glam(&center))
            .user_data(id)
            .build();
        self.world.colliders.insert(collider);
    }

    /// Adds a static axis-aligned box obstacle, centre and half extents \[m\].
    pub fn add_obstacle(&mut self, name: &str, center: Vector3<f64>, half_extents: Vector3<f64>) {
        self.add_static_box(name, center, half_extents);
    }

    /// Adds a box that moves along `script` (named `script.name` in contacts), placed where the
    /// script has it at time `t_s` \[s\] (0 before the first step). The script must be valid
    /// ([`MovingBox::validate`]).
    pub fn add_moving_obstacle(&mut self, script: MovingBox, t_s: f64) {
        let id = self.names.len() as u128;
        self.names.push(script.name.clone());
        let center = script.center_at(t_s);
        let body = RigidBodyBuilder::kinematic_position_based()
            .translation(to_glam(&center))
            .can_sleep(false)
            .build();
        let body = self.world.bodies.insert(body);
        let [hx, hy, hz] = script.half_extents;
        let collider = ColliderBuilder::cuboid(hx, hy, hz).user_data(id).build();
        self.world.colliders.insert_with_parent(collider, body, &mut self.world.bodies);
        let max_speed_mps = script.max_speed_mps();
        self.moving.push(MovingBody { body, script, max_speed_mps });
    }

    /// The centre of each moving obstacle now \[m\], in the order they were added.
    pub fn moving_obstacle_centers(&self) -> Vec<Vector3<f64>> {
        self.moving.iter().map(|m| from_glam(self.world.bodies[m.body].translation())).collect()
    }

    /// Encloses the room `[min, max]` \[m\] with a floor, a ceiling and four sides.
    pub fn add_room(&mut self, min: Vector3<f64>, max: Vector3<f64>) {
        let t = self.settings.wall_thickness_m;
        let c = (min + max) / 2.0;
        let h = (max - min) / 2.0 + Vector3::repeat(t);
        let sides = [
            ("wall_x_min", 0, -1.0),
            ("wall_x_max", 0, 1.0),
            ("wall_y_min", 1, -1.0),
            ("wall_y_max", 1, 1.0),
            ("floor", 2, -1.0),
            ("ceiling", 2, 1.0),
        ];
        for (name, axis, sign) in sides {
            let mut center = c;
            center[axis] = if sign < 0.0 { min[axis] - t / 2.0 } else { max[axis] + t / 2.0 };
            let mut half = h;
            half[axis] = t / 2.0;
            self.add_static_box(name, center, half);
        }
    }

    /// Adds a drone at state `x0` (position, velocity, ZYX angles, body rates). Its collider is
    /// a sphere of the vehicle's collision radius; mass and inertia come from the vehicle.
    pub fn add_drone(
        &mut self,
        name: &str,
        model: Arc<QuadrotorModel>,
        x0: &State,
        disturbance: Option<DisturbanceStream>,
    ) -> DroneId {
        let p = &model.params;
        let rotation = UnitQuaternion::from_euler_angles(x0[6], x0[7], x0[8]);
        let omega_world = rotation * Vector3::new(x0[9], x0[10], x0[11]);
        let inertia = Vector::new(p.inertia_kg_m2[0], p.inertia_kg_m2[1], p.inertia_kg_m2[2]);
        let body = RigidBodyBuilder::dynamic()
            .pose(DPose3::from_parts(Vector::new(x0[0], x0[1], x0[2]), quat_to_glam(&rotation)))
            .linvel(Vector::new(x0[3], x0[4], x0[5]))
            .angvel(to_glam(&omega_world))
            .additional_mass_properties(MassProperties::new(Vector::ZERO, p.mass_kg, inertia))
            .can_sleep(false)
            .ccd_enabled(true)
            .build();
        let body = self.world.bodies.insert(body);
        let id = self.names.len() as u128;
        self.names.push(name.to_owned());
        let collider = ColliderBuilder::ball(p.collision_radius_m).density(0.0).user_data(id).build();
        let collider = self.world.colliders.insert_with_parent(collider, body, &mut self.world.bodies);
        let command = model.hover_input();
        self.drones.push(DroneBody {
            body,
            collider,
            model,
            command,
            disturbance,
            sample: (Vector3::zeros(), Vector3::zeros()),
            touching: Vec::new(),
            frozen: false,
        });
        DroneId(self.drones.len() - 1)
    }

    /// Sets the motor thrusts \[N\] held during the next step; clamped to the motor bounds.
    /// Returns the clamped command.
    pub fn set_command(&mut self, id: DroneId, u: &Input) -> Input {
        let d = &mut self.drones[id.0];
        d.command = d.model.clamp_input(u);
        d.command
    }

    /// The drones whose bodies rapier quarantined (disabled because their pose or velocity went
    /// non-finite) since the last call; each once.
    pub fn take_quarantined(&mut self) -> Vec<DroneId> {
        std::mem::take(&mut self.quarantined)
    }

    fn collect_quarantined(&mut self) {
        for handle in self.world.quarantine().bodies() {
            if let Some(i) = self.drones.iter().position(|d| d.body == *handle) {
                let id = DroneId(i);
                if !self.drones[i].frozen && !self.quarantined.contains(&id) {
                    self.drones[i].frozen = true;
                    self.quarantined.push(id);
                }
            }
        }
    }

    /// Stops simulating a drone: its body becomes fixed where it is (a crashed, disarmed drone).
    pub fn freeze(&mut self, id: DroneId) {
        let d = &mut self.drones[id.0];
        d.frozen = true;
        if let Some(b) = self.world.bodies.get_mut(d.body) {
            b.set_linvel(Vector::ZERO, false);
            b.set_angvel(Vector::ZERO, false);
            b.set_body_type(RigidBodyType::Fixed, false);
        }
    }

    /// The drone's state: position, velocity (world), ZYX Euler angles, body rates.
    pub fn state(&self, id: DroneId) -> State {
        let b = &self.world.bodies[self.drones[id.0].body];
        let q = quat_from_glam(*b.rotation());
        let (roll, pitch, yaw) = q.euler_angles();
        let omega_body = q.inverse() * from_glam(b.angvel());
        let p = from_glam(b.translation());
        let v = from_glam(b.linvel());
        State::from_column_slice(&[
            p.x,
            p.y,
            p.z,
            v.x,
            v.y,
            v.z,
            roll,
            pitch,
            yaw,
            omega_body.x,
            omega_body.y,
            omega_body.z,
        ])
    }

    /// Advances the world by one control step of `dt` \[s\] from the time `steps * dt` (`steps`:
    /// the control steps taken so far): [`Self::step_from`] on the plant's own clock.
    pub fn step(&mut self, dt: f64) -> Vec<ContactStart> {
        self.step_from(self.steps as f64 * dt, dt)
    }

    /// Advances the world by one control step of `dt` \[s\] that starts at simulation time `t0_s`
    /// \[s\]: `substeps` physics steps holding each drone's command and its disturbance sample,
    /// each moving obstacle reaching its scripted pose at the end of each substep. Returns the
    /// contacts that began.
    pub fn step_from(&mut self, t0_s: f64, dt: f64) -> Vec<ContactStart> {
        let n = self.settings.substeps.max(1);
        self.world.integration_parameters.dt = dt / n as f64;
        self.steps += 1;
        // One sample per drone and control step, drawn in drone order (kept in the drone: no
        // allocation per step).
        for d in &mut self.drones {
            if let Some(stream) = d.disturbance.as_mut() {
                d.sample = stream.sample();
            }
        }
        let mut started = Vec::new();
        for substep in 0..n {
            for d in &self.drones {
                if d.frozen {
                    continue;
                }
                let (force_dist, torque_dist) = &d.sample;
                let body = &mut self.world.bodies[d.body];
                // The body-fixed wrench is held in the world frame over the substep, while the
                // body turns: take it at the substep's mid-point attitude (predicted with the
                // current rates), not at its start, or the torque's direction lags by half the
                // substep's turn (a rate error of up to 1.4e-2 rad/s per control step).
                let half_turn = from_glam(body.angvel()) * (0.5 * dt / n as f64);
                let rotation = UnitQuaternion::from_scaled_axis(half_turn) * quat_from_glam(*body.rotation());
                let (thrust, torque) = d.model.mixer.wrench(&d.command);
                let force = rotation * Vector3::new(0.0, 0.0, thrust) + force_dist;
                let torque = rotation * (torque + torque_dist);
                body.reset_forces(false);
                body.reset_torques(false);
                body.add_force(to_glam(&force), true);
                body.add_torque(to_glam(&torque), true);
            }
            let t_end = t0_s + dt * (substep + 1) as f64 / n as f64;
            for m in &self.moving {
                let next = m.script.center_at(t_end);
                self.world.bodies[m.body].set_next_kinematic_translation(to_glam(&next));
            }
            // The PGS and stabilization passes only solve constraints: with no solver contact
            // (and no joint) they change nothing, so steps that cannot have one skip them.
            let (pgs, stabilization) =
                if self.skip_idle_solver_passes && self.no_solver_contact_possible(t_end) {
                    (0, 0)
                } else {
                    self.solver_passes
                };
            let ip = &mut self.world.integration_parameters;
            ip.num_internal_pgs_iterations = pgs;
            ip.num_internal_stabilization_iterations = stabilization;
            self.world.step();
            self.collect_quarantined();
            self.collect_contacts(substep, &mut started);
        }
        started
    }

    /// Whether the next rapier step (ending at `t_end_s` \[s\]) surely has no solver contact:
    /// every moving drone is farther from every box and every other drone than twice the
    /// prediction distance plus twice the distance the two can close in one step. rapier only
    /// makes solver contacts closer than the prediction distance (or that close within the
    /// step), measured at the poses the step starts from, which are the current ones; a moving
    /// box counts with the hull of its poses over the step (from its current pose to its next)
    /// and its top speed.
    fn no_solver_contact_possible(&self, t_end_s: f64) -> bool {
        if self.drones.iter().filter(|d| !d.frozen).count() > IDLE_GATE_MAX_DRONES {
            return false;
        }
        let ip = &self.world.integration_parameters;
        let (prediction, dt) = (ip.prediction_distance(), ip.dt);
        let ball = |d: &DroneBody| {
            let b = &self.world.bodies[d.body];
            let r = d.model.params.collision_radius_m;
            (from_glam(b.translation()), r, b.linvel().length() + b.angvel().length() * r)
        };
        let clear = |gap: f64, speed: f64| gap > 2.0 * prediction + 2.0 * dt * speed;
        for (i, d) in self.drones.iter().enumerate() {
            if d.frozen {
                continue;
            }
            let (p, r, speed) = ball(d);
            for (center, half) in &self.boxes {
                let outside = ((p - center).abs() - half).map(|v| v.max(0.0)).norm();
                if !clear(outside - r, speed) {
                    return false;
                }
            }
            for m in &self.moving {
                let now = from_glam(self.world.bodies[m.body].translation());
                let half = Vector3::from(m.script.half_extents);
                let hull =
                    m.script.swept(t_end_s - dt, t_end_s).including(&(now - half)).including(&(now + half));
                if !clear(hull.distance(&p) - r, speed + m.max_speed_mps) {
                    return false;
                }
            }
            for (j, e) in self.drones.iter().enumerate() {
                if j != i {
                    let (q, re, speed_e) = ball(e);
                    if !clear((p - q).norm() - r - re, speed + speed_e) {
                        return false;
                    }
                }
            }
        }
        true
    }

    fn collect_contacts(&mut self, substep: u32, started: &mut Vec<ContactStart>) {
        for (i, d) in self.drones.iter_mut().enumerate() {
            self.touching_now.clear();
            let me = &self.world.colliders[d.collider];
            for pair in self.world.narrow_phase.contact_pairs_with(d.collider) {
                let other = if pair.collider1 == d.collider { pair.collider2 } else { pair.collider1 };
                let Some(c) = self.world.colliders.get(other) else { continue };
                // Exact test: the narrow phase only says the shapes are close.
                let gap =
                    rapier3d_f64::parry::query::distance(me.position(), me.shape(), c.position(), c.shape())
                        .map_or(f64::INFINITY, |d| d.distance);
                if gap <= CONTACT_TOLERANCE_M || applied_impulse(pair) > 0.0 {
                    self.touching_now.push(c.user_data as u32);
                }
            }
            self.touching_now.sort_unstable();
            self.touching_now.dedup();
            for &other in &self.touching_now {
                if d.touching.binary_search(&other).is_err() {
                    started.push(ContactStart {
                        drone: DroneId(i),
                        with: self.names[other as usize].clone(),
                        substep,
                    });
                }
            }
            std::mem::swap(&mut d.touching, &mut self.touching_now);
        }
    }
}

#[cfg(test)]
mod test;
