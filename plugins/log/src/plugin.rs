//! The wiring: the recorder as a resource, the log systems in `SimSystems::Log`.

use crate::layout::{layout_path, write_layout};
use crate::systems::{
    close_chunk_on_period, log_drones, log_events, log_moving_obstacles, log_scene, write_layout_once,
};
use crate::trail::Trails;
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
    layout: Option<PathBuf>,
}

impl McapLogPlugin {
    /// Validates `settings` and creates the log file at `path` with the run's metadata. With
    /// [`LogSettings::write_layout`], and if `path` is a regular file (not `/dev/null`), the
    /// Foxglove layout of the run's drones is written at the first step to
    /// [`layout_path`]`(path)`.
    pub fn create(path: impl AsRef<Path>, run: &RunInfo, settings: LogSettings) -> Result<Self, LogError> {
        let path = path.as_ref();
        let recorder = McapRecorder::create(path, run, &settings)?;
        let regular = std::fs::metadata(path).is_ok_and(|m| m.is_file());
        let layout = (settings.write_layout && regular).then(|| layout_path(path));
        Ok(Self { recorder: Mutex::new(Some(recorder)), settings, layout })
    }

    /// Uses an existing recorder (its chunk size was fixed at creation); writes no layout.
    pub fn from_recorder(recorder: McapRecorder, settings: LogSettings) -> Result<Self, LogError> {
        settings.validate()?;
        Ok(Self { recorder: Mutex::new(Some(recorder)), settings, layout: None })
    }
}

impl Plugin for McapLogPlugin {
    fn build(&self, app: &mut App) {
        let recorder = self.recorder.lock().unwrap_or_else(PoisonError::into_inner).take();
        if let Some(recorder) = recorder {
            let mut log = McapLog::new(recorder, self.settings.clone());
            log.layout = self.layout.clone();
            app.insert_resource(log);
        }
        app.add_systems(
            SimStep,
            (
                log_scene,
                log_moving_obstacles,
                log_drones,
                write_layout_once,
                log_events,
                close_chunk_on_period,
            )
                .chain()
                .in_set(SimSystems::Log),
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
    /// Each drone's flown path.
    pub(crate) trails: Trails,
    /// Where the layout is still to be written.
    pub(crate) layout: Option<PathBuf>,
    /// Why the layout could not be written (reported by [`finish_log`]).
    pub(crate) layout_error: Option<LogError>,
}

impl McapLog {
    /// Wraps a recorder.
    pub fn new(recorder: McapRecorder, settings: LogSettings) -> Self {
        Self {
            recorder,
            settings,
            journal_cursor: 0,
            trails: Trails::default(),
            layout: None,
            layout_error: None,
        }
    }

    /// The recorder.
    pub fn recorder(&self) -> &McapRecorder {
        &self.recorder
    }

    /// The settings.
    pub fn settings(&self) -> &LogSettings {
        &self.settings
    }

    /// Writes the journal entries added since the last call on `/events`, logged at `time_ns`.
    pub(crate) fn write_new_events(&mut self, journal: &Journal, time_ns: u64) {
        let start = self.journal_cursor.min(journal.entries.len());
        for entry in &journal.entries[start..] {
            self.recorder.write_event(time_ns, entry);
        }
        self.journal_cursor = journal.entries.len();
    }

    /// Writes the Foxglove layout of the drones registered so far, if it is still to be written
    /// (once: an error is kept for [`finish_log`]).
    pub(crate) fn write_pending_layout(&mut self) {
        if let Some(path) = self.layout.take()
            && let Err(e) = write_layout(&path, &self.recorder.layout_drones())
        {
            self.layout_error = Some(e);
        }
    }
}

/// Finishes the log of `world`: writes the journal entries not yet logged, the summary and the
/// index, and returns the file's path.
///
/// Returns `Ok(None)` when the world has no log (plugin absent) or the log was already
/// finished, so it is safe to call on every exit path, twice included. A write error of the run
/// is returned here (the file is still finished as far as possible), else an error writing the
/// Foxglove layout.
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
        let finished = log.recorder.finish().map(Some);
        match log.layout_error.take() {
            Some(e) if finished.is_ok() => Err(e),
            _ => finished,
        }
    };
    world.insert_resource(log);
    result
}
