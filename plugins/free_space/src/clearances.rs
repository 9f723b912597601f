//! One vehicle's collision radius and the clearances kept on top of it (see the crate docs).

use serde::{Deserialize, Serialize};

/// A vehicle's collision radius and the clearances the filter and the planner keep.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Clearances {
    /// Radius of the vehicle's collision sphere \[m\] (0.07 for a Crazyflie 2.0): the plant's
    /// hard radius.
    pub vehicle_radius_m: f64,
    /// What the safety filter keeps on top of the radius \[m\].
    pub filter_clearance_m: f64,
    /// What the planner keeps on top of the radius \[m\].
    pub planner_margin_m: f64,
}

/// Clearances that contradict each other.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ClearanceError {
    /// A number out of range.
    #[error("`{field}` = {value} m: {allowed}")]
    OutOfRange {
        /// The field.
        field: &'static str,
        /// Its value \[m\].
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },
    /// The planner would route the reference where the filter may not go.
    #[error(
        "the planner's margin {planner_margin_m} m is below the filter's clearance {filter_clearance_m} m: the planned reference could pass where the filter may not let the drone go; raise `planner.safety_margin_m` to at least {filter_clearance_m} m"
    )]
    PlannerInsideFilter {
        /// The planner's margin \[m\].
        planner_margin_m: f64,
        /// The filter's clearance \[m\].
        filter_clearance_m: f64,
    },
    /// The planner's margin does not leave room for the filter's tube.
    #[error(
        "the planner's margin {planner_margin_m} m is below the filter's clearance {filter_clearance_m} m plus its tracking tube {tracking_m:.4} m (disturbance tube and terminal excursion at the end of the plan: the horizon and its braking tail): a drone holding a reference that passes an obstacle at the margin could not be certified there; raise `planner.safety_margin_m` to at least {needed:.4} m",
        needed = filter_clearance_m + tracking_m
    )]
    MarginBelowTube {
        /// The planner's margin \[m\].
        planner_margin_m: f64,
        /// The filter's clearance \[m\].
        filter_clearance_m: f64,
        /// The filter's tracking tube \[m\].
        tracking_m: f64,
    },
}

impl Clearances {
    /// The radius the filter keeps around the centre, `r + filter_clearance_m` \[m\].
    pub fn filter_radius(&self) -> f64 {
        self.vehicle_radius_m + self.filter_clearance_m
    }

    /// The radius the planner keeps around the centre, `r + planner_margin_m` \[m\].
    pub fn planner_radius(&self) -> f64 {
        self.vehicle_radius_m + self.planner_margin_m
    }

    /// Checks the ranges and relation 1 of the crate docs (`planner_margin_m >= filter_clearance_m`).
    pub fn validate(&self) -> Result<(), ClearanceError> {
        let check = |field, value: f64, ok: bool, allowed| {
            if ok && value.is_finite() {
                Ok(())
            } else {
                Err(ClearanceError::OutOfRange { field, value, allowed })
            }
        };
        check(
            "vehicle_radius_m",
            self.vehicle_radius_m,
            self.vehicle_radius_m > 0.0,
            "must be finite and > 0",
        )?;
        check(
            "filter_clearance_m",
            self.filter_clearance_m,
            self.filter_clearance_m >= 0.0,
            "must be finite and >= 0",
        )?;
        check(
            "planner_margin_m",
            self.planner_margin_m,
            self.planner_margin_m >= 0.0,
            "must be finite and >= 0",
        )?;
        if self.planner_margin_m < self.filter_clearance_m {
            return Err(ClearanceError::PlannerInsideFilter {
                planner_margin_m: self.planner_margin_m,
                filter_clearance_m: self.filter_clearance_m,
            });
        }
        Ok(())
    }

    /// Relation 2 of the crate docs: `planner_margin_m >= filter_clearance_m + tracking_m`, with
    /// `tracking_m` the filter's tracking tube \[m\].
    pub fn check_tracking(&self, tracking_m: f64) -> Result<(), ClearanceError> {
        self.validate()?;
        if self.planner_margin_m < self.filter_clearance_m + tracking_m {
            return Err(ClearanceError::MarginBelowTube {
                planner_margin_m: self.planner_margin_m,
                filter_clearance_m: self.filter_clearance_m,
                tracking_m,
            });
        }
        Ok(())
    }
}
