//! The free space of a scenario, described once and shared by the planner, the safety filter,
//! the scenario check and the plant's contact accounting (pure Rust, no ECS).
//!
//! # What is described
//! - [`FreeSpace`]: the room (an axis-aligned box whose floor, ceiling and sides are walls) and
//!   the named axis-aligned box obstacles, with exact queries: the distance from a point to each
//!   surface, where a sphere placed at a point conflicts with the scene, and the convex safe
//!   corridor around a point ([`StepCorridor`]).
//! - [`Clearances`]: one vehicle's collision radius `r` and the two clearances kept on top of
//!   it, and the relation between them.
//!
//! # The clearances and how they relate
//! The vehicle is a sphere of radius `r` (0.07 m for a Crazyflie 2.0); a contact is a gap of
//! zero between that sphere and a surface. Three radii are measured from the sphere's centre:
//!
//! | radius | who keeps it | meaning |
//! |---|---|---|
//! | `r` | the plant | the hard collision radius: closer is a collision |
//! | `r_f = r + filter_clearance_m` | the safety filter | every predicted state of every certified plan keeps its centre this far from every surface, disturbance tube included |
//! | `r_p = r + planner_margin_m` | the planner | every planned path and trajectory keeps this clearance |
//!
//! The relations, checked by [`Clearances::validate`] and [`Clearances::check_tracking`]:
//! 1. `r_p >= r_f`: the reference is never where the filter may not go.
//! 2. `planner_margin_m >= filter_clearance_m + tracking`, where `tracking` is how far the
//!    filter's certified plans may end from a hover at the reference (the disturbance tube at the
//!    end of the horizon plus the terminal law's excursion): a drone holding a reference that
//!    grazes an obstacle at `r_p` can still be certified there.
//! 3. A state the filter may hold is a state the planner may plan from: the planner accepts a
//!    start whose clearance is at least `r` (outside the hard radius), and when it lies inside
//!    `r_p` its path first leads out of the margin, never closer to a surface than the start.
//!
//! # Corridors
//! [`FreeSpace::corridor`] gives, around a point `c` (a step of a predicted plan), a convex
//! polytope of centres whose spheres of radius `R` touch nothing: one separating half-space per
//! nearby obstacle at its exact closest point to `c` (obstacles behind a plane already held need
//! none), the room shrunk by `R`, and a trust box around `c` that keeps every obstacle without a
//! plane out of reach. See [`corridor`] for the construction and its proof of safety.
#![warn(missing_docs)]

mod aabb;
mod clearances;
pub mod corridor;
pub mod moving;
mod space;

#[cfg(test)]
mod test;

pub use aabb::{Aabb, segment_box_closer_than};
pub use clearances::{ClearanceError, Clearances};
pub use corridor::{CorridorSettings, Halfspace, StepCorridor};
pub use moving::{Axis, Motion, MotionError, MovingBox};
pub use space::{
    BoxObstacle, Conflict, FreeSpace, GeometryError, Room, RoomFace, Surface, sphere_clear_of_box,
};
