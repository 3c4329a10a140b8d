//! `vantage replay`: a recorded run fed back through the dataflow without
//! physics. Motion's part is played by `replay-motion`, which answers each
//! request with the view or the executed grasp the recording holds; sensor,
//! fusion, grasp, encoder and policy run as in the run, so a replay of an
//! unchanged dataflow gives the run's outcomes exactly, and one with
//! changed parameters (`--set grasp.quality_threshold_deg=140`, another
//! policy file) shows, episode by episode, what they change. Where a changed
//! parameter asks for a view or a grasp the run never took, the recording
//! has no answer: that episode ends there, and the report says so.

use crate::driver::{run, RunOptions, RunReport};
use crate::journal::{self, Journal, RunEpisode};
use crate::plan::{Clock, Plan, PlanSource};
use crate::SupervisorError;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::time::Duration;
use vantage_episode::end_after;
use vantage_recording::{EpisodeLog, ReplayLog};
use vantage_runtime::descriptor::{self, Descriptor, ParamValue, Params};
use vantage_schemas::{Direction, NOT_RECORDED};
use vantage_shells::ActorKind;

/// What `vantage replay` was asked.
#[derive(Debug, Clone)]
pub struct ReplayOptions {
    /// The recording (MCAP) of a `vantage run`, or its folder: every
    /// recording in it read as one (a resumed run's, a restarted recorder's).
    pub recording: PathBuf,
    /// `ACTOR.PARAM=VALUE` changes to the recorded dataflow.
    pub sets: Vec<String>,
    /// The replay's folder (default: replay-N beside the recording).
    pub out: Option<PathBuf>,
    /// A cycle without an answer for this long is replayed.
    pub cycle_timeout: Duration,
}

/// One episode whose replay differs from its recording.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EpisodeChange {
    /// Index in the plan.
    pub index: usize,
    /// The object.
    pub object: String,
    /// The trial's seed.
    pub seed: u64,
    /// Each field that differs: `success_after: 2 -> 1`.
    pub changes: Vec<String>,
    /// Where the replay left the recording, if it did.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub left_recording: Option<String>,
}

/// The replay against its recording.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Comparison {
    /// Episodes replayed that the recording holds.
    pub compared: usize,
    /// Of those, the ones whose outcome is the recorded one in every field.
    pub same: usize,
    /// The ones that differ.
    pub changed: usize,
    /// Of the changed, those that left the recording.
    pub left_recording: usize,
    /// Episodes of the plan the recording does not hold whole, not replayed:
    /// absent (a cut or resumed run, a restarted recorder's other file),
    /// begun before the file, cut off by its end, or missing a cycle's view
    /// or verdict (a restarted recorder not yet subscribed to them all).
    pub not_recorded: Vec<usize>,
    /// Every changed episode.
    pub episodes: Vec<EpisodeChange>,
    /// Why the recording ends early, if it does (a killed recorder): its
    /// last episode is incomplete, and shows as changed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cut_short: Option<String>,
}

/// A finished replay.
pub struct ReplayReport {
    /// The replay as a run (summary, latencies, folder).
    pub run: RunReport,
    /// What changed against the recording.
    pub comparison: Comparison,
}

/// Why each recorded episode is not whole (the first few), and why the
/// file ends early if it does: what a user needs when none can be replayed.
fn why_none_whole(log: &ReplayLog) -> String {
    const SHOWN: usize = 4;
    let mut why: Vec<String> = log
        .episodes
        .iter()
        .take(SHOWN)
        .map(|(e, ep)| {
            let gap = ep
                .gap()
                .unwrap_or_else(|| "cut off where the recording ends".into());
            format!("episode {e}: {gap}")
        })
        .collect();
    if log.episodes.len() > SHOWN {
        why.push(format!("{} more", log.episodes.len() - SHOWN));
    }
    if log.episodes.is_empty() {
        why.push("no view of any episode".into());
    }
    if let Some(cut) = &log.cut_short {
        why.push(format!("the recording ends early: {cut}"));
    }
    why.join("; ")
}

