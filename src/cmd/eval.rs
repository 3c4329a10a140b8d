//! `vantage eval`: the paper's protocol (docs/method.md section 10) in process.

use crate::cmd::common::{counted, objects_or, progress_bar, shard, threads};
use clap::ValueEnum;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;
use vantage_experiments::shard::{fingerprint, object_identity, ShardInfo};
use vantage_experiments::{
    evaluate, Episode, EpisodeConfig, EvalOptions, EvalReport, EvalSetup, MethodSet, Observers,
    MAX_REDRAWS,
};
use vantage_scene::objects::Split;

/// The methods an evaluation can compare.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MethodArg {
    /// The learned policy.
    Policy,
    /// A uniformly random direction.
    Random,
    /// The fixed heuristic sequence.
    Heuristic,
    /// The greedy information-gain baseline.
    Infogain,
    /// Breadth-first search over every move sequence (the bound).
    Oracle,
}

impl MethodArg {
    fn name(self) -> String {
        self.to_possible_value()
            .map(|v| v.get_name().to_string())
            .unwrap_or_default()
    }
}

/// `vantage eval`'s arguments.
#[derive(clap::Args)]
pub struct Args {
    /// Objects, comma-separated: built-in names (see `vantage objects`) or meshes as path.obj@scale or path.stl@scale (default: the test objects).
    #[arg(long, value_delimiter = ',')]
    objects: Option<Vec<String>>,
    #[arg(long, default_value_t = 200)]
    trials: usize,
    /// Methods, comma-separated.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "policy,random,heuristic"
    )]
    methods: Vec<MethodArg>,
    /// Moves allowed after the first view, 1 to 20.
    #[arg(long, default_value_t = 5)]
    max_steps: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Folder for results.json, episodes.jsonl, results.csv and the figures.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print results.json on stdout.
    #[arg(long)]
    json: bool,
    /// Worker threads (default: every core). Results do not depend on it.
    #[arg(long, value_parser = crate::cmd::common::at_least_one)]
    threads: Option<usize>,
    /// The policy file for method `policy` (default: the shipped policy, built in).
    #[arg(long)]
    policy: Option<PathBuf>,
    /// Execute every good grasp in physics and report the share that held.
    #[arg(long)]
    execute: bool,
    /// With --execute: execute at the search's first good view, as the
    /// paper's protocol ends (by default a hard episode explores on until
    /// the planner expects a grasp to hold, within the same moves).
    #[arg(long, requires = "execute")]
    execute_at_found: bool,
    /// The oracle's breadth-first search depth.
    #[arg(long, default_value_t = 3)]
    oracle_depth: usize,
    /// Run shard I of N (0-based): the trials k with k % N == I. Default:
    /// JOB_COMPLETION_INDEX/JOB_COMPLETIONS or SLURM_ARRAY_TASK_ID/COUNT,
    /// else every trial. `vantage merge` puts the shards' folders together.
    #[arg(long, value_name = "I/N")]
    shard: Option<String>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let objects = objects_or(args.objects.as_deref(), Split::Test)?;
    let methods: Vec<String> = args.methods.iter().map(|m| m.name()).collect();
    if args.max_steps == 0 || args.max_steps > 20 {
        anyhow::bail!("--max-steps {}: use 1 to 20", args.max_steps);
    }
    if args.trials == 0 {
        anyhow::bail!("--trials 0: use at least 1");
    }
    let mut config = EpisodeConfig::new();
    config.max_steps = args.max_steps;
    // Read once: the policy run, its encoder and its fingerprint are of
    // the same bytes.
    let policy_file = match &args.policy {
        Some(path) => Some((vantage_episode::Policy::read(path)?, path.display())),
        None => None,
    };
    let identity = policy_identity(&methods, policy_file.as_ref().map(|((_, t), _)| t));
    if let Some(((policy, _), _)) = &policy_file {
        // In process no encoder is configured apart from the policy: its
        // states are encoded as the policy file says it was fitted.
        config.haf = policy.haf;
    }
    let given = policy_file.map(|((policy, _), path)| (policy, path.to_string()));
    let set = MethodSet::new(&methods, given, args.oracle_depth, &config.haf)?;
    let threads = threads(args.threads);
    let shard = shard(args.shard.as_deref())?;
    let started = Instant::now();
    let jobs = objects.len() * args.trials;
    let bar = progress_bar(shard.map_or(jobs, |s| s.jobs_of(jobs)), "trials");
    let opts = EvalOptions {
        trials: args.trials,
        seed: args.seed,
        threads,
        execute: args.execute,
        explore_for_hold: !args.execute_at_found,
        shard,
    };
    // The folder is opened before the first trial, and every finished
    // trial's episodes go to episodes.jsonl as they come.
    let journal = match &args.out {
        Some(dir) => Some(Mutex::new(open_episodes(dir)?)),
        None => None,
    };
    let finished = |episodes: &[Episode]| -> std::io::Result<()> {
        let Some(journal) = &journal else {
            return Ok(());
        };
        let mut file = journal
            .lock()
            .map_err(|_| std::io::Error::other("poisoned"))?;
        for e in episodes {
            writeln!(file, "{}", serde_json::to_string(e)?)?;
        }
        file.flush()
    };
    let observers = Observers {
        progress: &|n: usize| bar.set_position(n as u64),
        finished: &finished,
    };
    let evaluation = evaluate(&objects, &set, opts, &config, &observers)?;
    bar.finish_and_clear();
    let setup = EvalSetup {
        trials: args.trials,
        max_steps: config.max_steps,
        seed: args.seed,
        threads,
        execute: args.execute,
        explore_for_hold: args.execute && !args.execute_at_found,
        oracle_depth: args.oracle_depth,
    };
    let names: Vec<String> = objects.iter().map(|o| o.name.clone()).collect();
    let elapsed = started.elapsed().as_secs_f64();
    let mut report = EvalReport::new(&names, &methods, &evaluation, setup, elapsed);
    if let Some(s) = shard {
        report.shard = Some(ShardInfo {
            index: s.index,
            count: s.count,
            objects: names.clone(),
            methods: methods.clone(),
            object_identities: objects.iter().map(object_identity).collect(),
            policy: identity,
        });
        eprintln!("shard {s}: these figures are over this shard's trials only");
    }
    print_table(&report);
    eprintln!(
        "{} in {elapsed:.1} s on {}",
        counted(evaluation.episodes.len(), "episode"),
        counted(threads, "thread")
    );
    if let Some(dir) = &args.out {
        write_folder(dir, &report)?;
    }
    if args.json {
        println!("{}", report.to_json());
    }
    Ok(())
}

