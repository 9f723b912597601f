//! Saved baselines for the benchmarks: compare a build with an earlier one without keeping two
//! builds around and alternating them by hand.
//!
//! The benches (`cargo bench -p safeflight_filter --bench filter_step`, `-p safeflight_planner
//! --bench rrt`) measure closed-loop runs step by step and report medians and tails of those
//! steps, which a harness that times one closure again and again (criterion, divan) cannot
//! give; so they keep their own timing and use this for what such a harness adds:
//!
//! - `cargo bench ... -- --save-baseline NAME` writes every measure's median and tail to
//!   `target/bench-baselines/<bench>/NAME.tsv`;
//! - `cargo bench ... -- --baseline NAME` prints, after each measure, its ratio to that saved
//!   run (`vs NAME: median 1.04x, tail 0.97x`; above 1 is slower or larger).
//!
//! Both may be given at once (compare with the old, then replace it). A measure the baseline
//! does not have says so. The file is plain text, one `name<TAB>median<TAB>tail` line per
//! measure, so two baselines can also be compared with `paste` or a spreadsheet.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Each measure's median and tail, by name.
type Measures = BTreeMap<String, (f64, f64)>;

/// One bench run's measures, and the baseline it is compared with.
#[derive(Debug, Default)]
pub struct BenchBaseline {
    dir: PathBuf,
    save: Option<String>,
    against: Option<(String, Measures)>,
    rows: Vec<(String, f64, f64)>,
}

/// What the command line asks of the baselines.
#[derive(Debug, Default, PartialEq, Eq)]
pub struct BaselineArgs {
    /// `--save-baseline NAME`.
    pub save: Option<String>,
    /// `--baseline NAME`.
    pub against: Option<String>,
}

impl BaselineArgs {
    /// Reads `--save-baseline NAME` and `--baseline NAME` (also `--flag=NAME`) out of `args`
    /// (the program name excluded); every other argument is ignored (cargo passes `--bench`).
    pub fn parse(args: &[String]) -> Result<Self, String> {
        let mut out = Self::default();
        let mut it = args.iter();
        while let Some(arg) = it.next() {
            let (flag, inline) = match arg.split_once('=') {
                Some((f, v)) => (f, Some(v.to_string())),
                None => (arg.as_str(), None),
            };
            let slot = match flag {
                "--save-baseline" => &mut out.save,
                "--baseline" => &mut out.against,
                _ => continue,
            };
            let name = inline.or_else(|| it.next().cloned()).unwrap_or_default();
            if name.is_empty() || name.contains(['/', '\\']) || name.starts_with('.') || name.starts_with('-')
            {
                return Err(format!(
                    "{flag} needs a name (letters, digits, `-`, `_`; no path), got {name:?}"
                ));
            }
            *slot = Some(name);
        }
        Ok(out)
    }
}

impl BenchBaseline {
    /// The baselines of bench `bench` as the command line of this process asks, kept under
    /// `target/bench-baselines/<bench>/` (found from the bench's own executable, which cargo
    /// puts in `target/<profile>/deps/`). Errors name the flag or the file.
    pub fn from_env(bench: &str) -> Result<Self, String> {
        let args: Vec<String> = std::env::args().skip(1).collect();
        let exe = std::env::current_exe().map_err(|e| format!("cannot find the bench executable: {e}"))?;
        // target/<profile>/deps/<bench>-<hash>: three levels up is target/.
        let target = exe.ancestors().nth(3).unwrap_or(Path::new("target"));
        Self::new(&target.join("bench-baselines").join(bench), BaselineArgs::parse(&args)?)
    }

    /// [`Self::from_env`] for a bench's `main`: a bad flag or an unreadable baseline is printed
    /// and ends the bench (exit 2).
    pub fn from_env_or_exit(bench: &str) -> Self {
        Self::from_env(bench).unwrap_or_else(|e| {
            eprintln!("{bench} bench: {e}");
            std::process::exit(2)
        })
    }

    /// [`Self::finish`] for a bench's `main`: says where the baseline was saved, or prints why
    /// it could not be and ends the bench (exit 1).
    pub fn finish_or_exit(self, bench: &str) {
        match self.finish() {
            Ok(Some(path)) => println!("baseline saved: {}", path.display()),
            Ok(None) => {}
            Err(e) => {
                eprintln!("{bench} bench: {e}");
                std::process::exit(1)
            }
        }
    }

    /// The baselines kept in `dir`; reads the one to compare with, if asked.
    pub fn new(dir: &Path, args: BaselineArgs) -> Result<Self, String> {
        let against = match args.against {
            None => None,
            Some(name) => {
                let path = dir.join(format!("{name}.tsv"));
                let text = std::fs::read_to_string(&path).map_err(|e| {
                    format!(
                        "--baseline {name}: cannot read {}: {e} (save one with --save-baseline {name})",
                        path.display()
                    )
                })?;
                Some((name, parse_rows(&text).map_err(|e| format!("{}: {e}", path.display()))?))
            }
        };
        Ok(Self { dir: dir.to_path_buf(), save: args.save, against, rows: Vec::new() })
    }

