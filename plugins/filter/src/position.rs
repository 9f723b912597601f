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
//!
//! # Moving obstacles
//! A [`MovingObstacles`] in the request (scripted boxes, other drones' certified plans) is asked
//! for one box per obstacle and plan step `i`, holding it over a window of time (from now):
//!
//! - `i < T`: `[(i-1) dt, (i+1) dt]`, so that both ends of every step's chord are checked
//!   against everywhere the obstacle is during that step;
//! - `i >= T` (the end of the horizon, the braking tail and the hover after it):
//!   `[(T-1) dt, N dt + moving_lookahead_s]`, one box: the corridor of step `T`, which the tail
//!   and the terminal hover stay in, keeps off the obstacle until `moving_lookahead_s` after
//!   the plan's end.
//!
//! Only the obstacles that can matter are asked: those whose whole track
//! ([`MovingObstacles::reach`]) comes within the sphere and its widest tube of the *region*, the
//! box around the current position and the previous plan grown by [`REGION_MARGIN_M`]; and a
//! plan is accepted only if every position of it lies in the region, so the ones left out
//! cannot be touched (with 64 drones, a drone asks about its neighbours only). The region is
//! known before the step ([`crate::PredictiveFilter::moving_region`]), so callers can tell
//! which drones' filters cannot interact this step and run those in parallel.
//!
//! These boxes enter each step's corridor and the exact rollout check like static ones. The
//! certificate is then: every plan step, and the hover after the plan for
//! `moving_lookahead_s`, keeps its sphere (tube included) off every obstacle's predicted box.
//! With an infinite look-ahead the hover point is off the obstacle's whole path and the
//! terminal set is invariant, as without moving obstacles; with a finite one the backup plan
//! is safe for that long after its end (the filter re-certifies every step).

use crate::qp_layout::{PlaneRow, QpLayout, Row};
use nalgebra::Vector3;
use safeflight_free_space::{
    Aabb, CorridorSettings, FreeSpace, Halfspace, StepCorridor, sphere_clear_of_box,
};
use safeflight_vehicle::{State, StateExt};

/// Obstacles that move: the filter asks where each may be over windows of time (see the module
/// docs). Implemented for scripted boxes and for other drones' plans by the callers.
pub trait MovingObstacles: std::fmt::Debug + Sync {
    /// How many there are.
    fn count(&self) -> usize;
    /// A box holding obstacle `j` (`< count()`) at every time of `[t0_s, t1_s]` \[s\] from
    /// now (`t1_s` may be infinite). A function of its arguments within a step: the filter
    /// asks once per distinct window.
    fn swept(&self, j: usize, t0_s: f64, t1_s: f64) -> Aabb;
    /// A box holding obstacle `j` from now on (by default `swept(j, 0, inf)`): the filter asks
    /// [`Self::swept`] only about the obstacles whose reach comes near it. It asks every
    /// obstacle every step, so an implementation with many obstacles should make this cheap.
    fn reach(&self, j: usize) -> Aabb {
        self.swept(j, 0.0, f64::INFINITY)
    }
}

/// How far a plan may go beyond the box around the current position and the previous plan
/// when moving obstacles are near \[m\] (see the module docs): a plan that leaves it is not
/// accepted. Plans move a few centimetres a step from the previous one.
pub const REGION_MARGIN_M: f64 = 0.6;

/// Marks a plane slot without a plane.
const NO_OBSTACLE: u32 = u32::MAX;

/// How far beyond the upper x bound an empty plane slot lies \[m\] (of the horizon and of the
/// braking tail).
pub(crate) const EMPTY_SLOT_SLACK_M: f64 = 1.0;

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
    /// The time window (from now) of each plan step `1..=N` at `[0..N)` \[s\].
    windows: Vec<(f64, f64)>,
    /// This step's moving obstacles: obstacle `j` at plan step `i` at `[(i - 1) * n + j]`.
    moving: Vec<Aabb>,
    /// Moving obstacles asked about this step (`n`).
    moving_count: usize,
    /// Where this step's plans must stay when there are moving obstacles (see the module
    /// docs); `None` without.
    region: Option<Aabb>,
    /// Scratch: the obstacles asked about.
    near: Vec<usize>,
}

