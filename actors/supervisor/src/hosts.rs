//! A closed loop across hosts: each host's share of the descriptor, its
//! bridge, and the share of a host that runs no supervisor.

use crate::plan::PlanSource;
use crate::SupervisorError;
use std::collections::BTreeSet;
use std::time::Duration;
use vantage_bridge::{Bridge, Endpoints};
use vantage_runtime::descriptor::Descriptor;
use vantage_runtime::hosts::HostEntry;
use vantage_runtime::launcher::LaunchOptions;
use vantage_runtime::remote::HostAgent;
use vantage_runtime::{iox, RunId};
use vantage_shells::bridged;

/// How long the supervisor goes on without a lost host before it ends the
/// run (the host may come back: a cut link heals, a bridge restarts).
pub const HOST_LOST_LIMIT: Duration = Duration::from_secs(10);

/// A host silent for this long is lost: ten of its beats.
pub const LINK_TIMEOUT: Duration = Duration::from_millis(1000);

/// How long a host without the supervisor waits, once it has heard the
/// supervisor, before it takes the run for over: longer than the
/// supervisor's own patience, so the supervisor ends a run first.
pub const SUPERVISOR_PATIENCE: Duration = Duration::from_secs(15);

/// One host's part of a descriptor with hosts.
#[derive(Debug, Clone)]
pub struct Share {
    /// The host.
    pub host: HostEntry,
    /// The run every host joins: named after the descriptor, so that the
    /// hosts agree on it without talking.
    pub run: RunId,
    /// Every other host.
    pub others: Vec<HostEntry>,
    /// The topics that cross between hosts (short names).
    pub crossing: BTreeSet<&'static str>,
}

/// `desc`'s share for host `name`.
pub fn share(desc: &Descriptor, name: &str) -> Result<Share, SupervisorError> {
    let shown = desc.path.display();
    if desc.hosts.is_empty() {
        return Err(SupervisorError::Hosts(format!(
            "--host {name}: {shown} has no [hosts.NAME] tables; it runs on one host (drop --host)"
        )));
    }
    let Some(host) = desc.hosts.iter().find(|h| h.name == name) else {
        let known: Vec<&str> = desc.hosts.iter().map(|h| h.name.as_str()).collect();
        return Err(SupervisorError::Hosts(format!(
            "--host {name}: {shown} has no host `{name}` (its hosts: {})",
            known.join(", ")
        )));
    };
    let stem = desc
        .path
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "hosts".into());
    let cleaned: String = stem
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '-'
            }
        })
        .take(30)
        .collect();
    let run =
        RunId::new(&format!("h-{cleaned}")).map_err(|e| SupervisorError::Hosts(e.to_string()))?;
    Ok(Share {
        host: host.clone(),
        run,
        others: desc
            .hosts
            .iter()
            .filter(|h| h.name != name)
            .cloned()
            .collect(),
        crossing: bridged::crossing(desc),
    })
}

/// Loads the descriptor, finds the host and enters its iceoryx2 domain
/// (when it names one). Call before any thread starts.
pub fn enter(launch: &PlanSource, name: &str) -> Result<Share, SupervisorError> {
    let desc = launch.load()?;
    let share = share(&desc, name)?;
    if let Some(domain) = &share.host.domain {
        vantage_runtime::private::enter_domain(domain).map_err(SupervisorError::Hosts)?;
    }
    Ok(share)
}

/// Only the share's actors.
pub fn local_part(desc: &Descriptor, share: &Share) -> Descriptor {
    let mut local = desc.clone();
    local.actors.retain(|a| share.host.actors.contains(&a.name));
    local
}

/// Starts this host's bridge: the crossing topics of the share's run.
pub fn start_bridge(share: &Share) -> Result<Bridge, SupervisorError> {
    let endpoints = Endpoints {
        listen: share.host.listen.clone(),
        connect: share.host.connect.clone(),
        scouting: share.host.scouting,
    };
    let allow: BTreeSet<String> = share
        .crossing
        .iter()
        .map(|t| share.run.service(t))
        .collect();
    let (run, topics) = (share.run.clone(), share.crossing.clone());
    let open = Box::new(move |node: &iox::IoxNode| bridged::open_watches(node, &run, &topics));
    Bridge::start(&endpoints, allow, open).map_err(|e| {
        SupervisorError::Hosts(format!(
            "host `{}` ([hosts.{}] of line {}): {e}",
            share.host.name, share.host.name, share.host.line
        ))
    })
}

/// Runs a host that has no supervisor: its bridge, its actors, its words
/// to the supervisor, until the supervisor says the run is over.
pub fn serve_host(launch: &PlanSource, share: &Share) -> Result<(), SupervisorError> {
    let desc = launch.load()?;
    let mut bridge = start_bridge(share)?;
    let exe = std::env::current_exe().map_err(SupervisorError::Executable)?;
    let node = iox::node("host-agent")?;
    let mut agent = HostAgent::open(&node, &share.run, &share.host.name, SUPERVISOR_PATIENCE)?;
    eprintln!(
        "host {}: bridge up ({}), carrying {}",
        share.host.name,
        endpoints_shown(&share.host),
        share
            .crossing
            .iter()
            .copied()
            .collect::<Vec<_>>()
            .join(", ")
    );
    let served = agent.serve(
        local_part(&desc, share),
        LaunchOptions {
            exe,
            run: share.run.clone(),
            extra_args: Vec::new(),
        },
    );
    bridge.stop();
    served.map_err(|e| SupervisorError::Hosts(format!("host `{}`: {e}", share.host.name)))
}

/// The endpoints, as a message shows them.
pub fn endpoints_shown(host: &HostEntry) -> String {
    let mut parts = Vec::new();
    if !host.listen.is_empty() {
        parts.push(format!("listening on {}", host.listen.join(", ")));
    }
    if !host.connect.is_empty() {
        parts.push(format!("connecting to {}", host.connect.join(", ")));
    }
    if host.scouting {
        parts.push("scouting".to_string());
    }
    parts.join("; ")
}
