//! The MCAP writer: a plain struct, no ECS.

use crate::background::Background;
use crate::drone_marks::{DroneBody, GoalRegion, drone_color};
use crate::foxglove::{FrameTransform, Quaternion, Time, Vector3};
use crate::layout::LayoutDrone;
use crate::messages::{LogMsg, RecordMsg, ReferenceMsg, StateMsg, ThrustMsg};
use crate::scene::{self, DroneMarks, MarkIds, MovingBoxPose, PathLine};
use crate::schemas::{self, MESSAGE_ENCODING, SCHEMA_ENCODING, minify_json, names};
use crate::{LogError, LogSettings};
use mcap::records::{MessageHeader, Metadata};
use nalgebra::Vector3 as NaVector3;
use safeflight_core::{JournalEntry, Obstacle, Reference, Room, TelemetryPath, TelemetryValue};
use safeflight_vehicle::{Input, State, StateIndex};
use serde::Serialize;
use std::borrow::Cow;
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

/// Frame of the world (parent of every drone's frame, frame of the scene).
pub const WORLD_FRAME: &str = "world";
/// Name of the run's metadata record.
pub const METADATA_NAME: &str = "safeflight";
/// Topic of the transforms world -> drone.
pub const TF_TOPIC: &str = "/tf";
/// Topic of the scene (room, obstacles, paths).
pub const SCENE_TOPIC: &str = "/scene";
/// Topic of the moving obstacles' poses (`foxglove.SceneUpdate`, one cube `moving/<name>` each,
/// every logged step; registered with the first such message).
pub const MOVING_SCENE_TOPIC: &str = "/scene/moving";
/// Topic of the run's journal entries (`foxglove.Log`, `name` = the drone or `safeflight`).
pub const EVENTS_TOPIC: &str = "/events";

/// What identifies a run; written once, as metadata and an attachment.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunInfo {
    /// Name of the scenario.
    pub scenario_name: String,
    /// Seed of the run's RNG.
    pub seed: u64,
    /// Version of the program that wrote the log.
    pub program_version: String,
    /// File name of the scenario (the attachment's name).
    pub scenario_file_name: String,
    /// Text of the scenario file (the attachment's content).
    pub scenario_text: String,
    /// Whether the drones' commands went through the safety filter (`safety_filter: on|off` in
    /// the metadata: a filtered and a bare run of one scenario differ here).
    pub safety_filter: bool,
}

/// Handle of a drone's channels in a [`McapRecorder`] (from [`McapRecorder::drone`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DroneId(usize);

/// A polyline to draw in the scene as entity `<drone>/<name>`.
#[derive(Clone, Copy, Debug)]
pub struct ScenePath<'a> {
    /// Owner.
    pub drone: DroneId,
    /// Name of the path (`Telemetry::paths` key).
    pub name: &'static str,
    /// The points and colour.
    pub path: &'a TelemetryPath,
}

/// What `/scene` draws of a drone besides its paths: its body (in its own frame), its start and
/// goal, and its trail. Missing parts are not drawn.
#[derive(Clone, Copy, Debug)]
pub struct SceneDrone<'a> {
    /// Owner.
    pub drone: DroneId,
    /// Start position \[m\], world frame.
    pub start: Option<NaVector3<f64>>,
    /// The region to reach.
    pub goal: Option<GoalRegion>,
    /// Size of the body.
    pub body: Option<DroneBody>,
    /// Positions flown \[m\], world frame, oldest first.
    pub trail: &'a [NaVector3<f64>],
}

struct Channel {
    id: u16,
    sequence: u32,
    topic: String,
}

