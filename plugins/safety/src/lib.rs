//! The predictive safety filter (`safeflight_filter`, the paper's eq. 7) in the ECS: every control
//! step, [`filter_controls`] replaces each filtered drone's `DesiredControl` by a certified
//! `AppliedControl`.
//!
//! The maths lives in `safeflight_filter` (pure, no ECS; usable and benchmarkable on its own);
//! this crate only holds the per-drone components and one thin system.
//!
//! # Per drone in an app
//! Insert `SafetyFilter::new(PredictiveFilter::new(model, settings)?)` and
//! `FilterStats::new(1.0 / dt_s)` on the drone entity and add [`SafetyFilterPlugin`]; the system
//! reads `MeasuredState`, `DesiredControl`, `Reference`, the `Obstacle`s and the `Room`.
#![warn(missing_docs)]

mod components;
mod plugin;
pub mod predictions;
mod systems;

pub use components::{DroneSeparation, FilterStats, ForecastMisses, SafetyFilter, quantile};
pub use plugin::SafetyFilterPlugin;
pub use systems::filter_controls;

/// Everything an app usually needs.
pub mod prelude {
    pub use crate::{FilterStats, SafetyFilter, SafetyFilterPlugin};
    pub use safeflight_filter::prelude::*;
}
