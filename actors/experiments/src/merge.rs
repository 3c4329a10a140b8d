//! `vantage merge`: the shards of one evaluation (their results folders) or
//! of one labelling run (their dataset files) put back together in the
//! unsharded run's job order, so that the merge is that run's result: the
//! same results.json figures, the same dataset bytes.

use crate::dataset::{self, Header, Sample, Writer};
use crate::eval::{Evaluation, Replacement};
use crate::report::EvalSetup;
use crate::shard::{Shard, ShardInfo};
use crate::{DatasetError, Episode};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Why shards could not be merged, naming the folder or file and the field.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    /// Nothing to merge.
    #[error("no shards given")]
    Empty,
    /// A file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// What failed.
        source: std::io::Error,
    },
    /// A file's JSON did not parse.
    #[error("{path}{}: {message}", line.map(|l| format!(" line {l}")).unwrap_or_default())]
    Json {
        /// The file.
        path: String,
        /// The line, in a JSON-lines file.
        line: Option<usize>,
        /// What the parser said.
        message: String,
    },
    /// A results.json or dataset of a whole run, not of a shard.
    #[error("{path}: not a shard's result (it has no shard section: run eval or gen-data with --shard I/N)")]
    NotAShard {
        /// The folder or file.
        path: String,
    },
    /// Two shards were run with different settings.
    #[error("{path}: `{field}` is {theirs}, but {first} has {ours}: shards of one run must agree")]
    Disagree {
        /// The shard that disagrees.
        path: String,
        /// The setting.
        field: &'static str,
        /// Its value there.
        theirs: String,
        /// The first shard.
        first: String,
        /// Its value in the first shard.
        ours: String,
    },
    /// The same shard given twice.
    #[error("{second}: shard {shard} again (also {first})")]
    Duplicate {
        /// The shard.
        shard: Shard,
        /// Where it was first.
        first: String,
        /// Where it was again.
        second: String,
    },
    /// Shards missing from the set.
    #[error("shards {missing:?} of {count} are missing: merge needs every shard")]
    Missing {
        /// Their indices.
        missing: Vec<usize>,
        /// How many shards the run has.
        count: usize,
    },
    /// A shard that did not finish, or holds something else.
    #[error("{path}: {what}")]
    Contents {
        /// The file.
        path: String,
        /// What is wrong.
        what: String,
    },
    /// A dataset could not be read or written.
    #[error(transparent)]
    Dataset(#[from] DatasetError),
}

/// What a shard's results.json holds that a merge needs.
#[derive(Debug, Clone, Deserialize)]
struct ShardReport {
    shard: Option<ShardInfo>,
    elapsed_s: f64,
    #[serde(default)]
    replaced: Vec<Replacement>,
    #[serde(default)]
    given_up: Vec<(String, usize)>,
    #[serde(flatten)]
    setup: EvalSetup,
}

/// One evaluation shard, read from its results folder.
#[derive(Debug, Clone)]
pub struct EvalShard {
    /// The folder.
    pub dir: String,
    report: ShardReport,
    info: ShardInfo,
    episodes: Vec<Episode>,
}

/// The whole evaluation made from its shards.
#[derive(Debug, Clone)]
pub struct MergedEval {
    /// Every episode, replacement and given-up trial, in job order.
    pub evaluation: Evaluation,
    /// The objects, in the evaluation's order.
    pub objects: Vec<String>,
    /// The methods, in the order asked for.
    pub methods: Vec<String>,
    /// The setup; `threads` is the shards' sum.
    pub setup: EvalSetup,
    /// The longest shard's seconds (the wall time when they ran side by side).
    pub elapsed_s: f64,
}

fn read_text(path: &Path) -> Result<String, MergeError> {
    std::fs::read_to_string(path).map_err(|source| MergeError::Io {
        path: path.display().to_string(),
        source,
    })
}

/// Reads an evaluation shard's results.json and episodes.jsonl.
pub fn read_eval_shard(dir: &Path) -> Result<EvalShard, MergeError> {
    let shown = dir.display().to_string();
    let results = dir.join("results.json");
    let report: ShardReport =
        serde_json::from_str(&read_text(&results)?).map_err(|e| MergeError::Json {
            path: results.display().to_string(),
            line: None,
            message: e.to_string(),
        })?;
    let info = report.shard.clone().ok_or(MergeError::NotAShard {
        path: shown.clone(),
    })?;
    let journal = dir.join("episodes.jsonl");
    let mut episodes = Vec::new();
    for (i, line) in read_text(&journal)?.lines().enumerate() {
        let episode = serde_json::from_str(line).map_err(|e| MergeError::Json {
            path: journal.display().to_string(),
            line: Some(i + 1),
            message: e.to_string(),
        })?;
        episodes.push(episode);
    }
    Ok(EvalShard {
        dir: shown,
        report,
        info,
        episodes,
    })
}

