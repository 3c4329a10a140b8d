//! What a recording holds for a replay: the run's plan and descriptor (the
//! file's metadata), and per episode its views, the grasps sent for
//! execution, what they did, and the planner's verdict at each cycle. Of an
//! episode the supervisor tried more than once (after a fault), the last
//! attempt is the one its outcome came from, and the one kept. A run folder
//! may hold several recordings (a resumed run's, a restarted recorder's):
//! read together, each episode comes from the last file that holds it whole.

use crate::channels::{CAMERAS, CYCLES, EXECUTES, EXECUTIONS};
use crate::error::ReadError;
use crate::reader::Recording;
use crate::records::{At, CameraRecord, ExecuteRecord, ExecutionRecord};
use serde::de::DeserializeOwned;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Metadata keys a recorder writes for replay.
pub const PLAN_KEY: &str = "plan";
/// The descriptor's text, as the run read it.
pub const DESCRIPTOR_KEY: &str = "descriptor";

/// The planner's verdict at one cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Verdict {
    /// The cycle.
    pub cycle: u32,
    /// A good grasp (quality above the threshold).
    pub success: bool,
    /// The best quality, degrees.
    pub quality_deg: f32,
}

/// One episode as recorded (its last attempt).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EpisodeLog {
    /// The attempt kept.
    pub attempt: u32,
    /// Views by cycle.
    pub views: BTreeMap<u32, CameraRecord>,
    /// Grasps sent for execution, by (cycle, execution).
    pub executes: BTreeMap<(u32, u32), ExecuteRecord>,
    /// What each did, by (cycle, execution).
    pub executions: BTreeMap<(u32, u32), ExecutionRecord>,
    /// The planner's verdicts, by cycle.
    pub verdicts: BTreeMap<u32, Verdict>,
    /// The recording holds the episode from its first view to its end: not
    /// begun before the file (a restarted recorder's), no cycle's view or
    /// verdict missing (see [`EpisodeLog::gap`]), nor the last one of a file
    /// cut short, which may lack its end.
    pub complete: bool,
}

/// A short account of an episode as recorded, to compare with a replay's.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeOutline {
    /// Qualities of the exploring cycles (not the looks after a failed grasp).
    pub qualities: Vec<f32>,
    /// Verdicts of the same cycles.
    pub successes: Vec<bool>,
    /// Directions asked and made at cycles 1, 2, ...
    pub asked: Vec<u32>,
    /// Directions made.
    pub made: Vec<u32>,
    /// Whether each executed grasp held, in order.
    pub held: Vec<bool>,
}

/// A recording read for replay.
#[derive(Debug, Clone)]
pub struct ReplayLog {
    /// The file.
    pub path: PathBuf,
    /// The run's plan (its run.json).
    pub plan: String,
    /// The run's descriptor.
    pub descriptor: String,
    /// Episodes by index.
    pub episodes: BTreeMap<u32, EpisodeLog>,
    /// None for a finished recording, else why it ends early.
    pub cut_short: Option<String>,
}

impl ReplayLog {
    /// Reads `path` for replay.
    pub fn read(path: &Path) -> Result<Self, ReadError> {
        let rec = Recording::read(path)?;
        let meta = |key: &str| {
            rec.metadata.get(key).cloned().ok_or_else(|| ReadError::NotReplayable {
                path: path.to_path_buf(),
                reason: format!(
                    "its metadata has no `{key}` (the file's metadata is damaged, or it was recorded by a vantage before replay, or not by `vantage run`)"
                ),
            })
        };
        let (plan, descriptor) = (meta(PLAN_KEY)?, meta(DESCRIPTOR_KEY)?);
        let cameras: Vec<CameraRecord> = records(&rec, CAMERAS)?;
        let mut last: BTreeMap<u32, u32> = BTreeMap::new();
        for c in &cameras {
            let a = last.entry(c.at.episode).or_insert(0);
            *a = (*a).max(c.at.attempt);
        }
        let mut episodes: BTreeMap<u32, EpisodeLog> = last
            .iter()
            .map(|(&e, &attempt)| {
                (
                    e,
                    EpisodeLog {
                        attempt,
                        ..Default::default()
                    },
                )
            })
            .collect();
        for c in cameras {
            if let Some(ep) = kept(&mut episodes, &c.at) {
                ep.views.insert(c.at.cycle, c);
            }
        }
        for x in records::<ExecuteRecord>(&rec, EXECUTES)? {
            if let Some(ep) = kept(&mut episodes, &x.at) {
                ep.executes.insert((x.at.cycle, x.execution), x);
            }
        }
        for x in records::<ExecutionRecord>(&rec, EXECUTIONS)? {
            if let Some(ep) = kept(&mut episodes, &x.at) {
                ep.executions.insert((x.at.cycle, x.execution), x);
            }
        }
        for v in records::<VerdictRecord>(&rec, CYCLES)? {
            if let Some(ep) = kept(&mut episodes, &v.at) {
                let verdict = Verdict {
                    cycle: v.at.cycle,
                    success: v.success,
                    quality_deg: v.quality_deg as f32,
                };
                ep.verdicts.insert(v.at.cycle, verdict);
            }
        }
        let last = rec
            .messages
            .iter()
            .rev()
            .filter(|m| [CAMERAS, CYCLES, EXECUTES, EXECUTIONS].contains(&m.topic.as_str()))
            .find_map(|m| {
                serde_json::from_slice::<At>(&m.data)
                    .ok()
                    .map(|at| at.episode)
            });
        for (&e, ep) in episodes.iter_mut() {
            let cut = rec.cut_short.is_some() && Some(e) == last;
            ep.complete = !cut && ep.gap().is_none();
        }
        Ok(ReplayLog {
            path: path.to_path_buf(),
            plan,
            descriptor,
            episodes,
            cut_short: rec.cut_short,
        })
    }
}

