//! `vantage bench cycle`: the closed loop in realtime mode: cycle latency
//! (capture to direction) and recovery from kills.

use crate::cmd::run::ClockArg;
use std::time::Duration;
use vantage_supervisor::plan::RecordPlan;
use vantage_supervisor::summary::CycleBench;
use vantage_supervisor::{PlanSource, RunOptions};

/// `vantage bench cycle`: the default dataflow; the cycle latency (capture
/// to direction) and, with kills, the recovery time.
pub fn run(
    episodes: usize,
    chaos: Option<String>,
    clock: ClockArg,
    execute: bool,
    record: bool,
    json: bool,
) -> anyhow::Result<()> {
    let out = std::env::temp_dir().join(format!("vantage-bench-cycle-{}", std::process::id()));
    let opts = RunOptions {
        launch: PlanSource::Builtin("default"),
        episodes: Some(episodes),
        objects: None,
        seed: 0,
        clock: Some(clock.into()),
        chaos,
        out: Some(out.clone()),
        resume: None,
        cycle_timeout: Duration::from_secs(20),
        execute,
        explore_for_hold: true,
        record: record.then_some(RecordPlan { raw_stride: 0 }),
        only: None,
        host: None,
    };
    let report = vantage_supervisor::run(&opts);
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
        println!("{}", serde_json::to_string(&bench)?);
    }
    Ok(())
}
