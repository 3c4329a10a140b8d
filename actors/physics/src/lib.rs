//! The motion actor's core: a rapier world with a fixed table, the object as
//! a dynamic body settled on it, and a six-joint arm (a rapier multibody with
//! joint limits and motors) carrying a parallel-jaw gripper and the wrist
//! camera. It moves the camera to viewsphere poses by closed-form inverse
//! kinematics and joint motors while physics steps, executes grasps, and
//! snapshots and restores the whole world.
#![warn(missing_docs)]

pub mod arm;
mod error;
pub mod ik;
pub mod profile;
pub mod world;

pub use arm::{ArmConfig, ArmDesign};
pub use error::PhysicsError;
pub use world::{
    Clock, Failure, GraspOutcome, MotionConfig, MoveError, MoveReport, PlannedMove, Route, World,
    HOME,
};
