//! `vantage merge`: the shards of one evaluation (their results folders) or
//! of one labelling run (their dataset files) put back together in the
//! unsharded run's job order, so that the merge is that run's result: the
//! same results.json figures, the same dataset bytes.

use crate::dataset::{self, Header, HeaderShard, Sample, Writer};
use crate::eval::{Evaluation, Replacement};
use crate::report::{EvalReport, EvalSetup};
use crate::shard::{Shard, ShardInfo};
use crate::{DatasetError, Episode};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use vantage_episode::{trial_seed, Stream};
use vantage_scene::files::WholeFile;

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
        field: String,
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
    /// Taken out into [`EvalShard::info`] once read.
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
    /// results.json's `methods` and `hard_case_rate`, to check against
    /// the figures its episodes give.
    figures: [serde_json::Value; 2],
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
    let json = |e: serde_json::Error| MergeError::Json {
        path: results.display().to_string(),
        line: None,
        message: e.to_string(),
    };
    let raw: serde_json::Value = serde_json::from_str(&read_text(&results)?).map_err(json)?;
    let figures = [raw["methods"].clone(), raw["hard_case_rate"].clone()];
    let mut report: ShardReport = serde_json::from_value(raw).map_err(json)?;
    let info = report.shard.take().ok_or(MergeError::NotAShard {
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
        figures,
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
            return Err(MergeError::Disagree {
                path: path.to_string(),
                field: "shard count".to_string(),
                theirs: shard.count.to_string(),
                first: p0.to_string(),
                ours: s0.count.to_string(),
            });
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

/// Every setting the shards of one evaluation must share, shown.
fn eval_settings(s: &EvalShard) -> [(&'static str, String); 10] {
    let (setup, info) = (&s.report.setup, &s.info);
    [
        ("trials", format!("{:?}", setup.trials)),
        ("max_steps", format!("{:?}", setup.max_steps)),
        ("seed", format!("{:?}", setup.seed)),
        ("execute", format!("{:?}", setup.execute)),
        ("explore_for_hold", format!("{:?}", setup.explore_for_hold)),
        ("oracle_depth", format!("{:?}", setup.oracle_depth)),
        ("objects", format!("{:?}", info.objects)),
        (
            "objects' identities",
            format!("{:?}", info.object_identities),
        ),
        ("methods", format!("{:?}", info.methods)),
        ("policy", format!("{:?}", info.policy)),
    ]
}

/// The first setting in which shard `b` differs from shard `a`.
fn check_same_eval(a: &EvalShard, b: &EvalShard) -> Result<(), MergeError> {
    for ((field, ours), (_, theirs)) in eval_settings(a).into_iter().zip(eval_settings(b)) {
        if ours != theirs {
            return Err(MergeError::Disagree {
                path: b.dir.clone(),
                field: field.to_string(),
                theirs,
                first: a.dir.clone(),
                ours,
            });
        }
    }
    Ok(())
}

/// The seed job `(o, t)`'s episodes carry: the trial's own, or the last
/// redraw's after `redraws` draws were replaced (as `eval::run_job` draws).
fn episode_seed(seed: u64, o: usize, t: usize, redraws: usize) -> u64 {
    let first = trial_seed(seed, o, t);
    match redraws {
        0 => first,
        r => Stream::redraw(first, r),
    }
}

/// One shard's jobs with their episodes, replacements and given-up
/// trials, checked against the job order and the trials' seeds.
fn jobs_of_shard(s: &EvalShard, jobs: usize) -> Result<Vec<(usize, Evaluation)>, MergeError> {
    let shard = Shard::new(s.info.index, s.info.count, "its shard section").map_err(|e| {
        MergeError::Contents {
            path: format!("{}/results.json", s.dir),
            what: e.to_string(),
        }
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
        let (o, trial) = (k / trials, k % trials);
        let object = &objects[o];
        let mut job = job_records(s, object, trial);
        if job.given_up.is_empty() {
            let seed = episode_seed(s.report.setup.seed, o, trial, job.replaced.len());
            for method in methods {
                let Some((i, e)) = episodes.next() else {
                    return Err(contents(format!(
                        "ends before `{object}` trial {trial}: the shard did not finish"
                    )));
                };
                if &e.object != object || &e.method != method || e.seed != seed {
                    return Err(contents(format!(
                        "line {}: `{}` by `{}` with seed {}, where the job order has `{object}` trial {trial} by `{method}` with seed {seed}",
                        i + 1,
                        e.object,
                        e.method,
                        e.seed
                    )));
                }
                job.episodes.push(e.clone());
            }
        }
        out.push((k, job));
    }
    if let Some((i, _)) = episodes.next() {
        return Err(contents(format!(
            "line {}: more episodes than the shard's trials",
            i + 1
        )));
    }
    Ok(out)
}

/// A job's replacements and given-up record from its shard's results.json
/// (its episodes still to be added).
fn job_records(s: &EvalShard, object: &str, trial: usize) -> Evaluation {
    let given_up = s
        .report
        .given_up
        .iter()
        .filter(|(o, t)| o == object && *t == trial)
        .cloned()
        .collect();
    let replaced = s
        .report
        .replaced
        .iter()
        .filter(|r| r.object == object && r.trial == trial)
        .cloned()
        .collect();
    Evaluation {
        episodes: Vec::new(),
        replaced,
        given_up,
    }
}

/// Checks that a shard's results.json has the figures its own episodes
/// give: a results.json left from an earlier attempt, or edited, is refused.
fn check_figures(s: &EvalShard, jobs: &[(usize, Evaluation)]) -> Result<(), MergeError> {
    let mut evaluation = Evaluation {
        episodes: Vec::new(),
        replaced: Vec::new(),
        given_up: Vec::new(),
    };
    for (_, job) in jobs {
        evaluation.episodes.extend(job.episodes.iter().cloned());
    }
    let report = EvalReport::new(
        &s.info.objects,
        &s.info.methods,
        &evaluation,
        s.report.setup,
        0.0,
    )
    .to_json();
    if [report["methods"].clone(), report["hard_case_rate"].clone()] != s.figures {
        return Err(MergeError::Contents {
            path: format!("{}/results.json", s.dir),
            what: "its figures are not the ones its episodes.jsonl gives (left from another attempt, or edited): run the shard again".to_string(),
        });
    }
    Ok(())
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
        let mine = jobs_of_shard(s, jobs)?;
        check_figures(s, &mine)?;
        by_job.extend(mine);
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
    info: HeaderShard,
    samples: Vec<Sample>,
}

fn read_dataset_shard(path: &Path) -> Result<DatasetShard, MergeError> {
    let shown = path.display().to_string();
    let (header, samples) = dataset::read(path)?;
    let Some(info) = header.shard.clone() else {
        return Err(MergeError::NotAShard { path: shown });
    };
    let contents = |what: String| MergeError::Contents {
        path: shown.clone(),
        what,
    };
    let shard = Shard::new(info.index, info.count, "its header's shard")
        .map_err(|e| contents(e.to_string()))?;
    let jobs: usize = info.per_object.iter().sum();
    if samples.len() != shard.jobs_of(jobs) {
        return Err(contents(format!(
            "{} sample{}, where shard {shard} of {jobs} jobs has {}: the shard did not finish",
            samples.len(),
            if samples.len() == 1 { "" } else { "s" },
            shard.jobs_of(jobs)
        )));
    }
    Ok(DatasetShard {
        path: shown,
        header,
        shard,
        info,
        samples,
    })
}

/// The header the whole run writes: without the shard section. The walk
/// policy's path is the first shard's (the shards compare its contents).
fn whole(header: &Header) -> Header {
    Header {
        shard: None,
        ..header.clone()
    }
}

/// Every setting the shards of one labelling run must share, shown: the
/// header's fields but the walk policy's path, and the shard section's
/// samples per object, objects' identities and walk policy contents.
/// Each setting by name: a setting one header leaves out (an option its run
/// did not use) is missing from its map, not shifted into the next one's place.
fn dataset_settings(s: &DatasetShard) -> BTreeMap<String, String> {
    let header = Header {
        walk_policy: None,
        ..whole(&s.header)
    };
    let mut settings: BTreeMap<String, String> = match serde_json::to_value(&header) {
        Ok(serde_json::Value::Object(map)) => {
            map.into_iter().map(|(k, v)| (k, v.to_string())).collect()
        }
        _ => BTreeMap::new(),
    };
    let info = &s.info;
    let list = |items: &[String]| format!("[{}]", items.join(", "));
    let per_object: Vec<String> = info.per_object.iter().map(|n| n.to_string()).collect();
    settings.insert("samples per object".into(), list(&per_object));
    settings.insert("objects' identities".into(), list(&info.object_identities));
    let walk_policy = info.walk_policy.as_deref().unwrap_or("none (random walks)");
    settings.insert("walk policy".into(), walk_policy.to_string());
    settings
}

/// The first setting, by name, whose value differs between `ours` and
/// `theirs`: (name, our value, their value), "not set" where one has none.
fn first_difference(
    ours: &BTreeMap<String, String>,
    theirs: &BTreeMap<String, String>,
) -> Option<(String, String, String)> {
    let unset = || "not set".to_string();
    ours.keys()
        .chain(theirs.keys())
        .find(|k| ours.get(*k) != theirs.get(*k))
        .map(|k| {
            let value = |m: &BTreeMap<String, String>| m.get(k).cloned().unwrap_or_else(unset);
            (k.clone(), value(ours), value(theirs))
        })
}

/// Merges every shard of one labelling run into `out`, the file the
/// unsharded run writes, byte for byte. Returns the number of samples.
/// The file is written beside `out` and renamed into place when whole, so
/// a failed merge leaves no partial file and never writes into an input.
pub fn merge_datasets(paths: &[PathBuf], out: &Path) -> Result<usize, MergeError> {
    let shards = paths
        .iter()
        .map(|p| read_dataset_shard(p))
        .collect::<Result<Vec<_>, _>>()?;
    let ordered = complete(&shards, |s| (s.shard, s.path.as_str()))?;
    let first = ordered[0];
    for s in &ordered[1..] {
        let differs = first_difference(&dataset_settings(first), &dataset_settings(s));
        if let Some((field, ours, theirs)) = differs {
            return Err(MergeError::Disagree {
                path: s.path.clone(),
                field,
                theirs,
                first: first.path.clone(),
                ours,
            });
        }
    }
    let partial = WholeFile::new(out);
    let written = write_in_job_order(&ordered, first, partial.path());
    let io = |source| MergeError::Io {
        path: out.display().to_string(),
        source,
    };
    match written {
        Ok(n) => partial.commit().map(|()| n).map_err(io),
        Err(e) => {
            partial.abandon();
            Err(e)
        }
    }
}

/// Job k is shard k % N's (k / N)-th sample, of the object whose block holds k.
fn write_in_job_order(
    ordered: &[&DatasetShard],
    first: &DatasetShard,
    path: &Path,
) -> Result<usize, MergeError> {
    let owners: Vec<&String> = first
        .info
        .per_object
        .iter()
        .zip(&first.header.objects)
        .flat_map(|(&n, name)| std::iter::repeat_n(name, n))
        .collect();
    let count = first.shard.count;
    let mut writer = Writer::create(path, &whole(&first.header))?;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_are_compared_by_name_and_a_missing_one_is_named() {
        let map = |pairs: &[(&str, &str)]| -> BTreeMap<String, String> {
            pairs
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect()
        };
        let ours = map(&[("lookahead", "1"), ("max_steps", "5")]);
        let theirs = map(&[("max_steps", "5")]);
        assert_eq!(
            first_difference(&ours, &theirs),
            Some(("lookahead".into(), "1".into(), "not set".into()))
        );
        assert_eq!(
            first_difference(&theirs, &ours),
            Some(("lookahead".into(), "not set".into(), "1".into()))
        );
        assert_eq!(first_difference(&ours, &ours.clone()), None);
    }
}
