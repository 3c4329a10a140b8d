//! The actor shells of a vantage dataflow. Each actor has a pure core (in
//! the scene, physics, perception and episode crates) and a thin shell here,
//! one file per kind, that implements [`shell::Actor`]: its spec, its
//! construction from parameters, its handling of one checked message. The
//! scaffold they share (node, ports, event loop, checks, error rule) is
//! [`shell`]. [`catalog`] tells the launcher which kinds exist and which
//! parameters each accepts; [`BUILTIN_DESCRIPTORS`] are the launch
//! descriptors built into the binary.
#![warn(missing_docs)]

pub mod bridged;
pub mod config_params;
mod encoder;
mod error;
mod fusion;
mod grasp;
pub mod motion;
pub mod policy;
pub mod probe;
pub mod recorder;
pub mod replay_motion;
mod sensor;
pub mod shell;
pub mod topics;
pub mod wire;

pub use error::ShellError;

use shell::{serve, spec};
use vantage_runtime::descriptor::{ActorSpec, Params};
use vantage_runtime::RunId;
use vantage_schemas::Stage;

/// Every kind of actor this crate has a shell for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActorKind {
    /// The probe's cloud sender.
    CloudSource,
    /// The probe's cloud receiver.
    CloudSink,
    /// Owns the physics world; moves the camera.
    Motion,
    /// Renders the depth image of each camera pose.
    Sensor,
    /// Fuses the episode's clouds.
    Fusion,
    /// Grasp synthesis.
    Grasp,
    /// The HAF state.
    Encoder,
    /// Chooses the next direction.
    Policy,
    /// Records the loop's messages into an MCAP file.
    Recorder,
    /// Motion for replay: answers requests from a recording.
    ReplayMotion,
}

impl ActorKind {
    /// Every kind.
    pub const ALL: [ActorKind; 10] = [
        ActorKind::CloudSource,
        ActorKind::CloudSink,
        ActorKind::Motion,
        ActorKind::Sensor,
        ActorKind::Fusion,
        ActorKind::Grasp,
        ActorKind::Encoder,
        ActorKind::Policy,
        ActorKind::Recorder,
        ActorKind::ReplayMotion,
    ];

    /// The six kinds the closed loop needs.
    pub const CLOSED_LOOP: [ActorKind; 6] = [
        ActorKind::Motion,
        ActorKind::Sensor,
        ActorKind::Fusion,
        ActorKind::Grasp,
        ActorKind::Encoder,
        ActorKind::Policy,
    ];

    /// The kind's name in descriptors and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            ActorKind::CloudSource => "cloud-source",
            ActorKind::CloudSink => "cloud-sink",
            ActorKind::Motion => "motion",
            ActorKind::Sensor => "sensor",
            ActorKind::Fusion => "fusion",
            ActorKind::Grasp => "grasp",
            ActorKind::Encoder => "encoder",
            ActorKind::Policy => "policy",
            ActorKind::Recorder => "recorder",
            ActorKind::ReplayMotion => "replay-motion",
        }
    }

    /// The kind of a name.
    pub fn from_name(name: &str) -> Option<ActorKind> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }

    /// Whether a restart loses episode state (motion's world, fusion's
    /// cloud); the other kinds are pure functions of their input messages.
    pub fn stateful(self) -> bool {
        matches!(self, ActorKind::Motion | ActorKind::Fusion)
    }

    /// The stage this kind stamps when it answers: the one its probes name.
    pub fn stage(self) -> Option<Stage> {
        Some(match self.role() {
            ActorKind::Motion => Stage::Motion,
            ActorKind::Sensor => Stage::Capture,
            ActorKind::Fusion => Stage::Fusion,
            ActorKind::Grasp => Stage::Grasp,
            ActorKind::Encoder => Stage::Encoder,
            ActorKind::Policy => Stage::Policy,
            _ => return None,
        })
    }

    /// The closed-loop part this kind plays: replay's motion plays motion's.
    pub fn role(self) -> ActorKind {
        match self {
            ActorKind::ReplayMotion => ActorKind::Motion,
            other => other,
        }
    }
}

