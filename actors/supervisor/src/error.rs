//! What can stop a run.

use std::path::PathBuf;

/// Why a run could not start or could not go on. Finished episodes are in
/// the journal whatever happened.
#[derive(Debug, thiserror::Error)]
pub enum SupervisorError {
    /// The plan is not usable (bad objects, descriptor, chaos clause, ...).
    #[error("{0}")]
    Plan(String),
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
    Wait(String),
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
}

impl SupervisorError {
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
