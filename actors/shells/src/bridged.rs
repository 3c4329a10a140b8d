//! The closed loop across hosts: which topics each part reads and writes,
//! which of them cross between hosts, and this host's watchers of them.

use crate::{topics, ActorKind};
use std::collections::BTreeSet;
use vantage_runtime::descriptor::{ActorEntry, Descriptor};
use vantage_runtime::hosts::HostEntry;
use vantage_runtime::iox::{IoxNode, RunId};
use vantage_runtime::port::{PortError, SliceSubscriber, Subscriber, Watch, Watcher};
use vantage_runtime::remote;
use vantage_schemas::{
    ArmState, CameraState, CycleRequest, DirectionReport, ExecutionReport, FrameHeader,
    FusedHeader, GraspReport, Notice, Point, Probe, StateMsg,
};

/// The topics a part of the loop publishes and subscribes to. Every shell
/// also answers probes (`probe` in, `probed` out).
pub fn ends(kind: ActorKind) -> (&'static [&'static str], &'static [&'static str]) {
    use topics::*;
    match kind {
        ActorKind::Motion => (&[CAMERA, EXECUTED, ARM], &[REQUEST]),
        ActorKind::ReplayMotion => (&[CAMERA, EXECUTED, NOTICE], &[REQUEST]),
        ActorKind::Sensor => (&[FRAME], &[CAMERA]),
        ActorKind::Fusion => (&[FUSED, NOTICE], &[FRAME]),
        ActorKind::Grasp => (&[GRASP], &[FUSED]),
        ActorKind::Encoder => (&[STATE], &[FUSED]),
        ActorKind::Policy => (&[DIRECTION], &[STATE]),
        ActorKind::Recorder => (
            &[],
            &[
                REQUEST, CAMERA, ARM, FRAME, FUSED, GRASP, DIRECTION, EXECUTED,
            ],
        ),
        ActorKind::CloudSource | ActorKind::CloudSink => (&[], &[]),
    }
}

/// The supervisor's ends: it requests and probes, and hears every answer.
pub const SUPERVISOR_ENDS: (&[&str], &[&str]) = (
    &[topics::REQUEST, topics::PROBE],
    &[
        topics::GRASP,
        topics::DIRECTION,
        topics::NOTICE,
        topics::EXECUTED,
        topics::ARM,
        topics::PROBED,
    ],
);

/// The part an actor entry plays (its kind, or an external actor's role).
pub fn part(a: &ActorEntry) -> Option<ActorKind> {
    match a.command {
        Some(_) => a.role.as_deref().and_then(ActorKind::from_name),
        None => ActorKind::from_name(&a.kind),
    }
}

/// Every topic one host publishes to and another subscribes to, and the
/// host topics: the bridges' allow-list. The same on every host, as it
/// comes from the one descriptor.
pub fn crossing(desc: &Descriptor) -> BTreeSet<&'static str> {
    let ends_of = |host: &HostEntry| {
        let mut publishes = BTreeSet::new();
        let mut subscribes = BTreeSet::new();
        for a in desc.actors.iter().filter(|a| host.actors.contains(&a.name)) {
            if let Some(kind) = part(a) {
                let (p, s) = ends(kind);
                publishes.extend(p.iter().copied().chain([topics::PROBED]));
                subscribes.extend(s.iter().copied().chain([topics::PROBE]));
            }
        }
        if host.supervisor {
            publishes.extend(SUPERVISOR_ENDS.0);
            subscribes.extend(SUPERVISOR_ENDS.1);
        }
        (publishes, subscribes)
    };
    let all: Vec<_> = desc.hosts.iter().map(ends_of).collect();
    let mut crossing = BTreeSet::new();
    for (i, (publishes, _)) in all.iter().enumerate() {
        for (j, (_, subscribes)) in all.iter().enumerate() {
            if i != j {
                crossing.extend(publishes.intersection(subscribes).copied());
            }
        }
    }
    if desc.hosts.len() > 1 {
        crossing.extend([remote::WORD_TOPIC, remote::ORDER_TOPIC]);
    }
    crossing
}

/// Opens a watcher of each topic in `names` with the topic's own message
/// types and queue sizes; an unknown name is an error naming it.
pub fn open_watches(
    node: &IoxNode,
    run: &RunId,
    names: &BTreeSet<&'static str>,
) -> Result<Vec<Box<dyn Watch>>, PortError> {
    use topics::*;
    let (small, clouds, probes) = (small_topic(), cloud_topic(), probe_topic());
    let mut watches: Vec<Box<dyn Watch>> = Vec::new();
    for &name in names {
        let w: Box<dyn Watch> = match name {
            REQUEST => Box::new(Watcher::<Subscriber<CycleRequest>>::fixed(
                node, run, name, small,
            )?),
            CAMERA => Box::new(Watcher::<Subscriber<CameraState>>::fixed(
                node, run, name, small,
            )?),
            GRASP => Box::new(Watcher::<Subscriber<GraspReport>>::fixed(
                node, run, name, small,
            )?),
            STATE => Box::new(Watcher::<Subscriber<StateMsg>>::fixed(
                node, run, name, small,
            )?),
            DIRECTION => Box::new(Watcher::<Subscriber<DirectionReport>>::fixed(
                node, run, name, small,
            )?),
            NOTICE => Box::new(Watcher::<Subscriber<Notice>>::fixed(
                node, run, name, small,
            )?),
            EXECUTED => Box::new(Watcher::<Subscriber<ExecutionReport>>::fixed(
                node, run, name, small,
            )?),
            ARM => Box::new(Watcher::<Subscriber<ArmState>>::fixed(
                node, run, name, small,
            )?),
            PROBE | PROBED => Box::new(Watcher::<Subscriber<Probe>>::fixed(
                node, run, name, probes,
            )?),
            FRAME => Box::new(Watcher::<SliceSubscriber<FrameHeader, f32>>::slices(
                node, run, name, clouds,
            )?),
            FUSED => Box::new(Watcher::<SliceSubscriber<FusedHeader, Point>>::slices(
                node, run, name, clouds,
            )?),
            remote::WORD_TOPIC => Box::new(Watcher::<Subscriber<remote::HostWord>>::fixed(
                node,
                run,
                name,
                remote::host_topic(),
            )?),
            remote::ORDER_TOPIC => Box::new(Watcher::<Subscriber<remote::HostOrder>>::fixed(
                node,
                run,
                name,
                remote::host_topic(),
            )?),
            other => {
                return Err(PortError::Setup(vantage_runtime::iox::IoxError::new(
                    format!("bridging topic `{other}`"),
                    std::io::Error::other("no such topic in the closed loop"),
                )))
            }
        };
        watches.push(w);
    }
    Ok(watches)
}
