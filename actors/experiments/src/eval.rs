//! The paper's protocol (docs/method.md section 10): every method on the same
//! trials, in parallel over scoped threads, results independent of the
//! thread count; optionally each good grasp executed in physics.

use crate::execution::execute as execute_grasp;
use crate::methods::MethodSet;
use crate::shard::Shard;
use crate::ExperimentError;
use crate::{explore_for, search, Episode, EpisodeConfig, Trial};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use vantage_episode::Stream;
use vantage_scene::objects::ObjectModel;

/// Per object and method: the protocol's figures over the hard trials.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Trials whose initial view had no good grasp: the only ones counted.
    pub hard_trials: usize,
    /// Cumulative share of hard trials that succeeded within k moves, k = 1..=max_steps.
    pub success_at: Vec<f64>,
    /// Mean moves of the hard trials that succeeded (null when none did:
    /// a mean of nothing is not 0 moves).
    pub mean_steps: Option<f64>,
    /// With grasp execution: the good grasps of hard trials that were executed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub executed: Option<usize>,
    /// With grasp execution: the share of executed grasps that held, 0 to 1
    /// (null when none was executed).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub held_rate: Option<Option<f64>>,
    /// With grasp execution: cumulative share of hard trials with a held
    /// grasp within k moves, k = 1..=max_steps.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub held_at: Option<Vec<f64>>,
    /// With grasp execution: executed episodes whose first grasp failed and
    /// that re-planned from the view.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub replanned: Option<usize>,
    /// With grasp execution: of those, the ones a re-planned grasp held.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub held_after_replan: Option<usize>,
    /// With grasp execution: every failed attempt by what happened
    /// (unreachable, blocked, missed, slipped, dropped).
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub failures: BTreeMap<String, usize>,
}

/// Summarises episodes (only hard ones count, as in the paper).
pub fn summarize(episodes: &[&Episode], max_steps: usize, executing: bool) -> Summary {
    let hard: Vec<&&Episode> = episodes.iter().filter(|e| e.hard).collect();
    let n = hard.len();
    let success_at = (1..=max_steps)
        .map(|k| {
            if n == 0 {
                0.0
            } else {
                hard.iter()
                    .filter(|e| e.success_after.is_some_and(|s| s <= k))
                    .count() as f64
                    / n as f64
            }
        })
        .collect();
    let done: Vec<usize> = hard.iter().filter_map(|e| e.success_after).collect();
    let executed: Vec<&&&Episode> = hard.iter().filter(|e| e.held.is_some()).collect();
    // With execution on, every execution key is there, zero or null when
    // nothing was executed (a reader need not test for missing keys).
    let any = executing;
    let held = |e: &&&Episode| e.held == Some(true);
    let held_at = (1..=max_steps)
        .map(|k| {
            let within = hard
                .iter()
                .filter(|e| e.executed_after.or(e.success_after).is_some_and(|s| s <= k));
            within.filter(|e| e.held == Some(true)).count() as f64 / n.max(1) as f64
        })
        .collect();
    let replanned: Vec<&&&&Episode> = executed.iter().filter(|e| e.attempts.len() > 1).collect();
    let mut failures = BTreeMap::new();
    for f in executed
        .iter()
        .flat_map(|e| e.attempts.iter().filter_map(|a| a.failure))
    {
        *failures.entry(f.name().to_string()).or_insert(0) += 1;
    }
    Summary {
        hard_trials: n,
        success_at,
        mean_steps: (!done.is_empty())
            .then(|| done.iter().sum::<usize>() as f64 / done.len() as f64),
        executed: any.then_some(executed.len()),
        held_rate: any.then(|| {
            (!executed.is_empty())
                .then(|| executed.iter().filter(|e| held(e)).count() as f64 / executed.len() as f64)
        }),
        held_at: any.then_some(held_at),
        replanned: any.then_some(replanned.len()),
        held_after_replan: any.then(|| replanned.iter().filter(|e| held(e)).count()),
        failures,
    }
}

/// How to run an evaluation.
#[derive(Debug, Clone, Copy)]
pub struct EvalOptions {
    /// Trials per object.
    pub trials: usize,
    /// The evaluation's seed; each trial's seed derives from it (`trial_seed`).
    pub seed: u64,
    /// Worker threads (0 runs one); the results do not depend on it.
    pub threads: usize,
    /// Execute every good grasp in physics (approach, close, lift, hold).
    pub execute: bool,
    /// With execution: a hard episode explores on past its good grasp until
    /// the planner expects a grasp to hold (false: the grasp is executed at
    /// the search's first good view).
    pub explore_for_hold: bool,
    /// Run only this shard's trials (see [`crate::shard`]); None runs all.
    pub shard: Option<Shard>,
}

