//! What a run log holds once decoded: per-drone time series, paths and the scene.

use std::collections::BTreeMap;
use std::path::PathBuf;

/// One decoded safeflight run (see [`read_run`](super::read_run)).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunData {
    /// The log it was read from.
    pub path: PathBuf,
    /// Name of the scenario (metadata `scenario`).
    pub scenario: String,
    /// Seed of the run (metadata `seed`, as written).
    pub seed: String,
    /// Version of the program that wrote the log (metadata `version`).
    pub version: String,
    /// Text of the scenario file attached to the log (its angle bounds, for instance), if any.
    pub scenario_text: Option<String>,
    /// The drones, sorted by name.
    pub drones: Vec<DroneData>,
    /// Room and obstacles, from the latest `/scene` update that drew them.
    pub scene: Scene,
    /// Where the log broke off, when it ends in a torn record (a run killed, a full disk): the
    /// log time \[s\] of the last message read and the reader's error. The figures show the run
    /// up to there.
    pub truncated: Option<(f64, String)>,
}

impl RunData {
    /// The drone named `name`, if the run has it.
    pub fn drone(&self, name: &str) -> Option<&DroneData> {
        self.drones.iter().find(|d| d.name == name)
    }

    /// Whether any drone has a safety-filter channel.
    pub fn has_filter(&self) -> bool {
        self.drones.iter().any(|d| d.filter.is_some())
    }
}

/// Everything logged about one drone. Every series is in log order; time is simulation time.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DroneData {
    /// Name of the drone (the topic prefix).
    pub name: String,
    /// `/<drone>/state`: x, y, z \[m\], vx, vy, vz [m/s], roll, pitch, yaw \[rad\], p, q, r [rad/s],
    /// world frame, ZYX Euler angles.
    pub state: Series,
    /// `/<drone>/reference`: x, y, z \[m\], vx, vy, vz [m/s], yaw \[rad\].
    pub reference: Series,
    /// `/<drone>/u_des`: the controller's motor thrusts f1..f4 and total \[N\].
    pub u_des: Series,
    /// `/<drone>/u_safe`: the thrusts sent to the plant f1..f4 and total \[N\].
    pub u_safe: Series,
    /// `/<drone>/filter`: the safety filter's numeric record, when the run had a filter.
    pub filter: Option<Series>,
    /// `/<drone>/planner`: the planner's numeric record (cost_m, wall_plan_ms, ...), when planned.
    pub planner: Option<Series>,
    /// Every other numeric topic `/<drone>/<topic>`, by topic.
    pub other: BTreeMap<String, Series>,
    /// The distinct RRT* paths (`<drone>/planned_path`), in the order they were first logged.
    pub planned_paths: Vec<TimedPath>,
    /// The latest version of each path the drone published, by path name (`planned_path`,
    /// `predicted_plan`, ...).
    pub latest_paths: BTreeMap<String, TimedPath>,
    /// The safety filter's corridor marks (`<drone>/corridor`, segments as point pairs), one
    /// every [`CORRIDOR_SAMPLE_S`] of the run at most.
    pub corridors: Vec<TimedPath>,
}

/// How often the plot keeps a corridor of the log \[s\] (the filter logs one a step).
pub const CORRIDOR_SAMPLE_S: f64 = 1.0;

impl DroneData {
    /// The filter's intervention norm \[N\] over time: `intervention_n`, or another field named
    /// for an intervention in newtons (`..interven.._n`); never the `intervened` flag.
    pub fn intervention(&self) -> Option<(&str, &[f64], &[f64])> {
        let f = self.filter.as_ref()?;
        let in_newtons = |n: &str| n.contains("interven") && n.ends_with("_n");
        let (name, values) = f.find(|n| n == "intervention_n").or_else(|| f.find(in_newtons))?;
        Some((name, &f.time_s, values))
    }

    /// The filter's solve time over time: its wall-clock field (`wall_solve_us` \[us\], logged
    /// with `log.wall_clock_fields`), or another field named for a solve time with a time unit
    /// (`..solve.._us`, `_ms`, `_ns`). Never a count such as `qp_solves`; `None` when the log
    /// has no timing (the default, so that logs stay byte-identical).
    pub fn solve_time(&self) -> Option<(&str, &[f64], &[f64])> {
        let f = self.filter.as_ref()?;
        let timed = |n: &str| n.contains("solve") && ["_us", "_ms", "_ns"].iter().any(|u| n.ends_with(u));
        let (name, values) = f.find(|n| n == "wall_solve_us").or_else(|| f.find(timed))?;
        Some((name, &f.time_s, values))
    }
}

