//! `vantage bench replay`: the README's realtime run, recorded, then
//! replayed several times: how much faster a replay is than the run it
//! replays, and whether each gives the run's outcomes.

use std::path::Path;
use std::time::{Duration, Instant};
use vantage_supervisor::plan::{Clock, RecordPlan};
use vantage_supervisor::{PlanSource, ReplayOptions, RunOptions};

/// What the benchmark measured.
#[derive(serde::Serialize)]
struct ReplayBench {
    episodes: usize,
    /// The realtime run, launch to shutdown, seconds.
    run_s: f64,
    /// Each replay, launch to shutdown, seconds.
    replay_s: Vec<f64>,
    /// run_s over the median replay.
    speedup: f64,
    /// Bytes of the run's recording.
    recording_bytes: u64,
    /// Every replay gave every recorded episode's outcome.
    identical: bool,
}

pub fn run(episodes: usize, replays: usize, json: bool) -> anyhow::Result<()> {
    let dir = std::env::temp_dir().join(format!("vantage-bench-replay-{}", std::process::id()));
    let result = measure(&dir, episodes, replays);
    std::fs::remove_dir_all(&dir).ok();
    let bench = result?;
    eprintln!(
        "{} episodes: realtime run {:.1} s; replay median {:.2} s (of {}), {:.0} times faster; recording {:.2} MB; identical {}",
        bench.episodes,
        bench.run_s,
        median(&bench.replay_s),
        bench.replay_s.len(),
        bench.speedup,
        bench.recording_bytes as f64 / 1e6,
        bench.identical
    );
    if json {
        println!("{}", serde_json::to_string(&bench)?);
    }
    Ok(())
}

fn measure(dir: &Path, episodes: usize, replays: usize) -> anyhow::Result<ReplayBench> {
    let out = dir.join("run");
    let opts = RunOptions {
        launch: PlanSource::Builtin("default"),
        episodes: Some(episodes),
        objects: None,
        seed: 0,
        clock: Some(Clock::Realtime),
        chaos: None,
        out: Some(out.clone()),
        resume: None,
        cycle_timeout: Duration::from_secs(20),
        execute: true,
        explore_for_hold: true,
        record: Some(RecordPlan { raw_stride: 0 }),
        only: None,
        host: None,
    };
    let started = Instant::now();
    vantage_supervisor::run(&opts)?;
    let run_s = started.elapsed().as_secs_f64();
    let recording = out.join("recording.mcap");
    let mut replay_s = Vec::new();
    let mut identical = true;
    for i in 0..replays {
        let opts = ReplayOptions {
            recording: recording.clone(),
            sets: Vec::new(),
            out: Some(dir.join(format!("replay-{i}"))),
            cycle_timeout: Duration::from_secs(20),
        };
        let started = Instant::now();
        let report = vantage_supervisor::replay(&opts)?;
        replay_s.push(started.elapsed().as_secs_f64());
        let c = &report.comparison;
        identical &= c.same == c.compared && c.compared == episodes;
    }
    let recording_bytes = std::fs::metadata(&recording)?.len();
    Ok(ReplayBench {
        episodes,
        run_s,
        speedup: run_s / median(&replay_s),
        replay_s,
        recording_bytes,
        identical,
    })
}

fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}
