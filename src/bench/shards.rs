//! `vantage bench shards`: N shards of `eval` and of `gen-data`, S of them
//! at a time on S cores, as separate `vantage` processes of one thread each
//! (as a cluster runs them), against the same work unsharded in one process
//! of one thread, timed just before and just after the shards: the
//! throughput of the S slots over S times the throughput of one. With more
//! shards than slots the rest wait in a queue, as an Indexed Job with
//! `parallelism` below `completions` or a Slurm array with a `%S` throttle
//! runs them: a slot that ends early takes the next shard, which evens out
//! jobs of uneven cost that a static split of N alone cannot. The shards
//! are merged and the merge compared with the unsharded result, so a
//! figure comes only from shards that gave the whole run.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// How a bench splits the work: `shards` shards, `slots` of them at a time.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct Split {
    pub shards: usize,
    pub slots: usize,
}

impl Split {
    /// Slots default to one per core and shards to one per slot.
    pub fn new(shards: Option<u64>, slots: Option<u64>) -> anyhow::Result<Self> {
        let slots = match slots {
            Some(s) => s as usize,
            None => match crate::cmd::common::threads(None) {
                1 => anyhow::bail!("this machine has one core: give --slots 2 or more"),
                cores => cores,
            },
        };
        let shards = shards.map_or(slots, |n| n as usize);
        if slots < 2 || shards < slots {
            anyhow::bail!(
                "--shards {shards} --slots {slots}: use at least 2 slots and at least as many shards as slots"
            );
        }
        Ok(Self { shards, slots })
    }
}

/// One round of one workload.
#[derive(serde::Serialize)]
struct Round {
    /// Jobs (trials or samples) of the workload.
    jobs: usize,
    /// Seconds of the unsharded run on one thread: the mean of the runs
    /// just before and just after the shards.
    one_s: f64,
    /// The unsharded run before the shards, seconds.
    one_before_s: f64,
    /// The unsharded run after the shards, seconds.
    one_after_s: f64,
    /// Seconds from starting the first shard until the last one ended.
    shards_s: f64,
    /// Each shard's own seconds, start to exit, in shard order: their
    /// spread is the static split's imbalance.
    shard_s: Vec<f64>,
    /// one_s / (slots * shards_s): 1 is perfect scaling.
    scaling: f64,
    /// The merged shards equal the unsharded run, and the two unsharded
    /// runs each other (results.json figures for eval, the bytes for
    /// gen-data).
    identical: bool,
}

#[derive(serde::Serialize)]
struct ShardBench {
    shards: usize,
    slots: usize,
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
    args: &'a (dyn Fn(&Path) -> Vec<String> + Sync),
    same: &'a (dyn Fn(&Path, &Path) -> anyhow::Result<bool> + Sync),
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
    split: Split,
    trials: usize,
    samples: usize,
    rounds: usize,
) -> anyhow::Result<()> {
    let dir = std::env::temp_dir().join(format!("vantage-bench-shards-{}", std::process::id()));
    // Ctrl-C ends the shards (they share the terminal's signal) and then
    // this process, through the clean-up below instead of around it.
    vantage_runtime::signal::install_termination_handler();
    let result = measure(&dir, split, trials, samples, rounds);
    std::fs::remove_dir_all(&dir).ok();
    let bench = result?;
    if json {
        println!("{}", serde_json::to_string(&bench)?);
    }
    Ok(())
}

fn measure(
    dir: &Path,
    split: Split,
    trials: usize,
    samples: usize,
    rounds: usize,
) -> anyhow::Result<ShardBench> {
    std::fs::create_dir_all(dir)
        .map_err(|e| anyhow::anyhow!("creating the bench's folder {}: {e}", dir.display()))?;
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
        shards: split.shards,
        slots: split.slots,
        eval_trials_per_object: trials,
        gen_data_per_object: samples,
        eval: Vec::new(),
        gen_data: Vec::new(),
    };
    for round in 0..rounds {
        bench.eval.push(time_round(dir, &eval, split, round)?);
        bench.gen_data.push(time_round(dir, &data, split, round)?);
    }
    Ok(bench)
}

