//! The wiring: the recorder as a resource, the log systems in `SimSystems::Log`.

use crate::systems::{close_chunk_on_period, log_drones, log_events, log_scene};
use crate::{LogError, LogSettings, McapRecorder, RunInfo};
use bevy_app::{App, Plugin};
use bevy_ecs::prelude::*;
use safeflight_core::{Journal, SimClock, SimStep, SimSystems};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, PoisonError};

/// Writes the run to one MCAP file (see the crate docs for the channels).
///
/// The file is created by [`McapLogPlugin::create`], before the app is built, so that an
/// unwritable path is an error at the API boundary; `build` only inserts the [`McapLog`]
/// resource and adds the systems. The runner calls [`finish_log`] on every exit path; if it
/// does not, dropping the world finishes the file.
pub struct McapLogPlugin {
    recorder: Mutex<Option<McapRecorder>>,
    settings: LogSettings,
}

impl McapLogPlugin {
    /// Validates `settings` and creates the log file at `path` with the run's metadata.
    pub fn create(path: impl AsRef<Path>, run: &RunInfo, settings: LogSettings) -> Result<Self, LogError> {
        let recorder = McapRecorder::create(path, run, &settings)?;
        Ok(Self { recorder: Mutex::new(Some(recorder)), settings })
    }

    /// Uses an existing recorder (its chunk size was fixed at creation).
    pub fn from_recorder(recorder: McapRecorder, settings: LogSettings) -> Result<Self, LogError> {
        settings.validate()?;
        Ok(Self { recorder: Mutex::new(Some(recorder)), settings })
    }
}

impl Plugin for McapLogPlugin {
    fn build(&self, app: &mut App) {
        let recorder = self.recorder.lock().unwrap_or_else(PoisonError::into_inner).take();
        if let Some(recorder) = recorder {
            app.insert_resource(McapLog::new(recorder, self.settings.clone()));
        }
        app.add_systems(
            SimStep,
            (log_scene, log_drones, log_events, close_chunk_on_period).chain().in_set(SimSystems::Log),
        );
    }
}

/// The log of the run: the recorder and the systems' bookkeeping.
#[derive(Resource)]
pub struct McapLog {
    pub(crate) recorder: McapRecorder,
    pub(crate) settings: LogSettings,
    /// Index of the first journal entry not yet written.
    pub(crate) journal_cursor: usize,
}

impl McapLog {
    /// Wraps a recorder.
    pub fn new(recorder: McapRecorder, settings: LogSettings) -> Self {
        Self { recorder, settings, journal_cursor: 0 }
    }

    /// The recorder.
    pub fn recorder(&self) -> &McapRecorder {
        &self.recorder
    }

    /// The settings.
    pub fn settings(&self) -> &LogSettings {
        &self.settings
    }

    /// Writes the journal entries added since the last call, at `time_ns`.
    pub(crate) fn write_new_events(&mut self, journal: &Journal, time_ns: u64) {
        let start = self.journal_cursor.min(journal.entries.len());
        for entry in &journal.entries[start..] {
            let drone = entry.drone.as_deref().map(|name| self.recorder.drone(name));
            self.recorder.write_event(drone, time_ns, entry);
        }
        self.journal_cursor = journal.entries.len();
    }
}

/// Finishes the log of `world`: writes the journal entries not yet logged, the summary and the
/// index, and returns the file's path.
///
/// Returns `Ok(None)` when the world has no log (plugin absent) or the log was already
/// finished, so it is safe to call on every exit path, twice included. A write error of the run
/// is returned here (the file is still finished as far as possible).
pub fn finish_log(world: &mut World) -> Result<Option<PathBuf>, LogError> {
    let time_ns = world.get_resource::<SimClock>().map_or(0, SimClock::time_ns);
    let Some(mut log) = world.remove_resource::<McapLog>() else {
        return Ok(None);
    };
    let result = if log.recorder.is_finished() {
        Ok(None)
    } else {
        if let Some(journal) = world.get_resource::<Journal>() {
            log.write_new_events(journal, time_ns);
        }
        log.recorder.finish().map(Some)
    };
    world.insert_resource(log);
    result
}