struct RecordChannel {
    topic: &'static str,
    /// The field names and kinds of values (the schema's).
    fields: Vec<(&'static str, std::mem::Discriminant<TelemetryValue>)>,
    channel: usize,
}

struct DroneChannels {
    name: String,
    state: usize,
    reference: usize,
    u_des: usize,
    u_safe: usize,
    records: Vec<RecordChannel>,
    /// Entity ids of the drone's paths, formatted once.
    path_ids: Vec<(&'static str, String)>,
    /// Entity ids of its body, start, goal and trail.
    mark_ids: MarkIds,
}

/// Where the bytes go: a seekable stream (a buffered file in practice).
trait Sink: Write + Seek + Send + Sync {}
impl<T: Write + Seek + Send + Sync> Sink for T {}

/// The schema and channel ids, assigned here (from 1, in order of registration, the same
/// content keeping its id, as `mcap::Writer::add_schema` / `add_channel` would) so that
/// registering never waits for the writer thread.
#[derive(Default)]
struct Registry {
    schemas: HashMap<(String, Vec<u8>), u16>,
    channels: HashMap<(u16, String), u16>,
}

#[derive(Default)]
struct SchemaIds {
    state: u16,
    reference: u16,
    thrusts: u16,
}

/// Writes one run to one MCAP file: JSON messages with inlined JSON Schemas, zstd chunks, a
/// summary and an index.
///
/// Channels are registered once (per drone on first use) and addressed by cached ids; messages
/// are serialised into one reused buffer. Time stamps are given by the caller in simulation
/// nanoseconds (`log_time = publish_time`), so two runs of one seed give byte-identical files
/// (compression runs single-threaded for that reason).
///
/// The MCAP writer itself (chunking, zstd, the index) runs on a thread of its own: the caller
/// only encodes the JSON messages into a batch (see `background`), and the file is the same,
/// byte for byte, as if it were written in place.
///
/// A write error never panics: the first one is stored, later messages are skipped, and
/// [`finish`](Self::finish) still indexes what was written and then returns the error. Dropping
/// an unfinished recorder (an early return, a panic unwinding) finishes the file (and waits
/// for the writer thread).
///
/// ```
/// # use safeflight_log::{McapRecorder, RunInfo, LogSettings};
/// # let path = std::env::temp_dir().join(format!("doc_recorder_{}.mcap", std::process::id()));
/// let mut rec = McapRecorder::create(&path, &RunInfo::default(), &LogSettings::default()).unwrap();
/// let cf1 = rec.drone("cf1");
/// rec.write_state(cf1, 20_000_000, &safeflight_vehicle::State::zeros());
/// assert_eq!(rec.finish().unwrap(), path);
/// # std::fs::remove_file(&path).unwrap();
/// ```
///
/// ## Performance note
/// A drone step (state, tf, reference, two controls) is five small JSON objects (~1.2 kB),
/// encoded into the current 64 kB batch: one allocation per batch, and the compression runs on
/// the writer thread; topic strings are formatted only at registration.
pub struct McapRecorder {
    path: PathBuf,
    /// The writer thread; `None` once finished.
    out: Option<Background>,
    registry: Registry,
    channels: Vec<Channel>,
    schemas: SchemaIds,
    tf: usize,
    scene: usize,
    /// `/scene/moving`, once a moving obstacle has been written.
    moving: Option<usize>,
    events: usize,
    drones: Vec<DroneChannels>,
}

impl McapRecorder {
    /// Creates (truncates) the file at `path` and writes the run's metadata record
    /// ([`METADATA_NAME`]: scenario, seed, version, scenario_file), the scenario text as an
    /// attachment and the global channels `/tf`, `/scene`, `/events`.
    /// Does not write the Foxglove layout (see [`crate::write_layout`]).
    pub fn create(path: impl AsRef<Path>, run: &RunInfo, settings: &LogSettings) -> Result<Self, LogError> {
        settings.validate()?;
        let path = path.as_ref().to_path_buf();
        let file = File::create(&path).map_err(|source| LogError::Create { path: path.clone(), source })?;
        Self::with_writer(BufWriter::new(file), path, run, settings)
    }

