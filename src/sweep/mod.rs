//! `safeflight sweep`: experiments of many runs (scenarios x configurations x seeds) on every
//! core of one machine, or sharded over a cluster's job array; one table row per drone of
//! each run, as CSV and Parquet; a report with confidence intervals and figures.
//!
//! A sweep folder holds `sweep.json` (the experiment's fingerprint and the table's columns),
//! `runs.jsonl` (the journal: a line per finished run, appended as it finishes), `runs.csv`
//! and `runs.parquet` (the table, in run order, rebuilt from the journal), `report.md`,
//! `rates.png`, `distributions.png`, and `logs/` when the experiment keeps logs. Rerunning a
//! sweep into its folder skips the runs done; a killed sweep loses only the runs in flight.

pub mod bench;
pub mod experiment;
mod figures;
pub mod journal;
pub mod overrides;
pub mod report;
pub mod rows;
pub mod run;
pub mod shard;
pub mod tables;

pub use experiment::Experiment;
pub use run::{SweepOptions, SweepResult, sweep};
pub use shard::Shard;

use journal::{Header, Index};
use std::io::Write;
use std::path::{Path, PathBuf};

/// What a merge found.
#[derive(Clone, Debug)]
pub struct MergeResult {
    /// The shard folders merged.
    pub sources: Vec<PathBuf>,
    /// Runs in the merged table.
    pub runs: u64,
    /// Runs of the experiment missing from every source.
    pub missing: u64,
}

/// The sweep folders named by `paths`: each a sweep folder, or a folder of `shard-*` folders.
fn sweep_folders(paths: &[PathBuf]) -> Result<Vec<PathBuf>, String> {
    let mut out = Vec::new();
    for p in paths {
        if p.join(journal::HEADER_FILE).exists() {
            out.push(p.clone());
            continue;
        }
        let entries = std::fs::read_dir(p).map_err(|e| format!("cannot read {}: {e}", p.display()))?;
        let mut shards: Vec<PathBuf> = entries
            .filter_map(Result::ok)
            .map(|e| e.path())
            .filter(|d| d.join(journal::HEADER_FILE).exists())
            .collect();
        if shards.is_empty() {
            return Err(format!("{} is not a sweep folder and holds none", p.display()));
        }
        shards.sort();
        out.extend(shards);
    }
    Ok(out)
}

/// Merges the shards (or partial sweeps) of one experiment into `out`: a sweep folder with all
/// their runs, its tables and report. Refuses folders of different experiments.
pub fn merge(paths: &[PathBuf], out: &Path, wall_clock: bool) -> Result<MergeResult, String> {
    let sources = sweep_folders(paths)?;
    let headers: Vec<Header> = sources.iter().map(|d| journal::read_header(d)).collect::<Result<_, _>>()?;
    let first = &headers[0];
    for (h, d) in headers.iter().zip(&sources).skip(1) {
        if h.fingerprint != first.fingerprint {
            return Err(format!(
                "{} is of another sweep (experiment `{}`, fingerprint {}) than {} (`{}`, {})",
                d.display(),
                h.experiment,
                h.fingerprint,
                sources[0].display(),
                first.experiment,
                first.fingerprint
            ));
        }
    }
    let canonical = |p: &Path| std::fs::canonicalize(p).ok();
    if sources.iter().any(|s| canonical(s).is_some() && canonical(s) == canonical(out)) {
        return Err(format!(
            "--out {} is one of the folders merged: write the merge elsewhere",
            out.display()
        ));
    }
    let mut index = Index::new();
    for (n, dir) in sources.iter().enumerate() {
        for (run, place) in journal::index_of(dir, n)? {
            index.entry(run).or_insert(place);
        }
    }
    let header = Header { shard: None, ..first.clone() };
    if out.join(journal::HEADER_FILE).exists() {
        let found = journal::read_header(out)?;
        if found.fingerprint != header.fingerprint {
            return Err(format!(
                "{} holds another sweep (`{}`): merge into another folder",
                out.display(),
                found.experiment
            ));
        }
    }
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    // The journal first (through a temporary file), then the header: a folder with a header
    // always has its whole journal.
    let runs_path = out.join(journal::RUNS_FILE);
    let tmp = runs_path.with_extension("jsonl.partial");
    {
        let mut file = std::io::BufWriter::new(
            std::fs::File::create(&tmp).map_err(|e| format!("cannot create {}: {e}", tmp.display()))?,
        );
        for line in journal::lines(&sources, &index) {
            let line = line.map_err(|e| format!("cannot read a merged sweep's journal: {e}"))?;
            file.write_all(&line).map_err(|e| format!("cannot write {}: {e}", tmp.display()))?;
        }
        file.into_inner()
            .map_err(|e| format!("cannot write {}: {}", tmp.display(), e.error()))?
            .sync_all()
            .map_err(|e| format!("cannot write {}: {e}", tmp.display()))?;
    }
    std::fs::rename(&tmp, &runs_path).map_err(|e| format!("cannot write {}: {e}", runs_path.display()))?;
    let text = serde_json::to_string_pretty(&header).expect("a header serialises") + "\n";
    journal::write_atomically(&out.join(journal::HEADER_FILE), text.as_bytes())?;
    run::write_tables(out, &header.columns()?, wall_clock)?;
    Ok(MergeResult { sources, runs: index.len() as u64, missing: header.runs - index.len() as u64 })
}
