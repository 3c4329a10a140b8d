//! The journal: one JSON line per finished episode, flushed and synced as it
//! is written, so a killed run loses at most the episode in flight.

use crate::machine::Outcome;
use crate::plan::Plan;
use crate::SupervisorError;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// One finished episode, as the journal records it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunEpisode {
    /// Index in the run's plan.
    pub index: usize,
    /// The object's name.
    pub object: String,
    /// The trial's seed.
    pub seed: u64,
    /// How directions were chosen.
    pub method: String,
    /// The initial view had no good grasp.
    pub hard: bool,
    /// Moves until a good grasp; None when none came.
    pub success_after: Option<usize>,
    /// Best quality after the initial view and after each move, degrees.
    pub qualities: Vec<f32>,
    /// Directions asked for.
    pub asked: Vec<String>,
    /// Directions made.
    pub made: Vec<String>,
    /// The initial view (theta, phi), radians.
    pub initial_view: [f64; 2],
    /// Attempts it took (1 without faults).
    pub attempts: u32,
    /// Wall-clock time of the episode.
    pub elapsed_s: f64,
    /// Why the episode ended without the loop's verdict (no table plane,
    /// no object in the first view); absent for a normal end.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failure: Option<String>,
    /// The found grasp's execution; absent when none was found or the run
    /// does not execute.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub execution: Option<crate::machine::ExecutionRecord>,
    /// Moves made when the grasp was executed, for a hard episode that
    /// explored on past its good grasp for a hold (as `vantage eval --execute` records).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub executed_after: Option<usize>,
}

impl RunEpisode {
    /// The record of an outcome.
    pub fn new(
        spec: &crate::machine::EpisodeSpec,
        method: &str,
        o: Outcome,
        elapsed_s: f64,
    ) -> Self {
        let names =
            |v: &[vantage_schemas::Direction]| v.iter().map(|d| d.name().to_string()).collect();
        RunEpisode {
            index: spec.index,
            object: spec.object.clone(),
            seed: spec.seed,
            method: method.to_string(),
            hard: o.hard,
            success_after: o.success_after,
            qualities: o.qualities,
            asked: names(&o.asked),
            made: names(&o.made),
            initial_view: spec.start,
            attempts: o.attempts,
            elapsed_s,
            failure: o.failure,
            execution: o.execution,
            executed_after: o.executed_after,
        }
    }
}

/// What a run folder's journal already holds.
#[derive(Debug, Default)]
pub struct Recorded {
    /// Finished episodes by plan index.
    pub done: BTreeMap<usize, RunEpisode>,
    /// Bytes of the file that hold whole records; a torn tail beyond is cut
    /// before anything is appended.
    pub keep: u64,
    /// The last record is whole but lacks its newline (the run was killed
    /// between the two writes); one is added before appending.
    pub unterminated: bool,
}

/// The journal of a run folder, open for appending.
pub struct Journal {
    path: PathBuf,
    file: std::fs::File,
}

impl Journal {
    /// The journal's file in a run folder.
    pub fn path_in(dir: &Path) -> PathBuf {
        dir.join("episodes.jsonl")
    }

    /// Opens (creating if needed) the journal of run folder `dir`, cut back
    /// to the whole records of `recorded`.
    pub fn open(dir: &Path, recorded: &Recorded) -> Result<Journal, SupervisorError> {
        let path = Self::path_in(dir);
        let mut file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(SupervisorError::file(&path))?;
        let len = file.metadata().map_err(SupervisorError::file(&path))?.len();
        if len > recorded.keep {
            eprintln!(
                "{}: cutting a torn last record ({} bytes) before appending",
                path.display(),
                len - recorded.keep
            );
            file.set_len(recorded.keep)
                .map_err(SupervisorError::file(&path))?;
        }
        if recorded.unterminated {
            file.write_all(b"\n")
                .map_err(SupervisorError::file(&path))?;
        }
        Ok(Journal { path, file })
    }

    /// Appends one episode, flushed and synced before it returns.
    pub fn append(&mut self, e: &RunEpisode) -> Result<(), SupervisorError> {
        let line = serde_json::to_string(e).map_err(|e| SupervisorError::File {
            path: self.path.clone(),
            source: std::io::Error::other(e),
        })?;
        // One write per record, so a kill tears at most this line.
        self.file
            .write_all(format!("{line}\n").as_bytes())
            .and_then(|_| self.file.flush())
            .and_then(|_| self.file.sync_data())
            .map_err(SupervisorError::file(&self.path))
    }
}

/// Reads a journal against its plan. Every newline-terminated line must be
/// a whole record of an episode in the plan (its object and seed as the plan
/// says), each episode at most once; only the bytes after the last newline
/// may be torn (a kill or a full disk mid-write), and those are cut.
pub fn read(path: &Path, plan: &Plan) -> Result<Recorded, SupervisorError> {
    let mut recorded = Recorded::default();
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(recorded),
        Err(e) => return Err(SupervisorError::file(path)(e)),
    };
    let bad = |line: usize, message: String| SupervisorError::Parse {
        path: path.to_path_buf(),
        line,
        message,
    };
    let mut lines: Vec<&[u8]> = bytes.split(|&b| b == b'\n').collect();
    // What follows the last newline: empty, a whole unterminated record, or torn.
    let tail = lines.pop().unwrap_or_default();
    let mut first_line = BTreeMap::new();
    let mut add = |n: usize, e: RunEpisode| -> Result<(), SupervisorError> {
        check_in_plan(&e, plan).map_err(|m| bad(n, m))?;
        if let Some(earlier) = first_line.insert(e.index, n) {
            return Err(bad(
                n,
                format!("episode {} is already recorded on line {earlier}", e.index),
            ));
        }
        recorded.done.insert(e.index, e);
        Ok(())
    };
    for (k, line) in lines.iter().enumerate() {
        let e = serde_json::from_slice::<RunEpisode>(line)
            .map_err(|e| bad(k + 1, format!("not a whole episode record: {e}")))?;
        add(k + 1, e)?;
    }
    recorded.keep = (bytes.len() - tail.len()) as u64;
    if !tail.is_empty() {
        match serde_json::from_slice::<RunEpisode>(tail) {
            Ok(e) => {
                add(lines.len() + 1, e)?;
                recorded.keep = bytes.len() as u64;
                recorded.unterminated = true;
            }
            Err(_) => eprintln!(
                "{}:{}: the last record is torn; it will be cut and its episode run again",
                path.display(),
                lines.len() + 1
            ),
        }
    }
    Ok(recorded)
}