    /// Like [`create`](Self::create), into any seekable stream (an in-memory buffer, a test
    /// double); `path` only names the destination in errors and in [`finish`](Self::finish)'s
    /// result. The stream is flushed by `finish`.
    pub fn with_writer<W>(
        writer: W,
        path: PathBuf,
        run: &RunInfo,
        settings: &LogSettings,
    ) -> Result<Self, LogError>
    where
        W: Write + Seek + Send + Sync + 'static,
    {
        settings.validate()?;
        let sink: Box<dyn Sink> = Box::new(writer);
        let write_error = |source| LogError::Write { path: path.clone(), source };
        let mut writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .chunk_size(Some(settings.chunk_size_bytes))
            .compression_threads(0)
            .create(sink)
            .map_err(write_error)?;
        write_run_info(&mut writer, run).map_err(write_error)?;
        let mut rec = Self {
            out: Some(Background::spawn(writer, path.clone())?),
            path,
            registry: Registry::default(),
            channels: Vec::new(),
            schemas: SchemaIds::default(),
            tf: 0,
            scene: 0,
            moving: None,
            events: 0,
            drones: Vec::new(),
        };
        let vendored = |text: &str| minify_json(text).into_bytes();
        let tf = rec.add_schema(names::FRAME_TRANSFORM, vendored(schemas::FRAME_TRANSFORM_JSON));
        let scene = rec.add_schema(names::SCENE_UPDATE, vendored(schemas::SCENE_UPDATE_JSON));
        let log = rec.add_schema(names::LOG, vendored(schemas::LOG_JSON));
        rec.schemas = SchemaIds {
            state: rec.add_schema(names::STATE, schemas::to_bytes(&schemas::state())),
            reference: rec.add_schema(names::REFERENCE, schemas::to_bytes(&schemas::reference())),
            thrusts: rec.add_schema(names::MOTOR_THRUSTS, schemas::to_bytes(&schemas::motor_thrusts())),
        };
        rec.tf = rec.add_channel(tf, TF_TOPIC.into());
        rec.scene = rec.add_channel(scene, SCENE_TOPIC.into());
        rec.events = rec.add_channel(log, EVENTS_TOPIC.into());
        Ok(rec)
    }

    /// The file written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Whether [`finish`](Self::finish) has run.
    pub fn is_finished(&self) -> bool {
        self.out.is_none()
    }

    /// Whether a write (or encoding) error has happened so far; messages after it are skipped
    /// and [`finish`](Self::finish) returns the first one. The writer thread reports an error
    /// when it meets it, so this may lag the call that caused it.
    pub fn has_failed(&self) -> bool {
        self.out.as_ref().is_some_and(Background::failed)
    }

    /// The handle of drone `name`; registers its channels `/<name>/state`, `reference`, `u_des`
    /// and `u_safe` the first time.
    pub fn drone(&mut self, name: &str) -> DroneId {
        if let Some(i) = self.drones.iter().position(|d| d.name == name) {
            return DroneId(i);
        }
        let s = &self.schemas;
        let (state, reference, thrusts) = (s.state, s.reference, s.thrusts);
        let drone = DroneChannels {
            name: name.to_owned(),
            state: self.add_channel(state, format!("/{name}/state")),
            reference: self.add_channel(reference, format!("/{name}/reference")),
            u_des: self.add_channel(thrusts, format!("/{name}/u_des")),
            u_safe: self.add_channel(thrusts, format!("/{name}/u_safe")),
            records: Vec::new(),
            path_ids: Vec::new(),
            mark_ids: MarkIds::new(name),
        };
        self.drones.push(drone);
        DroneId(self.drones.len() - 1)
    }

    /// Writes `/<drone>/state` at `time_ns` [ns of simulation time].
    pub fn write_state(&mut self, drone: DroneId, time_ns: u64, state: &State) {
        let slot = self.drones[drone.0].state;
        self.write(slot, time_ns, &StateMsg::new(Time::from_ns(time_ns), state));
    }

