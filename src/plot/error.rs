//! What can go wrong when reading a log or drawing its figures.

use std::path::PathBuf;

/// Why a run could not be read or plotted. Reading and drawing never panic: every failure is one
/// of these, naming the file concerned.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The log could not be read from disk.
    #[error("{}: cannot read: {source}", path.display())]
    Read {
        /// The log.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file is not an MCAP file (no MCAP magic, or a malformed record structure).
    #[error("{}: not an MCAP file: {reason}", path.display())]
    NotMcap {
        /// The file.
        path: PathBuf,
        /// What the reader found.
        reason: String,
    },
    /// The file is MCAP but holds no `safeflight` metadata record (scenario, seed, version).
    #[error("{}: not a safeflight log (no `safeflight` metadata record with scenario, seed and version)", path.display())]
    NotASafeflightLog {
        /// The file.
        path: PathBuf,
    },
    /// The MCAP structure broke after the header (a truncated chunk, a bad index, ...).
    #[error("{}: corrupt MCAP: {source}", path.display())]
    Corrupt {
        /// The log.
        path: PathBuf,
        /// The cause.
        source: mcap::McapError,
    },
    /// A message is not the JSON its topic promises.
    #[error("{}: message on `{topic}` at {log_time_ns} ns: {source}", path.display())]
    Message {
        /// The log.
        path: PathBuf,
        /// Topic of the message.
        topic: String,
        /// Its log time [ns of simulation time].
        log_time_ns: u64,
        /// The decoding error.
        source: serde_json::Error,
    },
    /// The output folder could not be created.
    #[error("{}: cannot create the output folder: {source}", path.display())]
    CreateDir {
        /// The folder.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Drawing or encoding a figure failed.
    #[error("{}: cannot draw the figure: {reason}", path.display())]
    Draw {
        /// The figure file.
        path: PathBuf,
        /// The backend's message.
        reason: String,
    },
}
