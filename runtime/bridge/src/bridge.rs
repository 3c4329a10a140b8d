//! The link's thread: discovery, propagation, and the wake-ups around it.

use crate::pacing::Pacing;
use crate::zenoh_config::Endpoints;
use iceoryx2::prelude::*;
use iceoryx2_integrations_zenoh_link_carrier::ZenohCarrier;
use iceoryx2_link::Link;
use iceoryx2_link_tunnel::Tunnel;
use std::collections::BTreeSet;
use std::fmt;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use vantage_runtime::iox::{self, IoxError, IoxNode};
use vantage_runtime::port::{PortError, Watch};
use vantage_runtime::remote;
use zenoh::Wait;

/// The longest the link sleeps with nothing to do (it then also looks
/// whether it was asked to stop).
const IDLE: Duration = Duration::from_millis(100);

/// Why a bridge could not start.
#[derive(Debug)]
pub enum BridgeError {
    /// The endpoints are malformed.
    Endpoints(crate::zenoh_config::EndpointError),
    /// Zenoh refused its configuration or could not open its session (a
    /// port in use, an address not on this host).
    Session(String),
    /// Creating the bridge's nodes or its wake-up failed.
    Iceoryx(IoxError),
    /// Opening a bridged topic's services on this host failed.
    Topic(PortError),
    /// The bridge's thread ended before it was ready.
    Ended,
}

impl fmt::Display for BridgeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BridgeError::Endpoints(e) => write!(f, "bridge: {e}"),
            BridgeError::Session(e) => write!(f, "bridge: the Zenoh session: {e}"),
            BridgeError::Iceoryx(e) => write!(f, "bridge: {e}"),
            BridgeError::Topic(e) => write!(f, "bridge: {e}"),
            BridgeError::Ended => write!(f, "bridge: its thread ended while starting"),
        }
    }
}

impl std::error::Error for BridgeError {}

/// What the bridge has done so far.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct BridgeStats {
    /// Rounds of propagation.
    pub rounds: u64,
    /// Rounds in which a bridge failed to propagate (the link retries).
    pub failed_rounds: u64,
    /// Samples from other hosts announced to local subscribers.
    pub announced: u64,
}

#[derive(Default)]
struct Counters {
    rounds: AtomicU64,
    failed_rounds: AtomicU64,
    announced: AtomicU64,
}

/// Opens this host's ends of the bridged topics (their watchers) on the
/// bridge's own node.
pub type OpenWatches = Box<dyn FnOnce(&IoxNode) -> Result<Vec<Box<dyn Watch>>, PortError> + Send>;

