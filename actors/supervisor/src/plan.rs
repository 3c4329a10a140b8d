//! What a run was asked to do, stored in its folder (run.json) so that
//! `--resume` continues the same plan from any directory.

use crate::SupervisorError;
use std::path::{Path, PathBuf};
use vantage_runtime::descriptor::{self, Descriptor};

/// Where the launch descriptor comes from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PlanSource {
    /// One of the descriptors built into the binary, by name.
    Builtin(&'static str),
    /// A descriptor file (stored absolute).
    File(PathBuf),
}

impl PlanSource {
    /// A file, made absolute against the current directory.
    pub fn file(path: &Path) -> Result<PlanSource, SupervisorError> {
        let abs = std::path::absolute(path).map_err(SupervisorError::file(path))?;
        Ok(PlanSource::File(abs))
    }

    /// Reads and checks the descriptor.
    pub fn load(&self) -> Result<Descriptor, SupervisorError> {
        let catalog = vantage_shells::catalog();
        Ok(match self {
            PlanSource::Builtin(name) => {
                let text = vantage_shells::builtin_descriptor(name).ok_or_else(|| {
                    SupervisorError::Plan(format!("no built-in descriptor `{name}`"))
                })?;
                descriptor::parse(&self.shown(), text, &catalog)?
            }
            PlanSource::File(path) => descriptor::load(path, &catalog)?,
        })
    }

    /// The descriptor's name in messages and in run.json.
    pub fn shown(&self) -> PathBuf {
        match self {
            PlanSource::Builtin(name) => PathBuf::from(format!("(built-in) launch/{name}.toml")),
            PlanSource::File(path) => path.clone(),
        }
    }

    fn to_record(&self) -> String {
        match self {
            PlanSource::Builtin(name) => format!("builtin:{name}"),
            PlanSource::File(path) => path.display().to_string(),
        }
    }

    fn from_record(s: &str) -> Result<PlanSource, SupervisorError> {
        match s.strip_prefix("builtin:") {
            Some(name) => vantage_shells::BUILTIN_DESCRIPTORS
                .iter()
                .find(|(n, _)| *n == name)
                .map(|(n, _)| PlanSource::Builtin(n))
                .ok_or_else(|| {
                    SupervisorError::Plan(format!("run.json: no built-in descriptor `{name}`"))
                }),
            None => Ok(PlanSource::File(PathBuf::from(s))),
        }
    }
}

/// How time advances in the closed loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Clock {
    /// The arm is driven with physics paced by the wall clock.
    Realtime,
    /// The camera is placed; deterministic, equal to `vantage eval`.
    Lockstep,
}

impl Clock {
    /// Its name, as the CLI and run.json spell it.
    pub fn name(self) -> &'static str {
        match self {
            Clock::Realtime => "realtime",
            Clock::Lockstep => "lockstep",
        }
    }
}

/// A run's plan.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The launch descriptor.
    pub launch: PlanSource,
    /// Built-in object names, in order.
    pub objects: Vec<String>,
    /// Episodes: episode i is trial i / objects of object i % objects.
    pub episodes: usize,
    /// The run's seed (trial seeds derive from it as `vantage eval`'s do).
    pub seed: u64,
    /// Realtime or lockstep.
    pub clock: Clock,
    /// The chaos spec, if any.
    pub chaos: Option<String>,
    /// Moves per episode.
    pub max_steps: usize,
}

/// run.json as stored.
#[derive(serde::Serialize, serde::Deserialize)]
struct PlanRecord {
    launch: String,
    objects: Vec<String>,
    episodes: usize,
    seed: u64,
    clock: Clock,
    chaos: Option<String>,
    max_steps: usize,
}

impl Plan {
    /// Planned episode `i`: (object index, trial index, trial seed), the
    /// same trial `vantage eval` runs as (object, trial).
    pub fn episode(&self, i: usize) -> (usize, usize, u64) {
        let o = i % self.objects.len();
        let t = i / self.objects.len();
        (o, t, vantage_episode::trial_seed(self.seed, o, t))
    }

    /// Writes run.json into `dir`.
    pub fn save(&self, dir: &Path) -> Result<(), SupervisorError> {
        let record = PlanRecord {
            launch: self.launch.to_record(),
            objects: self.objects.clone(),
            episodes: self.episodes,
            seed: self.seed,
            clock: self.clock,
            chaos: self.chaos.clone(),
            max_steps: self.max_steps,
        };
        let path = dir.join("run.json");
        let text = serde_json::to_string_pretty(&record).map_err(|e| SupervisorError::File {
            path: path.clone(),
            source: std::io::Error::other(e),
        })?;
        std::fs::write(&path, text).map_err(SupervisorError::file(&path))
    }

    /// Reads run.json from run folder `dir`.
    pub fn load(dir: &Path) -> Result<Plan, SupervisorError> {
        let path = dir.join("run.json");
        let text = std::fs::read_to_string(&path).map_err(|e| {
            SupervisorError::Plan(format!(
                "--resume {}: {e} (is it a run folder?)",
                dir.display()
            ))
        })?;
        let r: PlanRecord = serde_json::from_str(&text).map_err(|e| SupervisorError::Journal {
            path: path.clone(),
            line: e.line(),
            message: e.to_string(),
        })?;
        Ok(Plan {
            launch: PlanSource::from_record(&r.launch)?,
            objects: r.objects,
            episodes: r.episodes,
            seed: r.seed,
            clock: r.clock,
            chaos: r.chaos,
            max_steps: r.max_steps,
        })
    }
}
