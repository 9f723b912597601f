//! Errors of the log sink.

use std::path::PathBuf;

/// A [`crate::LogSettings`] value that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SettingsError {
    /// `scene_period_s` must be finite and > 0.
    #[error("scene_period_s must be finite and > 0, got {0}")]
    ScenePeriod(f64),
    /// `every_n_steps` must be >= 1.
    #[error("every_n_steps must be >= 1, got {0}")]
    EveryNSteps(u32),
    /// `chunk_size_bytes` must be >= 1024.
    #[error("chunk_size_bytes must be >= 1024, got {0}")]
    ChunkSize(u64),
    /// `chunk_period_s` must be finite and > 0.
    #[error("chunk_period_s must be finite and > 0, got {0}")]
    ChunkPeriod(f64),
    /// `trail_period_s` must be finite and > 0.
    #[error("trail_period_s must be finite and > 0, got {0}")]
    TrailPeriod(f64),
    /// `trail_max_points` must be >= 2.
    #[error("trail_max_points must be >= 2, got {0}")]
    TrailMaxPoints(usize),
}

/// Why a log could not be written.
///
/// A write error during the run is stored by the recorder (the first one wins, later writes are
/// skipped) and returned by [`crate::McapRecorder::finish`] / [`crate::finish_log`]; systems never
/// panic on it.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// The settings were rejected.
    #[error("invalid log settings: {0}")]
    Settings(#[from] SettingsError),
    /// The file could not be created.
    #[error("cannot create log file {path}: {source}")]
    Create {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Writing a record (or the summary) failed.
    #[error("cannot write log file {path}: {}", cause(source))]
    Write {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: mcap::McapError,
    },
    /// Flushing the file at the end failed (disk full, ...).
    #[error("cannot flush log file {path}: {source}")]
    Flush {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A message could not be serialised to JSON.
    #[error("cannot encode a message on {topic}: {source}")]
    Encode {
        /// Topic of the message.
        topic: String,
        /// The cause.
        source: serde_json::Error,
    },
    /// The Foxglove layout next to the log could not be written.
    #[error("cannot write Foxglove layout {path}: {source}")]
    Layout {
        /// The layout file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// `finish` was called on a log that is already finished.
    #[error("log file {path} is already finished")]
    AlreadyFinished {
        /// The file.
        path: PathBuf,
    },
}

/// The operating system's error when there is one (`No space left on device (os error 28)`),
/// which `mcap::McapError::Io` does not show.
fn cause(e: &mcap::McapError) -> String {
    match e {
        mcap::McapError::Io(io) => io.to_string(),
        other => other.to_string(),
    }
}
