//! `vantage run`: parse, call the supervisor library, print what it reports.

use std::path::PathBuf;
use vantage_supervisor::driver::RunReport;
use vantage_supervisor::plan::{Clock, RecordPlan};
use vantage_supervisor::{PlanSource, RunOptions, SupervisorError};

/// The clock, as the command line names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ClockArg {
    /// The arm driven, physics paced by the wall clock.
    Realtime,
    /// The camera placed; deterministic, equal to `vantage eval`.
    Lockstep,
}

impl From<ClockArg> for Clock {
    fn from(c: ClockArg) -> Clock {
        match c {
            ClockArg::Realtime => Clock::Realtime,
            ClockArg::Lockstep => Clock::Lockstep,
        }
    }
}

/// `vantage run`'s arguments.
#[derive(clap::Args)]
pub struct Args {
    /// The dataflow descriptor (six actors; default: the built-in launch/default.toml).
    #[arg(long)]
    launch: Option<PathBuf>,
    /// Episodes (default: two per object). Episode i is trial i / objects of object i % objects, as in `vantage eval`.
    #[arg(long)]
    episodes: Option<usize>,
    /// Built-in objects, comma-separated (default: the test objects).
    #[arg(long, value_delimiter = ',')]
    objects: Option<Vec<String>>,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Default: the descriptor's [run] clock.
    #[arg(long, value_enum)]
    clock: Option<ClockArg>,
    /// Fault injection, e.g. `kill=random,every=1s`, `kill=fusion,every=1s,times=3`, `kill=fusion,at=3s`, `corrupt=sensor,rate=0.1`.
    #[arg(long)]
    chaos: Option<String>,
    /// The run's folder (default: runs/run-ID).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Continue the killed run in this folder without repeating finished episodes.
    #[arg(long, conflicts_with_all = ["out", "episodes", "objects", "chaos", "clock", "seed", "launch"])]
    resume: Option<PathBuf>,
    /// With a descriptor across hosts ([hosts.NAME] tables, given by --launch, or by the run folder of --resume on the supervisor's host): run this host's share. The supervisor's host runs the episodes (and takes the other options); every other host serves its actors until the run ends.
    #[arg(long, value_name = "NAME")]
    host: Option<String>,
    /// Print the run's summary as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// Seconds without an answer before a cycle is re-issued (a driven move can take several).
    #[arg(long, default_value_t = 20.0)]
    cycle_timeout: f64,
    /// Do not execute the grasp an episode finds (by default the arm executes it: found and held are recorded apart).
    #[arg(long, conflicts_with = "resume")]
    no_execute: bool,
    /// Execute at the search's first good view, as the paper's protocol ends (by default a hard episode explores on, within the same moves, until the planner expects a grasp to hold).
    #[arg(long, conflicts_with_all = ["resume", "no_execute"])]
    execute_at_found: bool,
    /// Do not record the run (by default it records its fused clouds, poses, grasps, moves and latencies into the run folder's recording.mcap, for Foxglove or Rerun: docs/visualise.md).
    #[arg(long, conflicts_with_all = ["resume", "record_raw"])]
    no_record: bool,
    /// Also record the raw depth clouds, every N-th valid point (1: all; a 640 x 480 frame is up to 3.7 MB).
    #[arg(long, value_name = "N", conflicts_with = "resume", value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    record_raw: Option<u64>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let cycle_timeout = crate::cmd::common::cycle_timeout(args.cycle_timeout)?;
    let launch = match (&args.host, &args.resume, &args.launch) {
        // A resumed run across hosts is of the descriptor its folder names.
        (Some(_), Some(dir), _) => vantage_supervisor::plan::Plan::load(dir)?.launch,
        (Some(host), None, None) => anyhow::bail!(
            "--host {host}: give the descriptor across hosts with --launch FILE (or, on the supervisor's host, the run folder to continue with --resume DIR)"
        ),
        _ => PlanSource::named(args.launch.as_deref(), "default")?,
    };
    if let Some(host) = &args.host {
        // Before any thread starts: the host's own shared-memory domain.
        let share = vantage_supervisor::hosts::enter(&launch, host)?;
        if !share.host.supervisor {
            if let Some(dir) = &args.resume {
                eprintln!(
                    "host `{host}` runs no supervisor: it serves its actors for the run in {}, which continues on the supervisor's host",
                    dir.display()
                );
            }
            let given = given_run_options(&args);
            if !given.is_empty() {
                let robot = share
                    .others
                    .iter()
                    .find(|h| h.supervisor)
                    .map_or("", |h| h.name.as_str());
                eprintln!(
                    "host `{host}` runs no supervisor: {} ignored here; give them on host `{robot}`",
                    given.join(", ")
                );
            }
            return Ok(vantage_supervisor::hosts::serve_host(&launch, &share)?);
        }
    }
    let opts = RunOptions {
        launch,
        episodes: args.episodes,
        objects: args
            .objects
            .map(|list| list.iter().map(|s| s.trim().to_string()).collect()),
        seed: args.seed,
        clock: args.clock.map(Clock::from),
        chaos: args.chaos,
        out: args.out,
        resume: args.resume,
        cycle_timeout,
        execute: !args.no_execute,
        explore_for_hold: !args.execute_at_found,
        record: (!args.no_record).then_some(RecordPlan {
            raw_stride: args.record_raw.unwrap_or(0) as usize,
        }),
        only: None,
        host: args.host,
    };
    let (report, stopped) = match vantage_supervisor::run(&opts) {
        Ok(report) => (report, None),
        // A run that stopped early still reports and writes what it finished.
        Err(SupervisorError::Unfinished { report, cause }) => (*report, Some(*cause)),
        Err(e) => return Err(e.into()),
    };
    print_report(&report);
    write_report(&report)?;
    if args.json {
        println!("{}", serde_json::to_string(&report.summary)?);
    }
    match stopped {
        Some(cause) => Err(cause.into()),
        None => Ok(()),
    }
}

