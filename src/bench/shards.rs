//! `vantage bench shards`: N shards of `eval` and of `gen-data` side by side
//! on N cores, as separate `vantage` processes of one thread each (as a
//! cluster runs them), against the same work unsharded in one process of
//! one thread: the throughput of the N over N times the throughput of one.
//! The shards are merged and the merge compared with the unsharded result,
//! so a figure comes only from shards that gave the whole run.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Instant;

/// One round of one workload.
#[derive(serde::Serialize)]
struct Round {
    /// Jobs (trials or samples) of the workload.
    jobs: usize,
    /// Seconds of the unsharded run on one thread.
    one_s: f64,
    /// Seconds from starting the shards until the last one ended.
    shards_s: f64,
    /// Each shard's own seconds, start to exit: their spread is the
    /// static split's imbalance (the side-by-side time is the slowest's).
    shard_s: Vec<f64>,
    /// one_s / (shards * shards_s): 1 is perfect scaling.
    scaling: f64,
    /// The merged shards equal the unsharded run (results.json figures
    /// for eval, the bytes for gen-data).
    identical: bool,
}

#[derive(serde::Serialize)]
struct ShardBench {
    shards: usize,
    eval_trials_per_object: usize,
    gen_data_per_object: usize,
    eval: Vec<Round>,
    gen_data: Vec<Round>,
}

/// What one workload runs: its arguments writing to `out`, and how two
/// outputs are compared.
struct Workload<'a> {
    name: &'a str,
    jobs: usize,
    args: &'a dyn Fn(&Path) -> Vec<String>,
    same: &'a dyn Fn(&Path, &Path) -> anyhow::Result<bool>,
}

/// results.json without what differs between equal evaluations.
fn figures(dir: &Path) -> anyhow::Result<serde_json::Value> {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("results.json"))?)?;
    if let Some(map) = v.as_object_mut() {
        map.remove("elapsed_s");
        map.remove("threads");
    }
    Ok(v)
}

pub fn run(
    json: bool,
    shards: usize,
    trials: usize,
    samples: usize,
    rounds: usize,
) -> anyhow::Result<()> {
    if shards < 2 {
        anyhow::bail!("--shards {shards}: use at least 2");
    }
    let dir = std::env::temp_dir().join(format!("vantage-bench-shards-{}", std::process::id()));
    let result = measure(&dir, shards, trials, samples, rounds);
    std::fs::remove_dir_all(&dir).ok();
    let bench = result?;
    if json {
        println!("{}", serde_json::to_string(&bench)?);
    }
    Ok(())
}

fn measure(
    dir: &Path,
    shards: usize,
    trials: usize,
    samples: usize,
    rounds: usize,
) -> anyhow::Result<ShardBench> {
    std::fs::create_dir_all(dir)?;
    // `COMMAND FLAG N --out OUT`.
    let cli = |command: &str, flag: &str, n: usize, out: &Path| {
        let words = [command, flag, &n.to_string(), "--out"].map(String::from);
        let mut args = words.to_vec();
        args.push(out.display().to_string());
        args
    };
    let eval_args = |out: &Path| cli("eval", "--trials", trials, out);
    // gen-data's default objects are the training set: two of them.
    let data_args = |out: &Path| cli("gen-data", "--per-object", samples, out);
    let same_figures = |a: &Path, b: &Path| Ok(figures(a)? == figures(b)?);
    let same_bytes = |a: &Path, b: &Path| Ok(std::fs::read(a)? == std::fs::read(b)?);
    let eval = Workload {
        name: "eval",
        jobs: 5 * trials,
        args: &eval_args,
        same: &same_figures,
    };
    let data = Workload {
        name: "gen-data",
        jobs: 2 * samples,
        args: &data_args,
        same: &same_bytes,
    };
    let mut bench = ShardBench {
        shards,
        eval_trials_per_object: trials,
        gen_data_per_object: samples,
        eval: Vec::new(),
        gen_data: Vec::new(),
    };
    for round in 0..rounds {
        bench.eval.push(time_round(dir, &eval, shards, round)?);
        bench.gen_data.push(time_round(dir, &data, shards, round)?);
    }
    Ok(bench)
}

