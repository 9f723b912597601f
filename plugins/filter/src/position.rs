//! The filter's position constraints: the free space along the horizon.
//!
//! The sphere of radius `r_f` (the vehicle's radius plus `clearance_m`) must stay in the room
//! and off every obstacle at every step of the plan, with the disturbance tube around it:
//!
//! - **Room.** Per-axis bounds on the position: the room shrunk by `r_f`, the tube `s(i)` and
//!   the linearisation margin (at the plan's end also the terminal law's excursion), as the
//!   other state bounds.
//! - **Obstacles, in the QP.** Each step `i = 1..=T` gets the safe corridor of
//!   `safeflight_free_space` around its nominal position `p̄(i)`: up to `P` separating planes
//!   `n'p >= o` and a trust cube, both tightened by the tube in the plane's direction
//!   (`sum_c |n_c| s_c(i)`, the support of the tube box) and the margin. The corridors are
//!   rebuilt around every new nominal (every QP of the sequential loop). The braking tail after
//!   `T` stays in the corridor of step `T` (its box and planes, tightened by the tube at each
//!   tail step): the corridor is free space, and the tail moves a few centimetres from `p(T)`.
//! - **Obstacles, on the rollout.** Every plan the filter accepts (including `u_des` itself) is
//!   checked on the nonlinear rollout against the exact distance to every obstacle it can
//!   reach, the tube included ([`FreeSpace::sphere_clear_in_box`]): the planes only make the
//!   QP convex, the certificate is exact.
//!
//! Between two steps the sphere moves less than `v dt` (1 cm at 0.5 m/s and 50 Hz); the chord
//! between two checked centres comes closer to a box corner than its ends by at most
//! `(v dt)^2 / (8 r_f)` (0.2 mm there), which the clearance absorbs.

use crate::qp_layout::{PlaneRow, QpLayout, Row};
use nalgebra::Vector3;
use safeflight_free_space::{Aabb, CorridorSettings, FreeSpace, Halfspace, StepCorridor};
use safeflight_vehicle::{State, StateExt};

/// Marks a plane slot without a plane.
const NO_OBSTACLE: u32 = u32::MAX;

/// How far beyond the upper x bound an empty plane slot lies \[m\].
const EMPTY_SLOT_SLACK_M: f64 = 1.0;

/// The position side of one filter (see the module docs).
pub(crate) struct PositionConstraints {
    /// `r_f` \[m\].
    radius: f64,
    settings: CorridorSettings,
    /// Tightening of the QP's position constraints per step `0..=N`: tube + margin (+ terminal
    /// at `N`, the end of the braking tail, `T` without one).
    qp_shrink: Vec<Vector3<f64>>,
    /// Tightening of the certificate per step: tube (+ terminal at `N`).
    check_tube: Vec<Vector3<f64>>,
    /// The corridors of the last QP, steps `1..=T` at `[0..T)`.
    corridors: Vec<StepCorridor>,
    /// The obstacle behind each plane slot of the QP, in row order.
    slot_obstacle: Vec<u32>,
    /// Scratch: candidate obstacles.
    candidates: Vec<u32>,
}

impl PositionConstraints {
    /// For a horizon of `t` steps and a plan of `tube.len() - 1` (the horizon and the braking
    /// tail): `radius` \[m\], the tube's and the terminal law's position parts and the position
    /// margin \[m\].
    pub(crate) fn new(
        radius: f64,
        settings: CorridorSettings,
        t: usize,
        tube: &[State],
        terminal: &State,
        margin_m: f64,
    ) -> Self {
        let n = tube.len() - 1;
        let check_tube: Vec<Vector3<f64>> = (0..=n)
            .map(|i| tube[i].position() + if i == n { terminal.position() } else { Vector3::zeros() })
            .collect();
        let qp_shrink = check_tube.iter().map(|s| s.add_scalar(margin_m)).collect();
        Self {
            radius,
            settings,
            qp_shrink,
            check_tube,
            corridors: vec![StepCorridor::default(); t],
            slot_obstacle: vec![NO_OBSTACLE; t * settings.max_planes],
            candidates: Vec::new(),
        }
    }

    /// `r_f` \[m\].
    pub(crate) fn radius(&self) -> f64 {
        self.radius
    }

    /// The corridors of the last QP (steps `1..=T`).
    pub(crate) fn corridors(&self) -> &[StepCorridor] {
        &self.corridors
    }

    /// The room bounds of the certificate: positions of `lo`/`hi` (steps `1..=N`) from the room
    /// shrunk by `r_f`, the tube, the margin and (at `N`) the terminal excursion.
    pub(crate) fn fill_room_bounds(&self, space: &FreeSpace, lo: &mut [State], hi: &mut [State]) {
        let room = space.room().aabb().inflated(-self.radius);
        for i in 1..lo.len() {
            for c in 0..3 {
                lo[i][c] = room.min[c] + self.qp_shrink[i][c];
                hi[i][c] = room.max[c] - self.qp_shrink[i][c];
            }
        }
    }

