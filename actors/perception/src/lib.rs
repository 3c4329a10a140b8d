//! The three cores between the camera and the policy (docs/method.md sections 5
//! to 7): fusion with the unexplored region, antipodal grasp synthesis, and
//! the Height Accumulated Features state. Pure libraries: plain data in,
//! plain data out, so the in-process evaluator and the actor processes run
//! the same code. Every parameter lives in one serde config per core, with
//! the defaults of docs/method.md.
#![warn(missing_docs)]

pub mod encoder;
pub mod fusion;
pub mod gain;
pub mod grasp;
mod hash;
mod kdtree;
mod settings;

pub use encoder::{encode, state_len, HafConfig, HafFrame};
pub use fusion::{Fusion, FusionConfig, FusionError, FusionOutput, Plane};
pub use gain::{GainCamera, NextViews};
pub use grasp::{synthesize, Grasp, GraspConfig, GraspError};
pub use settings::SettingError;

use nalgebra::Point3;

/// A world-frame point, metres.
pub type P3 = Point3<f32>;