/// A running bridge; it stops when dropped.
pub struct Bridge {
    stop: Arc<AtomicBool>,
    counters: Arc<Counters>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Bridge {
    /// Starts the link on its own thread: a Zenoh session on `endpoints`
    /// carrying the services named in `allow` (full service names), whose
    /// local ends `open` opens. Returns once the session is open and the
    /// topics are held.
    pub fn start(
        endpoints: &Endpoints,
        allow: BTreeSet<String>,
        open: OpenWatches,
    ) -> Result<Self, BridgeError> {
        endpoints.check().map_err(BridgeError::Endpoints)?;
        let zenoh = endpoints.zenoh().map_err(BridgeError::Session)?;
        let stop = Arc::new(AtomicBool::new(false));
        let counters = Arc::new(Counters::default());
        let (ready_tx, ready_rx) = crossbeam_channel::bounded(1);
        let thread = {
            let (stop, counters) = (stop.clone(), counters.clone());
            std::thread::Builder::new()
                .name("bridge".into())
                .spawn(
                    move || match Running::new(zenoh, allow, open, stop.clone()) {
                        Ok(mut running) => {
                            let _ = ready_tx.send(Ok(()));
                            running.serve(&stop, &counters);
                        }
                        Err(e) => {
                            let _ = ready_tx.send(Err(e));
                        }
                    },
                )
                .map_err(|e| BridgeError::Iceoryx(IoxError::new("starting the bridge thread", e)))?
        };
        match ready_rx.recv() {
            Ok(Ok(())) => Ok(Self {
                stop,
                counters,
                thread: Some(thread),
            }),
            Ok(Err(e)) => Err(e),
            Err(_) => Err(BridgeError::Ended),
        }
    }

    /// What the bridge has done so far.
    pub fn stats(&self) -> BridgeStats {
        BridgeStats {
            rounds: self.counters.rounds.load(Ordering::Relaxed),
            failed_rounds: self.counters.failed_rounds.load(Ordering::Relaxed),
            announced: self.counters.announced.load(Ordering::Relaxed),
        }
    }

    /// Stops the link and closes the Zenoh session: the other hosts see
    /// this host's topics go.
    pub fn stop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

impl Drop for Bridge {
    fn drop(&mut self) {
        self.stop();
    }
}

type ZenohLink = Link<ipc::Service, Tunnel<ZenohCarrier>>;

/// The bridge thread's state.
struct Running {
    link: ZenohLink,
    watches: Vec<Box<dyn Watch>>,
    /// Woken by the carrier's wake-up relay (see `relay_carrier_wakes`).
    kick: iceoryx2::port::listener::Listener<ipc::Service>,
    /// Keeps the watchers' services alive beside the link's.
    _watch_node: IoxNode,
}

/// Zenoh's error text without the ` at /path/to/file.rs:LINE` it appends
/// to each cause: the cause is for the user, the line of Zenoh's source
/// is not.
fn without_source_locations(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(at) = rest.find(" at /") {
        out.push_str(&rest[..at]);
        let after = &rest[at + 4..];
        // The location ends after `.rs:` and its digits.
        let Some(rs) = after.find(".rs:") else {
            out.push_str(&rest[at..]);
            return out;
        };
        let digits = after[rs + 4..]
            .bytes()
            .take_while(u8::is_ascii_digit)
            .count();
        rest = &after[rs + 4 + digits..];
    }
    out.push_str(rest);
    out
}

impl Running {
    fn new(
        zenoh: zenoh::Config,
        allow: BTreeSet<String>,
        open: OpenWatches,
        stop: Arc<AtomicBool>,
    ) -> Result<Self, BridgeError> {
        // The watchers' node is not the link's: the link exports only the
        // services that some node other than its own holds.
        let watch_node = iox::node("bridge-topics").map_err(BridgeError::Iceoryx)?;
        let watches = open(&watch_node).map_err(BridgeError::Topic)?;
        let node = iox::node("bridge").map_err(BridgeError::Iceoryx)?;
        // The session is opened here, not by the carrier, whose error keeps
        // no cause: Zenoh's own says which endpoint failed and why (a port
        // in use, an address not on this host).
        let session = zenoh::open(zenoh)
            .wait()
            .map_err(|e| BridgeError::Session(without_source_locations(&e.to_string())))?;
        let carrier = ZenohCarrier::open(session).map_err(|e| {
            BridgeError::Session(format!("declaring the link's offers failed ({e})"))
        })?;
        let tunnel = Tunnel::new(carrier, iox::config());
        let mut link =
            Link::new(node, tunnel).with_filter(move |name| allow.contains(name.as_str()));
        let carrier_wakes = link
            .listener()
            .map_err(|e| BridgeError::Iceoryx(IoxError::new("creating the link's wake-up", e)))?;
        let kick = relay_carrier_wakes(&watch_node, carrier_wakes, stop)?;
        Ok(Self {
            link,
            watches,
            kick,
            _watch_node: watch_node,
        })
    }

    fn serve(&mut self, stop: &AtomicBool, counters: &Counters) {
        let Running {
            link,
            watches,
            kick,
            ..
        } = self;
        let Ok(waitset) = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
        else {
            eprintln!("bridge: cannot create its wait set; the bridge stops");
            return;
        };
        let mut guards = Vec::new();
        for listener in std::iter::once(&*kick).chain(watches.iter().map(|w| w.listener())) {
            match waitset.attach_notification(listener) {
                Ok(guard) => guards.push(guard),
                Err(e) => eprintln!("bridge: cannot wait on a topic ({e:?}); it is polled instead"),
            }
        }
        let mut pacing = Pacing::new(Instant::now());
        while !stop.load(Ordering::Relaxed) {
            if pacing.should_discover(Instant::now()) {
                // A failed discovery is retried next period; the link logs why.
                let _ = link.discover();
                pacing.discovered(Instant::now());
            }
            let arrived = round(link, watches, counters);
            pacing.arrived(Instant::now(), arrived.any, arrived.dataflow);
            let _ = waitset.wait_and_process_once_with_timeout(
                |_| CallbackProgression::Stop,
                IDLE.min(pacing.wait(Instant::now())),
            );
            // Consume the wake-ups: each only means "look again".
            let _ = kick.try_wait(|_| {});
            for w in watches.iter() {
                let _ = w.listener().try_wait(|_| {});
            }
        }
    }
}

/// The samples one round saw arrive from the other host.
struct Arrived {
    /// Every one.
    any: usize,
    /// Those of the dataflow: all but the hosts' heartbeats and orders,
    /// which come every 100 ms whatever the dataflow does.
    dataflow: usize,
}

fn is_heartbeat(topic: &str) -> bool {
    topic.ends_with(remote::WORD_TOPIC) || topic.ends_with(remote::ORDER_TOPIC)
}

/// Moves every waiting sample across, both ways, then announces to the
/// local subscribers the samples that arrived.
fn round(link: &mut ZenohLink, watches: &[Box<dyn Watch>], counters: &Counters) -> Arrived {
    counters.rounds.fetch_add(1, Ordering::Relaxed);
    // A failed bridge is retried next round; the link logs why.
    if link.propagate().is_err() {
        counters.failed_rounds.fetch_add(1, Ordering::Relaxed);
    }
    let bridge = *link.node().id();
    let mut arrived = Arrived {
        any: 0,
        dataflow: 0,
    };
    for w in watches {
        if let Ok(n @ 1..) = w.delivered_by(&bridge) {
            arrived.any += n;
            if !is_heartbeat(w.topic()) {
                arrived.dataflow += n;
            }
            if w.notify().is_ok() {
                counters.announced.fetch_add(n as u64, Ordering::Relaxed);
            }
        }
    }
    arrived
}

/// The carrier wakes the link through a thread-local iceoryx2 service, which
/// an inter-process wait set cannot wait on: a small thread waits on it and
/// passes each wake-up on as an inter-process event the link's thread waits
/// on beside the topics.
fn relay_carrier_wakes(
    node: &IoxNode,
    carrier_wakes: iceoryx2::port::listener::Listener<iceoryx2::service::local_threadsafe::Service>,
    stop: Arc<AtomicBool>,
) -> Result<iceoryx2::port::listener::Listener<ipc::Service>, BridgeError> {
    let name = format!("{}/bridge-wake/{}", iox::SERVICE_ROOT, std::process::id());
    let service = node
        .service_builder(&iox::service_name(&name).map_err(BridgeError::Iceoryx)?)
        .event()
        .open_or_create()
        .map_err(|e| BridgeError::Iceoryx(IoxError::new(format!("creating `{name}`"), e)))?;
    let kick = service
        .listener_builder()
        .create()
        .map_err(|e| BridgeError::Iceoryx(IoxError::new(format!("listening on `{name}`"), e)))?;
    let (ready_tx, ready_rx) = crossbeam_channel::bounded(1);
    std::thread::Builder::new()
        .name("bridge-wake".into())
        .spawn(move || {
            // iceoryx2's inter-process ports stay on the thread that made them.
            let notifier = iox::node("bridge-wake").and_then(|node| {
                let service = node
                    .service_builder(&iox::service_name(&name)?)
                    .event()
                    .open_or_create()
                    .map_err(|e| IoxError::new(format!("opening `{name}`"), e))?;
                let notifier = service
                    .notifier_builder()
                    .create()
                    .map_err(|e| IoxError::new(format!("notifying on `{name}`"), e))?;
                Ok((node, notifier))
            });
            let (_node, notifier) = match notifier {
                Ok(made) => {
                    let _ = ready_tx.send(Ok(()));
                    made
                }
                Err(e) => {
                    let _ = ready_tx.send(Err(e));
                    return;
                }
            };
            while !stop.load(Ordering::Relaxed) {
                match carrier_wakes.timed_wait(|_| {}, IDLE) {
                    Ok(0) => {}
                    Ok(_) => {
                        if notifier.notify().is_err() {
                            break;
                        }
                    }
                    Err(_) => break,
                }
            }
        })
        .map_err(|e| BridgeError::Iceoryx(IoxError::new("starting the wake-up relay", e)))?;
    match ready_rx.recv() {
        Ok(Ok(())) => Ok(kick),
        Ok(Err(e)) => Err(BridgeError::Iceoryx(e)),
        Err(_) => Err(BridgeError::Ended),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zenoh_s_source_locations_are_cut_from_its_errors() {
        let zenoh = "Can not create a new TCP listener bound to tcp/127.0.0.1:7447: [127.0.0.1:7447: Address already in use (os error 98) at /root/.cargo/registry/src/zenoh-link-commons-1.10.2/src/tcp.rs:61.] at /root/.cargo/registry/src/zenoh-link-tcp-1.10.2/src/unicast.rs:338.";
        assert_eq!(
            without_source_locations(zenoh),
            "Can not create a new TCP listener bound to tcp/127.0.0.1:7447: [127.0.0.1:7447: Address already in use (os error 98).]."
        );
        assert_eq!(
            without_source_locations("no location at /x"),
            "no location at /x"
        );
    }
}
