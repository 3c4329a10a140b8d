//! Sharded experiments: shard `I/N` of an evaluation or a labelling run
//! takes the jobs whose index `k` (in the unsharded run's job order) has
//! `k % N == I`. A job's outcome depends only on its seed and index, never
//! on which process ran it, so the shards' results merged in job order are
//! the unsharded run's (`merge`).

use serde::{Deserialize, Serialize};
use std::fmt;
use vantage_scene::objects::ObjectModel;

/// One slice of a run's jobs: `index` of `count`, 0-based.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// This shard, 0 to `count - 1`.
    pub index: usize,
    /// How many shards the jobs are split into, at least 1.
    pub count: usize,
}

/// What a shard's results.json says of it: its slice, and what every
/// shard of one evaluation must agree on for their merge to be the whole.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ShardInfo {
    /// This shard, 0 to `count - 1`.
    pub index: usize,
    /// How many shards the trials are split into.
    pub count: usize,
    /// The objects, in the evaluation's order (the job order derives from it).
    pub objects: Vec<String>,
    /// The methods, in the order asked for.
    pub methods: Vec<String>,
    /// Each object's [`object_identity`], in the same order: a mesh file
    /// changed or scaled otherwise between shards is another object.
    pub object_identities: Vec<String>,
    /// The [`fingerprint`] of the policy method `policy` used (the shipped
    /// one's bytes when no file was given), or `unused`.
    pub policy: String,
}

/// What makes an object the same object for a merge: its name, surface,
/// rests and mass, as a [`fingerprint`].
pub fn object_identity(object: &ObjectModel) -> String {
    let text = format!(
        "{}|{:?}|{:?}|{}",
        object.name, object.mesh, object.rests, object.mass_kg
    );
    fingerprint(text.as_bytes())
}

/// A file's identity for a merge's check that every shard used the same
/// one: its length and 64-bit FNV-1a hash.
pub fn fingerprint(bytes: &[u8]) -> String {
    let hash = bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    });
    format!("{} bytes, fnv1a64 {hash:016x}", bytes.len())
}

/// The most shards a run may be split into: far more than any cluster's
/// array, few enough that a typo (`--shard 1/10000000`) is caught.
pub const MAX_SHARDS: usize = 100_000;

/// Why a shard could not be read from the command line or the environment.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ShardError {
    /// Not of the form `I/N` with two whole numbers.
    #[error("{source_name} `{text}`: write the shard as I/N, e.g. 0/4 (I from 0 to N-1)")]
    Syntax {
        /// Where it came from (`--shard`, an environment variable).
        source_name: String,
        /// What was given.
        text: String,
    },
    /// The index or the count is out of range.
    #[error("{source_name}: shard {index} of {count} is out of range: the count must be 1 to {MAX_SHARDS} and the index 0 to count - 1")]
    Range {
        /// Where it came from.
        source_name: String,
        /// The index given.
        index: usize,
        /// The count given.
        count: usize,
    },
    /// A scheduler's variable that is not a whole number.
    #[error("{source_name} = `{text}`: not a whole number")]
    Number {
        /// The variable.
        source_name: String,
        /// Its value.
        text: String,
    },
    /// A Slurm task id that is not one of the array's (MIN + k * STEP).
    #[error("SLURM_ARRAY_TASK_ID = {id} is not a task of an array from SLURM_ARRAY_TASK_MIN = {min} in steps of SLURM_ARRAY_TASK_STEP = {step}")]
    SlurmTask {
        /// The task id.
        id: usize,
        /// The array's first id.
        min: usize,
        /// The array's step.
        step: usize,
    },
    /// Only one of a scheduler's pair of variables is set.
    #[error("{set} is set but {missing} is not: set both, or pass --shard I/N")]
    Incomplete {
        /// The variable that is set.
        set: String,
        /// The one missing.
        missing: String,
    },
}

impl Shard {
    /// Checks `index < count <= MAX_SHARDS`.
    pub fn new(index: usize, count: usize, source_name: &str) -> Result<Shard, ShardError> {
        if count == 0 || count > MAX_SHARDS || index >= count {
            return Err(ShardError::Range {
                source_name: source_name.to_string(),
                index,
                count,
            });
        }
        Ok(Shard { index, count })
    }

    /// Parses `I/N`.
    pub fn parse(text: &str, source_name: &str) -> Result<Shard, ShardError> {
        let syntax = || ShardError::Syntax {
            source_name: source_name.to_string(),
            text: text.to_string(),
        };
        let (i, n) = text.trim().split_once('/').ok_or_else(syntax)?;
        let number = |s: &str| s.trim().parse::<usize>().map_err(|_| syntax());
        Shard::new(number(i)?, number(n)?, source_name)
    }

