//! MCAP log -> [`RunData`]: metadata check, JSON decoding, per-drone series and paths.

use super::data::{CORRIDOR_SAMPLE_S, DroneData, RunData, Scene, SceneBox, Series, TimedPath};
use super::error::PlotError;
use mcap::records::{Metadata, Record};
use safeflight_log::{METADATA_NAME, SCENE_TOPIC};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// Reads a safeflight MCAP log into per-drone time series, paths and the scene.
///
/// - `path`: an MCAP file written by safeflight (indexed or not: a log whose run was killed
///   before `finish` has no summary and is read linearly).
///
/// Times are the messages' `log_time` [ns of simulation time] in seconds. Each `/<drone>/<topic>`
/// with numeric JSON fields becomes a [`Series`]; `/scene` gives the room, the obstacles (the
/// latest cubes of each entity) and the paths (`<drone>/<name>` line strips).
///
/// # Errors
/// [`PlotError::Read`] if the file cannot be read, [`PlotError::NotMcap`] if it is not MCAP,
/// [`PlotError::NotASafeflightLog`] without the `safeflight` metadata record,
/// [`PlotError::Corrupt`] for a broken record structure, [`PlotError::Message`] for a message
/// that is not JSON.
pub fn read_run(path: &Path) -> Result<RunData, PlotError> {
    let bytes = std::fs::read(path).map_err(|source| PlotError::Read { path: path.into(), source })?;
    if !bytes.starts_with(mcap::MAGIC) {
        return Err(PlotError::NotMcap { path: path.into(), reason: "no MCAP magic at the start".into() });
    }
    let (metadata, scenario_text) = find_run_records(path, &bytes)?;
    let metadata = metadata.ok_or_else(|| PlotError::NotASafeflightLog { path: path.into() })?;
    let field = |k: &str| metadata.metadata.get(k).cloned();
    let (Some(scenario), Some(seed), Some(version)) = (field("scenario"), field("seed"), field("version"))
    else {
        return Err(PlotError::NotASafeflightLog { path: path.into() });
    };
    let mut decoder = Decoder::default();
    let stream = mcap::MessageStream::new(&bytes).map_err(|e| not_mcap(path, &e))?;
    let (mut last_ns, mut truncated) = (None, None);
    for message in stream {
        let message = match message {
            Ok(m) => m,
            // A log that broke off (a killed run, a full disk) is read up to its last whole
            // chunk; one that breaks before any message is corrupt.
            Err(source) => match last_ns {
                Some(ns) => {
                    truncated = Some((ns as f64 * 1e-9, source.to_string()));
                    break;
                }
                None => return Err(PlotError::Corrupt { path: path.into(), source }),
            },
        };
        last_ns = Some(last_ns.map_or(message.log_time, |t: u64| t.max(message.log_time)));
        let topic = message.channel.topic.as_str();
        let bad = |source| PlotError::Message {
            path: path.into(),
            topic: topic.into(),
            log_time_ns: message.log_time,
            source,
        };
        decoder.message(topic, message.log_time, &message.data).map_err(bad)?;
    }
    Ok(decoder.finish(RunData {
        path: path.into(),
        scenario,
        seed,
        version,
        scenario_text,
        truncated,
        ..RunData::default()
    }))
}

fn not_mcap(path: &Path, e: &mcap::McapError) -> PlotError {
    PlotError::NotMcap { path: path.into(), reason: e.to_string() }
}

/// The `safeflight` metadata record and the scenario attachment (named by the metadata's
/// `scenario_file`, else the first attachment): through the summary's indexes if there are any,
/// else by a linear scan of the records (chunks are not decompressed).
fn find_run_records(path: &Path, bytes: &[u8]) -> Result<(Option<Metadata>, Option<String>), PlotError> {
    let corrupt = |source| PlotError::Corrupt { path: path.into(), source };
    if let Ok(Some(summary)) = mcap::Summary::read(bytes)
        && !summary.metadata_indexes.is_empty()
    {
        let Some(index) = summary.metadata_indexes.iter().find(|i| i.name == METADATA_NAME) else {
            return Ok((None, None));
        };
        let metadata = mcap::read::metadata(bytes, index).map_err(corrupt)?;
        let wanted = metadata.metadata.get("scenario_file");
        let indexes = &summary.attachment_indexes;
        let text = match indexes.iter().find(|a| Some(&a.name) == wanted).or(indexes.first()) {
            Some(a) => Some(text_of(&mcap::read::attachment(bytes, a).map_err(corrupt)?.data)),
            None => None,
        };
        return Ok((Some(metadata), text));
    }
    let reader = mcap::read::LinearReader::new(bytes).map_err(|e| not_mcap(path, &e))?;
    let (mut metadata, mut attachments) = (None, Vec::new());
    for record in reader {
        match record {
            Ok(Record::Metadata(m)) if m.name == METADATA_NAME => metadata = Some(m),
            Ok(Record::Attachment { header, data, .. }) => attachments.push((header.name, text_of(&data))),
            Ok(_) => {}
            // A truncated tail (a killed run) ends the scan, not the read.
            Err(_) => break,
        }
    }
    let wanted = metadata.as_ref().and_then(|m: &Metadata| m.metadata.get("scenario_file").cloned());
    let text = match attachments.iter().position(|(name, _)| Some(name) == wanted.as_ref()) {
        Some(i) => Some(attachments.swap_remove(i).1),
        None => attachments.into_iter().next().map(|(_, t)| t),
    };
    Ok((metadata, text))
}

