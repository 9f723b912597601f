//! Reading a scenario file: parse, resolve vehicles, validate.

use super::Scenario;
use super::validate::validate;
use safeflight_vehicle::VehicleParams;
use std::path::{Path, PathBuf};

/// The scenario run by `safeflight run` without a file.
pub const DEFAULT_SCENARIO: &str = "paper_maze";

/// Scenarios built into the binary, by name: `(name, file text)`.
pub const BUILTIN_SCENARIOS: &[(&str, &str)] = &[
    ("paper_maze", include_str!("../../scenarios/paper_maze.ron")),
    ("paper_maze_waypoints", include_str!("../../scenarios/paper_maze_waypoints.ron")),
    ("hover", include_str!("../../scenarios/hover.ron")),
    ("step_tracking", include_str!("../../scenarios/step_tracking.ron")),
    ("two_drones", include_str!("../../scenarios/two_drones.ron")),
    ("paper_maze_gusts", include_str!("../../scenarios/paper_maze_gusts.ron")),
    ("paper_maze_wind", include_str!("../../scenarios/paper_maze_wind.ron")),
    ("sliding_door", include_str!("../../scenarios/sliding_door.ron")),
    ("pendulum", include_str!("../../scenarios/pendulum.ron")),
    ("maze_crossing", include_str!("../../scenarios/maze_crossing.ron")),
    ("swap_8", include_str!("../../scenarios/swap_8.ron")),
    ("grid_16", include_str!("../../scenarios/grid_16.ron")),
    ("grid_64", include_str!("../../scenarios/grid_64.ron")),
];

/// Vehicles built into the binary, by name.
const BUILTIN_VEHICLES: &[(&str, &str)] = &[
    ("crazyflie2", include_str!("../../assets/vehicles/crazyflie2.ron")),
    ("crazyflie2_crazyswarm2", include_str!("../../assets/vehicles/crazyflie2_crazyswarm2.ron")),
];

/// A scenario that parsed and validated, with its resolved vehicles.
#[derive(Clone, Debug)]
pub struct LoadedScenario {
    /// The scenario.
    pub scenario: Scenario,
    /// Where it came from: a path, or `builtin:NAME`.
    pub origin: String,
    /// The file's text (attached to the log).
    pub text: String,
    /// Each drone's vehicle parameters, in the order of `scenario.drones`.
    pub vehicles: Vec<VehicleParams>,
}

/// Why a scenario could not be loaded. The display form is the message users see.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("{path}: cannot read: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The text is not a valid scenario (syntax, unknown field, wrong type).
    #[error("{file}:{line}:{col}: {message}")]
    Parse {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        col: usize,
        /// RON's message.
        message: String,
    },
    /// A value is outside what is allowed.
    #[error("{file}: `{field}` {message}")]
    Invalid {
        /// The file.
        file: String,
        /// Path of the field, e.g. `drones[0].start`.
        field: String,
        /// What is wrong and what is allowed.
        message: String,
    },
}

impl LoadedScenario {
    /// Loads a scenario file from disk. Vehicle paths are relative to the file's folder.
    pub fn from_path(path: &Path) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| ScenarioError::Io { path: path.display().to_string(), source })?;
        let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Self::from_text(&text, &path.display().to_string(), Some(&base))
    }

    /// Loads a built-in scenario by name (see [`BUILTIN_SCENARIOS`]).
    pub fn builtin(name: &str) -> Option<Result<Self, ScenarioError>> {
        let (_, text) = BUILTIN_SCENARIOS.iter().find(|(n, _)| *n == name)?;
        Some(Self::from_text(text, &format!("builtin:{name}"), None))
    }

    /// Loads a file, or a built-in scenario when `arg` names one and no such file exists.
    pub fn from_arg(arg: &str) -> Result<Self, ScenarioError> {
        let path = Path::new(arg);
        if !path.exists()
            && let Some(loaded) = Self::builtin(arg)
        {
            return loaded;
        }
        Self::from_path(path)
    }

    /// Parses and validates scenario text; `origin` names it in errors; `base` is the folder
    /// that vehicle paths are relative to.
    pub fn from_text(text: &str, origin: &str, base: Option<&Path>) -> Result<Self, ScenarioError> {
        let scenario: Scenario = ron::from_str(text).map_err(|e| ScenarioError::Parse {
            file: origin.to_owned(),
            line: e.span.start.line,
            col: e.span.start.col,
            message: e.code.to_string(),
        })?;
        let mut vehicles = Vec::with_capacity(scenario.drones.len());
        for (i, drone) in scenario.drones.iter().enumerate() {
            vehicles.push(resolve_vehicle(&drone.vehicle, base, origin, i)?);
        }
        validate(&scenario, &vehicles).map_err(|(field, message)| ScenarioError::Invalid {
            file: origin.to_owned(),
            field,
            message,
        })?;
        Ok(Self { scenario, origin: origin.to_owned(), text: text.to_owned(), vehicles })
    }
}

fn resolve_vehicle(
    name: &str,
    base: Option<&Path>,
    origin: &str,
    index: usize,
) -> Result<VehicleParams, ScenarioError> {
    let field = format!("drones[{index}].vehicle");
    let (text, file) = if let Some((_, text)) = BUILTIN_VEHICLES.iter().find(|(n, _)| *n == name) {
        ((*text).to_owned(), format!("builtin vehicle `{name}`"))
    } else {
        let path: PathBuf = base.map_or_else(|| PathBuf::from(name), |b| b.join(name));
        match std::fs::read_to_string(&path) {
            Ok(text) => (text, path.display().to_string()),
            Err(e) => {
                let known: Vec<&str> = BUILTIN_VEHICLES.iter().map(|(n, _)| *n).collect();
                return Err(ScenarioError::Invalid {
                    file: origin.to_owned(),
                    field,
                    message: format!(
                        "= \"{name}\": unknown vehicle ({}: {e}); use a built-in vehicle ({}) or the path of a vehicle file",
                        path.display(),
                        known.join(", ")
                    ),
                });
            }
        }
    };
    let params = VehicleParams::from_ron_str(&text).map_err(|e| ScenarioError::Parse {
        file: file.clone(),
        line: e.span.start.line,
        col: e.span.start.col,
        message: e.code.to_string(),
    })?;
    params.validate().map_err(|e| ScenarioError::Invalid {
        file,
        field: e.field.to_owned(),
        message: format!("= {}: {}", e.value, e.allowed),
    })?;
    Ok(params)
}
