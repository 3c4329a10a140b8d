//! `gen-data`'s worker pool: labels every (object, sample) job on scoped
//! threads and appends the samples to the dataset in job order.

use crate::dataset::{Sample, Writer};
use crate::labelling::{label_sample, LabelConfig};
use crate::shard::Shard;
use crate::{EpisodeConfig, ExperimentError};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use vantage_scene::objects::ObjectModel;

/// Per (object name, label index): how many samples got that label.
pub type LabelCounts = BTreeMap<(String, usize), usize>;

/// What a labelling run produced besides its samples.
#[derive(Debug, Default)]
pub struct Generated {
    /// How many samples got each label.
    pub labels: LabelCounts,
    /// Draws replaced because their trial could not be set up, each with
    /// its object and reason.
    pub redrawn: Vec<String>,
}

/// What to label.
#[derive(Debug, Clone, Copy)]
pub struct Jobs<'a> {
    /// The objects.
    pub objects: &'a [ObjectModel],
    /// Samples per object, in the objects' order.
    pub counts: &'a [usize],
    /// The dataset's seed.
    pub seed: u64,
    /// Worker threads (the file does not depend on it).
    pub threads: usize,
    /// Label only this shard's samples (see [`crate::shard`]); None labels all.
    pub shard: Option<Shard>,
}

/// Labels `counts[o]` samples of each of `objects` on `threads` threads and
/// appends them to `writer`. Samples are written in job order as they
/// finish (a reorder buffer) and flushed one by one: the file does not
/// depend on the thread count, and a failed or killed run keeps every
/// sample written before it. `progress` is called once per finished job.
pub fn generate(
    work: Jobs<'_>,
    config: &EpisodeConfig,
    lc: &LabelConfig,
    writer: Writer,
    progress: &(dyn Fn() + Sync),
) -> Result<Generated, ExperimentError> {
    let Jobs {
        objects,
        counts,
        seed,
        threads,
        shard,
    } = work;
    // A shard keeps its slice of the unsharded job order.
    let jobs: Vec<(usize, usize)> = counts
        .iter()
        .enumerate()
        .flat_map(|(o, &n)| (0..n).map(move |s| (o, s)))
        .enumerate()
        .filter(|(k, _)| shard.is_none_or(|s| s.owns(*k)))
        .map(|(_, job)| job)
        .collect();
    let pending = Mutex::new((0usize, BTreeMap::<usize, Sample>::new(), writer));
    let next = AtomicUsize::new(0);
    let error = Mutex::new(None::<ExperimentError>);
    let labels = Mutex::new(Generated::default());
    std::thread::scope(|scope| {
        for _ in 0..threads.max(1) {
            scope.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                if k >= jobs.len() || error.lock().map(|e| e.is_some()).unwrap_or(true) {
                    break;
                }
                let (o, s) = jobs[k];
                let labelled = label_sample(&objects[o], seed, o, s, config, lc);
                let written = labelled.and_then(|labelled| {
                    let sample = labelled.sample;
                    if let Ok(mut l) = labels.lock() {
                        let key = (sample.record.object.clone(), sample.record.label);
                        *l.labels.entry(key).or_default() += 1;
                        let object = &objects[o].name;
                        l.redrawn
                            .extend(labelled.redrawn.iter().map(|r| format!("`{object}` {r}")));
                    }
                    let mut p = pending
                        .lock()
                        .map_err(|_| ExperimentError::WorkerPanicked)?;
                    let (written, waiting, writer) = &mut *p;
                    waiting.insert(k, sample);
                    while let Some(ready) = waiting.remove(written) {
                        writer.append(&ready)?;
                        *written += 1;
                    }
                    Ok(())
                });
                if let Err(e) = written {
                    if let Ok(mut slot) = error.lock() {
                        slot.get_or_insert(ExperimentError::Sample {
                            index: s,
                            object: objects[o].name.clone(),
                            source: Box::new(e),
                        });
                    }
                }
                progress();
            });
        }
    });
    if let Some(e) = error
        .into_inner()
        .map_err(|_| ExperimentError::WorkerPanicked)?
    {
        return Err(e);
    }
    labels
        .into_inner()
        .map_err(|_| ExperimentError::WorkerPanicked)
}
