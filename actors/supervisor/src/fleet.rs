//! Every actor of a run, wherever it runs: this host's launcher, and the
//! other hosts through their words.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};
use vantage_bridge::Bridge;
use vantage_runtime::launcher::{Launcher, LauncherEvent};
use vantage_runtime::remote::RemoteHosts;
use vantage_runtime::RunId;

/// The run's actors: the local launcher's, and those of the other hosts.
pub(crate) struct Fleet {
    pub(crate) launcher: Launcher,
    remote: Option<RemoteHosts>,
    /// Kept running while the run lasts.
    bridge: Option<Bridge>,
    /// Hosts lost, and since when.
    lost: BTreeMap<String, (Instant, Vec<String>)>,
}

impl Fleet {
    /// A run on this host alone.
    pub(crate) fn local(launcher: Launcher) -> Self {
        Self {
            launcher,
            remote: None,
            bridge: None,
            lost: BTreeMap::new(),
        }
    }

    /// A run across hosts.
    pub(crate) fn across(launcher: Launcher, remote: RemoteHosts, bridge: Bridge) -> Self {
        Self {
            launcher,
            remote: Some(remote),
            bridge: Some(bridge),
            lost: BTreeMap::new(),
        }
    }

    /// The run the dataflow belongs to.
    pub(crate) fn run_id(&self) -> &RunId {
        self.launcher.run_id()
    }

    /// Sends `signal` to an actor wherever it runs; its pid when it is
    /// local, 0 when another host was asked to.
    pub(crate) fn signal(&mut self, actor: &str, signal: i32) -> Option<u32> {
        if let Some(pid) = self.launcher.signal(actor, signal) {
            return Some(pid);
        }
        let remote = self.remote.as_mut()?;
        remote.signal(actor, signal).then_some(0)
    }

    /// What happened since the last call, here and on the other hosts.
    pub(crate) fn poll(&mut self) -> Vec<LauncherEvent> {
        let mut events = self.launcher.poll(Duration::ZERO);
        if let Some(remote) = self.remote.as_mut() {
            for event in remote.poll() {
                match &event {
                    LauncherEvent::HostLost { host, actors, .. } => {
                        self.lost
                            .insert(host.clone(), (Instant::now(), actors.clone()));
                    }
                    LauncherEvent::HostBack { host, .. } => {
                        self.lost.remove(host);
                    }
                    _ => {}
                }
                events.push(event);
            }
        }
        events
    }

    /// A host lost for longer than `limit`: its name, how long, its actors.
    pub(crate) fn lost_longer_than(
        &self,
        limit: Duration,
    ) -> Option<(String, Duration, Vec<String>)> {
        self.lost
            .iter()
            .find(|(_, (since, _))| since.elapsed() > limit)
            .map(|(host, (since, actors))| (host.clone(), since.elapsed(), actors.clone()))
    }

    /// Restarts so far, per actor, on every host.
    pub(crate) fn restarts(&self) -> Vec<(String, u32)> {
        let mut all = self.launcher.restarts();
        if let Some(remote) = &self.remote {
            all.extend(remote.restarts());
        }
        all
    }

    /// Ends the run on every host: the others are told to stop, then this
    /// host's actors stop, then the bridge.
    pub(crate) fn shutdown(&mut self) {
        if let Some(remote) = self.remote.as_mut() {
            remote.stop();
        }
        self.launcher.shutdown();
        if let Some(bridge) = self.bridge.as_mut() {
            bridge.stop();
        }
    }
}