pub use vantage_episode::trial_seed;

/// A trial that could not be run as drawn (its object never came to rest,
/// no rest was reachable, ...) and was drawn again with the next seed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Replacement {
    /// The object.
    pub object: String,
    /// The trial's index.
    pub trial: usize,
    /// The seed that failed.
    pub seed: u64,
    /// Why it failed.
    pub reason: String,
}

/// Redraws of one trial before it is given up (each is recorded).
pub const MAX_REDRAWS: usize = 10;

/// What an evaluation produced.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// Every episode, in (object, trial, method) order.
    pub episodes: Vec<Episode>,
    /// Every draw that was replaced, and why.
    pub replaced: Vec<Replacement>,
    /// Trials given up after [`MAX_REDRAWS`] redraws, as (object, trial).
    pub given_up: Vec<(String, usize)>,
}

/// Who hears about an evaluation as it runs.
pub struct Observers<'a> {
    /// Called after each trial with the number of trials done.
    pub progress: &'a (dyn Fn(usize) + Sync),
    /// Called with each trial's episodes, in job order, as soon as every
    /// earlier trial is done too: a caller that writes them keeps every
    /// finished trial whatever happens later.
    pub finished: &'a (dyn Fn(&[Episode]) -> std::io::Result<()> + Sync),
}

/// Runs `trials` episodes of every method on every object, the same trials
/// (object pose and initial view from the trial's seed) for every method, on
/// `threads` threads. A trial that cannot be run is recorded and drawn
/// again ([`Replacement`]), never aborting the evaluation.
pub fn evaluate(
    objects: &[ObjectModel],
    methods: &MethodSet,
    opts: EvalOptions,
    config: &EpisodeConfig,
    observers: &Observers<'_>,
) -> Result<Evaluation, ExperimentError> {
    // One job per (object, trial): settle once, run every method on the
    // same scene. A shard keeps its slice of the unsharded job order.
    let jobs: Vec<(usize, usize)> = (0..objects.len())
        .flat_map(|o| (0..opts.trials).map(move |t| (o, t)))
        .enumerate()
        .filter(|(k, _)| opts.shard.is_none_or(|s| s.owns(*k)))
        .map(|(_, job)| job)
        .collect();
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    // Finished jobs wait here until every earlier one is done too.
    let ordered = Mutex::new((0usize, BTreeMap::<usize, TrialRun>::new(), Vec::new()));
    let error = Mutex::new(None::<ExperimentError>);
    std::thread::scope(|scope| {
        for _ in 0..opts.threads.max(1) {
            scope.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                if k >= jobs.len() || error.lock().map(|e| e.is_some()).unwrap_or(true) {
                    break;
                }
                let (o, t) = jobs[k];
                let run = run_job(&objects[o], o, t, methods, opts, config);
                if let Err(e) = deliver(&ordered, k, run, observers) {
                    if let Ok(mut slot) = error.lock() {
                        slot.get_or_insert(e);
                    }
                }
                (observers.progress)(done.fetch_add(1, Ordering::Relaxed) + 1);
            });
        }
    });
    if let Some(e) = error
        .into_inner()
        .map_err(|_| ExperimentError::WorkerPanicked)?
    {
        return Err(e);
    }
    let (_, _, runs) = ordered
        .into_inner()
        .map_err(|_| ExperimentError::WorkerPanicked)?;
    let mut evaluation = Evaluation {
        episodes: Vec::new(),
        replaced: Vec::new(),
        given_up: Vec::new(),
    };
    for run in runs {
        evaluation.episodes.extend(run.episodes);
        evaluation.replaced.extend(run.replaced);
        evaluation.given_up.extend(run.given_up);
    }
    Ok(evaluation)
}

/// One job's outcome: its episodes, or the draws it took.
struct TrialRun {
    episodes: Vec<Episode>,
    replaced: Vec<Replacement>,
    given_up: Option<(String, usize)>,
}

/// Trial `t` of object `o`, drawn again (up to [`MAX_REDRAWS`] times) when
/// a draw cannot be run.
fn run_job(
    object: &ObjectModel,
    o: usize,
    t: usize,
    methods: &MethodSet,
    opts: EvalOptions,
    config: &EpisodeConfig,
) -> TrialRun {
    let first = trial_seed(opts.seed, o, t);
    let mut replaced = Vec::new();
    for attempt in 0..=MAX_REDRAWS {
        let seed = match attempt {
            0 => first,
            a => Stream::redraw(first, a),
        };
        match run_trial(object, seed, methods, &opts, config) {
            Ok(episodes) => {
                return TrialRun {
                    episodes,
                    replaced,
                    given_up: None,
                }
            }
            Err(e) => replaced.push(Replacement {
                object: object.name.clone(),
                trial: t,
                seed,
                reason: e.to_string(),
            }),
        }
    }
    TrialRun {
        episodes: Vec::new(),
        replaced,
        given_up: Some((object.name.clone(), t)),
    }
}

