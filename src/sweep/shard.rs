//! Shards of a sweep, for clusters: shard I of N (1-based) holds the runs whose number is
//! I - 1 modulo N, a deterministic slice that spreads every configuration over the shards.
//!
//! Without `--shard`, a shard is taken from the job array a cluster runs the sweep in:
//! Slurm's `SLURM_ARRAY_TASK_ID` (less `SLURM_ARRAY_TASK_MIN`) of `SLURM_ARRAY_TASK_COUNT`, or
//! a Kubernetes Indexed Job's `JOB_COMPLETION_INDEX` of `SAFEFLIGHT_SHARDS` (Kubernetes does not
//! pass the completion count to the pod: the job sets it, see `examples/kubernetes`).

/// Most shards.
pub const MAX_SHARDS: u64 = 1_000_000;

/// Shard `index` of `count` (1-based).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// Which shard, 1..=count.
    pub index: u64,
    /// How many.
    pub count: u64,
}

impl Shard {
    /// Parses `I/N`.
    pub fn parse(text: &str) -> Result<Self, String> {
        let bad = || format!("--shard = {text}: write shard I of N as I/N, with 1 <= I <= N <= {MAX_SHARDS}");
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let (index, count) = (i.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
        Self::new(index, count).ok_or_else(bad)
    }

    fn new(index: u64, count: u64) -> Option<Self> {
        (index >= 1 && index <= count && count <= MAX_SHARDS).then_some(Self { index, count })
    }

    /// The shard of a job array, from the environment (`None` outside one).
    pub fn from_env(var: impl Fn(&str) -> Option<String>) -> Result<Option<Self>, String> {
        let number = |name: &str| -> Result<Option<u64>, String> {
            var(name)
                .map(|v| v.trim().parse::<u64>().map_err(|_| format!("{name} = {v:?}: not a whole number")))
                .transpose()
        };
        if let (Some(id), Some(count)) = (number("SLURM_ARRAY_TASK_ID")?, number("SLURM_ARRAY_TASK_COUNT")?) {
            let min = number("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let index = id.checked_sub(min).map(|i| i + 1);
            return index.and_then(|i| Self::new(i, count)).map(Some).ok_or_else(|| {
                format!("SLURM_ARRAY_TASK_ID {id} (min {min}) is not one of SLURM_ARRAY_TASK_COUNT {count} tasks: use an array of consecutive ids, e.g. --array=0-{}", count.saturating_sub(1))
            });
        }
        if let Some(id) = number("JOB_COMPLETION_INDEX")? {
            let count = number("SAFEFLIGHT_SHARDS")?.ok_or(
                "JOB_COMPLETION_INDEX is set but SAFEFLIGHT_SHARDS is not: set it to the job's completions",
            )?;
            return Self::new(id + 1, count)
                .map(Some)
                .ok_or_else(|| format!("JOB_COMPLETION_INDEX {id} is not below SAFEFLIGHT_SHARDS {count}"));
        }
        Ok(None)
    }

    /// Whether run `index` is in this shard.
    pub fn holds(self, index: u64) -> bool {
        index % self.count == self.index - 1
    }

    /// The shard's folder inside the sweep's.
    pub fn folder(self) -> String {
        format!("shard-{}-of-{}", self.index, self.count)
    }
}

#[cfg(test)]
mod test {
    use super::*;
    use std::collections::HashMap;

    fn env(pairs: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let map: HashMap<String, String> = pairs.iter().map(|(k, v)| ((*k).into(), (*v).into())).collect();
        move |k| map.get(k).cloned()
    }

    #[test]
    fn shards_parse_partition_and_come_from_job_arrays() {
        assert_eq!(Shard::parse("2/4").unwrap(), Shard { index: 2, count: 4 });
        for bad in ["0/4", "5/4", "1", "a/b", "1/0"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
        // Every run is in exactly one shard.
        let shards: Vec<Shard> = (1..=3).map(|i| Shard { index: i, count: 3 }).collect();
        for run in 0..100 {
            assert_eq!(shards.iter().filter(|s| s.holds(run)).count(), 1);
        }
        let slurm = env(&[
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "8"),
        ]);
        assert_eq!(Shard::from_env(slurm).unwrap(), Some(Shard { index: 5, count: 8 }));
        let k8s = env(&[("JOB_COMPLETION_INDEX", "0"), ("SAFEFLIGHT_SHARDS", "3")]);
        assert_eq!(Shard::from_env(k8s).unwrap(), Some(Shard { index: 1, count: 3 }));
        assert!(Shard::from_env(env(&[("JOB_COMPLETION_INDEX", "0")])).is_err());
        assert!(
            Shard::from_env(env(&[("SLURM_ARRAY_TASK_ID", "9"), ("SLURM_ARRAY_TASK_COUNT", "8")])).is_err()
        );
        assert_eq!(Shard::from_env(env(&[])).unwrap(), None);
    }
}