/// What a merge compares to tell that every shard used the same policy:
/// the bytes of the file (the shipped one's without `--policy`), or
/// `unused` when no method is the policy.
fn policy_identity(methods: &[String], text: Option<&String>) -> String {
    if !methods.iter().any(|m| m == "policy") {
        return "unused".to_string();
    }
    match text {
        None => fingerprint(vantage_episode::policy::SHIPPED.as_bytes()),
        Some(text) => fingerprint(text.as_bytes()),
    }
}

/// Success within 1..=max moves as percentages; `-` where no trial
/// counted (a share of nothing is not 0%).
fn percentages(success_at: &[f64], trials: usize) -> String {
    let cells: Vec<String> = success_at
        .iter()
        .map(|v| match trials {
            0 => format!("{:>6}", "-"),
            _ => format!("{:>5.1}%", v * 100.0),
        })
        .collect();
    cells.join(" ")
}

pub fn print_table(report: &EvalReport) {
    let setup = report.setup;
    eprintln!(
        "{:<18} {:<10} {:>5}  success after 1..{} moves (cumulative)  mean moves",
        "object", "method", "hard", setup.max_steps
    );
    let row = |object: &str, method: &str, s: &vantage_experiments::Summary| {
        let mean = s.mean_steps.map_or("-".to_string(), |m| format!("{m:.2}"));
        eprintln!(
            "{object:<18} {method:<10} {:>5}  {}  {mean:>5}",
            s.hard_trials,
            percentages(&s.success_at, s.hard_trials),
        )
    };
    for o in &report.object_order {
        for m in &report.method_order {
            row(o, m, &report.summary(m, o));
        }
    }
    for m in &report.method_order {
        row("overall", m, &report.overall(m));
    }
    if report.method_order.iter().any(|m| m == "oracle") {
        let d = setup.oracle_depth;
        eprintln!(
            "(the oracle searches {d} moves deep; its figures beyond move {d} repeat move {d})"
        );
    }
    if setup.execute {
        print_execution(report);
    }
    for (o, r) in &report.hard_case_rate {
        match r {
            Some(r) => eprintln!("hard-case rate {o}: {:.1}%", r * 100.0),
            None => eprintln!("hard-case rate {o}: none of its trials ran"),
        }
    }
    if !report.replaced.is_empty() {
        eprintln!(
            "{} draws could not be run and were drawn again:",
            report.replaced.len()
        );
        for r in &report.replaced {
            eprintln!(
                "  {} trial {} (seed {}): {}",
                r.object, r.trial, r.seed, r.reason
            );
        }
    }
    for (o, t) in &report.given_up {
        eprintln!("{o} trial {t}: given up after {MAX_REDRAWS} redraws");
    }
}