/// Why a record does not belong to the plan, if it does not.
fn check_in_plan(e: &RunEpisode, plan: &Plan) -> Result<(), String> {
    if e.index >= plan.episodes {
        return Err(format!(
            "episode index {} is outside the plan's 0 to {}",
            e.index,
            plan.episodes.saturating_sub(1)
        ));
    }
    let (o, _, seed) = plan.episode(e.index);
    if e.object != plan.objects[o] || e.seed != seed {
        return Err(format!(
            "episode {} is `{}` with seed {}, but the plan has `{}` with seed {seed}",
            e.index, e.object, e.seed, plan.objects[o]
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn episode(index: usize, plan: &Plan) -> RunEpisode {
        RunEpisode {
            index,
            object: "drill".into(),
            seed: plan.episode(index).2,
            method: "policy".into(),
            hard: true,
            success_after: Some(2),
            qualities: vec![100.0, 120.0, 155.5],
            asked: vec!["N".into(), "W".into()],
            made: vec!["N".into(), "W".into()],
            initial_view: [0.1, 0.2],
            attempts: 1,
            elapsed_s: 1.5,
            failure: None,
            execution: Some(crate::machine::ExecutionRecord {
                held: true,
                attempts: vec![crate::machine::ExecutedGrasp {
                    failure: None,
                    reason: "lifted and held".into(),
                    margin: 2.5,
                    looked_again: false,
                    lift_m: 0.1,
                }],
                stopped: None,
            }),
            executed_after: Some(2),
        }
    }

    fn plan() -> Plan {
        Plan {
            launch: crate::PlanSource::Builtin("default"),
            objects: vec!["drill".into()],
            episodes: 3,
            seed: 0,
            clock: crate::plan::Clock::Lockstep,
            chaos: None,
            max_steps: 5,
            method: "policy".into(),
            descriptor_digest: String::new(),
            execute: true,
            explore_for_hold: false,
            record: None,
        }
    }

    fn folder(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("vantage-journal-{name}-{}", std::process::id()));
        std::fs::remove_dir_all(&dir).ok();
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn a_torn_tail_is_cut_before_appending_and_the_journal_reads_back_whole() {
        let (dir, plan) = (folder("torn"), plan());
        let path = Journal::path_in(&dir);
        let mut j = Journal::open(&dir, &Recorded::default()).unwrap();
        j.append(&episode(0, &plan)).unwrap();
        drop(j);
        // A kill mid-write leaves half a record.
        let mut f = std::fs::OpenOptions::new()
            .append(true)
            .open(&path)
            .unwrap();
        f.write_all(b"{\"index\": 1, \"obj").unwrap();
        let recorded = read(&path, &plan).unwrap();
        assert_eq!(recorded.done.len(), 1);
        let mut j = Journal::open(&dir, &recorded).unwrap();
        j.append(&episode(1, &plan)).unwrap();
        let again = read(&path, &plan).unwrap();
        assert_eq!(again.done.get(&1), Some(&episode(1, &plan)));
        assert_eq!(again.keep, std::fs::metadata(&path).unwrap().len());
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_whole_record_without_its_newline_is_kept_and_terminated() {
        let (dir, plan) = (folder("nl"), plan());
        let path = Journal::path_in(&dir);
        let line = serde_json::to_string(&episode(0, &plan)).unwrap();
        std::fs::write(&path, line).unwrap();
        let recorded = read(&path, &plan).unwrap();
        assert!(recorded.unterminated && recorded.done.contains_key(&0));
        let mut j = Journal::open(&dir, &recorded).unwrap();
        j.append(&episode(2, &plan)).unwrap();
        assert_eq!(read(&path, &plan).unwrap().done.len(), 2);
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn bad_duplicate_and_foreign_lines_are_refused_with_their_line() {
        let (dir, plan) = (folder("bad"), plan());
        let path = Journal::path_in(&dir);
        let line = |e: &RunEpisode| serde_json::to_string(e).unwrap() + "\n";
        let cases = [
            (
                line(&episode(0, &plan)).replace("\"seed\":", "\"seed\":\"x\",\"s\":"),
                "episodes.jsonl:1: not a whole",
            ),
            ("garbage\n".to_string(), "not a whole episode record"),
            (
                line(&episode(0, &plan)) + &line(&episode(0, &plan)),
                "already recorded on line 1",
            ),
            (
                line(&RunEpisode {
                    index: 7,
                    ..episode(0, &plan)
                }),
                "outside the plan's 0 to 2",
            ),
            (
                line(&RunEpisode {
                    seed: 1,
                    ..episode(0, &plan)
                }),
                "but the plan has `drill`",
            ),
        ];
        for (text, says) in cases {
            std::fs::write(&path, &text).unwrap();
            let e = read(&path, &plan).unwrap_err().to_string();
            assert!(
                e.contains(says) && e.contains("episodes.jsonl:"),
                "{text}: {e}"
            );
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}
