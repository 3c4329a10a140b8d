//! What a run was asked to do, stored in its folder (run.json) so that
//! `--resume` continues the same plan from any directory.

use crate::error::write_json;
use crate::SupervisorError;
use std::path::{Path, PathBuf};
use vantage_runtime::descriptor::{self, ClockMode, Descriptor};

/// Where the launch descriptor comes from; run.json stores it as
/// `builtin:NAME` or the file's absolute path.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PlanSource {
    /// One of the descriptors built into the binary, by name.
    Builtin(&'static str),
    /// A descriptor file (stored absolute).
    File(PathBuf),
}

impl PlanSource {
    /// The file given on the command line, else the built-in descriptor `builtin`.
    pub fn named(
        path: Option<&Path>,
        builtin: &'static str,
    ) -> Result<PlanSource, SupervisorError> {
        match path {
            Some(p) => PlanSource::file(p),
            None => Ok(PlanSource::Builtin(builtin)),
        }
    }

    /// A file, made absolute against the current directory.
    pub fn file(path: &Path) -> Result<PlanSource, SupervisorError> {
        let abs = std::path::absolute(path).map_err(SupervisorError::file(path))?;
        Ok(PlanSource::File(abs))
    }

    /// Reads and checks the descriptor.
    pub fn load(&self) -> Result<Descriptor, SupervisorError> {
        let text = self.text()?;
        let desc = descriptor::parse(&self.shown(), &text, &vantage_shells::catalog())?;
        // What each actor would refuse when it starts, refused before any starts.
        for a in &desc.actors {
            let Some(kind) = vantage_shells::ActorKind::from_name(&a.kind) else {
                continue;
            };
            kind.check(&a.params)
                .map_err(|e| descriptor::DescriptorError {
                    file: self.shown(),
                    line: 0,
                    message: format!("[actors.{}.params]: {e}", a.name),
                })?;
        }
        Ok(desc)
    }

    /// The descriptor's text.
    pub fn text(&self) -> Result<String, SupervisorError> {
        match self {
            PlanSource::Builtin(name) => vantage_shells::builtin_descriptor(name)
                .map(str::to_string)
                .ok_or_else(|| SupervisorError::NoBuiltinDescriptor(name.to_string())),
            PlanSource::File(path) if std::fs::metadata(path).is_ok_and(|m| !m.is_file()) => {
                Err(SupervisorError::Descriptor(descriptor::DescriptorError {
                    file: path.clone(),
                    line: 0,
                    message: "cannot read the descriptor: not a regular file".into(),
                }))
            }
            PlanSource::File(path) => std::fs::read_to_string(path).map_err(|e| {
                SupervisorError::Descriptor(descriptor::DescriptorError {
                    file: path.clone(),
                    line: 0,
                    message: format!("cannot read the descriptor: {e}"),
                })
            }),
        }
    }

    /// The descriptor's name in messages and in run.json.
    pub fn shown(&self) -> PathBuf {
        match self {
            PlanSource::Builtin(name) => PathBuf::from(format!("(built-in) launch/{name}.toml")),
            PlanSource::File(path) => path.clone(),
        }
    }
}

impl From<PlanSource> for String {
    fn from(source: PlanSource) -> String {
        match source {
            PlanSource::Builtin(name) => format!("builtin:{name}"),
            PlanSource::File(path) => path.display().to_string(),
        }
    }
}

// By hand rather than `#[serde(try_from)]`: the derive would tie the
// `&'static str` of `Builtin` to the deserializer's lifetime.
impl serde::Serialize for PlanSource {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&String::from(self.clone()))
    }
}

impl<'de> serde::Deserialize<'de> for PlanSource {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        PlanSource::try_from(s).map_err(serde::de::Error::custom)
    }
}

impl TryFrom<String> for PlanSource {
    type Error = String;

