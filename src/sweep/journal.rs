//! A sweep's folder on disk: `sweep.json` (what the sweep is), `runs.jsonl` (one line per
//! finished run, appended as it finishes, so a killed sweep loses only the runs in flight and
//! a rerun skips what is done), and the tables built from it.

use super::rows::{Column, Kind, Row};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// The header of a sweep folder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// The experiment's name.
    pub experiment: String,
    /// The experiment file.
    pub file: String,
    /// Fingerprint of the runs (see `Experiment::fingerprint`).
    pub fingerprint: String,
    /// Runs in the whole experiment.
    pub runs: u64,
    /// The shard this folder holds, `[I, N]` (1-based), or none for all runs.
    pub shard: Option<[u64; 2]>,
    /// The swept field paths.
    pub swept: Vec<String>,
    /// The table's columns: name, type, whether a wall-clock time.
    pub columns: Vec<(String, String, bool)>,
}

impl Header {
    /// The columns, typed.
    pub fn columns(&self) -> Result<Vec<Column>, String> {
        self.columns
            .iter()
            .map(|(name, kind, wall_clock)| {
                let kind = match kind.as_str() {
                    "int" => Kind::Int,
                    "float" => Kind::Float,
                    "bool" => Kind::Bool,
                    "text" => Kind::Text,
                    other => return Err(format!("unknown column type `{other}`")),
                };
                Ok(Column { name: name.clone(), kind, wall_clock: *wall_clock })
            })
            .collect()
    }

    /// The columns as stored.
    pub fn describe_columns(columns: &[Column]) -> Vec<(String, String, bool)> {
        let kind = |k: Kind| match k {
            Kind::Int => "int",
            Kind::Float => "float",
            Kind::Bool => "bool",
            Kind::Text => "text",
        };
        columns.iter().map(|c| (c.name.clone(), kind(c.kind).to_owned(), c.wall_clock)).collect()
    }
}

/// One finished run, as a line of `runs.jsonl`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Record {
    /// The run's number.
    pub run: u64,
    /// Its key (scenario, configuration, seed).
    pub key: String,
    /// Its rows.
    pub rows: Vec<Row>,
}

/// File names in a sweep folder.
pub const HEADER_FILE: &str = "sweep.json";
/// The journal of finished runs.
pub const RUNS_FILE: &str = "runs.jsonl";
/// The table as CSV.
pub const CSV_FILE: &str = "runs.csv";
/// The table as Parquet.
pub const PARQUET_FILE: &str = "runs.parquet";

/// Where each finished run's line is: `run -> (file, byte offset, length)`.
pub type Index = BTreeMap<u64, (usize, u64, usize)>;

/// A sweep folder opened to append runs.
pub struct Journal {
    file: File,
    path: PathBuf,
}

impl Journal {
    /// Opens `dir` for `header`: creates it, or checks that it holds the same sweep and returns
    /// the runs already done (a torn last line, from a kill during a write, is cut off).
    pub fn open(dir: &Path, header: &Header) -> Result<(Self, Index), String> {
        std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
        let header_path = dir.join(HEADER_FILE);
        if header_path.exists() {
            let found = read_header(dir)?;
            if found.fingerprint != header.fingerprint || found.shard != header.shard {
                return Err(format!(
                    "{} holds another sweep (experiment `{}`, fingerprint {}, shard {:?}; this one: `{}`, {}, {:?}): use another --out, or remove the folder to start again",
                    dir.display(),
                    found.experiment,
                    found.fingerprint,
                    found.shard,
                    header.experiment,
                    header.fingerprint,
                    header.shard
                ));
            }
        } else {
            let text = serde_json::to_string_pretty(header).expect("a header serialises") + "\n";
            write_atomically(&header_path, text.as_bytes())?;
        }
        let path = dir.join(RUNS_FILE);
        let mut file = OpenOptions::new()
            .create(true)
            .read(true)
            .append(true)
            .open(&path)
            .map_err(|e| format!("cannot open {}: {e}", path.display()))?;
        let (index, good_len) = scan(&mut file, 0, &path)?;
        let len = file.metadata().map_err(|e| format!("{}: {e}", path.display()))?.len();
        if good_len < len {
            file.set_len(good_len)
                .map_err(|e| format!("cannot cut the torn last line of {}: {e}", path.display()))?;
        }
        Ok((Self { file, path }, index))
    }

