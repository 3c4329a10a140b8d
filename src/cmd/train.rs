//! `vantage train`: fit the policy to labelled data (docs/method.md section 9).

use std::path::{Path, PathBuf};
use std::time::Instant;
use vantage_episode::Policy;
use vantage_experiments::learn::{fit_dataset, Objective};
use vantage_experiments::trees::ForestOptions;
use vantage_experiments::EpisodeConfig;
use vantage_experiments::{dataset, mirror};
use vantage_perception::HafFrame;

use super::common::counted;

/// More trees add little past a few hundred, and each adds about 40 kB to
/// the policy file.
const MAX_TREES: usize = 1000;

/// `vantage train`'s arguments.
#[derive(clap::Args)]
pub struct Args {
    /// The dataset (`vantage gen-data`); give it more than once to fit on
    /// several (their move limits and voxel sizes must agree).
    #[arg(long, required = true)]
    data: Vec<PathBuf>,
    /// The policy file to write.
    #[arg(long)]
    out: PathBuf,
    /// Seed of the cross-validation folds and of the trees' thresholds.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Print the training report as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// Beyond the paper: regress each direction's cost instead of classifying the label.
    #[arg(long)]
    regress: bool,
    /// The HAF grids' axes the states are encoded on: `world` (the paper's)
    /// or `camera` (turned with the camera's azimuth). Default: the encoder's.
    #[arg(long, value_enum)]
    frame: Option<FrameArg>,
    /// Beyond the paper: each direction's information gain in the state (60
    /// numbers; the encoder's `gains`): `true` or `false`. Fitted by the
    /// cost regression only, so the default is `true` with --regress (the
    /// encoder's default) and `false` without (the paper's classifier).
    #[arg(long)]
    gains: Option<bool>,
    /// Beyond the paper, with --regress: regression trees on the whole state.
    #[arg(long)]
    forest: bool,
    /// With --forest: the number of trees.
    #[arg(long, requires = "forest", default_value_t = ForestOptions::default().trees)]
    trees: usize,
    /// With --forest: the fewest samples in a leaf.
    #[arg(long, requires = "forest", default_value_t = ForestOptions::default().min_leaf)]
    min_leaf: usize,
    /// With --forest: the share, 0 to 1, of the linear model's scores in the
    /// policy's; the rest are the trees'.
    #[arg(
        long,
        requires = "forest",
        allow_negative_numbers = true,
        default_value_t = ForestOptions::default().linear_share
    )]
    linear_share: f64,
    /// Beyond the paper, with --regress: count a direction's moves up to
    /// this many (2 up to one below the datasets' move limit), so that the fit ranks
    /// the first moves and not how long a walk took past them.
    #[arg(long, requires = "regress")]
    cost_cap: Option<usize>,
    /// Beyond the paper: fit on each sample and on its mirror image (the
    /// vertical plane through the camera; east and west trade labels).
    /// Measured in docs/results.md and not the default.
    #[arg(long)]
    mirror: bool,
}

/// `--frame`'s values.
#[derive(Clone, Copy, clap::ValueEnum)]
pub enum FrameArg {
    World,
    Camera,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let (data, out) = (&args.data, &args.out);
    if args.gains == Some(true) && !args.regress {
        // Before the dataset is read: the classifier has no term for them.
        anyhow::bail!(
            "--gains true: the gains are fitted by the cost regression only; add --regress"
        );
    }
    if args.forest && !args.regress {
        anyhow::bail!("--forest: the trees regress each direction's cost; add --regress");
    }
    if !(0.0..=1.0).contains(&args.linear_share) {
        anyhow::bail!("--linear-share {}: use 0 to 1", args.linear_share);
    }
    if !(1..=MAX_TREES).contains(&args.trees) || args.min_leaf == 0 {
        anyhow::bail!(
            "--trees {} --min-leaf {}: use 1 to {MAX_TREES} trees and a leaf of at least 1 sample",
            args.trees,
            args.min_leaf
        );
    }
    for d in data {
        refuse_writing_over(d, out)?;
    }
    Policy::check_writable(out)?;
    let (headers, mut samples) = dataset::read_all(data)?;
    let max_steps = headers.first().map_or(0, |h| h.max_steps);
    if let Some(cap) = args.cost_cap.filter(|c| !(2..max_steps).contains(c)) {
        // 1 would make every direction cost the same; at the limit or past
        // it nothing is capped.
        match max_steps {
            0..=2 => anyhow::bail!(
                "--cost-cap {cap}: the datasets' move limit, max_steps {max_steps}, leaves nothing to cap; leave --cost-cap out"
            ),
            _ => anyhow::bail!(
                "--cost-cap {cap}: use 2 to {} (below the datasets' move limit, max_steps {max_steps})",
                max_steps - 1
            ),
        }
    }
    let objects: Vec<String> = headers
        .iter()
        .map(|h| format!("{} (seed {})", h.objects.join(", "), h.seed))
        .collect();
    if samples.len() < 8 {
        anyhow::bail!(
            "{}: {}; training needs at least 8",
            names(data),
            counted(samples.len(), "sample")
        );
    }
    if args.mirror {
        let mirrored: Vec<_> = samples.iter().map(mirror::mirrored).collect();
        samples.extend(mirrored);
        eprintln!(
            "note: --mirror: {} samples and their mirror images; cross-validation may test a sample whose mirror it trained on, so its figure is optimistic",
            samples.len() / 2
        );
    }
    if args.forest && 2 * args.min_leaf > samples.len() {
        eprintln!(
            "note: --min-leaf {} with {}: no node can split, every tree is one leaf",
            args.min_leaf,
            counted(samples.len(), "sample")
        );
    }
    if args.forest && args.linear_share == 1.0 {
        eprintln!("note: --linear-share 1: the trees are written but change no score");
    }
    let mut haf = EpisodeConfig::new().haf;
    if let Some(frame) = args.frame {
        haf.frame = match frame {
            FrameArg::World => HafFrame::World,
            FrameArg::Camera => HafFrame::Camera,
        };
    }
    haf.gains = args.gains.unwrap_or(args.regress && haf.gains);
    let started = Instant::now();
    let forest = args.forest.then_some(ForestOptions {
        trees: args.trees,
        min_leaf: args.min_leaf,
        // -0 is 0: the file says 0.
        linear_share: args.linear_share + 0.0,
    });
    let objective = match args.regress {
        false => Objective::Classify,
        true => Objective::Regress { cap: args.cost_cap },
    };
    let mut policy = fit_dataset(&samples, haf, objective, forest, args.seed)?;
    policy.report.mirrored = args.mirror;
    let r = &policy.report;
    eprintln!(
        "{} of {}; PCA kept {} components ({:.1}% of the variance), LDA {} dimensions",
        counted(r.samples, "sample"),
        objects.join("; "),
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
    policy.save(out)?;
    eprintln!("wrote {}", out.display());
    if args.json {
        println!("{}", serde_json::to_string(&policy.report)?);
    }
    Ok(())
}

/// The files, as one name for messages.
fn names(paths: &[PathBuf]) -> String {
    let names: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
    names.join(", ")
}

/// An error when `out` is the dataset itself (or a link of either kind to
/// it): writing the policy would destroy the labelled samples it was fitted on.
fn refuse_writing_over(data: &Path, out: &Path) -> anyhow::Result<()> {
    let id = dataset::file_id(data);
    if id.is_some() && id == dataset::file_id(out) {
        anyhow::bail!(
            "--out {}: that is the dataset (--data {}); writing the policy there would destroy it",
            out.display(),
            data.display()
        );
    }
    Ok(())
}