/// Checks that `shards` are every shard of one run, each once, and returns
/// them by index.
fn complete<T>(
    shards: &[T],
    shard_of: impl Fn(&T) -> (Shard, &str),
) -> Result<Vec<&T>, MergeError> {
    let first = shards.first().ok_or(MergeError::Empty)?;
    let (s0, p0) = shard_of(first);
    let mut by_index: BTreeMap<usize, &T> = BTreeMap::new();
    for s in shards {
        let (shard, path) = shard_of(s);
        if shard.count != s0.count {
            return Err(disagree(path, "shard count", shard.count, p0, s0.count));
        }
        if let Some(before) = by_index.insert(shard.index, s) {
            return Err(MergeError::Duplicate {
                shard,
                first: shard_of(before).1.to_string(),
                second: path.to_string(),
            });
        }
    }
    let missing: Vec<usize> = (0..s0.count)
        .filter(|i| !by_index.contains_key(i))
        .collect();
    if !missing.is_empty() {
        return Err(MergeError::Missing {
            missing,
            count: s0.count,
        });
    }
    Ok(by_index.into_values().collect())
}

fn disagree(
    path: &str,
    field: &'static str,
    theirs: impl std::fmt::Debug,
    first: &str,
    ours: impl std::fmt::Debug,
) -> MergeError {
    MergeError::Disagree {
        path: path.to_string(),
        field,
        theirs: format!("{theirs:?}"),
        first: first.to_string(),
        ours: format!("{ours:?}"),
    }
}

/// Every setting the shards of one evaluation must share.
fn check_same_eval(a: &EvalShard, b: &EvalShard) -> Result<(), MergeError> {
    let (sa, sb) = (&a.report.setup, &b.report.setup);
    let d = |field, theirs: &dyn std::fmt::Debug, ours: &dyn std::fmt::Debug| {
        disagree(&b.dir, field, theirs, &a.dir, ours)
    };
    if sa.trials != sb.trials {
        return Err(d("trials", &sb.trials, &sa.trials));
    }
    if sa.max_steps != sb.max_steps {
        return Err(d("max_steps", &sb.max_steps, &sa.max_steps));
    }
    if sa.seed != sb.seed {
        return Err(d("seed", &sb.seed, &sa.seed));
    }
    if sa.execute != sb.execute {
        return Err(d("execute", &sb.execute, &sa.execute));
    }
    if sa.oracle_depth != sb.oracle_depth {
        return Err(d("oracle_depth", &sb.oracle_depth, &sa.oracle_depth));
    }
    let (ia, ib) = (&a.info, &b.info);
    if ia.objects != ib.objects {
        return Err(d("objects", &ib.objects, &ia.objects));
    }
    if ia.methods != ib.methods {
        return Err(d("methods", &ib.methods, &ia.methods));
    }
    if ia.policy != ib.policy {
        return Err(d("policy", &ib.policy, &ia.policy));
    }
    Ok(())
}

/// One shard's jobs with their episodes, replacements and given-up
/// trials, checked against the job order.
fn jobs_of_shard(s: &EvalShard, jobs: usize) -> Result<Vec<(usize, Evaluation)>, MergeError> {
    let shard =
        Shard::new(s.info.index, s.info.count, &s.dir).map_err(|e| MergeError::Contents {
            path: s.dir.clone(),
            what: e.to_string(),
        })?;
    let (objects, methods) = (&s.info.objects, &s.info.methods);
    let trials = s.report.setup.trials;
    let contents = |what: String| MergeError::Contents {
        path: format!("{}/episodes.jsonl", s.dir),
        what,
    };
    let mut episodes = s.episodes.iter().enumerate();
    let mut out = Vec::new();
    for k in (0..jobs).filter(|&k| shard.owns(k)) {
        let (object, trial) = (&objects[k / trials], k % trials);
        let job = |o: &String, t: usize| o == object && t == trial;
        let given_up: Vec<(String, usize)> = s
            .report
            .given_up
            .iter()
            .filter(|(o, t)| job(o, *t))
            .cloned()
            .collect();
        let replaced = s
            .report
            .replaced
            .iter()
            .filter(|r| job(&r.object, r.trial))
            .cloned()
            .collect();
        let mut mine = Vec::new();
        if given_up.is_empty() {
            for method in methods {
                let Some((i, e)) = episodes.next() else {
                    return Err(contents(format!(
                        "ends before `{object}` trial {trial}: the shard did not finish"
                    )));
                };
                if &e.object != object || &e.method != method {
                    return Err(contents(format!(
                        "line {}: `{}` by `{}`, where the job order has `{object}` by `{method}` (trial {trial})",
                        i + 1,
                        e.object,
                        e.method
                    )));
                }
                mine.push(e.clone());
            }
        }
        out.push((
            k,
            Evaluation {
                episodes: mine,
                replaced,
                given_up,
            },
        ));
    }
    if let Some((i, _)) = episodes.next() {
        return Err(contents(format!(
            "line {}: more episodes than the shard's trials",
            i + 1
        )));
    }
    Ok(out)
}

