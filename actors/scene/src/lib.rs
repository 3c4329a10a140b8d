//! The simulated world shared by the motion and sensor actors: the object
//! library and mesh loading, the pose sampler, the viewsphere, the depth
//! camera, point-cloud export, and writing output files whole. Pure code: no
//! processes, no physics engine.
#![warn(missing_docs)]

pub mod camera;
pub mod convert;
mod error;
pub mod export;
pub mod files;
pub mod mesh;
mod obj;
pub mod objects;
pub mod rests;
pub mod rng;
pub mod viewsphere;

pub use error::SceneError;
