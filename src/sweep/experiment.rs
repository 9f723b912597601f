//! The experiment file of `safeflight sweep`: which scenarios, which seeds, which settings; and
//! its expansion into numbered runs (scenario, then configuration, then seed).

use super::overrides::{self, show};
use crate::generate::{Family, GenerateOptions, generate};
use crate::scenario::{LoadedScenario, ScenarioError};
use clap::ValueEnum as _;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Most runs one experiment may expand to.
pub const MAX_RUNS: u64 = 10_000_000;
/// Most configurations (grid points times samples).
pub const MAX_CONFIGURATIONS: usize = 100_000;

/// An experiment file, as written.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentFile {
    /// Name of the experiment (the report's title).
    pub name: String,
    /// Scenario files (relative to the experiment file), built-in names, or generated worlds
    /// `"generated:FAMILY:SEEDS"` (e.g. `"generated:forest:1..=5"`).
    pub scenarios: Vec<String>,
    /// Seeds of every run: `"1..=100"`, `"1, 2, 7..=9"`.
    #[serde(default = "default_seeds")]
    pub seeds: String,
    /// Overrides as a grid: every combination of the listed values of each field path.
    #[serde(default)]
    pub grid: BTreeMap<String, Vec<ron::Value>>,
    /// Overrides drawn at random (combined with every grid point).
    #[serde(default)]
    pub sample: Option<SampleSpec>,
    /// Simulated duration of every run \[s\] instead of each scenario's.
    #[serde(default)]
    pub duration_s: Option<f64>,
    /// Which runs keep their MCAP log.
    #[serde(default)]
    pub logs: LogPolicy,
}

fn default_seeds() -> String {
    "1".into()
}

/// Random overrides: `draws` configurations, each field drawn from its distribution.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SampleSpec {
    /// Configurations drawn.
    pub draws: usize,
    /// Seed of the draws.
    #[serde(default)]
    pub seed: u64,
    /// Field path -> distribution.
    pub fields: BTreeMap<String, Distribution>,
}

/// Where a sampled field's values come from.
#[derive(Clone, Debug, Deserialize)]
pub enum Distribution {
    /// Uniform on `[lo, hi]`.
    Uniform(f64, f64),
    /// Log-uniform on `[lo, hi]` (both > 0).
    LogUniform(f64, f64),
    /// An integer, uniform on `lo..=hi`.
    Integers(i64, i64),
    /// One of the values, equally likely.
    Choice(Vec<ron::Value>),
}

/// Which runs keep their log.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
pub enum LogPolicy {
    /// No logs (the default: a sweep is about the table).
    #[default]
    None,
    /// The runs that failed (an internal failure) or in which a drone collided.
    Failed,
    /// The runs that failed, collided, left an angle bound or missed the goal.
    Misses,
    /// Every run.
    All,
}

/// Why an experiment cannot be run.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// The experiment file cannot be read, parsed, or has a wrong field (the same kinds of
    /// error, and messages, as a scenario file's).
    #[error(transparent)]
    File(#[from] ScenarioError),
    /// A scenario, once overridden, does not validate.
    #[error("{0}")]
    Scenario(String),
}

/// A scenario of the experiment with one configuration applied: what a run flies.
#[derive(Clone, Debug)]
pub struct Variant {
    /// The scenario's label: its name, or `FAMILY-SEED` for a generated world.
    pub scenario: String,
    /// The configuration's index.
    pub config: usize,
    /// Where the scenario came from (a path, `builtin:NAME`, `generated:FAMILY-SEED`).
    pub file: String,
    /// The overridden scenario, validated.
    pub loaded: LoadedScenario,
}

/// An experiment expanded into its runs.
#[derive(Clone, Debug)]
pub struct Experiment {
    /// The name.
    pub name: String,
    /// The file it came from.
    pub file: String,
    /// The field paths that vary, in column order.
    pub swept: Vec<String>,
    /// The configurations: one value per swept path.
    pub configs: Vec<Vec<ron::Value>>,
    /// Scenario-major, then configuration: `variants[s * configs.len() + c]`.
    pub variants: Vec<Variant>,
    /// The seeds.
    pub seeds: Vec<u64>,
    /// Duration override \[s\].
    pub duration_s: Option<f64>,
    /// Which logs to keep.
    pub logs: LogPolicy,
}