/// Replays a recording.
pub fn replay(opts: &ReplayOptions) -> Result<ReplayReport, SupervisorError> {
    let log = ReplayLog::read_any(&opts.recording)?;
    let recorded: Plan = serde_json::from_str(&log.plan).map_err(|e| {
        vantage_recording::ReadError::NotReplayable {
            path: opts.recording.clone(),
            reason: format!("its plan does not read: {e}"),
        }
    })?;
    let desc = replay_descriptor(&log, &recorded, &opts.sets)?;
    let whole: BTreeSet<usize> = log
        .episodes
        .iter()
        .filter(|(_, ep)| ep.complete)
        .map(|(&e, _)| e as usize)
        .filter(|&e| e < recorded.episodes)
        .collect();
    if whole.is_empty() {
        return Err(vantage_recording::ReadError::NotReplayable {
            path: opts.recording.clone(),
            reason: format!("it holds no whole episode ({})", why_none_whole(&log)),
        }
        .into());
    }
    let out = match &opts.out {
        Some(dir) => dir.clone(),
        None => default_out(&opts.recording),
    };
    let text = desc.to_toml();
    let file = out.join("replay.toml");
    check_folder(&out, &file, &text)?;
    let created = !out.exists();
    std::fs::create_dir_all(&out).map_err(SupervisorError::file(&out))?;
    std::fs::write(&file, &text).map_err(SupervisorError::file(&file))?;
    let run_opts = RunOptions {
        launch: PlanSource::file(&file)?,
        episodes: Some(recorded.episodes),
        objects: Some(recorded.objects.clone()),
        seed: recorded.seed,
        clock: Some(Clock::Lockstep),
        chaos: None,
        out: Some(out.clone()),
        resume: None,
        cycle_timeout: opts.cycle_timeout,
        execute: recorded.execute,
        explore_for_hold: recorded.explore_for_hold,
        record: None,
        only: Some(whole.clone()),
        host: None,
    };
    let report = match run(&run_opts) {
        Ok(report) => report,
        Err(e) => {
            // A replay refused before its first episode leaves no folder
            // behind; one with episodes keeps them (it can be resumed).
            if created && !Journal::path_in(&out).exists() {
                let _ = std::fs::remove_dir_all(&out);
            }
            return Err(match e.cause() {
                SupervisorError::Interrupted => SupervisorError::ReplayInterrupted { dir: out },
                _ => e,
            });
        }
    };
    let replayed = journal::read(&Journal::path_in(&out), &Plan::load(&out)?)?;
    let episodes: Vec<RunEpisode> = replayed.done.into_values().collect();
    let mut comparison = compare(&log, &episodes, recorded.max_steps);
    comparison.not_recorded = (0..recorded.episodes)
        .filter(|e| !whole.contains(e))
        .collect();
    // Kept beside the journal: the verdict is the replay's result.
    crate::error::write_json(&out.join("replay.json"), &comparison)?;
    Ok(ReplayReport {
        run: report,
        comparison,
    })
}

/// Refuses a folder that holds something other than this replay: a run
/// (its journal is not to be mixed with a replay's), or a replay of another
/// dataflow (its replay.toml says which).
fn check_folder(out: &Path, file: &Path, text: &str) -> Result<(), SupervisorError> {
    let refuse = |reason: &str| SupervisorError::ReplayFolder {
        dir: out.to_path_buf(),
        reason: reason.to_string(),
    };
    if out.exists() && !out.is_dir() {
        return Err(refuse("it is not a folder"));
    }
    match std::fs::read_to_string(file) {
        Ok(old) if old != text => Err(refuse(
            "it holds a replay of another dataflow or another --set (see its replay.toml)",
        )),
        Ok(_) => Ok(()),
        Err(_) if out.join("run.json").exists() => Err(refuse(
            "it holds a run, not a replay; a replay keeps a journal of its own",
        )),
        Err(_) => Ok(()),
    }
}

/// replay-N beside the recording: the first that does not exist.
fn default_out(recording: &Path) -> PathBuf {
    let dir = match recording.is_dir() {
        true => recording,
        false => recording.parent().unwrap_or(Path::new(".")),
    };
    (1..)
        .map(|n| dir.join(format!("replay-{n}")))
        .find(|d| !d.exists())
        .unwrap_or_else(|| dir.join("replay"))
}

