//! `vantage run` and `vantage bench cycle`: parse, call the supervisor
//! library, print what it reports.

use std::path::{Path, PathBuf};
use std::time::Duration;
use vantage_supervisor::driver::RunReport;
use vantage_supervisor::plan::Clock;
use vantage_supervisor::summary::CycleBench;
use vantage_supervisor::{PlanSource, RunOptions};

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
pub struct RunArgs<'a> {
    pub launch: Option<&'a Path>,
    pub episodes: Option<usize>,
    pub objects: Option<&'a str>,
    pub seed: u64,
    pub clock: Option<ClockArg>,
    pub chaos: Option<&'a str>,
    pub out: Option<&'a Path>,
    pub resume: Option<&'a Path>,
    pub json: bool,
    pub cycle_timeout_s: f64,
}

pub fn run(args: RunArgs) -> Result<(), String> {
    if !(args.cycle_timeout_s.is_finite() && args.cycle_timeout_s > 0.0) {
        return Err(format!(
            "--cycle-timeout {}: use a positive number of seconds",
            args.cycle_timeout_s
        ));
    }
    let opts = RunOptions {
        launch: PlanSource::named(args.launch, "default").map_err(|e| e.to_string())?,
        episodes: args.episodes,
        objects: args
            .objects
            .map(|l| l.split(',').map(|s| s.trim().to_string()).collect()),
        seed: args.seed,
        clock: args.clock.map(Clock::from),
        chaos: args.chaos.map(str::to_string),
        out: args.out.map(PathBuf::from),
        resume: args.resume.map(PathBuf::from),
        cycle_timeout: Duration::from_secs_f64(args.cycle_timeout_s),
    };
    let report = vantage_supervisor::run(&opts).map_err(|e| e.to_string())?;
    print_report(&report);
    write_report(&report)?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string(&report.summary).map_err(|e| e.to_string())?
        );
    }
    Ok(())
}

fn print_report(report: &RunReport) {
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
}

fn write_report(report: &RunReport) -> Result<(), String> {
    report.write().map_err(|e| e.to_string())?;
    let svg = crate::figures::latency_bars(&report.latency.summaries())?;
    let path = report.out.join("latency.svg");
    std::fs::write(&path, svg).map_err(|e| format!("{}: {e}", path.display()))
}

/// `vantage bench cycle`: the default dataflow; the cycle latency (capture
/// to direction) and, with kills, the recovery time.
pub fn bench_cycle(
    episodes: usize,
    kill_every: Option<&str>,
    clock: ClockArg,
    json: bool,
) -> Result<(), String> {
    let out = std::env::temp_dir().join(format!("vantage-bench-cycle-{}", std::process::id()));
    let opts = RunOptions {
        launch: PlanSource::Builtin("default"),
        episodes: Some(episodes),
        objects: None,
        seed: 0,
        clock: Some(clock.into()),
        chaos: kill_every.map(|d| format!("kill=each,every={d}")),
        out: Some(out.clone()),
        resume: None,
        cycle_timeout: Duration::from_secs(20),
    };
    let report = vantage_supervisor::run(&opts).map_err(|e| e.to_string());
    std::fs::remove_dir_all(&out).ok();
    let bench = CycleBench::from_run(&report?.summary, [640, 480]);
    let ms = |s: Option<vantage_supervisor::StageStats>| {
        s.map(|s| format!("p50 {:.2} ms, p99 {:.2} ms", s.p50, s.p99))
            .unwrap_or_else(|| "none".into())
    };
    eprintln!(
        "cycle (capture to direction) {}; recovery {}",
        ms(bench.cycle_ms),
        ms(bench.recovery_ms)
    );
    if json {
        println!(
            "{}",
            serde_json::to_string(&bench).map_err(|e| e.to_string())?
        );
    }
    Ok(())
}