    /// The shard a cluster scheduler assigned through the environment
    /// (`var` looks a variable up), or None outside one:
    /// - a Kubernetes Indexed Job: `JOB_COMPLETION_INDEX` (set by
    ///   Kubernetes) and `JOB_COMPLETIONS` (set in the manifest: Kubernetes
    ///   does not pass the count);
    /// - a Slurm job array: `SLURM_ARRAY_TASK_ID` and
    ///   `SLURM_ARRAY_TASK_COUNT`, the index counted from
    ///   `SLURM_ARRAY_TASK_MIN` in steps of `SLURM_ARRAY_TASK_STEP`, so
    ///   `--array=1-8` and `--array=0-14:2` both give shards 0 to 7.
    pub fn from_env(var: impl Fn(&str) -> Option<String>) -> Result<Option<Shard>, ShardError> {
        if let Some(shard) = pair(&var, "JOB_COMPLETION_INDEX", "JOB_COMPLETIONS")? {
            return Shard::new(shard.0, shard.1, "JOB_COMPLETION_INDEX").map(Some);
        }
        let Some((id, count)) = pair(&var, "SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_COUNT")? else {
            return Ok(None);
        };
        let number = |name: &str, default: usize| match var(name) {
            None => Ok(default),
            Some(text) => text
                .trim()
                .parse::<usize>()
                .map_err(|_| ShardError::Number {
                    source_name: name.to_string(),
                    text,
                }),
        };
        let (min, step) = (
            number("SLURM_ARRAY_TASK_MIN", 0)?,
            number("SLURM_ARRAY_TASK_STEP", 1)?,
        );
        if id < min || step == 0 || (id - min) % step != 0 {
            return Err(ShardError::SlurmTask { id, min, step });
        }
        Shard::new((id - min) / step, count, "SLURM_ARRAY_TASK_ID").map(Some)
    }

    /// Whether job `k` (in the unsharded run's order) is this shard's.
    pub fn owns(&self, k: usize) -> bool {
        k % self.count == self.index
    }

    /// How many of `jobs` jobs are this shard's.
    pub fn jobs_of(&self, jobs: usize) -> usize {
        jobs.saturating_sub(self.index).div_ceil(self.count)
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// Reads a scheduler's (index, count) pair: both or neither.
fn pair(
    var: &impl Fn(&str) -> Option<String>,
    index_name: &str,
    count_name: &str,
) -> Result<Option<(usize, usize)>, ShardError> {
    let number = |name: &str, text: String| {
        text.trim()
            .parse::<usize>()
            .map_err(|_| ShardError::Number {
                source_name: name.to_string(),
                text,
            })
    };
    match (var(index_name), var(count_name)) {
        (None, None) => Ok(None),
        (Some(_), None) => Err(ShardError::Incomplete {
            set: index_name.to_string(),
            missing: count_name.to_string(),
        }),
        (None, Some(_)) => Err(ShardError::Incomplete {
            set: count_name.to_string(),
            missing: index_name.to_string(),
        }),
        (Some(i), Some(n)) => Ok(Some((number(index_name, i)?, number(count_name, n)?))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn env(pairs: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let map: HashMap<String, String> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        move |name| map.get(name).cloned()
    }

    #[test]
    fn parses_and_refuses_shards() {
        assert_eq!(
            Shard::parse("2/3", "--shard"),
            Ok(Shard { index: 2, count: 3 })
        );
        for bad in ["3/3", "0/0", "1", "a/2", "1/2/3", "-1/2", "0/100001"] {
            let e = Shard::parse(bad, "--shard").unwrap_err().to_string();
            assert!(e.starts_with("--shard"), "{bad}: {e}");
        }
    }

    #[test]
    fn shards_partition_the_jobs() {
        for count in 1..6 {
            let mut seen = vec![0; 17];
            for index in 0..count {
                let s = Shard { index, count };
                let mine: Vec<usize> = (0..17).filter(|&k| s.owns(k)).collect();
                assert_eq!(mine.len(), s.jobs_of(17), "{s}");
                mine.iter().for_each(|&k| seen[k] += 1);
            }
            assert!(seen.iter().all(|&n| n == 1), "{count}: {seen:?}");
        }
    }

    #[test]
    fn reads_the_schedulers_variables() {
        let k8s = env(&[("JOB_COMPLETION_INDEX", "4"), ("JOB_COMPLETIONS", "5")]);
        assert_eq!(Shard::from_env(k8s), Ok(Some(Shard { index: 4, count: 5 })));
        let slurm = env(&[
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_STEP", "2"),
        ]);
        assert_eq!(
            Shard::from_env(slurm),
            Ok(Some(Shard { index: 2, count: 3 }))
        );
        assert_eq!(Shard::from_env(env(&[])), Ok(None));
        let half = env(&[("JOB_COMPLETION_INDEX", "0")]);
        let e = Shard::from_env(half).unwrap_err().to_string();
        assert!(e.contains("JOB_COMPLETIONS is not"), "{e}");
        let negative = env(&[("JOB_COMPLETION_INDEX", "-1"), ("JOB_COMPLETIONS", "2")]);
        let e = Shard::from_env(negative).unwrap_err().to_string();
        assert!(
            e.contains("JOB_COMPLETION_INDEX = `-1`: not a whole number"),
            "{e}"
        );
        let off_step = env(&[
            ("SLURM_ARRAY_TASK_ID", "4"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_STEP", "2"),
        ]);
        let e = Shard::from_env(off_step).unwrap_err().to_string();
        assert!(e.contains("is not a task of an array"), "{e}");
        let beyond = env(&[("JOB_COMPLETION_INDEX", "5"), ("JOB_COMPLETIONS", "5")]);
        assert!(Shard::from_env(beyond).is_err());
    }
}