/// The recorded dataflow with motion played by `replay-motion` from the
/// recording, no recorder, and the `--set` changes applied.
fn replay_descriptor(
    log: &ReplayLog,
    recorded: &Plan,
    sets: &[String],
) -> Result<Descriptor, SupervisorError> {
    let catalog = vantage_shells::catalog();
    let mut desc = descriptor::parse(&recorded.launch.shown(), &log.descriptor, &catalog)?;
    desc.clock = descriptor::ClockMode::Lockstep;
    desc.actors.retain(|a| a.kind != ActorKind::Recorder.name());
    let recording = std::path::absolute(&log.path).unwrap_or_else(|_| log.path.clone());
    for a in desc
        .actors
        .iter_mut()
        .filter(|a| a.kind == ActorKind::Motion.name())
    {
        let kind = ActorKind::ReplayMotion;
        a.kind = kind.name().into();
        a.params = Params::defaults(&kind.spec());
        let path = ParamValue::Str(recording.display().to_string());
        a.params.0.insert("path".into(), path);
    }
    let mut seen = BTreeSet::new();
    for arg in sets {
        let target = arg.split_once('=').map_or(arg.as_str(), |(t, _)| t);
        if !seen.insert(target.to_string()) {
            return Err(SupervisorError::Set {
                arg: arg.clone(),
                reason: format!("`{target}` is set twice; give each parameter once"),
            });
        }
        desc = with_set(desc, arg, &catalog)?;
    }
    Ok(desc)
}

/// `desc` with one `ACTOR.PARAM=VALUE` applied and checked as a descriptor
/// file's value would be.
fn with_set(
    mut desc: Descriptor,
    arg: &str,
    catalog: &[descriptor::ActorSpec],
) -> Result<Descriptor, SupervisorError> {
    let refuse = |reason: String| SupervisorError::Set {
        arg: arg.to_string(),
        reason,
    };
    let (target, raw) = arg
        .split_once('=')
        .ok_or_else(|| refuse("write it ACTOR.PARAM=VALUE".into()))?;
    let (actor, param) = target
        .split_once('.')
        .ok_or_else(|| refuse("write it ACTOR.PARAM=VALUE".into()))?;
    let names: Vec<String> = desc.actors.iter().map(|a| a.name.clone()).collect();
    if actor == ActorKind::Recorder.name() {
        return Err(refuse("the recorder takes no part in a replay".into()));
    }
    let Some(entry) = desc.actors.iter_mut().find(|a| a.name == actor) else {
        let hint = descriptor::suggest(actor, names.iter().map(String::as_str))
            .map(|s| format!(" (did you mean `{s}`?)"))
            .unwrap_or_default();
        return Err(refuse(format!(
            "no actor `{actor}` in the recorded dataflow{hint}; it has {}",
            names.join(", ")
        )));
    };
    if entry.kind == ActorKind::ReplayMotion.name() {
        return Err(refuse(format!(
            "`{actor}` is motion, whose answers come from the recording in a replay; its parameters cannot change them"
        )));
    }
    if entry.kind == descriptor::EXTERNAL_KIND {
        // No spec describes an external actor's parameters: set as written
        // (a number, a boolean, else a string), checked by the actor itself.
        let value = raw
            .parse::<toml::Value>()
            .unwrap_or_else(|_| toml::Value::String(raw.to_string()));
        entry.params.0.insert(param.to_string(), from_toml(&value));
        let text = desc.to_toml();
        return descriptor::parse(Path::new("--set"), &text, catalog)
            .map_err(|e| refuse(e.message));
    }
    let spec = catalog
        .iter()
        .find(|s| s.kind == entry.kind)
        .ok_or_else(|| refuse(format!("no actor kind `{}`", entry.kind)))?;
    let Some(pspec) = spec.params.iter().find(|p| p.name == param) else {
        let hint = descriptor::suggest(param, spec.params.iter().map(|p| p.name))
            .map(|s| format!(" (did you mean `{s}`?)"))
            .unwrap_or_default();
        return Err(refuse(format!(
            "`{actor}` ({}) has no parameter `{param}`{hint}",
            entry.kind
        )));
    };
    let value = match (pspec.kind, raw.parse::<toml::Value>()) {
        (descriptor::ParamKind::Path, _) => {
            // Relative to where the command is run, as on a command line.
            let abs = std::path::absolute(raw).map_err(|e| refuse(e.to_string()))?;
            toml::Value::String(abs.display().to_string())
        }
        (_, Ok(v)) => v,
        (_, Err(_)) => toml::Value::String(raw.to_string()),
    };
    let shown = value.to_string();
    entry.params.0.insert(param.to_string(), from_toml(&value));
    // Read back as a descriptor file is read: types and ranges checked.
    let text = desc.to_toml();
    let checked = descriptor::parse(Path::new("--set"), &text, catalog)
        .map_err(|e| refuse(format!("{shown}: {}", e.message)))?;
    // And as the actor will check it when it starts (ranges, files).
    for a in &checked.actors {
        if let Some(kind) = ActorKind::from_name(&a.kind) {
            kind.check(&a.params).map_err(|e| refuse(e.to_string()))?;
        }
    }
    Ok(checked)
}