/// Executed grasps: held among executed, held within 1..=max moves, re-plans
/// and what happened to the ones that did not hold.
fn print_execution(report: &EvalReport) {
    eprintln!(
        "{:<18} {:<10} {:>5} {:>6}  hard trials held within 1..{} moves  re-planned  failed attempts",
        "executed", "method", "grasps", "held", report.setup.max_steps
    );
    let row = |object: &str, method: &str, s: &vantage_experiments::Summary| {
        let (Some(n), Some(at)) = (s.executed, &s.held_at) else {
            return;
        };
        let rate = s
            .held_rate
            .flatten()
            .map_or("-".to_string(), |r| format!("{:.1}%", r * 100.0));
        let failures: Vec<String> = s.failures.iter().map(|(k, v)| format!("{k} {v}")).collect();
        eprintln!(
            "{object:<18} {method:<10} {n:>5} {rate:>6}  {}  {:>4} ({} held)  {}",
            percentages(at, s.hard_trials),
            s.replanned.unwrap_or(0),
            s.held_after_replan.unwrap_or(0),
            failures.join(", ")
        );
    };
    for o in &report.object_order {
        for m in &report.method_order {
            row(o, m, &report.summary(m, o));
        }
    }
    for m in &report.method_order {
        row("overall", m, &report.overall(m));
    }
}

/// An error when `dir` names something other than a folder, or a link to
/// nothing: create_dir_all would say only "File exists" of either.
pub fn refuse_non_folder(dir: &Path) -> anyhow::Result<()> {
    // "f.txt/" does not exist to the file system when f.txt is a file.
    let text = dir.to_string_lossy();
    let bare = Path::new(match text.trim_end_matches('/') {
        "" => "/",
        t => t,
    });
    let link = std::fs::symlink_metadata(bare).is_ok_and(|m| m.file_type().is_symlink());
    match std::fs::metadata(bare) {
        Ok(m) if !m.is_dir() => anyhow::bail!(
            "--out {}: a file, not a folder; the results are a folder (episodes.jsonl, results.json, results.csv, figures)",
            dir.display()
        ),
        Err(_) if link => anyhow::bail!(
            "--out {}: a symbolic link to nothing; give a folder, or create the link's target",
            dir.display()
        ),
        _ => Ok(()),
    }
}

/// Creates the results folder and its episodes.jsonl, before any trial runs.
pub fn open_episodes(dir: &Path) -> anyhow::Result<BufWriter<File>> {
    if dir.join("run.json").exists() {
        // Its episodes.jsonl is a run's journal: overwriting it loses the run.
        anyhow::bail!(
            "--out {}: a `vantage run` folder; choose another folder for eval's results",
            dir.display()
        );
    }
    refuse_non_folder(dir)?;
    std::fs::create_dir_all(dir).map_err(|e| anyhow::anyhow!("--out {}: {e}", dir.display()))?;
    let path = dir.join("episodes.jsonl");
    let file = File::create(&path).map_err(|e| anyhow::anyhow!("--out {}: {e}", path.display()))?;
    Ok(BufWriter::new(file))
}

/// results.json, results.csv and the two figures (episodes.jsonl is
/// written as the trials finish).
pub fn write_folder(dir: &Path, report: &EvalReport) -> anyhow::Result<()> {
    let write = |name: &str, bytes: &[u8]| {
        let path = dir.join(name);
        std::fs::write(&path, bytes).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
    };
    write(
        "results.json",
        serde_json::to_string_pretty(&report.to_json())?.as_bytes(),
    )?;
    write("results.csv", report.csv().as_bytes())?;
    write(
        "success_after_max_steps.svg",
        crate::figures::success_bars(report)?.as_bytes(),
    )?;
    write(
        "success_vs_moves.svg",
        crate::figures::success_curves(report)?.as_bytes(),
    )?;
    eprintln!(
        "wrote results.json, episodes.jsonl, results.csv, success_after_max_steps.svg and success_vs_moves.svg to {}",
        dir.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::percentages;

    #[test]
    fn a_share_of_no_trials_is_a_dash_not_zero() {
        assert_eq!(percentages(&[0.5, 1.0], 2), " 50.0% 100.0%");
        assert_eq!(percentages(&[0.0, 0.0], 0), "     -      -");
    }
}
