//! The closed loop as a library (`vantage run`).
//!
//! At its centre, [`machine::EpisodeMachine`]: a pure state machine of one
//! episode, events in (a grasp report, a direction, a notice, an actor died
//! or restarted, a timeout), actions out (issue a request, a cycle done, the
//! episode finished). It reads no clock and touches no process, so every
//! recovery rule is a unit test. Around it [`driver`] binds the machine to
//! the runtime's ports and the launcher, sleeping on the ports' events;
//! [`journal`] records each finished episode (JSON lines, synced per line);
//! [`chaos`] is the fault-injection schedule; [`summary`] the typed run
//! summary that `vantage run --json` and `vantage bench cycle` serialise.

#![warn(missing_docs)]

pub mod chaos;
pub mod driver;
mod error;
mod fleet;
pub mod hosts;
pub mod journal;
pub mod lock;
pub mod machine;
pub mod plan;
pub mod recovery;
pub mod replay;
pub mod stages;
pub mod summary;

pub use driver::{run, RunOptions};
pub use error::SupervisorError;
pub use journal::RunEpisode;
pub use plan::{Plan, PlanSource};
pub use replay::{replay, ReplayOptions, ReplayReport};
pub use summary::{RunSummary, StageStats};
