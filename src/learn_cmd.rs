//! `vantage gen-data` (the automated labelling, docs/method.md section 8) and
//! `vantage train` (the policy, section 9).

use crate::eval_cmd::{objects_or, progress_bar, threads};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;
use vantage_episode::Policy;
use vantage_experiments::dataset::{self, Header, Sample, Writer};
use vantage_experiments::labelling::{label_sample, LabelConfig};
use vantage_experiments::learn::FitOptions;
use vantage_experiments::EpisodeConfig;
use vantage_scene::objects::Split;
use vantage_schemas::Direction;

pub struct GenArgs<'a> {
    pub objects: Option<&'a str>,
    pub per_object: Option<usize>,
    pub seed: u64,
    pub out: &'a Path,
    pub threads: Option<usize>,
    pub random_searches: usize,
    pub walk_policy: Option<&'a Path>,
    pub epsilon: f64,
}

/// The paper's set: 200 samples of the square prism and 50 of the bowl.
fn paper_count(name: &str) -> usize {
    match name {
        "bowl" => 50,
        _ => 200,
    }
}

pub fn gen_data(args: GenArgs) -> Result<(), String> {
    let objects = objects_or(args.objects, Split::Train)?;
    let config = EpisodeConfig::new();
    if !(0.0..=1.0).contains(&args.epsilon) {
        return Err(format!("--epsilon {}: use 0 to 1", args.epsilon));
    }
    let lc = LabelConfig {
        random_searches: args.random_searches,
        walk_policy: match args.walk_policy {
            Some(p) => Some(std::sync::Arc::new(
                Policy::load(p).map_err(|e| e.to_string())?,
            )),
            None => None,
        },
        epsilon: args.epsilon,
        ..LabelConfig::default()
    };
    let jobs: Vec<(usize, usize)> = objects
        .iter()
        .enumerate()
        .flat_map(|(o, obj)| {
            let n = args.per_object.unwrap_or_else(|| paper_count(&obj.name));
            (0..n).map(move |s| (o, s))
        })
        .collect();
    let header = Header {
        seed: args.seed,
        objects: objects.iter().map(|o| o.name.clone()).collect(),
        max_steps: config.max_steps,
        random_searches: lc.random_searches,
        voxel_size_m: config.fusion.voxel_size_m,
        walk_policy: args.walk_policy.map(|p| p.display().to_string()),
        epsilon: args.walk_policy.map(|_| args.epsilon),
    };
    let writer = Mutex::new(Writer::create(args.out, &header)?);
    let threads = threads(args.threads);
    let bar = progress_bar(jobs.len(), "samples");
    let started = Instant::now();
    // Samples are written in job order as they finish (a reorder buffer), and
    // flushed one by one: the file does not depend on the thread count, and
    // a killed run keeps every sample written so far.
    let pending = Mutex::new((0usize, BTreeMap::<usize, Sample>::new()));
    let next = AtomicUsize::new(0);
    let error = Mutex::new(None::<String>);
    let labels = Mutex::new(BTreeMap::<(String, usize), usize>::new());
    std::thread::scope(|scope| {
        for _ in 0..threads.max(1) {
            scope.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                if k >= jobs.len() || error.lock().map(|e| e.is_some()).unwrap_or(true) {
                    break;
                }
                let (o, s) = jobs[k];
                let result =
                    label_sample(&objects[o], args.seed, o, s, &config, &lc).and_then(|sample| {
                        if let Ok(mut l) = labels.lock() {
                            *l.entry((sample.record.object.clone(), sample.record.label))
                                .or_default() += 1;
                        }
                        let mut p = pending.lock().map_err(|_| "poisoned".to_string())?;
                        p.1.insert(k, sample);
                        let mut w = writer.lock().map_err(|_| "poisoned".to_string())?;
                        loop {
                            let at = p.0;
                            let Some(ready) = p.1.remove(&at) else { break };
                            w.append(&ready)?;
                            p.0 += 1;
                        }
                        Ok(())
                    });
                if let Err(e) = result {
                    if let Ok(mut slot) = error.lock() {
                        slot.get_or_insert(format!("sample {s} of `{}`: {e}", objects[o].name));
                    }
                }
                bar.inc(1);
            });
        }
    });
    bar.finish_and_clear();
    if let Some(e) = error.into_inner().map_err(|_| "a worker panicked")? {
        return Err(format!(
            "{e} (the samples before it are in {})",
            args.out.display()
        ));
    }
    let elapsed = started.elapsed().as_secs_f64();
    let labels = labels.into_inner().map_err(|_| "a worker panicked")?;
    for o in &objects {
        let counts: Vec<String> = Direction::ALL
            .iter()
            .map(|d| {
                format!(
                    "{} {}",
                    d.name(),
                    labels.get(&(o.name.clone(), d.index())).unwrap_or(&0)
                )
            })
            .collect();
        eprintln!("{}: labels {}", o.name, counts.join(", "));
    }
    eprintln!(
        "{} samples in {elapsed:.1} s on {threads} threads, written to {}",
        jobs.len(),
        args.out.display()
    );
    Ok(())
}

pub fn train(data: &Path, out: &Path, seed: u64, regress: bool, json: bool) -> Result<(), String> {
    let (header, samples) = dataset::read(data)?;
    if samples.len() < 8 {
        return Err(format!(
            "{}: {} samples; training needs at least 8",
            data.display(),
            samples.len()
        ));
    }
    let config = EpisodeConfig::new();
    let states: Vec<Vec<f32>> = samples.iter().map(|s| s.state(&config.haf)).collect();
    let labels: Vec<usize> = samples.iter().map(|s| s.record.label).collect();
    let started = Instant::now();
    // Cost of a direction: its moves to a good grasp, ties to the higher quality.
    let costs: Vec<[f64; 8]> = samples
        .iter()
        .map(|s| {
            std::array::from_fn(|k| {
                s.record.steps[k] as f64 - s.record.qualities[k] as f64 / 1000.0
            })
        })
        .collect();
    let policy = vantage_experiments::learn::fit_with(
        &states,
        &labels,
        regress.then_some(costs.as_slice()),
        config.haf,
        &FitOptions::default(),
        seed,
    )?;
    let r = &policy.report;
    eprintln!(
        "{} samples of {} (seed {}); PCA kept {} components ({:.1}% of the variance), LDA {} dimensions",
        r.samples,
        header.objects.join(", "),
        header.seed,
        r.pca_components,
        r.pca_explained * 100.0,
        r.lda_dims
    );
    eprintln!(
        "training accuracy {:.1}%, {}-fold cross-validated {:.1}% (always the most common label: {:.1}%), {:.1} s",
        r.train_accuracy * 100.0,
        r.cv_folds,
        r.cv_accuracy * 100.0,
        r.majority_accuracy * 100.0,
        started.elapsed().as_secs_f64()
    );
    policy.save(out).map_err(|e| e.to_string())?;
    eprintln!("wrote {}", out.display());
    if json {
        println!(
            "{}",
            serde_json::to_string(&policy.report).map_err(|e| e.to_string())?
        );
    }
    Ok(())
}