fn text_of(data: &[u8]) -> String {
    String::from_utf8_lossy(data).into_owned()
}

/// Accumulates the messages of one log.
#[derive(Default)]
struct Decoder {
    drones: BTreeMap<String, DroneData>,
    room: Option<([f64; 3], [f64; 3])>,
    obstacles: BTreeMap<String, SceneBox>,
}

impl Decoder {
    fn message(&mut self, topic: &str, log_time_ns: u64, data: &[u8]) -> Result<(), serde_json::Error> {
        let time_s = log_time_ns as f64 * 1e-9;
        if topic == SCENE_TOPIC {
            let update: SceneUpdateMsg = serde_json::from_slice(data)?;
            self.scene(time_s, update);
            return Ok(());
        }
        let Some((drone, kind)) = topic.strip_prefix('/').and_then(|t| t.split_once('/')) else {
            return Ok(()); // /tf, /events
        };
        let value: serde_json::Value = serde_json::from_slice(data)?;
        let Some(object) = value.as_object() else {
            return Ok(());
        };
        let fields = object.iter().filter_map(|(k, v)| {
            let x = v.as_f64().or_else(|| v.as_bool().map(|b| f64::from(u8::from(b))))?;
            Some((k.as_str(), x))
        });
        let d = self.drone(drone);
        let series = match kind {
            "state" => &mut d.state,
            "reference" => &mut d.reference,
            "u_des" => &mut d.u_des,
            "u_safe" => &mut d.u_safe,
            "filter" => d.filter.get_or_insert_with(Series::default),
            "planner" => d.planner.get_or_insert_with(Series::default),
            other => d.other.entry(other.to_owned()).or_default(),
        };
        series.push(time_s, fields);
        Ok(())
    }

    fn drone(&mut self, name: &str) -> &mut DroneData {
        self.drones
            .entry(name.to_owned())
            .or_insert_with(|| DroneData { name: name.into(), ..Default::default() })
    }

    fn scene(&mut self, time_s: f64, update: SceneUpdateMsg) {
        for entity in update.entities {
            if entity.id == "room" {
                let points = entity.lines.iter().flat_map(|l| &l.points);
                self.room = bounding_box(points).or(self.room);
            } else if let Some(cube) = entity.cubes.first() {
                let name = entity.id.strip_prefix("obstacle/").unwrap_or(&entity.id).to_owned();
                let (p, s) = (&cube.pose.position, &cube.size);
                let obstacle = SceneBox { name, center: [p.x, p.y, p.z], size: [s.x, s.y, s.z] };
                self.obstacles.insert(entity.id, obstacle);
            } else if let Some((drone, path_name)) = entity.id.split_once('/') {
                let points: Vec<[f64; 3]> =
                    entity.lines.iter().flat_map(|l| &l.points).map(|p| [p.x, p.y, p.z]).collect();
                let path = TimedPath { time_s, points };
                let d = self.drone(drone);
                if path_name == "planned_path"
                    && !path.points.is_empty()
                    && d.planned_paths.last().is_none_or(|last| last.points != path.points)
                {
                    d.planned_paths.push(path.clone());
                }
                if path_name == "corridor"
                    && !path.points.is_empty()
                    && d.corridors.last().is_none_or(|last| time_s - last.time_s >= CORRIDOR_SAMPLE_S)
                {
                    d.corridors.push(path.clone());
                }
                d.latest_paths.insert(path_name.to_owned(), path);
            }
        }
    }

    fn finish(self, mut run: RunData) -> RunData {
        run.drones = self.drones.into_values().collect();
        run.scene = Scene { room: self.room, obstacles: self.obstacles.into_values().collect() };
        run
    }
}

fn bounding_box<'a>(points: impl Iterator<Item = &'a Vec3Msg>) -> Option<([f64; 3], [f64; 3])> {
    points.fold(None, |acc, p| {
        let q = [p.x, p.y, p.z];
        Some(match acc {
            None => (q, q),
            Some((lo, hi)) => {
                (std::array::from_fn(|i| lo[i].min(q[i])), std::array::from_fn(|i| hi[i].max(q[i])))
            }
        })
    })
}

/// The parts of `foxglove.SceneUpdate` the figures use.
#[derive(Deserialize)]
struct SceneUpdateMsg {
    #[serde(default)]
    entities: Vec<EntityMsg>,
}

#[derive(Deserialize)]
struct EntityMsg {
    #[serde(default)]
    id: String,
    #[serde(default)]
    cubes: Vec<CubeMsg>,
    #[serde(default)]
    lines: Vec<LineMsg>,
}

#[derive(Deserialize)]
struct CubeMsg {
    pose: PoseMsg,
    size: Vec3Msg,
}

#[derive(Deserialize)]
struct PoseMsg {
    position: Vec3Msg,
}

#[derive(Deserialize)]
struct LineMsg {
    #[serde(default)]
    points: Vec<Vec3Msg>,
}

#[derive(Deserialize)]
struct Vec3Msg {
    #[serde(default)]
    x: f64,
    #[serde(default)]
    y: f64,
    #[serde(default)]
    z: f64,
}
