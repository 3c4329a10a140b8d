//! `vantage gen-data`: labelled training data by the automated labelling
//! (docs/method.md section 8).

use crate::cmd::common::{counted, objects_or, progress_bar, shard, threads};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;
use vantage_episode::Policy;
use vantage_experiments::dataset::{Header, HeaderShard, Writer};
use vantage_experiments::generate::{generate, Jobs};
use vantage_experiments::labelling::LabelConfig;
use vantage_experiments::shard::{fingerprint, object_identity};
use vantage_experiments::EpisodeConfig;
use vantage_scene::objects::Split;
use vantage_schemas::Direction;

/// `vantage gen-data`'s arguments.
#[derive(clap::Args)]
pub struct Args {
    /// Objects, comma-separated: built-in names (see `vantage objects`) or meshes as path.obj@scale or path.stl@scale (default: the training objects).
    #[arg(long, value_delimiter = ',')]
    objects: Option<Vec<String>>,
    /// Samples per object (default: the paper's 200 square prisms and 50 bowls).
    #[arg(long)]
    per_object: Option<usize>,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The dataset file to write.
    #[arg(long)]
    out: PathBuf,
    /// Worker threads (default: every core). The file does not depend on it.
    #[arg(long, value_parser = crate::cmd::common::at_least_one)]
    threads: Option<usize>,
    /// Random walks per direction.
    #[arg(long, default_value_t = 3)]
    random_searches: usize,
    /// Beyond the paper: the walks follow this policy (epsilon-greedy) instead of moving at random.
    #[arg(long)]
    walk_policy: Option<PathBuf>,
    /// With --walk-policy: the share of random moves in a walk.
    #[arg(long, default_value_t = 0.2, requires = "walk_policy")]
    epsilon: f64,
    /// Beyond the paper: after each direction's first step, try every
    /// sequence of up to this many further moves (as the oracle does), so
    /// its cost within 1 + N moves is exact; walks judge the rest.
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u64).range(0..=3))]
    lookahead: u64,
    /// Label shard I of N (0-based): the samples k with k % N == I. Default:
    /// JOB_COMPLETION_INDEX/JOB_COMPLETIONS or SLURM_ARRAY_TASK_ID/COUNT,
    /// else every sample. `vantage merge` puts the shards' files together.
    #[arg(long, value_name = "I/N")]
    shard: Option<String>,
}

/// The paper's set: 200 samples of the square prism and 50 of the bowl.
fn paper_count(name: &str) -> usize {
    match name {
        "bowl" => 50,
        _ => 200,
    }
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let objects = objects_or(args.objects.as_deref(), Split::Train)?;
    let mut config = EpisodeConfig::new();
    if !(0.0..=1.0).contains(&args.epsilon) {
        anyhow::bail!("--epsilon {}: use 0 to 1", args.epsilon);
    }
    // Read once: the walks' policy and its fingerprint are of the same bytes.
    let (walk_policy, walk_policy_text) = match &args.walk_policy {
        Some(p) => {
            let (policy, text) = Policy::read(p)?;
            // The walks encode their states as the policy was fitted.
            config.haf = policy.haf;
            (Some(Arc::new(policy)), Some(text))
        }
        None => (None, None),
    };
    let lc = LabelConfig {
        random_searches: args.random_searches,
        walk_policy,
        epsilon: args.epsilon,
        lookahead: args.lookahead as usize,
        ..LabelConfig::default()
    };
    let counts: Vec<usize> = objects
        .iter()
        .map(|o| args.per_object.unwrap_or_else(|| paper_count(&o.name)))
        .collect();
    let shard = shard(args.shard.as_deref())?;
    let shown = |p: &PathBuf| p.display().to_string();
    let header = Header {
        seed: args.seed,
        objects: objects.iter().map(|o| o.name.clone()).collect(),
        max_steps: config.max_steps,
        random_searches: lc.random_searches,
        voxel_size_m: config.fusion.voxel_size_m,
        walk_policy: args.walk_policy.as_ref().map(shown),
        epsilon: args.walk_policy.as_ref().map(|_| args.epsilon),
        lookahead: (args.lookahead > 0).then_some(args.lookahead as usize),
        shard: shard.map(|s| HeaderShard {
            index: s.index,
            count: s.count,
            per_object: counts.clone(),
            object_identities: objects.iter().map(object_identity).collect(),
            walk_policy: walk_policy_text
                .as_deref()
                .map(|t| fingerprint(t.as_bytes())),
        }),
    };
    let writer = Writer::create(&args.out, &header)?;
    let threads = threads(args.threads);
    let total: usize = counts.iter().sum();
    let total = shard.map_or(total, |s| s.jobs_of(total));
    let bar = progress_bar(total, "samples");
    let started = Instant::now();
    let jobs = Jobs {
        objects: &objects,
        counts: &counts,
        seed: args.seed,
        threads,
        shard,
    };
    let labels = generate(jobs, &config, &lc, writer, &|| bar.inc(1));
    bar.finish_and_clear();
    let generated = labels.map_err(|e| {
        anyhow::anyhow!("{e} (the samples before it are in {})", args.out.display())
    })?;
    let labels = &generated.labels;
    if !generated.redrawn.is_empty() {
        eprintln!(
            "{} draws could not be set up and were drawn again:",
            generated.redrawn.len()
        );
        for r in &generated.redrawn {
            eprintln!("  {r}");
        }
    }
    let elapsed = started.elapsed().as_secs_f64();
    for o in &objects {
        let counts: Vec<String> = Direction::ALL
            .iter()
            .map(|d| {
                let n = labels.get(&(o.name.clone(), d.index())).unwrap_or(&0);
                format!("{} {n}", d.name())
            })
            .collect();
        eprintln!("{}: labels {}", o.name, counts.join(", "));
    }
    eprintln!(
        "{} in {elapsed:.1} s on {}, written to {}",
        counted(total, "sample"),
        counted(threads, "thread"),
        args.out.display()
    );
    Ok(())
}