/// One run: an index into the experiment.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RunRef {
    /// Its number, 0-based, in the experiment's order.
    pub index: u64,
    /// The variant it flies.
    pub variant: usize,
    /// Its seed.
    pub seed: u64,
}

impl Experiment {
    /// Reads and expands an experiment file; every variant is validated here, before any run.
    pub fn from_path(path: &Path) -> Result<Self, ExperimentError> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| ScenarioError::Io { path: path.display().to_string(), source })?;
        let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Self::from_text(&text, &path.display().to_string(), &base)
    }

    /// Reads and expands experiment text; `file` names it in errors, scenario paths are
    /// relative to `base`.
    pub fn from_text(text: &str, file: &str, base: &Path) -> Result<Self, ExperimentError> {
        let spec: ExperimentFile = ron::from_str(text).map_err(|e| ScenarioError::Parse {
            file: file.to_owned(),
            line: e.span.start.line,
            col: e.span.start.col,
            message: e.code.to_string(),
        })?;
        let invalid = |field: &str, message: String| {
            ExperimentError::File(ScenarioError::Invalid {
                file: file.to_owned(),
                field: field.to_owned(),
                message,
            })
        };
        crate::scenario::ranges::name("name", &spec.name).map_err(|(f, m)| invalid(&f, m))?;
        let seeds =
            parse_seeds(&spec.seeds).map_err(|m| invalid("seeds", format!("= \"{}\": {m}", spec.seeds)))?;
        if spec.scenarios.is_empty() {
            return Err(invalid("scenarios", "is empty: name at least one scenario".into()));
        }
        if let Some(d) = spec.duration_s {
            use crate::scenario::ranges::MAX_DURATION_S;
            if !(d.is_finite() && d > 0.0 && d <= MAX_DURATION_S) {
                return Err(invalid("duration_s", format!("= {d}: must be in (0, {MAX_DURATION_S}] s")));
            }
        }
        let (swept, configs) = configurations(&spec).map_err(|(field, m)| invalid(&field, m))?;
        let mut scenarios = Vec::new();
        for (i, entry) in spec.scenarios.iter().enumerate() {
            let field = format!("scenarios[{i}]");
            scenarios.extend(
                resolve_scenarios(entry, base).map_err(|m| invalid(&field, format!("= \"{entry}\": {m}")))?,
            );
        }
        let runs = (scenarios.len() * configs.len()) as u64 * seeds.len() as u64;
        if runs > MAX_RUNS {
            return Err(invalid(
                "scenarios",
                format!("x configurations x seeds = {runs} runs, more than {MAX_RUNS}"),
            ));
        }
        let mut variants = Vec::with_capacity(scenarios.len() * configs.len());
        for (label, loaded) in &scenarios {
            for (c, values) in configs.iter().enumerate() {
                let pairs: Vec<(String, ron::Value)> =
                    swept.iter().cloned().zip(values.iter().cloned()).collect();
                let overridden = overrides::apply(&loaded.scenario, &pairs).map_err(|m| {
                    ExperimentError::Scenario(format!(
                        "{file}: scenario `{label}`, configuration {}: {m}",
                        describe(&swept, values)
                    ))
                })?;
                let text = ron::ser::to_string_pretty(&overridden, ron::ser::PrettyConfig::default())
                    .map_err(|e| {
                        ExperimentError::Scenario(format!(
                            "{label}: cannot write the overridden scenario: {e}"
                        ))
                    })?;
                let origin = if pairs.is_empty() {
                    loaded.origin.clone()
                } else {
                    format!("{} with {}", loaded.origin, describe(&swept, values))
                };
                let base = loaded_base(&loaded.origin);
                let checked = LoadedScenario::from_text(&text, &origin, base.as_deref())
                    .map_err(|e: ScenarioError| ExperimentError::Scenario(format!("{file}: {e}")))?;
                variants.push(Variant {
                    scenario: label.clone(),
                    config: c,
                    file: loaded.origin.clone(),
                    loaded: checked,
                });
            }
        }
        Ok(Self {
            name: spec.name,
            file: file.to_owned(),
            swept,
            configs,
            variants,
            seeds,
            duration_s: spec.duration_s,
            logs: spec.logs,
        })
    }

    /// Number of runs.
    pub fn run_count(&self) -> u64 {
        self.variants.len() as u64 * self.seeds.len() as u64
    }

    /// Run `index` (scenario-major, then configuration, then seed).
    pub fn run(&self, index: u64) -> RunRef {
        let k = self.seeds.len() as u64;
        RunRef { index, variant: (index / k) as usize, seed: self.seeds[(index % k) as usize] }
    }

    /// The configuration of a variant, as `path=value, ...` (empty when nothing is swept).
    pub fn config_label(&self, config: usize) -> String {
        describe(&self.swept, &self.configs[config])
    }

    /// A stable key of a run, stored with its row: checked when a sweep resumes.
    pub fn run_key(&self, run: RunRef) -> String {
        let v = &self.variants[run.variant];
        format!("{} | {} | seed {}", v.scenario, self.config_label(v.config), run.seed)
    }

    /// A fingerprint of everything that decides the runs' results: the program version, every
    /// variant's scenario text, the seeds and the duration. A resumed sweep must match it.
    pub fn fingerprint(&self) -> String {
        let mut h = Fnv::default();
        h.add(env!("CARGO_PKG_VERSION").as_bytes());
        for v in &self.variants {
            h.add(v.scenario.as_bytes());
            h.add(v.loaded.text.as_bytes());
            for vehicle in &v.loaded.vehicles {
                h.add(format!("{vehicle:?}").as_bytes());
            }
        }
        for s in &self.seeds {
            h.add(&s.to_le_bytes());
        }
        h.add(format!("{:?}", self.duration_s.map(f64::to_bits)).as_bytes());
        format!("{:016x}", h.0)
    }
}