/// `work` on one thread: shard `i` of `n`, or all of it (`None`).
fn command(
    work: &Workload<'_>,
    out: &Path,
    shard: Option<(usize, usize)>,
) -> anyhow::Result<Command> {
    let mut cmd = Command::new(std::env::current_exe()?);
    cmd.args((work.args)(out)).args(["--threads", "1"]);
    if let Some((i, n)) = shard {
        cmd.args(["--shard", &format!("{i}/{n}")]);
    }
    // The unsharded run must not pick a shard up from a scheduler.
    for k in [
        "JOB_COMPLETION_INDEX",
        "JOB_COMPLETIONS",
        "SLURM_ARRAY_TASK_ID",
        "SLURM_ARRAY_TASK_COUNT",
    ] {
        cmd.env_remove(k);
    }
    cmd.stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    Ok(cmd)
}

fn finish(child: Child, what: &str) -> anyhow::Result<()> {
    let out = child.wait_with_output()?;
    if !out.status.success() {
        anyhow::bail!("{what} failed: {}", String::from_utf8_lossy(&out.stderr));
    }
    Ok(())
}

fn time_round(dir: &Path, work: &Workload<'_>, n: usize, round: usize) -> anyhow::Result<Round> {
    let out = |tag: &str| dir.join(format!("{}-{round}-{tag}", work.name));
    let started = Instant::now();
    finish(command(work, &out("one"), None)?.spawn()?, work.name)?;
    let one_s = started.elapsed().as_secs_f64();
    let started = Instant::now();
    // Each shard is waited for on its own thread, so that its own end is timed.
    let shard_s = std::thread::scope(|scope| {
        let waits: Vec<_> = (0..n)
            .map(|i| {
                let child = command(work, &out(&format!("shard-{i}")), Some((i, n)))
                    .and_then(|mut c| Ok(c.spawn()?));
                let name = work.name;
                scope.spawn(move || -> anyhow::Result<f64> {
                    finish(child?, name)?;
                    Ok(started.elapsed().as_secs_f64())
                })
            })
            .collect();
        waits
            .into_iter()
            .map(|w| {
                w.join()
                    .map_err(|_| anyhow::anyhow!("a waiting thread panicked"))?
            })
            .collect::<anyhow::Result<Vec<f64>>>()
    })?;
    let shards_s = shard_s.iter().cloned().fold(0.0, f64::max);
    let merged = out("merged");
    merge(
        (0..n).map(|i| out(&format!("shard-{i}"))).collect(),
        &merged,
        work.name,
    )?;
    let identical = (work.same)(&out("one"), &merged)?;
    let scaling = one_s / (n as f64 * shards_s);
    eprintln!(
        "{} round {}: {} jobs unsharded on one thread {one_s:.1} s; as {n} shards side by side {shards_s:.1} s (each {}); scaling {scaling:.3}; merge identical: {identical}",
        work.name,
        round + 1,
        work.jobs,
        shard_s.iter().map(|s| format!("{s:.1}")).collect::<Vec<_>>().join(", "),
    );
    Ok(Round {
        jobs: work.jobs,
        one_s,
        shards_s,
        shard_s,
        scaling,
        identical,
    })
}

/// Merges a round's shards into `target`.
fn merge(parts: Vec<PathBuf>, target: &Path, name: &str) -> anyhow::Result<()> {
    let out = Command::new(std::env::current_exe()?)
        .arg("merge")
        .args(&parts)
        .arg("--out")
        .arg(target)
        .stdin(Stdio::null())
        .output()?;
    if !out.status.success() {
        anyhow::bail!(
            "merging the {name} shards failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    Ok(())
}