/// Numeric fields of one topic sampled at the times of its messages. A field missing from a
/// message reads NaN there; non-numeric fields are not kept (booleans read 0 or 1).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Series {
    /// Time of each sample [s of simulation time] (the message's `log_time`).
    pub time_s: Vec<f64>,
    columns: Vec<(String, Vec<f64>)>,
}

impl Series {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }

    /// The values of field `name` (one per sample), if any message had it.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.columns.iter().find(|(n, _)| n == name).map(|(_, v)| v.as_slice())
    }

    /// The first field whose name satisfies `pred`, with its values.
    pub fn find(&self, pred: impl Fn(&str) -> bool) -> Option<(&str, &[f64])> {
        self.columns.iter().find(|(n, _)| pred(n)).map(|(n, v)| (n.as_str(), v.as_slice()))
    }

    /// The field names, in the order they first appeared.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.columns.iter().map(|(n, _)| n.as_str())
    }

    /// Appends one sample at `time_s` \[s\]; fields not given read NaN, new fields read NaN before.
    pub fn push<'a>(&mut self, time_s: f64, fields: impl IntoIterator<Item = (&'a str, f64)>) {
        let n = self.time_s.len();
        self.time_s.push(time_s);
        for (name, value) in fields {
            match self.columns.iter_mut().find(|(c, _)| c == name) {
                Some((_, values)) if values.len() == n => values.push(value),
                Some(_) => {} // a repeated field in one message: the first one counts
                None => {
                    let mut values = vec![f64::NAN; n];
                    values.push(value);
                    self.columns.push((name.to_owned(), values));
                }
            }
        }
        for (_, values) in &mut self.columns {
            values.resize(n + 1, f64::NAN);
        }
    }
}

/// A polyline published at a time.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TimedPath {
    /// When it was published [s of simulation time].
    pub time_s: f64,
    /// Its points, world frame \[m\].
    pub points: Vec<[f64; 3]>,
}

/// An axis-aligned box, world frame \[m\].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SceneBox {
    /// Name (the entity id without its `obstacle/` prefix).
    pub name: String,
    /// Centre \[m\].
    pub center: [f64; 3],
    /// Full size along x, y, z \[m\].
    pub size: [f64; 3],
}

impl SceneBox {
    /// The lowest corner \[m\].
    pub fn min(&self) -> [f64; 3] {
        std::array::from_fn(|i| self.center[i] - 0.5 * self.size[i])
    }

    /// The highest corner \[m\].
    pub fn max(&self) -> [f64; 3] {
        std::array::from_fn(|i| self.center[i] + 0.5 * self.size[i])
    }
}

/// The static world drawn on `/scene`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Scene {
    /// Bounds of the room (the bounding box of the `room` entity's edges), if drawn.
    pub room: Option<([f64; 3], [f64; 3])>,
    /// The obstacles (cubes), sorted by entity id.
    pub obstacles: Vec<SceneBox>,
}

#[cfg(test)]
mod test {
    use super::*;

    fn drone_with_filter(fields: &[(&str, f64)]) -> DroneData {
        let mut filter = Series::default();
        filter.push(0.0, fields.iter().copied());
        DroneData { filter: Some(filter), ..DroneData::default() }
    }

    #[test]
    fn the_solve_time_is_a_timing_field_never_a_count() {
        // What every default log holds: counts, no timing.
        let counts =
            drone_with_filter(&[("intervention_n", 0.1), ("qp_solves", 1.0), ("active_set_steps", 4.0)]);
        assert!(counts.solve_time().is_none());
        let flags = drone_with_filter(&[("intervened", 1.0), ("intervention_n", 0.02)]);
        assert_eq!(flags.intervention().map(|(n, _, v)| (n, v[0])), Some(("intervention_n", 0.02)));
        let timed = drone_with_filter(&[("qp_solves", 1.0), ("wall_solve_us", 120.0)]);
        assert_eq!(timed.solve_time().map(|(n, _, v)| (n, v[0])), Some(("wall_solve_us", 120.0)));
        let other = drone_with_filter(&[("qp_solves", 1.0), ("solve_ms", 0.2)]);
        assert_eq!(other.solve_time().map(|(n, ..)| n), Some("solve_ms"));
    }
}