    /// Appends one finished run (one write, so a kill leaves it whole or as a torn line).
    pub fn append(&mut self, record: &Record) -> Result<(), String> {
        let mut line = serde_json::to_string(record).map_err(|e| format!("cannot write a run: {e}"))?;
        line.push('\n');
        self.file
            .write_all(line.as_bytes())
            .and_then(|()| self.file.flush())
            .map_err(|e| format!("cannot write {}: {e}", self.path.display()))
    }
}

/// Reads a folder's header.
pub fn read_header(dir: &Path) -> Result<Header, String> {
    let path = dir.join(HEADER_FILE);
    let text = std::fs::read_to_string(&path).map_err(|e| {
        format!("{}: cannot read ({e}): is {} a sweep folder?", path.display(), dir.display())
    })?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// Indexes a folder's finished runs (file number `file_no` in the index).
pub fn index_of(dir: &Path, file_no: usize) -> Result<Index, String> {
    let path = dir.join(RUNS_FILE);
    let mut file = File::open(&path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    Ok(scan(&mut file, file_no, &path)?.0)
}

/// The index of the whole lines of a journal, and the length of its whole lines.
fn scan(file: &mut File, file_no: usize, path: &Path) -> Result<(Index, u64), String> {
    file.seek(SeekFrom::Start(0)).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut reader = BufReader::new(file);
    let mut index = Index::new();
    let mut offset = 0u64;
    let mut line = String::new();
    let mut number = 0;
    loop {
        line.clear();
        let n = reader.read_line(&mut line).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        number += 1;
        if n == 0 || !line.ends_with('\n') {
            break; // the end, or a torn last line
        }
        #[derive(Deserialize)]
        struct Head {
            run: u64,
        }
        let head: Head = serde_json::from_str(&line)
            .map_err(|e| format!("{}:{number}: not a run of a sweep: {e}", path.display()))?;
        index.insert(head.run, (file_no, offset, n));
        offset += n as u64;
    }
    Ok((index, offset))
}

/// Reads the journal lines of `index` in run order, whole (newline included), from the
/// journals `files` (indexed by the index's file numbers); each file is opened once.
pub fn lines<'a>(
    files: &'a [PathBuf],
    index: &'a Index,
) -> impl Iterator<Item = std::io::Result<Vec<u8>>> + 'a {
    let mut open: Vec<Option<File>> = files.iter().map(|_| None).collect();
    index.values().map(move |&(f, offset, len)| {
        let file = match &mut open[f] {
            Some(file) => file,
            slot => slot.insert(File::open(files[f].join(RUNS_FILE))?),
        };
        file.seek(SeekFrom::Start(offset))?;
        let mut buf = vec![0; len];
        file.read_exact(&mut buf)?;
        Ok(buf)
    })
}

/// Reads the records of `index` in run order, in batches of about `batch_rows` rows (see
/// [`lines`]).
pub fn batches<'a>(
    files: &'a [PathBuf],
    index: &'a Index,
    batch_rows: usize,
) -> impl Iterator<Item = std::io::Result<Vec<Row>>> + 'a {
    let mut lines = lines(files, index).peekable();
    std::iter::from_fn(move || {
        lines.peek()?;
        let mut rows = Vec::new();
        while rows.len() < batch_rows {
            let Some(line) = lines.next() else { break };
            let record =
                line.and_then(|l| serde_json::from_slice::<Record>(&l).map_err(std::io::Error::other));
            match record {
                Ok(r) => rows.extend(r.rows),
                Err(e) => return Some(Err(e)),
            }
        }
        Some(Ok(rows))
    })
}

/// Writes a file through a temporary one renamed into place.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), String> {
    let tmp = path.with_extension("partial");
    std::fs::write(&tmp, bytes)
        .and_then(|()| std::fs::rename(&tmp, path))
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// A value of a row as a float (null and non-numbers: `None`).
pub fn float(row: &Row, column: &str) -> Option<f64> {
    row.get(column).and_then(Value::as_f64)
}