/// 64-bit FNV-1a (stable across builds and platforms, unlike std's hasher).
struct Fnv(u64);

impl Default for Fnv {
    fn default() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv {
    fn add(&mut self, bytes: &[u8]) {
        for b in bytes.iter().chain(&[0xff]) {
            self.0 = (self.0 ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3);
        }
    }
}

/// The folder that vehicle paths of a loaded scenario are relative to (`None` for a built-in
/// or generated one).
fn loaded_base(origin: &str) -> Option<PathBuf> {
    let path = Path::new(origin);
    (path.exists()).then(|| path.parent().map(Path::to_path_buf).unwrap_or_default())
}

fn describe(paths: &[String], values: &[ron::Value]) -> String {
    paths.iter().zip(values).map(|(p, v)| format!("{p}={}", show(v))).collect::<Vec<_>>().join(", ")
}

/// `"1..=100"`, `"3"`, `"1, 2, 7..=9"` as a list of distinct seeds, in order.
pub fn parse_seeds(text: &str) -> Result<Vec<u64>, String> {
    let mut seeds = Vec::new();
    for part in text.split(',').map(str::trim) {
        let number =
            |s: &str| s.trim().parse::<u64>().map_err(|_| format!("`{s}` is not a seed (0 to 2^64-1)"));
        if let Some((a, b)) = part.split_once("..=") {
            let (a, b) = (number(a)?, number(b)?);
            if b < a {
                return Err(format!("`{part}` is an empty range"));
            }
            if seeds.len() as u64 + (b - a) >= MAX_RUNS {
                return Err(format!("more than {MAX_RUNS} seeds"));
            }
            seeds.extend(a..=b);
        } else if part.contains("..") {
            return Err(format!("`{part}`: write inclusive ranges as `A..=B`"));
        } else {
            seeds.push(number(part)?);
        }
    }
    let mut seen = std::collections::HashSet::new();
    if let Some(dup) = seeds.iter().find(|s| !seen.insert(**s)) {
        return Err(format!("seed {dup} appears twice"));
    }
    Ok(seeds)
}

/// The swept paths (grid first, then sampled ones) and every configuration's values.
type Configurations = (Vec<String>, Vec<Vec<ron::Value>>);

fn configurations(spec: &ExperimentFile) -> Result<Configurations, (String, String)> {
    let mut swept: Vec<String> = Vec::new();
    let mut configs: Vec<Vec<ron::Value>> = vec![Vec::new()];
    for (path, values) in &spec.grid {
        let field = format!("grid[\"{path}\"]");
        if values.is_empty() {
            return Err((field, "lists no value".into()));
        }
        if configs.len() * values.len() > MAX_CONFIGURATIONS {
            return Err((field, format!("makes more than {MAX_CONFIGURATIONS} configurations")));
        }
        swept.push(path.clone());
        configs = configs
            .iter()
            .flat_map(|c| values.iter().map(move |v| c.iter().cloned().chain([v.clone()]).collect()))
            .collect();
    }
    let Some(sample) = &spec.sample else { return Ok((swept, configs)) };
    if sample.draws == 0 || configs.len() * sample.draws > MAX_CONFIGURATIONS {
        return Err((
            "sample.draws".into(),
            format!("= {}: must be 1 to {MAX_CONFIGURATIONS} configurations in all", sample.draws),
        ));
    }
    for (path, dist) in &sample.fields {
        let field = format!("sample.fields[\"{path}\"]");
        if spec.grid.contains_key(path) {
            return Err((field, "is in the grid too: sweep a field one way".into()));
        }
        let ok = match dist {
            Distribution::Uniform(a, b) => a.is_finite() && b.is_finite() && a <= b,
            Distribution::LogUniform(a, b) => a.is_finite() && b.is_finite() && *a > 0.0 && a <= b,
            Distribution::Integers(a, b) => a <= b,
            Distribution::Choice(values) => !values.is_empty(),
        };
        if !ok {
            return Err((
                field,
                "needs finite bounds lo <= hi (lo > 0 for LogUniform) or a non-empty Choice".into(),
            ));
        }
        swept.push(path.clone());
    }
    let mut rng = ChaCha8Rng::seed_from_u64(sample.seed);
    let mut drawn = Vec::with_capacity(configs.len() * sample.draws);
    for _ in 0..sample.draws {
        let values: Vec<ron::Value> = sample.fields.values().map(|d| draw(d, &mut rng)).collect();
        for c in &configs {
            drawn.push(c.iter().cloned().chain(values.iter().cloned()).collect());
        }
    }
    Ok((swept, drawn))
}

fn draw(dist: &Distribution, rng: &mut ChaCha8Rng) -> ron::Value {
    let float = |v: f64| ron::Value::Number(ron::Number::F64(v.into()));
    match dist {
        Distribution::Uniform(a, b) => float(a + (b - a) * rng.random::<f64>()),
        Distribution::LogUniform(a, b) => float((a.ln() + (b.ln() - a.ln()) * rng.random::<f64>()).exp()),
        Distribution::Integers(a, b) => ron::Value::Number(ron::Number::I64(rng.random_range(*a..=*b))),
        Distribution::Choice(values) => values[rng.random_range(0..values.len())].clone(),
    }
}

/// One entry of `scenarios`: a file (relative to `base`), a built-in name, or
/// `generated:FAMILY:SEEDS`; as `(label, scenario)` pairs.
fn resolve_scenarios(entry: &str, base: &Path) -> Result<Vec<(String, LoadedScenario)>, String> {
    if let Some(rest) = entry.strip_prefix("generated:") {
        let (family, seeds) =
            rest.split_once(':').ok_or("write a generated world as `generated:FAMILY:SEEDS`")?;
        let family: Family = clap::ValueEnum::from_str(family, true).map_err(|_| {
            let names: Vec<String> = Family::value_variants().iter().map(|f| f.name().to_owned()).collect();
            format!("unknown family `{family}` (families: {})", names.join(", "))
        })?;
        let seeds = parse_seeds(seeds)?;
        if seeds.len() > 1000 {
            return Err("at most 1000 generated worlds per entry".into());
        }
        return seeds
            .into_iter()
            .map(|seed| {
                let options = GenerateOptions { family, seed, count: None, min_gap_m: None };
                let text = generate(&options).map_err(|e| e.to_string())?;
                let label = format!("{}-{seed}", family.name());
                let loaded = LoadedScenario::from_text(&text, &format!("generated:{label}"), None)
                    .map_err(|e| e.to_string())?;
                Ok((label, loaded))
            })
            .collect();
    }
    let path = base.join(entry);
    let loaded = if path.exists() {
        LoadedScenario::from_path(&path)
    } else if let Some(builtin) = LoadedScenario::builtin(entry) {
        builtin
    } else {
        return Err(format!("no such file ({}) and no built-in scenario of that name", path.display()));
    }
    .map_err(|e| e.to_string())?;
    Ok(vec![(loaded.scenario.name.clone(), loaded)])
}

#[cfg(test)]
mod test {
    use super::*;