/// The recordings a run folder holds, in the order they were written:
/// recording.mcap, then recording.1.mcap, recording.2.mcap, ...
/// (`crate::next_free` names them so).
fn recordings_in(dir: &Path) -> Result<Vec<PathBuf>, ReadError> {
    let entries = std::fs::read_dir(dir).map_err(|e| ReadError::NotReplayable {
        path: dir.to_path_buf(),
        reason: format!("the folder cannot be listed: {e}"),
    })?;
    let mut found: Vec<(u64, PathBuf)> = Vec::new();
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(name) = name.to_str() else { continue };
        let number = match name {
            "recording.mcap" => Some(0),
            _ => name
                .strip_prefix("recording.")
                .and_then(|n| n.strip_suffix(".mcap"))
                .and_then(|n| n.parse::<u64>().ok())
                .filter(|&n| n > 0),
        };
        if let Some(n) = number {
            found.push((n, entry.path()));
        }
    }
    found.sort();
    Ok(found.into_iter().map(|(_, p)| p).collect())
}

impl ReplayLog {
    /// Reads a recording, or every recording of a run folder as one
    /// (each episode from the last file that holds it whole).
    pub fn read_any(path: &Path) -> Result<Self, ReadError> {
        if !path.is_dir() {
            return Self::read(path);
        }
        let files = recordings_in(path)?;
        if files.is_empty() {
            return Err(ReadError::NotReplayable {
                path: path.to_path_buf(),
                reason: "the folder holds no recording (recording.mcap, recording.1.mcap, ...)"
                    .into(),
            });
        }
        let logs = files
            .iter()
            .map(|f| Self::read(f))
            .collect::<Result<Vec<_>, _>>()?;
        Self::merge(path, logs)
    }

    /// Recordings of one run, in the order written, as one: each episode
    /// from the last file that holds it whole, else (not replayable) from
    /// the last that holds part of it. Files of another run are refused.
    fn merge(path: &Path, logs: Vec<ReplayLog>) -> Result<Self, ReadError> {
        let mut logs = logs.into_iter();
        let Some(mut merged) = logs.next() else {
            return Err(ReadError::NotReplayable {
                path: path.to_path_buf(),
                reason: "no recording to read".into(),
            });
        };
        let plan = parsed_plan(&merged)?;
        let mut cut = Vec::new();
        let mut note_cut = |log: &ReplayLog| {
            if let Some(why) = &log.cut_short {
                cut.push(format!("{}: {why}", log.path.display()));
            }
        };
        note_cut(&merged);
        for log in logs {
            if parsed_plan(&log)? != plan || log.descriptor != merged.descriptor {
                return Err(ReadError::NotReplayable {
                    path: log.path.clone(),
                    reason: format!(
                        "it records another run than {} (its plan or its descriptor differs)",
                        merged.path.display()
                    ),
                });
            }
            note_cut(&log);
            for (e, ep) in log.episodes {
                let whole_before = merged.episodes.get(&e).is_some_and(|p| p.complete);
                if ep.complete || !whole_before {
                    merged.episodes.insert(e, ep);
                }
            }
        }
        merged.path = path.to_path_buf();
        merged.cut_short = (!cut.is_empty()).then(|| cut.join("; "));
        Ok(merged)
    }
}

/// A recording's plan as JSON, to compare two files' plans by content.
fn parsed_plan(log: &ReplayLog) -> Result<serde_json::Value, ReadError> {
    serde_json::from_str(&log.plan).map_err(|e| ReadError::NotReplayable {
        path: log.path.clone(),
        reason: format!("its plan does not read: {e}"),
    })
}

impl EpisodeLog {
    /// What the episode lacks to be replayed, if anything. A restarted
    /// recorder opens its subscriptions one by one while the loop runs, so
    /// it can hear a cycle's view and miss its verdict: every cycle from 0
    /// to the last must have both, and every grasp sent its outcome.
    pub fn gap(&self) -> Option<String> {
        if !self.views.contains_key(&0) {
            return Some("no view of cycle 0 (it began before the file)".into());
        }
        let last = self.views.keys().chain(self.verdicts.keys()).max();
        for cycle in 0..=last.copied().unwrap_or(0) {
            match (
                self.views.contains_key(&cycle),
                self.verdicts.contains_key(&cycle),
            ) {
                (true, true) => {}
                (false, _) => return Some(format!("no view of cycle {cycle}")),
                (true, false) => return Some(format!("no verdict of cycle {cycle}")),
            }
        }
        let sent = self
            .executes
            .keys()
            .find(|k| !self.executions.contains_key(k));
        let heard = self
            .executions
            .keys()
            .find(|k| !self.executes.contains_key(k));
        match (sent, heard) {
            (Some((c, x)), _) => Some(format!("no outcome of execution {x} of cycle {c}")),
            (None, Some((c, x))) => Some(format!("no grasp sent for execution {x} of cycle {c}")),
            (None, None) => None,
        }
    }

