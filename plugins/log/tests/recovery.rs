//! Files stay readable when the run does not end cleanly, and write errors are reported.

mod common;

use common::*;
use safeflight_log::{LogError, LogSettings, McapRecorder, finish_log};
use safeflight_vehicle::State;

fn assert_indexed(bytes: &[u8], states: usize) {
    let summary = mcap::Summary::read(bytes).unwrap().expect("summary present");
    assert!(!summary.chunk_indexes.is_empty());
    assert_eq!(counts(&read_messages(bytes))["/cf1/state"], states);
}

#[test]
fn dropping_the_world_without_finish_leaves_an_indexed_file() {
    let path = temp_path("dropped_app");
    let mut app = build_app(Some((&path, LogSettings::default())));
    run_steps(&mut app, 25);
    drop(app);
    assert_indexed(&std::fs::read(&path).unwrap(), 25);
    std::fs::remove_file(path).unwrap();
}

#[test]
fn dropping_the_recorder_without_finish_leaves_an_indexed_file() {
    let path = temp_path("dropped_recorder");
    let mut rec = McapRecorder::create(&path, &run_info(), &LogSettings::default()).unwrap();
    let cf1 = rec.drone("cf1");
    for k in 0..10 {
        rec.write_state(cf1, step_ns(k), &State::zeros());
        // A record whose fields change gets a second channel on the same topic.
        let fields: &[(&'static str, f64)] = if k < 5 { &[("a", 1.0)] } else { &[("a", 1.0), ("b", 2.0)] };
        rec.write_record(cf1, step_ns(k), "extra", fields);
    }
    drop(rec);
    let bytes = std::fs::read(&path).unwrap();
    assert_indexed(&bytes, 10);
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert_eq!(summary.channels.values().filter(|c| c.topic == "/cf1/extra").count(), 2);
    std::fs::remove_file(path).unwrap();
}

#[test]
fn a_panic_unwinding_through_the_run_leaves_an_indexed_file() {
    let path = temp_path("panicked");
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let mut app = build_app(Some((&path, LogSettings::default())));
        run_steps(&mut app, 30);
        panic!("simulated failure");
    }));
    assert!(result.is_err());
    assert_indexed(&std::fs::read(&path).unwrap(), 30);
    std::fs::remove_file(path).unwrap();
}

#[cfg(target_os = "linux")]
#[test]
fn an_unwritable_file_is_an_error_at_creation() {
    let full = std::path::Path::new("/dev/full");
    if !full.exists() {
        return;
    }
    let err = safeflight_log::McapLogPlugin::create(full, &run_info(), LogSettings::default())
        .err()
        .expect("disk full");
    assert!(matches!(err, LogError::Write { .. }), "{err}");
    let missing = std::path::Path::new("/nonexistent-dir/run.mcap");
    let err = McapRecorder::create(missing, &run_info(), &LogSettings::default()).err().expect("no dir");
    assert!(matches!(err, LogError::Create { .. }), "{err}");
}

/// A stream that accepts `budget` bytes, then fails like a full disk.
struct FailingAfter {
    inner: std::io::Cursor<Vec<u8>>,
    budget: usize,
}

impl std::io::Write for FailingAfter {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if self.inner.get_ref().len() + buf.len() > self.budget {
            return Err(std::io::Error::from(std::io::ErrorKind::StorageFull));
        }
        self.inner.write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl std::io::Seek for FailingAfter {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        self.inner.seek(pos)
    }
}

#[test]
fn a_write_error_during_the_run_is_reported_by_finish_not_a_panic() {
    use bevy_app::App;
    use safeflight_log::McapLogPlugin;
    let settings = LogSettings { chunk_size_bytes: 4096, ..Default::default() };
    let sink = FailingAfter { inner: std::io::Cursor::new(Vec::new()), budget: 20_000 };
    let rec = McapRecorder::with_writer(sink, "memory.mcap".into(), &run_info(), &settings)
        .expect("fits the budget");
    let mut app = App::new();
    app.add_plugins(safeflight_core::SimCorePlugin { dt_s: DT_S });
    app.add_plugins(McapLogPlugin::from_recorder(rec, settings).unwrap());
    let world = app.world_mut();
    world.spawn((
        safeflight_core::Drone { name: "cf1".into(), index: 0 },
        safeflight_core::MeasuredState::default(),
    ));
    app.finish();
    app.cleanup();
    run_steps(&mut app, 500);
    let err = finish_log(app.world_mut()).expect_err("out of space");
    assert!(matches!(err, LogError::Write { .. }), "{err}");
    assert_eq!(finish_log(app.world_mut()).unwrap(), None);
}