    /// Records one measure (its median and its tail: p99, the worst, whatever the bench calls
    /// its tail) and returns what to print after it: the ratios to the baseline, or nothing
    /// when there is no baseline.
    pub fn record(&mut self, name: &str, median: f64, tail: f64) -> String {
        let name = name.replace(['\t', '\n'], " ");
        let text = match &self.against {
            None => String::new(),
            Some((base, rows)) => match rows.get(&name) {
                Some(&(m0, t0)) => {
                    format!(" | vs {base}: median {}, tail {}", ratio(median, m0), ratio(tail, t0))
                }
                None => format!(" | vs {base}: not in the baseline"),
            },
        };
        self.rows.push((name, median, tail));
        text
    }

    /// Writes the baseline if asked; returns where.
    pub fn finish(self) -> Result<Option<PathBuf>, String> {
        let Some(name) = self.save else { return Ok(None) };
        std::fs::create_dir_all(&self.dir)
            .map_err(|e| format!("cannot create {}: {e}", self.dir.display()))?;
        let path = self.dir.join(format!("{name}.tsv"));
        let text: String = self.rows.iter().map(|(n, m, t)| format!("{n}\t{m:e}\t{t:e}\n")).collect();
        std::fs::write(&path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        Ok(Some(path))
    }
}

/// `now / then` as `1.04x`, or `n/a` when either is not a positive finite number.
fn ratio(now: f64, then: f64) -> String {
    if now.is_finite() && then.is_finite() && then > 0.0 && now >= 0.0 {
        format!("{:.2}x", now / then)
    } else {
        "n/a".to_string()
    }
}

fn parse_rows(text: &str) -> Result<Measures, String> {
    let mut rows = BTreeMap::new();
    for (i, line) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let mut cols = line.split('\t');
        let (Some(name), Some(m), Some(t), None) = (cols.next(), cols.next(), cols.next(), cols.next())
        else {
            return Err(format!("line {}: expected `name<TAB>median<TAB>tail`", i + 1));
        };
        let num = |s: &str| s.trim().parse::<f64>().map_err(|e| format!("line {}: {s:?}: {e}", i + 1));
        rows.insert(name.to_string(), (num(m)?, num(t)?));
    }
    Ok(rows)
}

#[cfg(test)]
mod test {
    use super::*;

    fn args(a: &[&str]) -> Vec<String> {
        a.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn parses_both_flags_in_both_spellings_and_ignores_the_rest() {
        let a =
            BaselineArgs::parse(&args(&["--bench", "--save-baseline", "new", "--baseline=main"])).unwrap();
        assert_eq!(a, BaselineArgs { save: Some("new".into()), against: Some("main".into()) });
        assert_eq!(BaselineArgs::parse(&args(&["--bench"])).unwrap(), BaselineArgs::default());
        for bad in
            [&["--baseline"][..], &["--save-baseline", "../x"], &["--baseline="], &["--baseline", "--bench"]]
        {
            let e = BaselineArgs::parse(&args(bad)).unwrap_err();
            assert!(e.contains("needs a name"), "{bad:?}: {e}");
        }
    }

    #[test]
    fn a_saved_baseline_reads_back_and_gives_ratios() {
        let dir = std::env::temp_dir().join(format!("safeflight-baseline-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut first =
            BenchBaseline::new(&dir, BaselineArgs { save: Some("a".into()), against: None }).unwrap();
        assert_eq!(first.record("step\tus", 100.0, 400.0), "");
        first.record("plan ms", 2.0, 0.0);
        assert_eq!(first.finish().unwrap(), Some(dir.join("a.tsv")));

        let mut second =
            BenchBaseline::new(&dir, BaselineArgs { save: None, against: Some("a".into()) }).unwrap();
        assert_eq!(second.record("step us", 110.0, 300.0), " | vs a: median 1.10x, tail 0.75x");
        assert_eq!(second.record("plan ms", 1.0, 1.0), " | vs a: median 0.50x, tail n/a");
        assert_eq!(second.record("new", 1.0, 1.0), " | vs a: not in the baseline");
        assert_eq!(second.finish().unwrap(), None);

        let missing =
            BenchBaseline::new(&dir, BaselineArgs { save: None, against: Some("b".into()) }).unwrap_err();
        assert!(missing.contains("b.tsv") && missing.contains("--save-baseline b"), "{missing}");
        std::fs::write(dir.join("c.tsv"), "x\t1\n").unwrap();
        let torn =
            BenchBaseline::new(&dir, BaselineArgs { save: None, against: Some("c".into()) }).unwrap_err();
        assert!(torn.contains("c.tsv") && torn.contains("line 1"), "{torn}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