    /// The episode in short: exploring cycles are those whose view is not a
    /// look after a failed grasp.
    pub fn outline(&self) -> EpisodeOutline {
        let exploring = |c: &u32| self.views.get(c).is_some_and(|v| !v.fresh);
        let verdicts = self.verdicts.values().filter(|v| exploring(&v.cycle));
        let moves = self.views.values().filter(|v| !v.fresh && v.at.cycle > 0);
        EpisodeOutline {
            qualities: verdicts.clone().map(|v| v.quality_deg).collect(),
            successes: verdicts.map(|v| v.success).collect(),
            asked: moves.clone().map(|v| v.asked).collect(),
            made: moves.map(|v| v.made).collect(),
            held: self.executions.values().map(|x| x.held).collect(),
        }
    }
}

/// The episode `at` belongs to, if `at` is of its kept attempt.
fn kept<'a>(episodes: &'a mut BTreeMap<u32, EpisodeLog>, at: &At) -> Option<&'a mut EpisodeLog> {
    episodes
        .get_mut(&at.episode)
        .filter(|ep| ep.attempt == at.attempt)
}

/// The part of a cycle record a replay compares.
#[derive(serde::Deserialize)]
struct VerdictRecord {
    #[serde(flatten)]
    at: At,
    success: bool,
    quality_deg: f64,
}

/// Every record on `topic`, parsed; the first that does not parse is the error.
fn records<T: DeserializeOwned>(rec: &Recording, topic: &str) -> Result<Vec<T>, ReadError> {
    let mut out = Vec::new();
    for (i, m) in rec.messages.iter().enumerate() {
        if m.topic != topic {
            continue;
        }
        let parsed = serde_json::from_slice(&m.data).map_err(|e| ReadError::NotReplayable {
            path: rec.path.clone(),
            reason: format!("message {i} on {topic}: {e}"),
        })?;
        out.push(parsed);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::records::PoseRecord;

    fn at(cycle: u32) -> At {
        At {
            episode: 1,
            cycle,
            attempt: 0,
            seed: 7,
        }
    }

    fn view(cycle: u32) -> CameraRecord {
        let pose = PoseRecord {
            position_m: [0.0; 3],
            orientation_xyzw: [0.0, 0.0, 0.0, 1.0],
        };
        CameraRecord {
            at: at(cycle),
            object_id: 0,
            replaced: 0,
            object_pose: pose,
            camera_pose: pose,
            view_rad: [0.0; 2],
            start_rad: [0.0; 2],
            asked: 0,
            made: 0,
            move_s: 0.0,
            fresh: false,
        }
    }

    /// An episode of `cycles` cycles, each with its view and verdict.
    fn whole(cycles: u32) -> EpisodeLog {
        let mut ep = EpisodeLog::default();
        for cycle in 0..cycles {
            ep.views.insert(cycle, view(cycle));
            let verdict = Verdict {
                cycle,
                success: cycle + 1 == cycles,
                quality_deg: 60.0,
            };
            ep.verdicts.insert(cycle, verdict);
        }
        ep
    }

    #[test]
    fn an_episode_with_every_view_and_verdict_has_no_gap() {
        assert_eq!(whole(1).gap(), None);
        assert_eq!(whole(3).gap(), None);
    }

    #[test]
    fn a_missing_first_view_verdict_or_middle_view_is_a_gap() {
        let mut late = whole(3);
        late.views.remove(&0);
        assert!(late.gap().unwrap().contains("cycle 0"), "{:?}", late.gap());
        // What a restarted recorder heard: view 0, not its verdict.
        let mut deaf = whole(2);
        deaf.verdicts.remove(&0);
        assert_eq!(deaf.gap().as_deref(), Some("no verdict of cycle 0"));
        let mut holed = whole(3);
        holed.views.remove(&1);
        assert_eq!(holed.gap().as_deref(), Some("no view of cycle 1"));
        // A verdict past the last view is a view missing too.
        let mut ahead = whole(2);
        ahead.views.remove(&1);
        assert_eq!(ahead.gap().as_deref(), Some("no view of cycle 1"));
    }

    #[test]
    fn a_grasp_sent_without_its_outcome_is_a_gap() {
        let mut ep = whole(2);
        let sent = ExecuteRecord {
            at: at(1),
            execution: 0,
            gripper_pose: ep.views[&0].camera_pose,
            width_m: 0.05,
        };
        ep.executes.insert((1, 0), sent);
        let gap = ep.gap().unwrap();
        assert!(gap.contains("execution 0 of cycle 1"), "{gap}");
    }
}
