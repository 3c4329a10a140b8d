//! The actor shells of a vantage dataflow. Each actor has a pure core (in
//! the scene, physics, perception and episode crates) and a thin shell here
//! that binds it to runtime ports; [`catalog`] tells the launcher which kinds
//! exist and which parameters each accepts; [`BUILTIN_DESCRIPTORS`] are the
//! launch descriptors built into the binary.

pub mod config_params;
pub mod cycle;
pub mod probe;

use vantage_runtime::descriptor::{ActorSpec, Params};
use vantage_runtime::RunId;

/// Every kind of actor this crate has a shell for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActorKind {
    /// The probe's cloud sender.
    CloudSource,
    /// The probe's cloud receiver.
    CloudSink,
    /// Owns the physics world; moves the camera.
    Motion,
    /// Renders the depth cloud of each camera pose.
    Sensor,
    /// Fuses the episode's clouds.
    Fusion,
    /// Grasp synthesis.
    Grasp,
    /// The HAF state.
    Encoder,
    /// Chooses the next direction.
    Policy,
}

impl ActorKind {
    /// Every kind.
    pub const ALL: [ActorKind; 8] = [
        ActorKind::CloudSource,
        ActorKind::CloudSink,
        ActorKind::Motion,
        ActorKind::Sensor,
        ActorKind::Fusion,
        ActorKind::Grasp,
        ActorKind::Encoder,
        ActorKind::Policy,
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
    let mut all = vec![probe::source_spec(), probe::sink_spec()];
    all.extend(cycle::specs());
    all
}

/// Runs actor `kind` as this process until it stops or is signalled.
pub fn run(kind: &str, run: &RunId, name: &str, params_json: &str) -> Result<(), String> {
    let catalog = catalog();
    let known = || {
        let kinds: Vec<&str> = catalog.iter().map(|s| s.kind).collect();
        format!("unknown actor kind `{kind}` (known: {})", kinds.join(", "))
    };
    let spec = catalog.iter().find(|s| s.kind == kind).ok_or_else(known)?;
    let params =
        Params::from_json(spec, params_json).map_err(|e| format!("actor `{name}`: {e}"))?;
    match ActorKind::from_name(kind).ok_or_else(known)? {
        ActorKind::CloudSource => probe::run_source(run, name, &params),
        ActorKind::CloudSink => probe::run_sink(run, name, &params),
        ActorKind::Motion => cycle::run_motion(run, name, &params),
        ActorKind::Sensor => cycle::run_sensor(run, name, &params),
        ActorKind::Fusion => cycle::run_fusion(run, name, &params),
        ActorKind::Grasp => cycle::run_grasp(run, name, &params),
        ActorKind::Encoder => cycle::run_encoder(run, name, &params),
        ActorKind::Policy => cycle::run_policy(run, name, &params),
    }
    .map_err(|e| format!("actor `{name}` ({kind}): {e}"))
}
