//! `vantage replay`: parse, call the supervisor's replay, print what changed.

use crate::cmd::run::{print_report, write_report};
use std::path::PathBuf;
use vantage_supervisor::replay::Comparison;
use vantage_supervisor::ReplayOptions;

/// `vantage replay`'s arguments.
#[derive(clap::Args)]
pub struct Args {
    /// The recording of a `vantage run` (its folder's recording.mcap), or the run's folder: every recording in it (recording.mcap, recording.1.mcap, ...: a resumed run's, a restarted recorder's) read as one, each episode from the last file that holds it whole.
    recording: PathBuf,
    /// Replay through a changed parameter, e.g. `grasp.quality_threshold_deg=140` or `policy.policy_file=other.json` (repeatable).
    #[arg(long = "set", value_name = "ACTOR.PARAM=VALUE")]
    sets: Vec<String>,
    /// The replay's folder (default: replay-N beside the recording).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the summary as JSON on stdout: `vantage run --json`'s fields and `replay`, what changed.
    #[arg(long)]
    json: bool,
    /// Seconds without an answer before a cycle is re-issued.
    #[arg(long, default_value_t = 20.0)]
    cycle_timeout: f64,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let cycle_timeout = crate::cmd::common::cycle_timeout(args.cycle_timeout)?;
    let opts = ReplayOptions {
        recording: args.recording,
        sets: args.sets,
        out: args.out,
        cycle_timeout,
    };
    let report = vantage_supervisor::replay(&opts)?;
    print_report(&report.run);
    write_report(&report.run)?;
    print_comparison(&report.comparison);
    if args.json {
        let mut doc = serde_json::to_value(&report.run.summary)?;
        doc["replay"] = serde_json::to_value(&report.comparison)?;
        println!("{doc}");
    }
    Ok(())
}

fn print_comparison(c: &Comparison) {
    eprintln!(
        "replayed {} recorded episodes: {} as recorded, {} changed ({} left the recording)",
        c.compared, c.same, c.changed, c.left_recording
    );
    if let Some(why) = &c.cut_short {
        eprintln!("a recording reads only up to a point ({why}): the episode there is not replayed from it, nor any after it that no other file holds");
    }
    if !c.not_recorded.is_empty() {
        eprintln!(
            "not replayed, not whole in the recording: episodes {:?}",
            c.not_recorded
        );
    }
    for e in &c.episodes {
        eprintln!("episode {} ({}, seed {}):", e.index, e.object, e.seed);
        for change in &e.changes {
            eprintln!("  {change}");
        }
        if let Some(left) = &e.left_recording {
            eprintln!("  left the recording: {left}");
        }
    }
}
