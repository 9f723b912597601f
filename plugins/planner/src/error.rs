//! Error and failure types: every failure is data with typed fields.

use std::fmt;

/// Why a single robot position is not admissible.
#[derive(Debug, Clone, PartialEq)]
pub enum InvalidReason {
    /// A coordinate is NaN or infinite.
    NotFinite,
    /// The robot sphere leaves the room shrunk by radius + margin.
    OutsideRoom {
        /// Axis name: `'x'`, `'y'` or `'z'`.
        axis: char,
        /// The offending coordinate \[m\].
        value: f64,
        /// The admissible limit that was crossed \[m\] (room face moved in by radius + margin).
        limit: f64,
        /// `true` if `value > limit` (upper face), `false` if `value < limit`.
        above: bool,
    },
    /// The robot sphere (radius + margin) touches an obstacle.
    InObstacle {
        /// Name of the obstacle.
        name: String,
        /// Distance from the robot centre to the obstacle box \[m\] (0 inside it).
        distance: f64,
        /// Required distance: robot radius + safety margin \[m\].
        required: f64,
    },
}

impl fmt::Display for InvalidReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NotFinite => write!(f, "a coordinate is not finite"),
            Self::OutsideRoom { axis, value, limit, above } => {
                let op = if *above { '>' } else { '<' };
                write!(f, "outside the room ({axis} = {value} {op} {limit})")
            }
            Self::InObstacle { name, distance, required } => {
                if *distance <= 0.0 {
                    write!(f, "inside obstacle `{name}`")
                } else {
                    write!(f, "too close to obstacle `{name}` ({distance:.4} m < {required:.4} m)")
                }
            }
        }
    }
}

/// Invalid input when building a [`crate::PlanningWorld`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WorldError {
    /// Room bounds not finite or `min >= max` on some axis.
    #[error("invalid room bounds: min {min:?} must be finite and below max {max:?}")]
    InvalidRoom {
        /// Room lower corner \[m\].
        min: [f64; 3],
        /// Room upper corner \[m\].
        max: [f64; 3],
    },
    /// An obstacle has a non-finite centre or a non-positive / non-finite half extent.
    #[error("invalid obstacle `{name}`: centre and half extents must be finite, extents > 0")]
    InvalidObstacle {
        /// Name of the obstacle.
        name: String,
    },
    /// Robot radius or safety margin negative or not finite (radius must be > 0).
    #[error("invalid robot radius {radius} m or safety margin {margin} m")]
    InvalidRobot {
        /// Robot radius \[m\].
        radius: f64,
        /// Safety margin \[m\].
        margin: f64,
    },
}

/// Why planning failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// The budget ran out before any path reached the goal ball.
    #[error("no path within budget ({iterations} iterations, {tree_size} tree nodes)")]
    NoPathWithinBudget {
        /// Iterations run.
        iterations: u64,
        /// Number of nodes in the tree when the budget ran out.
        tree_size: usize,
    },
    /// The start position is not admissible.
    #[error("invalid start: {0}")]
    InvalidStart(InvalidReason),
    /// The goal position is not admissible.
    #[error("invalid goal: {0}")]
    InvalidGoal(InvalidReason),
    /// A planner setting is out of range.
    #[error("invalid planner setting: {0}")]
    InvalidSettings(&'static str),
}

impl PlanError {
    /// A short, stable name of the kind of failure (for counting failures by reason).
    pub fn kind(&self) -> &'static str {
        match self {
            Self::NoPathWithinBudget { .. } => "no path within budget",
            Self::InvalidStart(_) => "invalid start",
            Self::InvalidGoal(_) => "invalid goal",
            Self::InvalidSettings(_) => "invalid settings",
        }
    }
}

/// Why a trajectory could not be generated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrajectoryError {
    /// The path has no points.
    #[error("empty path")]
    EmptyPath,
    /// A setting or an input is not finite or out of range.
    #[error("invalid trajectory input: {0}")]
    InvalidInput(&'static str),
    /// The initial speed is above the speed limit.
    #[error("initial speed {speed} m/s above the limit {v_max} m/s")]
    InitialSpeedTooHigh {
        /// Initial speed [m/s].
        speed: f64,
        /// Speed limit [m/s].
        v_max: f64,
    },
    /// The speed / acceleration limits could not be met by time scaling.
    #[error(
        "limits not met after {iterations} time-scaling iterations{}",
        if *duration_capped { " (stopped: the slowed-down trajectory would last over 3600 s)" } else { "" }
    )]
    LimitsNotMet {
        /// Iterations tried.
        iterations: usize,
        /// Whether the iteration stopped because the trajectory grew past its duration cap
        /// (3600 s) rather than after all its iterations.
        duration_capped: bool,
    },
    /// The smoothed curve still collides after the allowed waypoint insertions.
    #[error("trajectory collides at t = {t:.3} s, position {position:?}: {reason}")]
    Collision {
        /// Time of the first colliding sample \[s\].
        t: f64,
        /// Colliding position \[m\], world frame.
        position: [f64; 3],
        /// Why that sample is invalid (or "swept segment" for a capsule hit).
        reason: String,
    },
}

impl TrajectoryError {
    /// A short, stable name of the kind of failure (for counting failures by reason).
    pub fn kind(&self) -> &'static str {
        match self {
            Self::EmptyPath => "trajectory: empty path",
            Self::InvalidInput(_) => "trajectory: invalid input",
            Self::InitialSpeedTooHigh { .. } => "trajectory: initial speed above the limit",
            Self::LimitsNotMet { .. } => "trajectory: limits not met",
            Self::Collision { .. } => "trajectory: collides",
        }
    }
}