fn from_toml(v: &toml::Value) -> ParamValue {
    match v {
        toml::Value::Boolean(b) => ParamValue::Bool(*b),
        toml::Value::Integer(i) => ParamValue::Int(*i),
        toml::Value::Float(f) => ParamValue::Float(*f),
        other => ParamValue::Str(
            other
                .as_str()
                .map_or_else(|| other.to_string(), str::to_string),
        ),
    }
}

/// Each replayed episode against its recording.
fn compare(log: &ReplayLog, episodes: &[RunEpisode], max_steps: usize) -> Comparison {
    let mut c = Comparison {
        cut_short: log.cut_short.clone(),
        ..Comparison::default()
    };
    for e in episodes {
        let Some(ep) = log.episodes.get(&(e.index as u32)) else {
            continue;
        };
        c.compared += 1;
        let changes = differences(ep, e, max_steps);
        if changes.is_empty() {
            c.same += 1;
            continue;
        }
        c.changed += 1;
        let left = left_recording(e);
        c.left_recording += left.is_some() as usize;
        c.episodes.push(EpisodeChange {
            index: e.index,
            object: e.object.clone(),
            seed: e.seed,
            changes,
            left_recording: left,
        });
    }
    c
}

/// Where a replayed episode left its recording: its failure, or its
/// execution's stop, names it.
fn left_recording(e: &RunEpisode) -> Option<String> {
    if let Some(f) = e.failure.as_ref().filter(|f| f.contains(NOT_RECORDED)) {
        return Some(f.clone());
    }
    let stopped = e.execution.as_ref().and_then(|x| x.stopped.as_ref());
    stopped
        .filter(|s| s.contains(NOT_RECORDED))
        .map(|_| format!("the grasp's execution: {NOT_RECORDED}"))
}

/// The fields in which the replayed episode differs from the recorded one.
fn differences(ep: &EpisodeLog, e: &RunEpisode, max_steps: usize) -> Vec<String> {
    let o = ep.outline();
    let found = o
        .successes
        .iter()
        .enumerate()
        .find_map(|(c, &good)| end_after(c, good, max_steps))
        .and_then(|end| end.success_after());
    let names = |v: &[u32]| -> Vec<String> {
        v.iter()
            .map(|&d| Direction::from_index(d).map_or(format!("#{d}"), |d| d.name().to_string()))
            .collect()
    };
    let shown = |n: Option<usize>| n.map_or("none".to_string(), |n| n.to_string());
    let mut out = Vec::new();
    if found != e.success_after {
        out.push(format!(
            "success_after: {} -> {}",
            shown(found),
            shown(e.success_after)
        ));
    }
    if o.qualities != e.qualities {
        out.push(format!(
            "qualities_deg: {:?} -> {:?}",
            o.qualities, e.qualities
        ));
    }
    if names(&o.asked) != e.asked {
        out.push(format!("asked: {:?} -> {:?}", names(&o.asked), e.asked));
    }
    if names(&o.made) != e.made {
        out.push(format!("made: {:?} -> {:?}", names(&o.made), e.made));
    }
    let held = |h: &[bool]| h.last().copied();
    let replayed: Vec<bool> = e
        .execution
        .iter()
        .flat_map(|x| x.attempts.iter().map(|a| a.failure.is_none()))
        .collect();
    if o.held != replayed {
        let word = |h: Option<bool>| match h {
            Some(true) => "held",
            Some(false) => "not held",
            None => "not executed",
        };
        out.push(format!(
            "execution: {} grasp(s), {} -> {} grasp(s), {}",
            o.held.len(),
            word(held(&o.held)),
            replayed.len(),
            word(held(&replayed))
        ));
    }
    out
}
