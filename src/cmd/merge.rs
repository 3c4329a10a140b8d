//! `vantage merge`: the shards of one `eval` (their results folders) or of
//! one `gen-data` (their dataset files) into the unsharded run's result.

use crate::cmd::common::counted;
use crate::cmd::eval::{open_episodes, print_table, refuse_non_folder, write_folder};
use std::io::Write;
use std::path::{Path, PathBuf};
use vantage_experiments::merge::{merge_datasets, merge_eval, read_eval_shard};
use vantage_experiments::EvalReport;

/// `vantage merge`'s arguments.
#[derive(clap::Args)]
pub struct Args {
    /// Every shard: eval's --out folders, or gen-data's --out files.
    #[arg(required = true, value_name = "SHARD")]
    shards: Vec<PathBuf>,
    /// Eval shards: the folder for the merged results (optional). Gen-data
    /// shards: the dataset file to write (required).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the merged results.json (eval) or a summary (gen-data) on stdout.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if let Some(missing) = args.shards.iter().find(|p| !p.exists()) {
        anyhow::bail!("{}: no such file or folder", missing.display());
    }
    let folders = args.shards.iter().filter(|p| p.is_dir()).count();
    if let Some(out) = &args.out {
        refuse_overwrite(out, &args.shards)?;
    }
    match folders {
        0 => merge_data(&args),
        n if n == args.shards.len() => merge_results(&args),
        _ => anyhow::bail!(
            "give either eval's results folders or gen-data's dataset files, not both"
        ),
    }
}

/// A merge never writes over one of its own shards (by any name: the
/// same file or folder, a symbolic or a hard link).
fn refuse_overwrite(out: &Path, shards: &[PathBuf]) -> anyhow::Result<()> {
    use std::os::unix::fs::MetadataExt;
    let same = |a: &Path, b: &Path| match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    };
    if let Some(s) = shards.iter().find(|s| same(out, s)) {
        anyhow::bail!(
            "--out {}: that is one of the shards; write the merge elsewhere",
            s.display()
        );
    }
    Ok(())
}

fn merge_results(args: &Args) -> anyhow::Result<()> {
    if let Some(dir) = &args.out {
        // Before the shards are read and the table printed.
        refuse_non_folder(dir)?;
    }
    let shards = args
        .shards
        .iter()
        .map(|d| read_eval_shard(d))
        .collect::<Result<Vec<_>, _>>()?;
    let merged = merge_eval(&shards)?;
    let report = EvalReport::new(
        &merged.objects,
        &merged.methods,
        &merged.evaluation,
        merged.setup,
        merged.elapsed_s,
    );
    print_table(&report);
    eprintln!(
        "{} from {}",
        counted(merged.evaluation.episodes.len(), "episode"),
        counted(shards.len(), "shard")
    );
    if let Some(dir) = &args.out {
        let mut journal = open_episodes(dir)?;
        for e in &merged.evaluation.episodes {
            writeln!(journal, "{}", serde_json::to_string(e)?)?;
        }
        journal.flush()?;
        write_folder(dir, &report)?;
    }
    if args.json {
        println!("{}", report.to_json());
    }
    Ok(())
}

fn merge_data(args: &Args) -> anyhow::Result<()> {
    let Some(out) = &args.out else {
        anyhow::bail!("merging gen-data shards: give --out FILE for the merged dataset");
    };
    if let Some(parent) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .map_err(|e| anyhow::anyhow!("--out {}: {e}", out.display()))?;
    }
    let samples = merge_datasets(&args.shards, out)?;
    eprintln!(
        "{} from {}, written to {}",
        counted(samples, "sample"),
        counted(args.shards.len(), "shard"),
        out.display()
    );
    if args.json {
        let summary = serde_json::json!({
            "samples": samples,
            "shards": args.shards.len(),
            "out": out.display().to_string(),
        });
        println!("{summary}");
    }
    Ok(())
}