/// Hands job `k`'s run, and every later one already waiting, to the
/// observers in job order.
fn deliver(
    ordered: &Mutex<(usize, BTreeMap<usize, TrialRun>, Vec<TrialRun>)>,
    k: usize,
    run: TrialRun,
    observers: &Observers<'_>,
) -> Result<(), ExperimentError> {
    let mut guard = ordered
        .lock()
        .map_err(|_| ExperimentError::WorkerPanicked)?;
    let (next, waiting, delivered) = &mut *guard;
    waiting.insert(k, run);
    while let Some(ready) = waiting.remove(next) {
        (observers.finished)(&ready.episodes).map_err(ExperimentError::Output)?;
        delivered.push(ready);
        *next += 1;
    }
    Ok(())
}

/// Every method on one trial.
fn run_trial(
    object: &ObjectModel,
    seed: u64,
    methods: &MethodSet,
    opts: &EvalOptions,
    config: &EpisodeConfig,
) -> Result<Vec<Episode>, ExperimentError> {
    let execute = opts.execute;
    let for_hold = execute && opts.explore_for_hold;
    let mut trial = Trial::new(object, seed, config)?;
    let settled = if execute {
        Some(trial.world.snapshot()?)
    } else {
        None
    };
    let mut out = Vec::new();
    for name in &methods.names {
        let (mut e, ending) = match methods.make(name) {
            Some(mut m) => explore_for(&mut trial, m.as_mut(), config, for_hold)?,
            None => search(&mut trial, methods.oracle_depth, config)?,
        };
        e.object = object.name.clone();
        // Easy trials do not count in the protocol: their grasps are not executed.
        if let (Some(snapshot), Some(ending), true) = (&settled, ending, e.hard) {
            let done = execute_grasp(&mut trial, ending, e.grasp.as_ref(), config)?;
            e.held = Some(done.held);
            e.execution = Some(match (&done.stopped, done.attempts.last()) {
                (Some(why), _) => why.clone(),
                (None, Some(last)) => last.reason.clone(),
                (None, None) => String::new(),
            });
            e.attempts = done.attempts;
            // Back to the settled scene for the next method: physics, and
            // the renderer's copy, which a re-planning look may have moved.
            trial.world.restore(snapshot)?;
            let pose = trial.world.object_pose();
            trial.move_object(&pose.ok_or(vantage_physics::PhysicsError::NoObject)?)?;
        }
        out.push(e);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tests::object;

    #[test]
    fn evaluation_is_the_same_on_one_thread_and_on_two() {
        let config = EpisodeConfig::new();
        let objects = [object("rectangular_prism"), object("glass")];
        let names = vec!["random".to_string(), "heuristic".to_string()];
        let methods = MethodSet::new(&names, None, 3, &config.haf).unwrap();
        let opts = |threads| EvalOptions {
            trials: 3,
            seed: 7,
            threads,
            execute: false,
            explore_for_hold: false,
            shard: None,
        };
        let observers = Observers {
            progress: &|_| {},
            finished: &|_| Ok(()),
        };
        let a = evaluate(&objects, &methods, opts(1), &config, &observers).unwrap();
        let b = evaluate(&objects, &methods, opts(2), &config, &observers).unwrap();
        assert!(a.replaced.is_empty() && a.given_up.is_empty());
        let (a, b) = (a.episodes, b.episodes);
        assert_eq!(a.len(), 2 * 3 * 2);
        assert_eq!(a, b);
        // Every method saw the same trials: same poses and initial views.
        for pair in a.chunks(2) {
            assert_eq!(pair[0].initial_view, pair[1].initial_view);
            assert_eq!(pair[0].rest, pair[1].rest);
            assert_eq!(pair[0].hard, pair[1].hard);
        }
        let hard: Vec<&Episode> = a.iter().filter(|e| e.method == "random").collect();
        let s = summarize(&hard, config.max_steps, false);
        assert_eq!(s.success_at.len(), 5);
        assert!(
            s.success_at.windows(2).all(|w| w[0] <= w[1]),
            "cumulative: {:?}",
            s.success_at
        );
        assert!(MethodSet::new(&["greedy".to_string()], None, 3, &config.haf).is_err());
        // Without a file, method `policy` uses the shipped policy.
        let shipped = MethodSet::new(&["policy".to_string()], None, 3, &config.haf).unwrap();
        assert!(shipped.make("policy").is_some());
    }
}