    /// Writes the transform `world -> <drone>` on `/tf` from the state's position and ZYX angles.
    pub fn write_transform(&mut self, drone: DroneId, time_ns: u64, state: &State) {
        let (p, a) = (StateIndex::POS, StateIndex::ROLL);
        let msg = FrameTransform {
            timestamp: Time::from_ns(time_ns),
            parent_frame_id: WORLD_FRAME,
            child_frame_id: &self.drones[drone.0].name,
            translation: Vector3 { x: state[p], y: state[p + 1], z: state[p + 2] },
            rotation: Quaternion::from_euler_zyx(state[a], state[a + 1], state[a + 2]),
        };
        let channel = &mut self.channels[self.tf];
        write_message(&mut self.out, channel, time_ns, &msg);
    }

    /// Writes `/<drone>/reference`.
    pub fn write_reference(&mut self, drone: DroneId, time_ns: u64, reference: &Reference) {
        let slot = self.drones[drone.0].reference;
        self.write(slot, time_ns, &ReferenceMsg::new(Time::from_ns(time_ns), reference));
    }

    /// Writes `/<drone>/u_des`: the controller's motor thrusts \[N\].
    pub fn write_u_des(&mut self, drone: DroneId, time_ns: u64, u: &Input) {
        let slot = self.drones[drone.0].u_des;
        self.write(slot, time_ns, &ThrustMsg::new(Time::from_ns(time_ns), u));
    }

    /// Writes `/<drone>/u_safe`: the motor thrusts sent to the plant \[N\].
    pub fn write_u_safe(&mut self, drone: DroneId, time_ns: u64, u: &Input) {
        let slot = self.drones[drone.0].u_safe;
        self.write(slot, time_ns, &ThrustMsg::new(Time::from_ns(time_ns), u));
    }

    /// Writes a journal entry on `/events` as a `foxglove.Log` (level from the severity,
    /// `name` = the entry's drone or `safeflight`, `timestamp` = the entry's simulation time),
    /// logged at `time_ns`.
    pub fn write_event(&mut self, time_ns: u64, entry: &JournalEntry) {
        self.write(self.events, time_ns, &LogMsg::new(entry));
    }