/// The options of a run that a host without the supervisor does not use.
fn given_run_options(args: &Args) -> Vec<&'static str> {
    let given = [
        ("--episodes", args.episodes.is_some()),
        ("--objects", args.objects.is_some()),
        ("--seed", args.seed != 0),
        ("--clock", args.clock.is_some()),
        ("--chaos", args.chaos.is_some()),
        ("--out", args.out.is_some()),
        ("--json", args.json),
        ("--cycle-timeout", args.cycle_timeout != 20.0),
        ("--no-execute", args.no_execute),
        ("--execute-at-found", args.execute_at_found),
        ("--no-record", args.no_record),
        ("--record-raw", args.record_raw.is_some()),
    ];
    given
        .into_iter()
        .filter(|(_, set)| *set)
        .map(|(name, _)| name)
        .collect()
}

pub fn print_report(report: &RunReport) {
    eprintln!(
        "{:<22} {:>6} {:>9} {:>9} {:>9} {:>9}",
        "stage (ms)", "count", "p50", "p90", "p99", "max"
    );
    for (stage, s) in report.latency.summaries() {
        eprintln!(
            "{stage:<22} {:>6} {:>9.3} {:>9.3} {:>9.3} {:>9.3}",
            s.count, s.p50, s.p90, s.p99, s.max
        );
    }
    let s = &report.summary;
    eprintln!(
        "{} episodes, {} with a good grasp ({} of {} hard ones), {} failed; {} cycle overruns of the 33 ms frame; restarts {:?}; {:.1} s",
        s.episodes, s.succeeded, s.hard_succeeded, s.hard, s.failed, s.overruns, s.restarts, s.elapsed_s
    );
    if let Some(rate) = s.held_rate {
        eprintln!(
            "executed {} grasps: {} held ({:.1}%); of the hard episodes' {}, {} held",
            s.executed,
            s.held,
            100.0 * rate,
            s.hard_executed,
            s.hard_held
        );
    }
}

pub fn write_report(report: &RunReport) -> anyhow::Result<()> {
    report.write()?;
    let bars = crate::figures::latency_bars(&report.latency.summaries())?;
    let histograms = crate::figures::latency_histograms(&report.latency)?;
    for (name, svg) in [
        ("latency.svg", bars),
        ("latency_histograms.svg", histograms),
    ] {
        let path = report.out.join(name);
        std::fs::write(&path, svg).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    }
    Ok(())
}
