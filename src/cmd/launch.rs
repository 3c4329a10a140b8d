//! `vantage launch`: start a dataflow descriptor's actors and supervise
//! them (restarts by the descriptor's policy) until a signal or `--for`.

use crate::cmd::common::shown;
use std::path::PathBuf;
use std::time::{Duration, Instant};
use vantage_runtime::launcher::{LaunchOptions, Launcher, LauncherEvent};
use vantage_runtime::RunId;

/// `vantage launch`'s arguments.
#[derive(clap::Args)]
pub struct Args {
    /// Descriptor file (TOML; default: the built-in launch/probe.toml).
    descriptor: Option<PathBuf>,
    /// Run id; every service of the run is named under it (default: generated).
    #[arg(long)]
    run: Option<String>,
    /// Stop after this many seconds (default: run until signalled).
    #[arg(long = "for", value_name = "SECONDS")]
    duration: Option<f64>,
    /// Print one JSON document with the run's events on stdout.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    // Without a file, the built-in probe descriptor.
    let source = vantage_supervisor::PlanSource::named(args.descriptor.as_deref(), "probe")?;
    let desc = source.load()?;
    let run = match &args.run {
        Some(r) => RunId::new(r)?,
        None => RunId::generate(),
    };
    let (duration, json) = (args.duration, args.json);
    if let Some(d) = duration.filter(|d| !(d.is_finite() && (0.0..=1e7).contains(d))) {
        anyhow::bail!("--for {}: use 0 to 10000000 seconds", shown(d));
    }
    let exe = std::env::current_exe()
        .map_err(|e| anyhow::anyhow!("cannot find the vantage executable: {e}"))?;
    let started = Instant::now();
    let mut launcher = Launcher::start(
        desc,
        LaunchOptions {
            exe,
            run: run.clone(),
            extra_args: Vec::new(),
        },
    )?;
    eprintln!(
        "run {run}: {} actors ready after {:.0} ms",
        launcher.descriptor().actors.len(),
        started.elapsed().as_secs_f64() * 1e3
    );
    let deadline = duration.map(|s| started + Duration::from_secs_f64(s));
    let mut log = Vec::new();
    let mut failure = None;
    while !vantage_runtime::signal::termination_requested() {
        if deadline.is_some_and(|d| Instant::now() >= d) {
            break;
        }
        for event in launcher.poll(Duration::from_millis(100)) {
            eprintln!("run {run}: {event}");
            if let LauncherEvent::GaveUp { actor, reason } = &event {
                failure = Some(format!(
                    "actor `{actor}` {reason}: the dataflow was shut down"
                ));
            }
            log.push(event);
        }
        if failure.is_some() || !launcher.any_alive() {
            break;
        }
    }
    let restarts = launcher.restarts();
    launcher.shutdown();
    eprintln!(
        "run {run}: stopped after {:.1} s",
        started.elapsed().as_secs_f64()
    );
    if json {
        let doc = serde_json::json!({
            "run": run.as_str(),
            "elapsed_s": started.elapsed().as_secs_f64(),
            "restarts": restarts.iter().map(|(a, n)| (a.clone(), *n)).collect::<std::collections::BTreeMap<_, _>>(),
            "events": log.iter().map(|e| e.to_string()).collect::<Vec<_>>(),
            "failure": failure,
        });
        println!("{doc}");
    }
    match failure {
        Some(f) => Err(anyhow::anyhow!(f)),
        None => Ok(()),
    }
}
