//! Components and resources shared by several plugins.

use bevy_ecs::prelude::{Component, Resource};
use nalgebra::Vector3;
use safeflight_vehicle::{Input, QuadrotorModel, State};
use std::sync::Arc;

/// Marks a drone entity and names it.
#[derive(Component, Clone, Debug)]
pub struct Drone {
    /// Name from the scenario, unique in a run.
    pub name: String,
    /// Position in the scenario's list of drones (stable ordering for logs and summaries).
    pub index: usize,
}

/// The drone's nominal model (parameters, mixer, dynamics).
#[derive(Component, Clone, Debug)]
pub struct Vehicle(pub Arc<QuadrotorModel>);

/// State the drone starts in (the plant creates its body from it).
#[derive(Component, Clone, Debug)]
pub struct InitialState(pub State);

/// State measured at the start of the step (the plant's truth, no estimator yet).
#[derive(Component, Clone, Debug, Default)]
pub struct MeasuredState(pub State);

/// The reference the controller tracks, world frame.
#[derive(Component, Clone, Debug, Default, PartialEq)]
pub struct Reference {
    /// Position \[m\].
    pub position: Vector3<f64>,
    /// Velocity [m/s].
    pub velocity: Vector3<f64>,
    /// Acceleration [m/s^2] (feed-forward; the LQR of the paper does not use it).
    pub acceleration: Vector3<f64>,
    /// Yaw \[rad\].
    pub yaw: f64,
}

impl Reference {
    /// A hover reference at `position` with yaw `yaw`.
    pub fn hover(position: Vector3<f64>, yaw: f64) -> Self {
        Self { position, yaw, ..Default::default() }
    }

    /// The reference as a 12-state (zero angles except yaw, zero rates).
    pub fn to_state(&self) -> State {
        let mut x = State::zeros();
        x.fixed_rows_mut::<3>(0).copy_from(&self.position);
        x.fixed_rows_mut::<3>(3).copy_from(&self.velocity);
        x[8] = self.yaw;
        x
    }
}

/// A detour point that the deadlock resolution gives a drone flying a waypoint route (world
/// frame \[m\]): while it is set, the route's reference flies there at the route's speed limit
/// and holds it; once it is cleared, the route goes on from there. `None`: the route itself.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq)]
pub struct RouteDetour(pub Option<Vector3<f64>>);

/// The controller's command u_des: motor thrusts \[N\].
#[derive(Component, Clone, Debug, Default)]
pub struct DesiredControl(pub Input);

/// The command sent to the plant u_safe: motor thrusts \[N\], within the motor bounds (the
/// filter's output, or u_des clamped to the motor bounds when no filter runs). Written once a
/// step, in [`crate::SimSystems::Filter`]: by the drone's safety filter when it carries
/// [`FilteredCommand`], by [`crate::pass_through_commands`] otherwise.
#[derive(Component, Clone, Debug, Default)]
pub struct AppliedControl(pub Input);

/// Marks a drone whose [`AppliedControl`] a safety filter writes (the pass-through leaves it).
#[derive(Component, Clone, Copy, Debug, Default)]
pub struct FilteredCommand;

/// Where a drone is in its mission.
#[derive(Clone, Debug, PartialEq)]
pub enum MissionPhase {
    /// On its way.
    Flying,
    /// Done: at its goal and held for the required time.
    Finished,
    /// Stopped early (collision policy, failure); the reason is given.
    Stopped(String),
}

/// Mission progress of a drone.
#[derive(Component, Clone, Debug)]
pub struct MissionStatus {
    /// Current phase.
    pub phase: MissionPhase,
    /// Simulation time at which the drone first reached its goal \[s\].
    pub reached_goal_at_s: Option<f64>,
}

impl Default for MissionStatus {
    fn default() -> Self {
        Self { phase: MissionPhase::Flying, reached_goal_at_s: None }
    }
}

impl MissionStatus {
    /// Finished or stopped: nothing more will happen to this drone.
    pub fn is_done(&self) -> bool {
        !matches!(self.phase, MissionPhase::Flying)
    }
}

