//! Settings of the log sink.

use crate::SettingsError;

/// What the log writes and how often.
///
/// Build it with `..Default::default()`: fields are added as the log grows.
///
/// ```
/// use safeflight_log::LogSettings;
/// let settings = LogSettings { every_n_steps: 5, ..Default::default() };
/// assert!(settings.validate().is_ok());
/// assert!(LogSettings { scene_period_s: 0.0, ..Default::default() }.validate().is_err());
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct LogSettings {
    /// Period [s of simulation time] at which the whole scene (room, obstacles, paths) is
    /// re-published on `/scene`, so that seeking in a viewer always shows it. Rounded to a whole
    /// number of steps (at least one); the scene is always published at step 0.
    pub scene_period_s: f64,
    /// Decimation of the per-step channels (state, reference, controls, `/tf`, telemetry
    /// records): they are written at steps `0, n, 2n, ...`. Events and path updates are never
    /// decimated. 1 logs every step.
    pub every_n_steps: u32,
    /// Target uncompressed size of an MCAP chunk \[bytes\]. Smaller chunks seek finer, larger
    /// chunks compress better.
    pub chunk_size_bytes: u64,
    /// Period [s of simulation time] after which the current chunk is closed and written to the
    /// file even if it is smaller than `chunk_size_bytes`, so that a killed run (SIGKILL, a
    /// crash, a full disk) leaves a file readable (by a streaming reader) up to at most twice
    /// this period before its end. Rounded to a whole number of steps (at least one); a chunk
    /// then holds the steps `[jN, (j+1)N)`.
    pub chunk_period_s: f64,
    /// Also log telemetry fields that are wall-clock measurements (named `wall_*`, e.g. the
    /// filter's solve time). Off by default: with them two runs of one seed are no longer
    /// byte-identical. The summary reports the timings either way.
    pub wall_clock_fields: bool,
    /// Period [s of simulation time] at which each drone's position is added to its trail (the
    /// flown path drawn in `/scene`, re-published with the scene every `scene_period_s`).
    /// Rounded to a whole number of steps (at least one).
    pub trail_period_s: f64,
    /// Most points a trail keeps (the oldest are dropped), so that a long run's scene updates
    /// stay small: at the defaults 1000 points of 0.1 s, the last 100 s of flight.
    pub trail_max_points: usize,
    /// Write a Foxglove layout for the run's drones next to the log (`run.mcap` ->
    /// `run.layout.json`) at the first step. Only for a log created at a path that is a
    /// regular file.
    pub write_layout: bool,
}

impl Default for LogSettings {
    fn default() -> Self {
        Self {
            scene_period_s: 1.0,
            every_n_steps: 1,
            chunk_size_bytes: 1024 * 1024,
            chunk_period_s: 0.5,
            wall_clock_fields: false,
            trail_period_s: 0.1,
            trail_max_points: 1000,
            write_layout: true,
        }
    }
}

impl LogSettings {
    /// Checks every field; returns the first problem found.
    pub fn validate(&self) -> Result<(), SettingsError> {
        if !(self.scene_period_s.is_finite() && self.scene_period_s > 0.0) {
            return Err(SettingsError::ScenePeriod(self.scene_period_s));
        }
        if self.every_n_steps == 0 {
            return Err(SettingsError::EveryNSteps(self.every_n_steps));
        }
        if self.chunk_size_bytes < 1024 {
            return Err(SettingsError::ChunkSize(self.chunk_size_bytes));
        }
        if !(self.chunk_period_s.is_finite() && self.chunk_period_s > 0.0) {
            return Err(SettingsError::ChunkPeriod(self.chunk_period_s));
        }
        if !(self.trail_period_s.is_finite() && self.trail_period_s > 0.0) {
            return Err(SettingsError::TrailPeriod(self.trail_period_s));
        }
        if self.trail_max_points < 2 {
            return Err(SettingsError::TrailMaxPoints(self.trail_max_points));
        }
        Ok(())
    }

    /// The scene period in whole steps of `dt_s` \[s\] (at least 1).
    pub fn scene_period_steps(&self, dt_s: f64) -> u64 {
        whole_steps(self.scene_period_s, dt_s)
    }

    /// The trail period in whole steps of `dt_s` \[s\] (at least 1).
    pub fn trail_period_steps(&self, dt_s: f64) -> u64 {
        whole_steps(self.trail_period_s, dt_s)
    }

    /// The chunk period in whole steps of `dt_s` \[s\] (at least 1).
    pub fn chunk_period_steps(&self, dt_s: f64) -> u64 {
        whole_steps(self.chunk_period_s, dt_s)
    }
}

/// `period_s / dt_s` rounded, at least 1.
fn whole_steps(period_s: f64, dt_s: f64) -> u64 {
    let steps = (period_s / dt_s).round();
    if steps.is_finite() && steps >= 1.0 { steps as u64 } else { 1 }
}