/// `work` on one thread: shard `i` of `n`, or all of it (`None`).
fn command(
    work: &Workload<'_>,
    out: &Path,
    shard: Option<(usize, usize)>,
) -> anyhow::Result<Command> {
    interrupted()?;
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

/// An error once SIGINT or SIGTERM has come: nothing more is started.
fn interrupted() -> anyhow::Result<()> {
    if vantage_runtime::signal::termination_requested() {
        anyhow::bail!("interrupted (SIGINT or SIGTERM): the bench's folder is removed");
    }
    Ok(())
}

fn finish(child: Child, what: &str) -> anyhow::Result<()> {
    let out = child.wait_with_output()?;
    interrupted()?;
    if !out.status.success() {
        anyhow::bail!("{what} failed: {}", String::from_utf8_lossy(&out.stderr));
    }
    Ok(())
}

fn time_round(
    dir: &Path,
    work: &Workload<'_>,
    split: Split,
    round: usize,
) -> anyhow::Result<Round> {
    let out = |tag: &str| dir.join(format!("{}-{round}-{tag}", work.name));
    let unsharded = |tag: &str| -> anyhow::Result<f64> {
        let started = Instant::now();
        finish(command(work, &out(tag), None)?.spawn()?, work.name)?;
        Ok(started.elapsed().as_secs_f64())
    };
    // The unsharded run before and after the shards: the machine's speed
    // drifts (by up to 1.5x within an hour on a shared VM), and the mean of
    // the two cancels a steady drift across the round.
    let one_before_s = unsharded("one")?;
    let started = Instant::now();
    let shard_s = run_queued(split, |i| {
        command(work, &out(&format!("shard-{i}")), Some((i, split.shards)))
    })?;
    let shards_s = started.elapsed().as_secs_f64();
    let one_after_s = unsharded("one-after")?;
    let one_s = (one_before_s + one_after_s) / 2.0;
    let merged = out("merged");
    merge(
        (0..split.shards)
            .map(|i| out(&format!("shard-{i}")))
            .collect(),
        &merged,
        work.name,
    )?;
    let identical =
        (work.same)(&out("one"), &merged)? && (work.same)(&out("one"), &out("one-after"))?;
    let scaling = one_s / (split.slots as f64 * shards_s);
    eprintln!(
        "{} round {}: {} jobs unsharded on one thread {one_s:.1} s ({one_before_s:.1} before, {one_after_s:.1} after); as {} shards {} at a time {shards_s:.1} s (each {}); scaling {scaling:.3}; merge identical: {identical}",
        work.name,
        round + 1,
        work.jobs,
        split.shards,
        split.slots,
        shard_s.iter().map(|s| format!("{s:.1}")).collect::<Vec<_>>().join(", "),
    );
    Ok(Round {
        jobs: work.jobs,
        one_s,
        one_before_s,
        one_after_s,
        shards_s,
        shard_s,
        scaling,
        identical,
    })
}

/// Runs shards 0 to N - 1 through `split.slots` slots, each slot taking the
/// lowest shard not yet started when its last one ends (as a scheduler's
/// queue does), and returns each shard's own seconds in shard order.
fn run_queued(
    split: Split,
    command: impl Fn(usize) -> anyhow::Result<Command> + Sync,
) -> anyhow::Result<Vec<f64>> {
    let next = AtomicUsize::new(0);
    let seconds = Mutex::new(vec![0.0; split.shards]);
    std::thread::scope(|scope| {
        let slots: Vec<_> = (0..split.slots)
            .map(|_| {
                scope.spawn(|| -> anyhow::Result<()> {
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        if i >= split.shards {
                            return Ok(());
                        }
                        let began = Instant::now();
                        let ran = command(i)
                            .and_then(|mut c| Ok(c.spawn()?))
                            .and_then(|child| finish(child, &format!("shard {i}")));
                        if ran.is_err() {
                            // The others start nothing more: the round has failed.
                            next.store(split.shards, Ordering::Relaxed);
                        }
                        ran?;
                        let own = began.elapsed().as_secs_f64();
                        if let Ok(mut s) = seconds.lock() {
                            s[i] = own;
                        }
                    }
                })
            })
            .collect();
        slots.into_iter().try_for_each(|slot| {
            slot.join()
                .map_err(|_| anyhow::anyhow!("a slot's thread panicked"))?
        })
    })?;
    seconds
        .into_inner()
        .map_err(|_| anyhow::anyhow!("a slot's thread panicked"))
}

/// Merges a round's shards into `target`.
fn merge(parts: Vec<PathBuf>, target: &Path, name: &str) -> anyhow::Result<()> {
    interrupted()?;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_split_needs_two_slots_and_a_shard_for_each() {
        let split = Split::new(Some(8), Some(2)).unwrap();
        assert_eq!((split.shards, split.slots), (8, 2));
        assert_eq!(Split::new(None, Some(3)).unwrap().shards, 3);
        let err = Split::new(Some(3), Some(4)).unwrap_err().to_string();
        assert!(err.contains("--shards 3 --slots 4"), "{err}");
    }

    #[test]
    fn the_queue_runs_every_shard_once_and_stops_at_a_failure() {
        let dir = std::env::temp_dir().join(format!("vantage-queue-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let split = Split::new(Some(5), Some(2)).unwrap();
        let touch = |i: usize| {
            let mut c = Command::new("sh");
            c.args(["-c", &format!("echo {i} >> '{}/ran'", dir.display())]);
            Ok(c)
        };
        let seconds = run_queued(split, touch).unwrap();
        assert_eq!(seconds.len(), 5);
        let mut ran: Vec<usize> = std::fs::read_to_string(dir.join("ran"))
            .unwrap()
            .lines()
            .map(|l| l.parse().unwrap())
            .collect();
        ran.sort();
        assert_eq!(ran, [0, 1, 2, 3, 4]);
        let fail = |i: usize| {
            let mut c = Command::new("sh");
            c.args(["-c", &format!("echo shard {i} broke >&2; exit 3")])
                .stderr(Stdio::piped());
            Ok(c)
        };
        let err = run_queued(split, fail).unwrap_err().to_string();
        assert!(err.contains("broke"), "{err}");
        std::fs::remove_dir_all(dir).ok();
    }
}