    /// Builds the corridor of every step around the nominal positions `nominal[1..=T]`, writes
    /// its planes into `layout` and its box into the positions of `qp_lo`/`qp_hi` (intersected
    /// with the room bounds `lo`/`hi`); the steps of the braking tail (`T+1..=N`) get the box of
    /// step `T` (see [`Self::tail_plane`] for its planes).
    pub(crate) fn set_corridors(
        &mut self,
        space: &FreeSpace,
        nominal: &[State],
        layout: &mut QpLayout,
        (lo, hi): (&[State], &[State]),
        (qp_lo, qp_hi): (&mut [State], &mut [State]),
    ) {
        let reach = self.radius + self.settings.trust_radius_m;
        let t = self.corridors.len();
        space.candidates(&bounding_box(&nominal[1..=t]), reach, &mut self.candidates);
        let p = layout.planes_per_step;
        for i in 1..=t {
            let corridor = &mut self.corridors[i - 1];
            space.corridor(&nominal[i].position(), self.radius, &self.settings, &self.candidates, corridor);
            let s = &self.qp_shrink[i];
            for c in 0..3 {
                qp_lo[i][c] = lo[i][c].max(corridor.bounds.min[c] + s[c]);
                qp_hi[i][c] = hi[i][c].min(corridor.bounds.max[c] - s[c]);
            }
            for slot in 0..p {
                let (row, obstacle) = match corridor.planes.get(slot) {
                    Some(h) => (tightened_row(h, s), h.obstacle),
                    // A slot without a plane: 1 m beyond the upper x bound, never active (a
                    // repeat of the bound itself would make the QP degenerate for Clarabel).
                    None => {
                        (PlaneRow { a: [1.0, 0.0, 0.0], beta: qp_hi[i][0] + EMPTY_SLOT_SLACK_M }, NO_OBSTACLE)
                    }
                };
                layout.set_plane(i, slot, row);
                self.slot_obstacle[(i - 1) * p + slot] = obstacle;
            }
        }
        for i in t + 1..qp_lo.len() {
            let (bounds, s) = (&self.corridors[t - 1].bounds, &self.qp_shrink[i]);
            for c in 0..3 {
                qp_lo[i][c] = lo[i][c].max(bounds.min[c] + s[c]);
                qp_hi[i][c] = hi[i][c].min(bounds.max[c] - s[c]);
            }
        }
    }

    /// Plane `slot` of step `T`'s corridor as a constraint on the position at tail step `i`
    /// (`> T`), tightened by the tube and margin there: `a'p <= beta`. `None` for an empty slot.
    pub(crate) fn tail_plane(&self, i: usize, slot: usize) -> Option<PlaneRow> {
        let t = self.corridors.len();
        let h = self.corridors[t - 1].planes.get(slot)?;
        Some(tightened_row(h, &self.qp_shrink[i]))
    }

    /// The obstacle behind a plane row of the last QP (`None` for other rows and empty slots).
    pub(crate) fn row_obstacle(&self, layout: &QpLayout, k: usize) -> Option<u32> {
        match layout.rows[k] {
            Row::Plane { .. } => {
                Some(self.slot_obstacle[k - layout.first_plane]).filter(|&o| o != NO_OBSTACLE)
            }
            _ => None,
        }
    }

    /// The plane row of step `i` of the last QP that keeps `obstacle` away, if any.
    pub(crate) fn plane_row_for(&self, layout: &QpLayout, i: usize, obstacle: u32) -> Option<usize> {
        let p = layout.planes_per_step;
        (0..p)
            .find(|&slot| self.slot_obstacle[(i - 1) * p + slot] == obstacle)
            .map(|slot| layout.first_plane + (i - 1) * p + slot)
    }

    /// Whether the spheres of `states[1..=N]` keep clear of every obstacle, with the tube around
    /// them (and, with `with_margin`, the linearisation margin too): the exact certificate.
    pub(crate) fn rollout_clear(&mut self, space: &FreeSpace, states: &[State], with_margin: bool) -> bool {
        let widest = self.qp_shrink.iter().fold(0.0f64, |m, s| m.max(s.max()));
        space.candidates(&bounding_box(&states[1..]), self.radius + widest, &mut self.candidates);
        if self.candidates.is_empty() {
            return true;
        }
        (1..states.len()).all(|i| {
            let tube = if with_margin { &self.qp_shrink[i] } else { &self.check_tube[i] };
            space.sphere_clear_in_box(&states[i].position(), tube, self.radius, &self.candidates)
        })
    }
}

/// The QP row of the corridor half-space `h` tightened by `s` in its direction:
/// `n'p >= o + sum |n_c| s_c  <=>  -n'p <= -(o + ...)`.
fn tightened_row(h: &Halfspace, s: &Vector3<f64>) -> PlaneRow {
    let tighten: f64 = (0..3).map(|c| h.normal[c].abs() * s[c]).sum();
    PlaneRow { a: [-h.normal.x, -h.normal.y, -h.normal.z], beta: -(h.offset + tighten) }
}

/// The bounding box of the states' positions.
fn bounding_box(states: &[State]) -> Aabb {
    let first = states[0].position();
    states.iter().fold(Aabb::point(&first), |b, x| b.including(&x.position()))
}