/// One contact between a drone and something else.
#[derive(Clone, Debug, PartialEq)]
pub struct CollisionRecord {
    /// Simulation time at which the contact began \[s\].
    pub time_s: f64,
    /// Name of the obstacle, room side or drone touched.
    pub with: String,
}

/// Contacts of a drone, in the order they began.
#[derive(Component, Clone, Debug, Default)]
pub struct Collisions(pub Vec<CollisionRecord>);

/// A static axis-aligned box obstacle (wall, pillar), world frame.
#[derive(Component, Clone, Debug, PartialEq)]
pub struct Obstacle {
    /// Name from the scenario, used in collision reports.
    pub name: String,
    /// Centre \[m\].
    pub center: Vector3<f64>,
    /// Half extents \[m\], all > 0.
    pub half_extents: Vector3<f64>,
}

/// A box obstacle that moves along a scripted path (a door, a swinging bar), world frame: the
/// plant moves a kinematic body along it, the safety filter keeps every plan off the box's
/// predicted poses, the log draws it where it is. See `safeflight_free_space::moving`.
#[derive(Component, Clone, Debug, PartialEq)]
pub struct MovingObstacle {
    /// The box and its script (name, centre at `t = 0`, half extents, motion).
    pub script: safeflight_free_space::MovingBox,
    /// Where the filter's predictions of it come from.
    pub prediction: ObstaclePrediction,
}

impl MovingObstacle {
    /// What a drone observes of it at `now_s`: its centre \[m\] and the velocity of the last
    /// control step of `dt_s` (its displacement over `dt_s`) \[m/s\]. The one observation every
    /// constant-velocity forecast (the filters', the replanner's) starts from.
    pub fn observed(&self, now_s: f64, dt_s: f64) -> (nalgebra::Vector3<f64>, nalgebra::Vector3<f64>) {
        let p = self.script.center_at(now_s);
        (p, (p - self.script.center_at(now_s - dt_s)) / dt_s)
    }
}

/// How the safety filter predicts a moving obstacle over its horizon.
#[derive(Clone, Copy, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub enum ObstaclePrediction {
    /// Its script, known exactly.
    #[default]
    Script,
    /// Its observed velocity held constant, with an error bound that grows as
    /// `0.5 accel_bound_mps2 tau^2` at a look-ahead `tau` (a bound below the obstacle's true
    /// acceleration leaves the filter with wrong predictions, which the summary reports).
    ConstantVelocity {
        /// The acceleration the error bound assumes \[m/s^2\], >= 0.
        accel_bound_mps2: f64,
    },
}

/// The room: an axis-aligned box whose floor, ceiling and sides are walls.
#[derive(Resource, Clone, Debug, PartialEq)]
pub struct Room {
    /// Lower corner \[m\].
    pub min: Vector3<f64>,
    /// Upper corner \[m\].
    pub max: Vector3<f64>,
}

impl Room {
    /// Whether a sphere of `radius` \[m\] at `p` lies inside the room.
    pub fn contains_sphere(&self, p: &Vector3<f64>, radius: f64) -> bool {
        (0..3).all(|i| p[i] - radius >= self.min[i] && p[i] + radius <= self.max[i])
    }
}

/// The run's free space (room, obstacles), built once from the scenario and shared by every
/// plugin that needs it (the safety filter, the log); see `safeflight_free_space`.
#[derive(Resource, Clone, Debug)]
pub struct SceneFreeSpace(pub std::sync::Arc<safeflight_free_space::FreeSpace>);

impl SceneFreeSpace {
    /// The free space of the `room` and the `obstacles` (in the given order); `None` when the
    /// geometry is invalid (non-finite, empty room, non-positive extents).
    pub fn from_parts<'a>(room: &Room, obstacles: impl IntoIterator<Item = &'a Obstacle>) -> Option<Self> {
        let room = safeflight_free_space::Room { min: room.min.into(), max: room.max.into() };
        let boxes = obstacles
            .into_iter()
            .map(|o| {
                safeflight_free_space::BoxObstacle::new(
                    o.name.clone(),
                    o.center.into(),
                    o.half_extents.into(),
                )
            })
            .collect();
        safeflight_free_space::FreeSpace::new(room, boxes).ok().map(|s| Self(std::sync::Arc::new(s)))
    }
}