    fn try_from(s: String) -> Result<PlanSource, String> {
        match s.strip_prefix("builtin:") {
            Some(name) => vantage_shells::BUILTIN_DESCRIPTORS
                .iter()
                .find(|(n, _)| *n == name)
                .map(|(n, _)| PlanSource::Builtin(n))
                .ok_or_else(|| format!("no built-in descriptor `{name}`")),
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

impl From<ClockMode> for Clock {
    fn from(mode: ClockMode) -> Clock {
        match mode {
            ClockMode::Realtime => Clock::Realtime,
            ClockMode::Lockstep => Clock::Lockstep,
        }
    }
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

/// A run's plan, stored as run.json.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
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
    /// How the policy actor chooses (its `method` parameter).
    #[serde(default)]
    pub method: String,
    /// FNV-1a digest of the descriptor's text, so a resumed run notices a
    /// descriptor file that changed under it (empty in older run folders).
    #[serde(default)]
    pub descriptor_digest: String,
    /// Whether each episode's grasp is executed (false in run folders from
    /// before execution, which continue as they began).
    #[serde(default)]
    pub execute: bool,
    /// With execution: whether a hard episode explores on past its good
    /// grasp until the planner expects a grasp to hold (false in run
    /// folders from before this rule, which continue as they began).
    #[serde(default)]
    pub explore_for_hold: bool,
    /// What the run records into its folder's recording.mcap (None: no
    /// recording; also run folders from before recordings).
    #[serde(default)]
    pub record: Option<RecordPlan>,
}

/// What a run records (docs/visualise.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct RecordPlan {
    /// Every n-th valid point of each raw depth cloud (0: no raw clouds).
    pub raw_stride: usize,
}

/// A 64-bit FNV-1a digest in hex: enough to notice an edited descriptor.
pub fn digest(text: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h = (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

impl Plan {
    /// Planned episode `i`: (object index, trial index, trial seed), the
    /// same trial `vantage eval` runs as (object, trial).
    pub fn episode(&self, i: usize) -> (usize, usize, u64) {
        let o = i % self.objects.len();
        let t = i / self.objects.len();
        (o, t, vantage_episode::trial_seed(self.seed, o, t))
    }

    /// The most episodes one run plans (their indices are held in memory).
    pub const MAX_EPISODES: usize = 10_000_000;

    /// Checks the plan's numbers, whether they came from the command line
    /// or from a run.json.
    pub fn check(&self) -> Result<(), SupervisorError> {
        let bad = |field, value: String, allowed| {
            Err(SupervisorError::BadPlan {
                field,
                value,
                allowed,
            })
        };
        if self.objects.is_empty() {
            return bad("objects", "[]".into(), "name at least one object");
        }
        if !(1..=Self::MAX_EPISODES).contains(&self.episodes) {
            return bad("episodes", self.episodes.to_string(), "use 1 to 10000000");
        }
        if !(1..=20).contains(&self.max_steps) {
            return bad("max_steps", self.max_steps.to_string(), "use 1 to 20");
        }
        Ok(())
    }

    /// The fields in which `other` differs from this plan, by name.
    pub fn differences(&self, other: &Plan) -> Vec<&'static str> {
        let fields = [
            ("launch", self.launch != other.launch),
            ("objects", self.objects != other.objects),
            ("episodes", self.episodes != other.episodes),
            ("seed", self.seed != other.seed),
            ("clock", self.clock != other.clock),
            ("chaos", self.chaos != other.chaos),
            ("max_steps", self.max_steps != other.max_steps),
            ("method", self.method != other.method),
            ("execute", self.execute != other.execute),
            (
                "explore_for_hold",
                self.explore_for_hold != other.explore_for_hold,
            ),
            (
                "descriptor",
                self.descriptor_digest != other.descriptor_digest,
            ),
        ];
        fields
            .into_iter()
            .filter(|(_, d)| *d)
            .map(|(f, _)| f)
            .collect()
    }

    /// Writes run.json into `dir` atomically: a temporary file, synced,
    /// renamed over the old one, so a full disk or a kill never leaves a
    /// partial run.json.
    pub fn save(&self, dir: &Path) -> Result<(), SupervisorError> {
        let (tmp, path) = (dir.join("run.json.tmp"), dir.join("run.json"));
        let written = write_json(&tmp, self).and_then(|()| {
            let sync = |p: &Path| std::fs::File::open(p).and_then(|f| f.sync_all());
            sync(&tmp)
                .and_then(|()| std::fs::rename(&tmp, &path))
                .and_then(|()| sync(dir))
                .map_err(SupervisorError::file(&path))
        });
        if written.is_err() {
            std::fs::remove_file(&tmp).ok();
        }
        written
    }

    /// Reads run.json from run folder `dir`.
    pub fn load(dir: &Path) -> Result<Plan, SupervisorError> {
        let path = dir.join("run.json");
        let text =
            std::fs::read_to_string(&path).map_err(|source| SupervisorError::NotRunFolder {
                dir: dir.to_path_buf(),
                source,
            })?;
        serde_json::from_str(&text).map_err(|e| SupervisorError::Parse {
            path,
            line: e.line(),
            message: e.to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_json_round_trips_and_names_its_descriptor_and_clock_as_written() {
        let dir = std::env::temp_dir().join(format!("vantage-plan-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut plan = Plan {
            launch: PlanSource::Builtin("default"),
            objects: vec!["drill".into()],
            episodes: 3,
            seed: 7,
            clock: Clock::Lockstep,
            chaos: Some("kill=each,every=1s".into()),
            max_steps: 5,
            method: "policy".into(),
            descriptor_digest: digest("x"),
            execute: true,
            explore_for_hold: false,
            record: None,
        };
        plan.save(&dir).unwrap();
        let text = std::fs::read_to_string(dir.join("run.json")).unwrap();
        assert!(text.contains("\"launch\": \"builtin:default\""), "{text}");
        assert!(text.contains("\"clock\": \"lockstep\""), "{text}");
        assert_eq!(Plan::load(&dir).unwrap(), plan);
        plan.launch = PlanSource::file(Path::new("some/where.toml")).unwrap();
        plan.save(&dir).unwrap();
        let back = Plan::load(&dir).unwrap();
        assert!(matches!(&back.launch, PlanSource::File(p) if p.is_absolute()));
        assert_eq!(back, plan);
        std::fs::write(
            dir.join("run.json"),
            text.replace("builtin:default", "builtin:nope"),
        )
        .unwrap();
        let e = Plan::load(&dir).unwrap_err().to_string();
        assert!(
            e.contains("run.json:") && e.contains("no built-in descriptor `nope`"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn differences_name_every_field_that_changed() {
        let a = Plan {
            launch: PlanSource::Builtin("default"),
            objects: vec!["drill".into()],
            episodes: 3,
            seed: 7,
            clock: Clock::Lockstep,
            chaos: None,
            max_steps: 5,
            method: "policy".into(),
            descriptor_digest: digest("a"),
            execute: true,
            explore_for_hold: false,
            record: None,
        };
        assert!(a.differences(&a.clone()).is_empty());
        let b = Plan {
            seed: 8,
            descriptor_digest: digest("b"),
            execute: false,
            explore_for_hold: false,
            ..a.clone()
        };
        assert_eq!(a.differences(&b), ["seed", "execute", "descriptor"]);
        assert_ne!(digest("a"), digest("b"));
    }
}
