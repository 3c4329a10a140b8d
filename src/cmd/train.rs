//! `vantage train`: fit the policy to labelled data (docs/method.md section 9).

use std::path::PathBuf;
use std::time::Instant;
use vantage_experiments::dataset;
use vantage_experiments::learn::fit_dataset;
use vantage_experiments::EpisodeConfig;
use vantage_perception::HafFrame;

/// `vantage train`'s arguments.
#[derive(clap::Args)]
pub struct Args {
    /// The dataset (`vantage gen-data`).
    #[arg(long)]
    data: PathBuf,
    /// The policy file to write.
    #[arg(long)]
    out: PathBuf,
    /// Seed of the cross-validation folds.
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
    let (header, samples) = dataset::read(data)?;
    if samples.len() < 8 {
        anyhow::bail!(
            "{}: {} samples; training needs at least 8",
            data.display(),
            samples.len()
        );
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
    let policy = fit_dataset(&samples, haf, args.regress, args.seed)?;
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
    policy.save(out)?;
    eprintln!("wrote {}", out.display());
    if args.json {
        println!("{}", serde_json::to_string(&policy.report)?);
    }
    Ok(())
}
