//! The rules of one episode that the actor processes and the in-process
//! experiments share, so that both run the same episode for a seed: the
//! settings ([`EpisodeConfig`]), the named random streams ([`Stream`]), how a
//! trial's scene is set up (the object's pose from the seed, settled by
//! physics; the initial view), when an episode ends ([`end_after`]), the
//! baselines' per-step choices and the fitted policy model ([`Policy`]).
//!
//! docs/method.md states the method these rules implement.

#![warn(missing_docs)]

pub mod baselines;
mod config;
mod end_rule;
mod error;
pub mod execution;
pub mod forest;
pub mod policy;
mod setup;
pub mod state;
mod streams;

pub use config::EpisodeConfig;
pub use end_rule::{end_after, EpisodeEnd};
pub use error::EpisodeError;
pub use policy::{Policy, PolicyError, TrainingReport, CLASSES};
pub use setup::{depth_view, initial_sphere, scene_at, settle_trial, trial_seed, SettledTrial};
pub use streams::Stream;
