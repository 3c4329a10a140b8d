//! The journal: one JSON line per finished episode, flushed and synced as it
//! is written, so a killed run loses at most the episode in flight.

use crate::machine::Outcome;
use crate::SupervisorError;
use std::collections::BTreeMap;
use std::io::{BufRead, Write};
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
        }
    }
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

    /// Opens (creating if needed) the journal of run folder `dir`.
    pub fn open(dir: &Path) -> Result<Journal, SupervisorError> {
        let path = Self::path_in(dir);
        let file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(SupervisorError::file(&path))?;
        Ok(Journal { path, file })
    }

    /// Appends one episode, flushed and synced before it returns.
    pub fn append(&mut self, e: &RunEpisode) -> Result<(), SupervisorError> {
        let line = serde_json::to_string(e).map_err(|e| SupervisorError::File {
            path: self.path.clone(),
            source: std::io::Error::other(e),
        })?;
        writeln!(self.file, "{line}")
            .and_then(|_| self.file.flush())
            .and_then(|_| self.file.sync_data())
            .map_err(SupervisorError::file(&self.path))
    }
}

/// Finished episodes of a journal by index; a torn last line (the run was
/// killed while writing) is ignored, any other bad line is an error.
pub fn read(path: &Path) -> Result<BTreeMap<usize, RunEpisode>, SupervisorError> {
    let mut done = BTreeMap::new();
    let Ok(file) = std::fs::File::open(path) else {
        return Ok(done);
    };
    let lines: Vec<String> = std::io::BufReader::new(file)
        .lines()
        .collect::<Result<_, _>>()
        .map_err(SupervisorError::file(path))?;
    for (n, line) in lines.iter().enumerate() {
        match serde_json::from_str::<RunEpisode>(line) {
            Ok(e) => {
                done.insert(e.index, e);
            }
            Err(_) if n + 1 == lines.len() => {
                eprintln!("{}:{}: ignoring a torn last line", path.display(), n + 1);
            }
            Err(e) => {
                return Err(SupervisorError::Parse {
                    path: path.to_path_buf(),
                    line: n + 1,
                    message: e.to_string(),
                })
            }
        }
    }
    Ok(done)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn episode(index: usize) -> RunEpisode {
        RunEpisode {
            index,
            object: "drill".into(),
            seed: 9,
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
        }
    }

    #[test]
    fn episodes_read_back_equal_and_a_torn_last_line_is_ignored_but_not_another() {
        let dir = std::env::temp_dir().join(format!("vantage-journal-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = Journal::path_in(&dir);
        std::fs::remove_file(&path).ok();
        let mut j = Journal::open(&dir).unwrap();
        j.append(&episode(0)).unwrap();
        j.append(&episode(1)).unwrap();
        let done = read(&path).unwrap();
        assert_eq!(done.get(&1), Some(&episode(1)));
        std::fs::OpenOptions::new()
            .append(true)
            .open(&path)
            .unwrap()
            .write_all(b"{\"index\": 2, \"obj")
            .unwrap();
        assert_eq!(read(&path).unwrap().len(), 2);
        let text = std::fs::read_to_string(&path).unwrap();
        std::fs::write(&path, format!("garbage\n{text}")).unwrap();
        let e = read(&path).unwrap_err().to_string();
        assert!(e.contains("episodes.jsonl:1:"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