    #[test]
    fn seeds_are_ranges_and_lists() {
        assert_eq!(parse_seeds("1..=3").unwrap(), vec![1, 2, 3]);
        assert_eq!(parse_seeds("5, 1..=2,9").unwrap(), vec![5, 1, 2, 9]);
        for bad in ["", "a", "3..=1", "1..3", "1,1", "-1"] {
            assert!(parse_seeds(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn a_grid_expands_in_a_stable_order_and_scenarios_round_trip() {
        let text = r#"(name: "t", scenarios: ["paper_maze"], seeds: "1..=2",
            grid: {"filter.enabled": [true, false], "filter.horizon_steps": [20, 30]})"#;
        let e = Experiment::from_text(text, "t.ron", Path::new(".")).unwrap();
        assert_eq!(e.run_count(), 8);
        assert_eq!(e.swept, ["filter.enabled", "filter.horizon_steps"]);
        assert_eq!(e.config_label(1), "filter.enabled=true, filter.horizon_steps=30");
        assert_eq!(e.run(3), RunRef { index: 3, variant: 1, seed: 2 });
        assert!(!e.variants[2].loaded.scenario.filter.enabled);
        assert_eq!(e.variants[1].loaded.scenario.filter.horizon_steps, 30);
        // The overridden text reads back as the overridden scenario.
        let plain =
            Experiment::from_text(r#"(name: "t", scenarios: ["paper_maze"])"#, "t.ron", Path::new("."))
                .unwrap();
        let maze = LoadedScenario::builtin("paper_maze").unwrap().unwrap();
        assert_eq!(plain.variants[0].loaded.scenario, maze.scenario);
        assert_eq!(plain.fingerprint(), plain.clone().fingerprint());
        assert_ne!(plain.fingerprint(), e.fingerprint());
    }

    #[test]
    fn samples_are_seeded_and_bad_fields_are_named() {
        let text = r#"(name: "t", scenarios: ["hover"], sample: Some((draws: 3, seed: 4,
            fields: {"filter.horizon_steps": Integers(10, 30), "disturbance.wind_force_n": Choice([(0.0, 0.0, 0.0), (0.001, 0.0, 0.0)])})))"#;
        let a = Experiment::from_text(text, "t.ron", Path::new(".")).unwrap();
        let b = Experiment::from_text(text, "t.ron", Path::new(".")).unwrap();
        assert_eq!(a.configs, b.configs);
        assert_eq!(a.configs.len(), 3);
        let bad = r#"(name: "t", scenarios: ["hover"], grid: {"filter.horizon_steps": [1000]})"#;
        let e = Experiment::from_text(bad, "t.ron", Path::new(".")).unwrap_err().to_string();
        assert!(e.contains("filter.horizon_steps") && e.contains("1000"), "{e}");
        let bad = r#"(name: "t", scenarios: ["nowhere"])"#;
        let e = Experiment::from_text(bad, "t.ron", Path::new(".")).unwrap_err().to_string();
        assert!(e.contains("scenarios[0]") && e.contains("nowhere"), "{e}");
        let bad = "(name: \"t\",\n scenarios: [\"hover\"], seed: \"1\")";
        let e = Experiment::from_text(bad, "t.ron", Path::new(".")).unwrap_err().to_string();
        assert!(e.starts_with("t.ron:2:"), "{e}");
    }
}
