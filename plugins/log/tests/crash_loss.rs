//! Little lost when the run does not finish its file: chunks are closed by simulation time, so a
//! full disk (or a killed process) leaves a file readable up to about a second before its end.

mod common;

use bevy_app::App;
use common::*;
use safeflight_log::{LogSettings, McapLogPlugin, McapRecorder, finish_log};
use std::io::{Cursor, Seek, SeekFrom, Write};
use std::sync::{Arc, Mutex, PoisonError};

/// Simulated time a failed run may lose [s] (two chunk periods of the default settings).
const MAX_LOSS_S: f64 = 1.0;

/// A disk of `capacity` bytes: a write that does not fit is cut short, the next one fails with
/// `StorageFull` (as `write(2)` does on a full file system). The bytes stay readable by the test.
#[derive(Clone)]
struct SmallDisk {
    file: Arc<Mutex<Cursor<Vec<u8>>>>,
    capacity: usize,
}

impl SmallDisk {
    fn new(capacity: usize) -> Self {
        Self { file: Arc::default(), capacity }
    }

    fn bytes(&self) -> Vec<u8> {
        self.file.lock().unwrap_or_else(PoisonError::into_inner).get_ref().clone()
    }
}

impl Write for SmallDisk {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let mut file = self.file.lock().unwrap_or_else(PoisonError::into_inner);
        let room = self.capacity.saturating_sub(file.position() as usize);
        if room == 0 {
            return Err(std::io::Error::from(std::io::ErrorKind::StorageFull));
        }
        file.write(&buf[..buf.len().min(room)])
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Seek for SmallDisk {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.file.lock().unwrap_or_else(PoisonError::into_inner).seek(pos)
    }
}

fn app_logging_to(disk: &SmallDisk, settings: LogSettings) -> App {
    let rec = McapRecorder::with_writer(disk.clone(), "small-disk.mcap".into(), &run_info(), &settings)
        .expect("the header fits");
    build_app_with(Some(McapLogPlugin::from_recorder(rec, settings).unwrap()))
}

fn log_failed(app: &App) -> bool {
    app.world().resource::<safeflight_log::McapLog>().recorder().has_failed()
}

#[test]
fn chunks_hold_one_period_of_simulation_time_each() {
    let path = temp_path("chunk_period");
    let settings = LogSettings { chunk_period_s: 0.5, ..Default::default() };
    let mut app = build_app(Some((&path, settings)));
    run_steps(&mut app, 130);
    finish_log(app.world_mut()).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("indexed");
    let spans: Vec<(u64, u64)> =
        summary.chunk_indexes.iter().map(|c| (c.message_start_time, c.message_end_time)).collect();
    // 130 steps of 20 ms: 25 steps a chunk, the last one partial.
    assert_eq!(spans.len(), 6, "{spans:?}");
    for (k, &(start, end)) in spans.iter().enumerate() {
        assert_eq!(start, k as u64 * 500_000_000, "chunk {k}: {spans:?}");
        assert!(end < start + 500_000_000, "chunk {k}: {spans:?}");
    }
    std::fs::remove_file(path).unwrap();
}

#[test]
fn a_full_disk_leaves_the_file_readable_to_within_a_second_of_the_failure() {
    let disk = SmallDisk::new(60_000);
    let mut app = app_logging_to(&disk, LogSettings::default());
    let mut failed_at_s = None;
    for step in 0..5_000u64 {
        run_steps(&mut app, 1);
        if log_failed(&app) {
            failed_at_s = Some(step as f64 * DT_S);
            break;
        }
    }
    let failed_at_s = failed_at_s.expect("the disk fills up");
    assert!(finish_log(app.world_mut()).is_err(), "the write error is reported");
    let readable_s = safeflight_log::readable_until_s(&disk.bytes()).expect("an MCAP header");
    eprintln!("the log failed at {failed_at_s:.2} s, readable to {readable_s:.2} s");
    // The step thread learns of a failed chunk at the next close: one period (and a step) late.
    let observed_late_s = LogSettings::default().chunk_period_s + DT_S;
    assert!(
        readable_s >= failed_at_s - observed_late_s - MAX_LOSS_S,
        "readable until {readable_s:.2} s, the log failed at {failed_at_s:.2} s"
    );
    assert!(readable_s > 1.0, "some seconds were written: {readable_s:.2} s");
}