impl PositionConstraints {
    /// For a horizon of `t` steps of `dt_s` and a plan of `tube.len() - 1` (the horizon and the
    /// braking tail): `radius` \[m\], the tube's and the terminal law's position parts, the
    /// position margin \[m\] and the moving obstacles' look-ahead \[s\].
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new(
        radius: f64,
        settings: CorridorSettings,
        (t, dt_s): (usize, f64),
        tube: &[State],
        terminal: &State,
        margin_m: f64,
        lookahead_s: f64,
    ) -> Self {
        let n = tube.len() - 1;
        let windows = (1..=n)
            .map(|i| {
                if i < t {
                    ((i - 1) as f64 * dt_s, (i + 1) as f64 * dt_s)
                } else {
                    ((t - 1) as f64 * dt_s, n as f64 * dt_s + lookahead_s)
                }
            })
            .collect();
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
            windows,
            moving: Vec::new(),
            moving_count: 0,
            region: None,
            near: Vec::new(),
        }
    }

    /// Takes this step's moving obstacles (none: `None`): the box over each plan step's window
    /// of each obstacle that can come near `around` (the current position and the previous
    /// plan's; see the module docs). A non-finite box makes the step's input non-finite.
    pub(crate) fn set_moving(&mut self, obstacles: Option<&dyn MovingObstacles>, region: &Aabb) {
        self.moving.clear();
        self.near.clear();
        self.region = None;
        self.moving_count = 0;
        let Some(m) = obstacles else { return };
        let region = *region;
        let reach = self.reach();
        for j in 0..m.count() {
            let b = m.reach(j);
            let finite = b.min.iter().chain(b.max.iter()).all(|v| v.is_finite());
            if !finite || b.linf_gap_to_box(&region) < reach {
                self.near.push(j);
            }
        }
        if m.count() > 0 {
            self.region = Some(region);
        }
        let n = self.near.len();
        self.moving_count = n;
        for (w, &(t0, t1)) in self.windows.iter().enumerate() {
            if w > 0 && self.windows[w - 1] == (t0, t1) {
                // The steps from `T` on share one window: the same boxes.
                self.moving.extend_from_within((w - 1) * n..w * n);
                continue;
            }
            for &j in &self.near {
                self.moving.push(m.swept(j, t0, t1));
            }
        }
    }

    /// How close to the region an obstacle's reach must come to be asked about \[m\]: the
    /// sphere's radius and the widest tightening of any plan step.
    pub(crate) fn reach(&self) -> f64 {
        self.radius + self.qp_shrink.iter().fold(0.0f64, |w, s| w.max(s.max()))
    }

    /// How far the QP keeps the sphere's centre from an obstacle at plan step `i` \[m\]: the
    /// radius and that step's widest tightening (tube and margin).
    pub(crate) fn qp_clearance_at(&self, i: usize) -> f64 {
        self.radius + self.qp_shrink.get(i).map_or(0.0, |s| s.max())
    }

    /// How many moving obstacles this step's plans are kept off (those near the region).
    pub(crate) fn moving_near(&self) -> usize {
        self.moving_count
    }

    /// Whether every moving obstacle's box is finite (checked before any plan is accepted).
    pub(crate) fn moving_finite(&self) -> bool {
        self.moving.iter().all(|b| b.min.iter().chain(b.max.iter()).all(|v| v.is_finite()))
    }

    /// The moving obstacles at plan step `i` (`1..=N`).
    fn moving_at(&self, i: usize) -> &[Aabb] {
        let n = self.moving_count;
        &self.moving[(i - 1) * n..i * n]
    }

    /// The certificate's position tube per plan step `0..=N` \[m\] (the terminal law's
    /// excursion included at `N`).
    pub(crate) fn check_tube(&self) -> &[Vector3<f64>] {
        &self.check_tube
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
            let n = self.moving_count;
            let moving = &self.moving[(i - 1) * n..i * n];
            let corridor = &mut self.corridors[i - 1];
            space.corridor_with(
                &nominal[i].position(),
                self.radius,
                &self.settings,
                &self.candidates,
                moving,
                corridor,
            );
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
        if let Some(region) = &self.region
            && !states[1..].iter().all(|x| region.contains(&x.position()))
        {
            return false;
        }
        if self.candidates.is_empty() && self.moving_count == 0 {
            return true;
        }
        (1..states.len()).all(|i| {
            let tube = if with_margin { &self.qp_shrink[i] } else { &self.check_tube[i] };
            let p = states[i].position();
            space.sphere_clear_in_box(&p, tube, self.radius, &self.candidates)
                && self.moving_at(i).iter().all(|b| sphere_clear_of_box(b, &p, tube, self.radius))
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
