//! What can stop a run.

use std::path::PathBuf;

/// Why a run could not start or could not go on. Finished episodes are in
/// the journal whatever happened.
#[derive(Debug, thiserror::Error)]
pub enum SupervisorError {
    /// A dataflow across hosts could not start or go on: the message names
    /// the host and what failed.
    #[error("{0}")]
    Hosts(String),
    /// Another host was not heard from for too long.
    #[error("host `{host}` not heard from for {silent_s:.1} s: the run stops (its actors: {actors}); the finished episodes are in the journal")]
    HostLost {
        /// The host.
        host: String,
        /// How long it had been silent.
        silent_s: f64,
        /// Its actors.
        actors: String,
    },
    /// A recording to replay could not be read, or lacks what replay needs.
    #[error(transparent)]
    Recording(#[from] vantage_recording::ReadError),
    /// A `--set ACTOR.PARAM=VALUE` of a replay that cannot be applied.
    #[error("--set {arg}: {reason}")]
    Set {
        /// The argument as given.
        arg: String,
        /// Why it cannot be applied.
        reason: String,
    },
    /// An external actor's role that is no part of the closed loop.
    #[error("actor `{actor}`: role `{role}` is not a part of the closed loop ({known})")]
    BadRole {
        /// The actor.
        actor: String,
        /// Its role.
        role: String,
        /// The parts there are.
        known: String,
    },
    /// A replay's --out that holds something else.
    #[error("--out {}: {reason}; choose another folder", dir.display())]
    ReplayFolder {
        /// The folder.
        dir: PathBuf,
        /// What it holds.
        reason: String,
    },
    /// SIGINT or SIGTERM during a replay.
    #[error("interrupted: the finished episodes are in {}'s journal; the same `vantage replay` with `--out {}` goes on from there", dir.display(), dir.display())]
    ReplayInterrupted {
        /// The replay's folder.
        dir: PathBuf,
    },
    /// `vantage run` drives built-in objects only.
    #[error("object `{0}`: `vantage run` takes built-in objects (`vantage objects`); meshes work in `vantage eval`")]
    NotBuiltinObject(String),
    /// No built-in descriptor has this name.
    #[error("no built-in descriptor `{0}` (built in: default, chaos, probe)")]
    NoBuiltinDescriptor(String),
    /// The descriptor lacks an actor the closed loop needs, or has two.
    #[error("{}: the closed loop needs exactly one actor of kind `{kind}`, the descriptor has {count}", descriptor.display())]
    NotClosedLoop {
        /// The descriptor.
        descriptor: PathBuf,
        /// The kind.
        kind: &'static str,
        /// How many actors of that kind the descriptor has.
        count: usize,
    },
    /// A run into (or a resume of) a folder of `vantage eval` results.
    #[error("{} {}: it holds `vantage eval` results, not a run (choose another folder)", if *resuming { "--resume" } else { "--out" }, dir.display())]
    EvalFolder {
        /// The folder given.
        dir: PathBuf,
        /// Whether it was given to `--resume`.
        resuming: bool,
    },
    /// `--resume` of a folder without run.json.
    #[error("--resume {}: {source} (is it a run folder?)", dir.display())]
    NotRunFolder {
        /// The folder given.
        dir: PathBuf,
        /// Why run.json could not be read.
        source: std::io::Error,
    },
    /// The run folder holds another plan than the one asked for.
    #[error("{}: this folder holds a run with a different {fields} (see its run.json); choose another --out, or --resume it as it was planned", dir.display())]
    PlanMismatch {
        /// The run folder.
        dir: PathBuf,
        /// The fields that differ, comma-separated.
        fields: String,
    },
    /// The descriptor file of a run being resumed changed since it began.
    #[error("--resume {}: the descriptor {} changed since the run began, so the rest of the run would not be the run it started as; restore the file, or start a new run with --out", dir.display(), descriptor.display())]
    DescriptorChanged {
        /// The run folder.
        dir: PathBuf,
        /// The descriptor.
        descriptor: PathBuf,
    },
    /// A plan (from the command line or a run.json) that cannot be run.
    #[error("plan: {field} = {value}: {allowed}")]
    BadPlan {
        /// The plan's field.
        field: &'static str,
        /// Its value.
        value: String,
        /// What it may be.
        allowed: &'static str,
    },
    /// Another run owns the folder.
    #[error("{}: in use by another run (process {}); wait for it or choose another --out", dir.display(), if holder.is_empty() { "starting" } else { holder.as_str() })]
    Locked {
        /// The run folder.
        dir: PathBuf,
        /// The pid the lock file names.
        holder: String,
    },
    /// The running executable, which the launcher starts actors from, cannot be found.
    #[error("cannot find the vantage executable: {0}")]
    Executable(#[source] std::io::Error),
    /// The descriptor's policy file cannot be used with its encoder.
    #[error(transparent)]
    Policy(#[from] vantage_episode::PolicyError),
    /// An actor's parameters do not form its configuration.
    #[error(transparent)]
    Shell(#[from] vantage_shells::ShellError),
    /// The chaos clause is not usable.
    #[error(transparent)]
    Chaos(#[from] crate::chaos::ChaosError),
    /// The launch descriptor is invalid.
    #[error(transparent)]
    Descriptor(#[from] vantage_runtime::descriptor::DescriptorError),
    /// The dataflow could not be launched.
    #[error(transparent)]
    Launch(#[from] vantage_runtime::launcher::LaunchError),
    /// A port of the supervisor failed.
    #[error(transparent)]
    Port(#[from] vantage_runtime::port::PortError),
    /// The supervisor's iceoryx2 node could not be created.
    #[error(transparent)]
    Iox(#[from] vantage_runtime::iox::IoxError),
    /// Waiting on the ports failed.
    #[error("waiting for the actors' messages: {0}")]
    Wait(#[source] vantage_runtime::iox::IoxError),
    /// A file of the run folder could not be read or written.
    #[error("{path}: {source}")]
    File {
        /// The file.
        path: PathBuf,
        /// What failed.
        source: std::io::Error,
    },
    /// A line of a run folder's file (journal, run.json) cannot be read.
    #[error("{path}:{line}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// What is wrong with it.
        message: String,
    },
    /// An actor is dead for good.
    #[error(
        "actor `{actor}` {reason}: the run cannot go on (finished episodes are in the journal)"
    )]
    GaveUp {
        /// The actor's name.
        actor: String,
        /// Why it is not restarted.
        reason: String,
    },
    /// One episode could not be finished in the attempts allowed.
    #[error("{0} (finished episodes are in the journal; continue with --resume)")]
    Episode(String),
    /// SIGINT or SIGTERM.
    #[error("interrupted: the finished episodes are in the journal; continue with --resume")]
    Interrupted,
    /// The run stopped before its end (`cause`); `report` holds what it
    /// finished, its summary saying why it stopped, for the caller to write.
    #[error("{cause}")]
    Unfinished {
        /// The finished part of the run.
        report: Box<crate::driver::RunReport>,
        /// Why it stopped.
        cause: Box<SupervisorError>,
    },
}

impl SupervisorError {
    /// Why the run stopped: the cause of an unfinished run's error, else itself.
    pub fn cause(&self) -> &SupervisorError {
        match self {
            SupervisorError::Unfinished { cause, .. } => cause,
            e => e,
        }
    }

    /// A file error with its path.
    pub fn file(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> SupervisorError {
        let path = path.into();
        move |source| SupervisorError::File { path, source }
    }
}

/// Writes `value` as pretty JSON to `path`.
pub(crate) fn write_json(
    path: &std::path::Path,
    value: &impl serde::Serialize,
) -> Result<(), SupervisorError> {
    let text = serde_json::to_string_pretty(value).map_err(std::io::Error::other);
    text.and_then(|t| std::fs::write(path, t))
        .map_err(SupervisorError::file(path))
}