/// Merges every shard of one evaluation into the unsharded evaluation.
pub fn merge_eval(shards: &[EvalShard]) -> Result<MergedEval, MergeError> {
    let ordered = complete(shards, |s| {
        (
            Shard {
                index: s.info.index,
                count: s.info.count,
            },
            s.dir.as_str(),
        )
    })?;
    let first = ordered[0];
    for s in &ordered[1..] {
        check_same_eval(first, s)?;
    }
    let jobs = first.info.objects.len() * first.report.setup.trials;
    let mut by_job = BTreeMap::new();
    for s in &ordered {
        by_job.extend(jobs_of_shard(s, jobs)?);
    }
    let mut evaluation = Evaluation {
        episodes: Vec::new(),
        replaced: Vec::new(),
        given_up: Vec::new(),
    };
    for (_, job) in by_job {
        evaluation.episodes.extend(job.episodes);
        evaluation.replaced.extend(job.replaced);
        evaluation.given_up.extend(job.given_up);
    }
    let mut setup = first.report.setup;
    setup.threads = ordered.iter().map(|s| s.report.setup.threads).sum();
    let elapsed_s = ordered
        .iter()
        .map(|s| s.report.elapsed_s)
        .fold(0.0, f64::max);
    Ok(MergedEval {
        evaluation,
        objects: first.info.objects.clone(),
        methods: first.info.methods.clone(),
        setup,
        elapsed_s,
    })
}

/// One labelling shard, read from its dataset file.
struct DatasetShard {
    path: String,
    header: Header,
    shard: Shard,
    per_object: Vec<usize>,
    samples: Vec<Sample>,
}

fn read_dataset_shard(path: &Path) -> Result<DatasetShard, MergeError> {
    let shown = path.display().to_string();
    let (header, samples) = dataset::read(path)?;
    let Some(s) = header.shard.clone() else {
        return Err(MergeError::NotAShard { path: shown });
    };
    let shard = Shard::new(s.index, s.count, &shown).map_err(|e| MergeError::Contents {
        path: shown.clone(),
        what: e.to_string(),
    })?;
    let jobs: usize = s.per_object.iter().sum();
    if samples.len() != shard.jobs_of(jobs) {
        return Err(MergeError::Contents {
            path: shown,
            what: format!(
                "{} samples, where shard {shard} of {jobs} jobs has {}: the shard did not finish",
                samples.len(),
                shard.jobs_of(jobs)
            ),
        });
    }
    Ok(DatasetShard {
        path: shown,
        header,
        shard,
        per_object: s.per_object,
        samples,
    })
}

/// Merges every shard of one labelling run into `out`, the file the
/// unsharded run writes, byte for byte. Returns the number of samples.
pub fn merge_datasets(paths: &[PathBuf], out: &Path) -> Result<usize, MergeError> {
    let shards = paths
        .iter()
        .map(|p| read_dataset_shard(p))
        .collect::<Result<Vec<_>, _>>()?;
    let ordered = complete(&shards, |s| (s.shard, s.path.as_str()))?;
    let first = ordered[0];
    let whole = |h: &Header| Header {
        shard: None,
        ..h.clone()
    };
    for s in &ordered[1..] {
        if s.per_object != first.per_object {
            return Err(disagree(
                &s.path,
                "samples per object",
                &s.per_object,
                &first.path,
                &first.per_object,
            ));
        }
        if whole(&s.header) != whole(&first.header) {
            return Err(disagree(
                &s.path,
                "header",
                whole(&s.header),
                &first.path,
                whole(&first.header),
            ));
        }
    }
    // Job k is shard k % N's (k / N)-th sample, of the object whose block holds k.
    let owners: Vec<&String> = first
        .per_object
        .iter()
        .zip(&first.header.objects)
        .flat_map(|(&n, name)| std::iter::repeat_n(name, n))
        .collect();
    let count = first.shard.count;
    let mut writer = Writer::create(out, &whole(&first.header))?;
    for (k, object) in owners.iter().enumerate() {
        let s = ordered[k % count];
        let sample = &s.samples[k / count];
        if &&sample.record.object != object {
            return Err(MergeError::Contents {
                path: s.path.clone(),
                what: format!(
                    "sample {} is of `{}`, where the job order has `{object}`",
                    k / count,
                    sample.record.object
                ),
            });
        }
        writer.append(sample)?;
    }
    Ok(owners.len())
}