    /// Writes a telemetry record on `/<drone>/<topic>`; its schema lists the field names and
    /// types (numbers, booleans, names as strings). A record whose fields change (names or
    /// kinds) gets a new schema (and channel) on the same topic.
    pub fn write_record<V: Copy + Into<TelemetryValue>>(
        &mut self,
        drone: DroneId,
        time_ns: u64,
        topic: &'static str,
        fields: &[(&'static str, V)],
    ) {
        let kind = |v: &V| std::mem::discriminant(&(*v).into());
        let same_fields = |r: &RecordChannel| {
            r.fields.len() == fields.len()
                && r.fields.iter().zip(fields).all(|((a, ka), (b, vb))| a == b && *ka == kind(vb))
        };
        let d = &self.drones[drone.0];
        let slot = match d.records.iter().position(|r| r.topic == topic) {
            Some(i) if same_fields(&d.records[i]) => d.records[i].channel,
            found => {
                let typed: Vec<(&'static str, TelemetryValue)> =
                    fields.iter().map(|(n, v)| (*n, (*v).into())).collect();
                let schema = schemas::to_bytes(&schemas::telemetry(topic, &typed));
                let schema = self.add_schema(&format!("safeflight.telemetry.{topic}"), schema);
                let channel = self.add_channel(schema, format!("/{}/{topic}", self.drones[drone.0].name));
                let names = typed.iter().map(|(n, v)| (*n, std::mem::discriminant(v))).collect();
                let record = RecordChannel { topic, fields: names, channel };
                let records = &mut self.drones[drone.0].records;
                match found {
                    Some(i) => records[i] = record,
                    None => records.push(record),
                }
                channel
            }
        };
        self.write(slot, time_ns, &RecordMsg { timestamp: Time::from_ns(time_ns), fields });
    }

    /// Writes one `/scene` update of the room, the obstacles and the paths, none of the drones'
    /// marks: [`write_scene_with_drones`](Self::write_scene_with_drones) with no drones.
    pub fn write_scene(
        &mut self,
        time_ns: u64,
        room: Option<&Room>,
        obstacles: &[&Obstacle],
        paths: &[ScenePath<'_>],
    ) {
        self.write_scene_with_drones(time_ns, room, obstacles, paths, &[]);
    }

    /// Writes one `/scene` update: the room's 12 edges (entity `room`), each obstacle as a cube
    /// (entity `obstacle/<name>`), each path as a line strip (entity `<drone>/<path>`), and of
    /// each of `drones` its body (`<drone>/body`: collision sphere, arms and heading arrow in the
    /// drone's frame, frame-locked), start (`<drone>/start`), goal region (`<drone>/goal`) and
    /// trail (`<drone>/trail`), with infinite lifetime. Pass no room, no obstacles and no drones
    /// to update only paths.
    pub fn write_scene_with_drones(
        &mut self,
        time_ns: u64,
        room: Option<&Room>,
        obstacles: &[&Obstacle],
        paths: &[ScenePath<'_>],
        drones: &[SceneDrone<'_>],
    ) {
        for p in paths {
            let ids = &mut self.drones[p.drone.0].path_ids;
            if !ids.iter().any(|(n, _)| *n == p.name) {
                let id = format!("{}/{}", self.drones[p.drone.0].name, p.name);
                self.drones[p.drone.0].path_ids.push((p.name, id));
            }
        }
        let lines: Vec<PathLine> = paths
            .iter()
            .map(|p| {
                let ids = &self.drones[p.drone.0].path_ids;
                let id = ids.iter().find(|(n, _)| *n == p.name).map_or("", |(_, id)| id);
                PathLine { id, path: p.path }
            })
            .collect();
        let marks: Vec<DroneMarks> = drones
            .iter()
            .map(|d| DroneMarks {
                frame: &self.drones[d.drone.0].name,
                ids: &self.drones[d.drone.0].mark_ids,
                color: drone_color(d.drone.0),
                start: d.start,
                goal: d.goal,
                body: d.body,
                trail: d.trail,
            })
            .collect();
        scene::with_scene_update(time_ns, room, obstacles, &lines, &marks, |msg| {
            write_message(&mut self.out, &mut self.channels[self.scene], time_ns, msg);
        });
    }

    /// Writes one `/scene/moving` update ([`MOVING_SCENE_TOPIC`]): each box as a translucent
    /// orange cube where it is at `time_ns` (entity `moving/<name>`, frame `world`), replacing
    /// the previous update's. The channel is registered with the first call, so a run without
    /// moving obstacles has none.
    pub fn write_moving_obstacles(&mut self, time_ns: u64, boxes: &[MovingBoxPose<'_>]) {
        let slot = match self.moving {
            Some(slot) => slot,
            None => {
                let schema = self
                    .add_schema(names::SCENE_UPDATE, minify_json(schemas::SCENE_UPDATE_JSON).into_bytes());
                let slot = self.add_channel(schema, MOVING_SCENE_TOPIC.into());
                self.moving = Some(slot);
                slot
            }
        };
        scene::with_moving_update(time_ns, boxes, |msg| {
            write_message(&mut self.out, &mut self.channels[slot], time_ns, msg);
        });
    }

    /// Ends the current chunk (whatever its size) and has it written and flushed to the file, so
    /// that the messages so far survive a killed process; returns at once, but first waits for
    /// the previous close to be done. Byte-identical reruns need the closes at the same messages
    /// (the log systems close every `chunk_period_s` of simulation time).
    pub fn close_chunk(&mut self) {
        if let Some(out) = self.out.as_mut() {
            out.close_chunk();
        }
    }

    /// Writes what is queued, the summary and the index, flushes the file and returns its path;
    /// then reports the first write error of the run, if any. Waits for the writer thread.
    /// Later calls return [`LogError::AlreadyFinished`].
    pub fn finish(&mut self) -> Result<PathBuf, LogError> {
        let Some(mut out) = self.out.take() else {
            return Err(LogError::AlreadyFinished { path: self.path.clone() });
        };
        out.finish()?;
        Ok(self.path.clone())
    }

    fn write<T: Serialize>(&mut self, slot: usize, time_ns: u64, msg: &T) {
        write_message(&mut self.out, &mut self.channels[slot], time_ns, msg);
    }

    /// The drones registered so far, in order of registration, for a Foxglove layout (with
    /// whether each has written a `filter` record).
    pub fn layout_drones(&self) -> Vec<LayoutDrone> {
        let drone = |d: &DroneChannels| LayoutDrone {
            name: d.name.clone(),
            filter: d.records.iter().any(|r| r.topic == "filter"),
        };
        self.drones.iter().map(drone).collect()
    }

    fn add_schema(&mut self, name: &str, data: Vec<u8>) -> u16 {
        let key = (name.to_owned(), data);
        if let Some(&id) = self.registry.schemas.get(&key) {
            return id;
        }
        let id = self.registry.schemas.len() as u16 + 1;
        if let Some(out) = self.out.as_mut() {
            out.add_schema(id, name, SCHEMA_ENCODING, key.1.clone());
        }
        self.registry.schemas.insert(key, id);
        id
    }

    fn add_channel(&mut self, schema_id: u16, topic: String) -> usize {
        let next = self.registry.channels.len() as u16 + 1;
        let id = *self.registry.channels.entry((schema_id, topic.clone())).or_insert(next);
        if id == next
            && let Some(out) = self.out.as_mut()
        {
            out.add_channel(id, schema_id, &topic, MESSAGE_ENCODING);
        }
        self.channels.push(Channel { id, sequence: 0, topic });
        self.channels.len() - 1
    }
}

/// The run's metadata record ([`METADATA_NAME`]) and the scenario text as an attachment.
fn write_run_info(writer: &mut mcap::Writer<Box<dyn Sink>>, run: &RunInfo) -> mcap::McapResult<()> {
    let metadata = BTreeMap::from([
        ("scenario".to_owned(), run.scenario_name.clone()),
        ("seed".to_owned(), run.seed.to_string()),
        ("version".to_owned(), run.program_version.clone()),
        ("scenario_file".to_owned(), run.scenario_file_name.clone()),
        ("safety_filter".to_owned(), if run.safety_filter { "on" } else { "off" }.to_owned()),
    ]);
    let name = if run.scenario_file_name.is_empty() { "scenario" } else { run.scenario_file_name.as_str() };
    writer.write_metadata(&Metadata { name: METADATA_NAME.into(), metadata })?;
    writer.attach(&mcap::Attachment {
        log_time: 0,
        create_time: 0,
        name: name.into(),
        media_type: "text/plain".into(),
        data: Cow::Borrowed(run.scenario_text.as_bytes()),
    })
}

/// Serialises `msg` into the writer's batch, on `channel`; skips it once the log has failed.
fn write_message<T: Serialize>(out: &mut Option<Background>, channel: &mut Channel, time_ns: u64, msg: &T) {
    let Some(out) = out.as_mut() else {
        return;
    };
    if out.failed() {
        return;
    }
    let header = MessageHeader {
        channel_id: channel.id,
        sequence: channel.sequence,
        log_time: time_ns,
        publish_time: time_ns,
    };
    channel.sequence = channel.sequence.wrapping_add(1);
    out.write_message(&header, |buf| {
        serde_json::to_writer(buf, msg)
            .map_err(|source| LogError::Encode { topic: channel.topic.clone(), source })
    });
}

impl Drop for McapRecorder {
    fn drop(&mut self) {
        if self.out.is_some() {
            let _ = self.finish();
        }
    }
}
