//! What can stop an actor, and what only spoils one message.

use vantage_episode::{EpisodeError, PolicyError};
use vantage_physics::{MoveError, PhysicsError};
use vantage_runtime::descriptor::ParamError;
use vantage_runtime::iox::IoxError;
use vantage_runtime::port::PortError;
use vantage_scene::SceneError;
use vantage_schemas::ValidationError;

/// An actor shell's error. [`ShellError::is_fatal`] tells the two families
/// apart: setup and port failures end the process (the launcher restarts
/// it); a message the actor cannot serve is logged and skipped, and the
/// supervisor's timeout recovers the cycle.
#[derive(Debug, thiserror::Error)]
pub enum ShellError {
    /// `vantage actor KIND` with a kind no shell has.
    #[error("unknown actor kind `{kind}` (known: {known})")]
    UnknownKind {
        /// What was asked for.
        kind: String,
        /// The known kinds, comma-separated.
        known: String,
    },
    /// A parameter could not be read.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// The parameters do not form the core's configuration.
    #[error("configuration: {0}")]
    Config(#[source] serde_json::Error),
    /// One parameter's value does not fit its field of the core's
    /// configuration (such as a name outside an enum's set).
    #[error("parameter `{name}` = {value}: {source}")]
    ConfigParam {
        /// The parameter.
        name: String,
        /// Its value, as the descriptor gave it.
        value: String,
        /// What the configuration's field says of it.
        #[source]
        source: serde_json::Error,
    },
    /// A parameter holds a value outside its closed set.
    #[error("parameter `{name}`: `{value}` is not one of {allowed}")]
    Choice {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: String,
        /// The values it may take.
        allowed: &'static str,
    },
    /// Setting up shared memory failed.
    #[error(transparent)]
    Iox(#[from] IoxError),
    /// A port failed.
    #[error(transparent)]
    Port(#[from] PortError),
    /// A core's settings are unusable.
    #[error(transparent)]
    Setting(#[from] vantage_perception::SettingError),
    /// The policy file could not be loaded.
    #[error(transparent)]
    Policy(#[from] PolicyError),
    /// The camera or scene refused.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The physics world refused.
    #[error(transparent)]
    Physics(#[from] PhysicsError),
    /// The arm could not make a move.
    #[error(transparent)]
    Move(#[from] MoveError),
    /// The episode could not be set up.
    #[error(transparent)]
    Episode(#[from] EpisodeError),
    /// A field of a checked message still cannot be decoded.
    #[error(transparent)]
    Message(#[from] ValidationError),
    /// A message names an object the library does not have.
    #[error("object id {0} is not in the library (see `vantage objects`)")]
    UnknownObject(u32),
    /// A later cycle of an episode this process did not start (it was
    /// restarted); the supervisor re-issues from the start.
    #[error("a cycle of an episode not started here (waiting for its start)")]
    NotStarted,
    /// A state of another length than the policy reads (an encoder with
    /// or without `gains` that the launcher could not check).
    #[error("a state of {got} numbers; the policy reads {expected} (the encoder's `gains` must be as the policy was trained)")]
    StateLength {
        /// The state message's `len`.
        got: usize,
        /// The policy's `input_dims`.
        expected: usize,
    },
    /// Every direction from the current view is refused.
    #[error("no valid move from this view")]
    NoMove,
    /// A resumed move's joint angles are beyond the arm's limits.
    #[error("a move resumed from joint angles {0:?} beyond the arm's limits")]
    BadResume([f64; 6]),
    /// The recorder was started without a file to write.
    #[error("the recorder's `path` parameter is empty: name the MCAP file to write")]
    NoRecordingPath,
    /// Writing the recording failed.
    #[error(transparent)]
    Record(#[from] vantage_recording::RecordError),
    /// The run's plan, or its descriptor, could not be read for the recording.
    #[error("cannot read {}: {reason}", path.display())]
    PlanFile {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        reason: String,
    },
    /// The recording to replay cannot be read.
    #[error(transparent)]
    Replay(#[from] vantage_recording::ReadError),
}

impl ShellError {
    /// Whether the actor process must stop: its setup or its ports failed.
    /// Anything else concerns one message only.
    pub fn is_fatal(&self) -> bool {
        matches!(
            self,
            ShellError::UnknownKind { .. }
                | ShellError::Param(_)
                | ShellError::Config(_)
                | ShellError::ConfigParam { .. }
                | ShellError::Choice { .. }
                | ShellError::Iox(_)
                | ShellError::Port(_)
                | ShellError::Policy(_)
                | ShellError::Setting(_)
                | ShellError::NoRecordingPath
                | ShellError::PlanFile { .. }
                | ShellError::Replay(_)
        )
    }
}
