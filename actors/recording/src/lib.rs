//! Recordings of a run: the loop's messages as an MCAP file that Foxglove,
//! Lichtblick and the Rerun viewer open, and the reading back that tests,
//! `vantage export` and replay use.
//!
//! The recorder actor (`vantage_shells::recorder`) subscribes to the loop's
//! topics and hands each checked message to a [`Recorder`]; nothing on the
//! loop's own path changes. [`channels`] lists what is recorded where.

pub mod channels;
pub mod convert;
mod error;
pub mod reader;
pub mod records;
mod replay_log;
mod writer;

pub use error::{ReadError, RecordError};
pub use reader::{CloudKind, RecordedMessage, Recording};
pub use replay_log::{EpisodeLog, EpisodeOutline, ReplayLog, Verdict, DESCRIPTOR_KEY, PLAN_KEY};
pub use writer::{next_free, RecordOptions, Recorder};