/// The launch descriptors built into the binary, by name, so that vantage
/// runs from any directory.
pub const BUILTIN_DESCRIPTORS: [(&str, &str); 3] = [
    ("default", include_str!("../../../launch/default.toml")),
    ("chaos", include_str!("../../../launch/chaos.toml")),
    ("probe", include_str!("../../../launch/probe.toml")),
];

/// A built-in descriptor's text.
pub fn builtin_descriptor(name: &str) -> Option<&'static str> {
    BUILTIN_DESCRIPTORS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, text)| *text)
}

/// Every actor kind `vantage actor KIND` can run.
pub fn catalog() -> Vec<ActorSpec> {
    ActorKind::ALL.into_iter().map(ActorKind::spec).collect()
}

impl ActorKind {
    /// The kind's spec: what it does, the parameters it takes.
    pub fn spec(self) -> ActorSpec {
        match self {
            ActorKind::CloudSource => spec::<probe::CloudSource>(),
            ActorKind::CloudSink => spec::<probe::CloudSink>(),
            ActorKind::Motion => spec::<motion::Motion>(),
            ActorKind::Sensor => spec::<sensor::Sensor>(),
            ActorKind::Fusion => spec::<fusion::Fusion>(),
            ActorKind::Grasp => spec::<grasp::Grasp>(),
            ActorKind::Encoder => spec::<encoder::Encoder>(),
            ActorKind::Policy => spec::<policy::Policy>(),
            ActorKind::Recorder => spec::<recorder::Recorder>(),
            ActorKind::ReplayMotion => spec::<replay_motion::ReplayMotion>(),
        }
    }

    /// Runs an actor of this kind as this process until it stops or is signalled.
    pub fn serve(self, run: &RunId, name: &str, params: &Params) -> Result<(), ShellError> {
        match self {
            ActorKind::CloudSource => serve::<probe::CloudSource>(run, name, params),
            ActorKind::CloudSink => serve::<probe::CloudSink>(run, name, params),
            ActorKind::Motion => serve::<motion::Motion>(run, name, params),
            ActorKind::Sensor => serve::<sensor::Sensor>(run, name, params),
            ActorKind::Fusion => serve::<fusion::Fusion>(run, name, params),
            ActorKind::Grasp => serve::<grasp::Grasp>(run, name, params),
            ActorKind::Encoder => serve::<encoder::Encoder>(run, name, params),
            ActorKind::Policy => serve::<policy::Policy>(run, name, params),
            ActorKind::Recorder => serve::<recorder::Recorder>(run, name, params),
            ActorKind::ReplayMotion => serve::<replay_motion::ReplayMotion>(run, name, params),
        }
    }
}

impl ActorKind {
    /// Checks parameters the way the actor will when it starts (its core's
    /// settings, the policy's method and file), without starting it, so a
    /// launcher can refuse a descriptor before any process is spawned.
    pub fn check(self, params: &Params) -> Result<(), ShellError> {
        match self {
            ActorKind::Sensor => {
                let camera: vantage_scene::camera::CameraConfig = config_params::config(params)?;
                Ok(camera.validate()?)
            }
            ActorKind::Fusion => {
                let c: vantage_perception::FusionConfig = config_params::config(params)?;
                Ok(c.validate()?)
            }
            ActorKind::Grasp => {
                let c: vantage_perception::GraspConfig = config_params::config(params)?;
                Ok(c.validate()?)
            }
            ActorKind::Encoder => {
                let c: vantage_perception::HafConfig = config_params::config(params)?;
                Ok(c.validate()?)
            }
            ActorKind::Policy => policy::Policy::check(params),
            ActorKind::Motion
            | ActorKind::CloudSource
            | ActorKind::CloudSink
            | ActorKind::Recorder
            | ActorKind::ReplayMotion => Ok(()),
        }
    }
}

/// Runs actor `kind` as this process, its parameters given as JSON by the
/// launcher and checked again against the kind's spec.
pub fn run(kind: &str, run: &RunId, name: &str, params_json: &str) -> Result<(), ShellError> {
    let kind = ActorKind::from_name(kind).ok_or_else(|| ShellError::UnknownKind {
        kind: kind.to_string(),
        known: ActorKind::ALL.map(ActorKind::name).join(", "),
    })?;
    let params = Params::from_json(&kind.spec(), params_json)?;
    kind.serve(run, name, &params)
}
