//! Scenario files (RON): the typed format, loading with file/line/column errors, validation.
//!
//! Every struct denies unknown fields, so a typo is an error and never a silent default.
//! Units are in the field names. See `README.md` for an annotated example.

mod load;
pub mod ranges;
mod types;
mod validate;

pub use load::{BUILTIN_SCENARIOS, DEFAULT_SCENARIO, LoadedScenario, ScenarioError};
pub use types::*;
