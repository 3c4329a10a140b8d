//! The hosts of a dataflow across hosts, as the supervisor sees them.
//!
//! A host that runs no supervisor runs a [`HostAgent`]: its own launcher
//! for its actors, which reports over the bridge what the launcher sees
//! (deaths, restarts) and beats every [`WORD_PERIOD`], and takes the
//! supervisor's orders (signal an actor, stop). On the supervisor's host,
//! [`RemoteHosts`] turns those words into the launcher's own events, so a
//! remote actor's death is handled as a local one's, and tells a host whose
//! words stopped (its bridge stopped, its machine, the network) from one
//! that only lost an actor.

use crate::descriptor::Descriptor;
use crate::hosts::HostEntry;
use crate::iox::{IoxNode, RunId};
use crate::launcher::{ExitInfo, LaunchError, LaunchOptions, Launcher, LauncherEvent};
use crate::port::{PortError, Publisher, Subscriber, TopicOptions};
use iceoryx2::prelude::ZeroCopySend;
use std::collections::BTreeMap;
use std::time::{Duration, Instant};

/// Hosts to the supervisor: what their launchers saw, and that they live.
pub const WORD_TOPIC: &str = "hosts/word";
/// The supervisor to the hosts: signal an actor, stop, and that it lives.
pub const ORDER_TOPIC: &str = "hosts/order";
/// How often a host and the supervisor tell each other that they live.
pub const WORD_PERIOD: Duration = Duration::from_millis(100);

/// Queue sizes of both topics: a burst of deaths must not drop a word.
pub fn host_topic() -> TopicOptions {
    TopicOptions {
        subscriber_buffer: 64,
        history: 0,
        max_subscribers: 8,
        max_publishers: 8,
    }
}

/// What a [`HostWord`] says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum WordKind {
    /// The host lives (`ready`: all its actors are ready).
    Alive = 1,
    /// An actor died.
    Died = 2,
    /// An actor is ready again after a restart.
    Restarted = 3,
    /// An actor is dead for good (`text` says why).
    GaveUp = 4,
}

/// A host's word to the supervisor.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("vantage.HostWord.v1")]
#[repr(C)]
pub struct HostWord {
    /// The run ([`RunId::as_u64`]).
    pub run: u64,
    /// Counts the host's words from 1.
    pub seq: u64,
    /// The host's name, NUL-padded.
    pub host: [u8; 16],
    /// The actor the word is about, NUL-padded (empty for `Alive`).
    pub actor: [u8; 32],
    /// A [`WordKind`].
    pub kind: u32,
    /// The actor's pid (the dead one's, or the new one's).
    pub pid: u32,
    /// `Died`: the exit code, or the signal when `signalled` is 1.
    pub exit: i32,
    /// `Died`: 1 when `exit` is a signal.
    pub signalled: u32,
    /// `Died`: ms until the restart, or `u32::MAX` for none.
    pub restart_in_ms: u32,
    /// `Restarted`: restarts so far. `Alive`: 1 once every actor is ready.
    pub count: u32,
    /// `Restarted`: µs from the death until ready again.
    pub downtime_us: u64,
    /// `GaveUp`: why, NUL-padded UTF-8.
    pub text: [u8; 96],
}

/// What a [`HostOrder`] asks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum OrderKind {
    /// The supervisor lives.
    Alive = 1,
    /// Send `signal` to `actor`.
    Signal = 2,
    /// The run is over: stop every actor and end.
    Stop = 3,
}

/// The supervisor's order to a host.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("vantage.HostOrder.v1")]
#[repr(C)]
pub struct HostOrder {
    /// The run ([`RunId::as_u64`]).
    pub run: u64,
    /// Counts the supervisor's orders from 1.
    pub seq: u64,
    /// The host it is for, NUL-padded; empty for every host.
    pub host: [u8; 16],
    /// `Signal`: the actor, NUL-padded.
    pub actor: [u8; 32],
    /// An [`OrderKind`].
    pub kind: u32,
    /// `Signal`: the signal number.
    pub signal: i32,
}

/// `text` NUL-padded into `N` bytes, cut at a character boundary.
pub fn padded<const N: usize>(text: &str) -> [u8; N] {
    let mut out = [0u8; N];
    let mut end = text.len().min(N);
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    out[..end].copy_from_slice(&text.as_bytes()[..end]);
    out
}

/// The text of a NUL-padded field, or why it is none.
pub fn unpadded(field: &[u8], what: &str) -> Result<String, String> {
    let end = field.iter().position(|&b| b == 0).unwrap_or(field.len());
    if field[end..].iter().any(|&b| b != 0) {
        return Err(format!("{what}: bytes after its end"));
    }
    std::str::from_utf8(&field[..end])
        .map(str::to_string)
        .map_err(|_| format!("{what}: not UTF-8"))
}

fn word(run: u64, host: &str, kind: WordKind) -> HostWord {
    HostWord {
        run,
        seq: 0,
        host: padded(host),
        actor: [0; 32],
        kind: kind as u32,
        pid: 0,
        exit: 0,
        signalled: 0,
        restart_in_ms: u32::MAX,
        count: 0,
        downtime_us: 0,
        text: [0; 96],
    }
}

/// The word that tells the supervisor of a launcher event; None for the
/// events that stay on the host (node clean-ups, the frozen actor's kill
/// that its death then follows).
pub fn word_of(run: u64, host: &str, event: &LauncherEvent) -> Option<HostWord> {
    let w = match event {
        LauncherEvent::Died {
            actor,
            pid,
            exit,
            restart_in,
        } => {
            let (code, signalled) = match exit {
                ExitInfo::Code(c) => (*c, 0),
                ExitInfo::Signal(s) => (*s, 1),
            };
            HostWord {
                actor: padded(actor),
                pid: *pid,
                exit: code,
                signalled,
                restart_in_ms: restart_in
                    .map_or(u32::MAX, |d| d.as_millis().min(u32::MAX as u128 - 1) as u32),
                ..word(run, host, WordKind::Died)
            }
        }
        LauncherEvent::Restarted {
            actor,
            pid,
            restarts,
            downtime,
        } => HostWord {
            actor: padded(actor),
            pid: *pid,
            count: *restarts,
            downtime_us: downtime.as_micros() as u64,
            ..word(run, host, WordKind::Restarted)
        },
        LauncherEvent::GaveUp { actor, reason } => HostWord {
            actor: padded(actor),
            text: padded(reason),
            ..word(run, host, WordKind::GaveUp)
        },
        _ => return None,
    };
    Some(w)
}

/// What one remote host has said.
#[derive(Debug)]
struct Remote {
    entry: HostEntry,
    heard: Option<Instant>,
    ready: bool,
    lost: bool,
    last_seq: u64,
    restarts: BTreeMap<String, u32>,
}

/// The supervisor's view of the other hosts.
pub struct RemoteHosts {
    run: u64,
    words: Subscriber<HostWord>,
    orders: Publisher<HostOrder>,
    hosts: Vec<Remote>,
    link_timeout: Duration,
    beaten: Instant,
    seq: u64,
}

impl RemoteHosts {
    /// Opens the host topics of `run` for the hosts in `hosts` (every host
    /// but the supervisor's). A host not heard for `link_timeout` is lost.
    pub fn open(
        node: &IoxNode,
        run: &RunId,
        hosts: &[HostEntry],
        link_timeout: Duration,
    ) -> Result<Self, PortError> {
        Ok(Self {
            run: run.as_u64(),
            words: Subscriber::new(node, run, WORD_TOPIC, host_topic())?,
            orders: Publisher::new(node, run, ORDER_TOPIC, host_topic())?,
            hosts: hosts
                .iter()
                .map(|entry| Remote {
                    entry: entry.clone(),
                    heard: None,
                    ready: false,
                    lost: false,
                    last_seq: 0,
                    restarts: BTreeMap::new(),
                })
                .collect(),
            link_timeout,
            beaten: Instant::now() - WORD_PERIOD,
            seq: 0,
        })
    }

    /// The remote host that runs `actor`.
    pub fn host_of(&self, actor: &str) -> Option<&str> {
        self.hosts
            .iter()
            .find(|h| h.entry.actors.iter().any(|a| a == actor))
            .map(|h| h.entry.name.as_str())
    }

    fn order(
        &mut self,
        host: &str,
        kind: OrderKind,
        actor: &str,
        signal: i32,
    ) -> Result<(), PortError> {
        self.seq += 1;
        self.orders.send(HostOrder {
            run: self.run,
            seq: self.seq,
            host: padded(host),
            actor: padded(actor),
            kind: kind as u32,
            signal,
        })
    }

    /// Waits until every host has said that all its actors are ready, for
    /// at most `timeout`; says which hosts were not heard from, or not ready.
    pub fn wait_ready(&mut self, timeout: Duration) -> Result<(), String> {
        let deadline = Instant::now() + timeout;
        while self.hosts.iter().any(|h| !h.ready) {
            if Instant::now() >= deadline {
                let missing: Vec<String> = self
                    .hosts
                    .iter()
                    .filter(|h| !h.ready)
                    .map(|h| match h.heard {
                        None => format!("`{}` never heard from (is `vantage run --host {}` running there, and can its bridge reach this host's?)", h.entry.name, h.entry.name),
                        Some(_) => format!("`{}` heard from, but its actors are not all ready", h.entry.name),
                    })
                    .collect();
                return Err(format!(
                    "hosts not ready after {:.0} s: {}",
                    timeout.as_secs_f64(),
                    missing.join("; ")
                ));
            }
            // Events before ready (an actor restarting) are the host's own.
            let _ = self.poll();
            std::thread::sleep(Duration::from_millis(10));
        }
        Ok(())
    }

    /// Beats when due, reads the hosts' words, and returns what happened
    /// as launcher events: remote deaths and restarts, and hosts lost or
    /// back.
    pub fn poll(&mut self) -> Vec<LauncherEvent> {
        let mut events = Vec::new();
        if self.beaten.elapsed() >= WORD_PERIOD {
            self.beaten = Instant::now();
            // A failed beat shows at the hosts as silence.
            let _ = self.order("", OrderKind::Alive, "", 0);
        }
        loop {
            match self.words.receive() {
                Ok(Some(w)) => self.heard(w, &mut events),
                Ok(None) => break,
                Err(e) => {
                    eprintln!("hosts: reading their words: {e}");
                    break;
                }
            }
        }
        for h in &mut self.hosts {
            let silent = h.heard.map(|t| t.elapsed());
            if !h.lost && silent.is_some_and(|s| s > self.link_timeout) {
                h.lost = true;
                events.push(LauncherEvent::HostLost {
                    host: h.entry.name.clone(),
                    silent: silent.unwrap_or_default(),
                    actors: h.entry.actors.clone(),
                });
            }
        }
        events
    }

    fn heard(&mut self, w: HostWord, events: &mut Vec<LauncherEvent>) {
        if w.run != self.run {
            return;
        }
        let checked = unpadded(&w.host, "host").and_then(|host| {
            let actor = unpadded(&w.actor, "actor")?;
            Ok((host, actor))
        });
        let Ok((host, actor)) = checked else {
            eprintln!("hosts: a word with a malformed host or actor name; ignored");
            return;
        };
        let Some(h) = self.hosts.iter_mut().find(|h| h.entry.name == host) else {
            eprintln!("hosts: a word from `{host}`, which the descriptor does not name; ignored");
            return;
        };
        if w.seq <= h.last_seq {
            // A host restarted counts from 1 again; anything else is a repeat.
            if w.seq != 1 {
                return;
            }
        }
        h.last_seq = w.seq;
        h.heard = Some(Instant::now());
        if h.lost {
            h.lost = false;
            events.push(LauncherEvent::HostBack {
                host: host.clone(),
                actors: h.entry.actors.clone(),
            });
        }
        let known = h.entry.actors.contains(&actor);
        match w.kind {
            k if k == WordKind::Alive as u32 => h.ready = w.count == 1,
            k if k == WordKind::Died as u32 && known => {
                let exit = match w.signalled {
                    1 => ExitInfo::Signal(w.exit),
                    _ => ExitInfo::Code(w.exit),
                };
                let restart_in = (w.restart_in_ms != u32::MAX)
                    .then(|| Duration::from_millis(w.restart_in_ms as u64));
                events.push(LauncherEvent::Died {
                    actor,
                    pid: w.pid,
                    exit,
                    restart_in,
                });
            }
            k if k == WordKind::Restarted as u32 && known => {
                h.restarts.insert(actor.clone(), w.count);
                events.push(LauncherEvent::Restarted {
                    actor,
                    pid: w.pid,
                    restarts: w.count,
                    downtime: Duration::from_micros(w.downtime_us),
                });
            }
            k if k == WordKind::GaveUp as u32 && known => {
                let reason = unpadded(&w.text, "reason").unwrap_or_else(|e| e);
                events.push(LauncherEvent::GaveUp {
                    actor,
                    reason: format!("{reason} (on host `{host}`)"),
                });
            }
            _ => eprintln!(
                "hosts: a word of kind {} about `{actor}` from `{host}`; ignored",
                w.kind
            ),
        }
    }

    /// Asks the actor's host to send it `signal`; false when no remote host runs it.
    pub fn signal(&mut self, actor: &str, signal: i32) -> bool {
        let Some(host) = self.host_of(actor).map(str::to_string) else {
            return false;
        };
        self.order(&host, OrderKind::Signal, actor, signal).is_ok()
    }

    /// Restarts per remote actor, as their hosts reported them.
    pub fn restarts(&self) -> Vec<(String, u32)> {
        self.hosts
            .iter()
            .flat_map(|h| {
                h.entry
                    .actors
                    .iter()
                    .map(|a| (a.clone(), h.restarts.get(a).copied().unwrap_or(0)))
            })
            .collect()
    }

    /// Tells every host that the run is over (a few times: a word can be
    /// lost while a bridge is busy).
    pub fn stop(&mut self) {
        for _ in 0..3 {
            let _ = self.order("", OrderKind::Stop, "", 0);
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

/// How a host's share of a run ended.
#[derive(Debug)]
pub enum AgentError {
    /// Its launcher could not start its actors.
    Launch(LaunchError),
    /// Its host topics could not be opened.
    Port(PortError),
    /// The supervisor was silent for this long (its host ended, or the link).
    SupervisorSilent(Duration),
    /// One of its actors is dead for good.
    GaveUp {
        /// The actor.
        actor: String,
        /// Why.
        reason: String,
    },
    /// SIGINT or SIGTERM.
    Interrupted,
}

impl std::fmt::Display for AgentError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AgentError::Launch(e) => write!(f, "{e}"),
            AgentError::Port(e) => write!(f, "{e}"),
            AgentError::SupervisorSilent(d) => write!(
                f,
                "the supervisor's host was silent for {:.0} s (it ended, or the link to it is cut): stopping this host's actors",
                d.as_secs_f64()
            ),
            AgentError::GaveUp { actor, reason } => write!(f, "actor `{actor}` {reason}"),
            AgentError::Interrupted => write!(f, "interrupted"),
        }
    }
}

impl std::error::Error for AgentError {}

/// A host's share of a dataflow across hosts: its launcher, its words to
/// the supervisor, the supervisor's orders.
pub struct HostAgent {
    host: String,
    run: u64,
    words: Publisher<HostWord>,
    orders: Subscriber<HostOrder>,
    seq: u64,
    /// How long the supervisor may be silent, once heard, before this host stops.
    patience: Duration,
}

impl HostAgent {
    /// Opens the host topics of `run` as host `host`.
    pub fn open(
        node: &IoxNode,
        run: &RunId,
        host: &str,
        patience: Duration,
    ) -> Result<Self, PortError> {
        Ok(Self {
            host: host.to_string(),
            run: run.as_u64(),
            words: Publisher::new(node, run, WORD_TOPIC, host_topic())?,
            orders: Subscriber::new(node, run, ORDER_TOPIC, host_topic())?,
            seq: 0,
            patience,
        })
    }

    fn say(&mut self, mut w: HostWord) {
        self.seq += 1;
        w.seq = self.seq;
        // A lost word shows at the supervisor as silence, then as the link's loss.
        let _ = self.words.send(w);
    }

    fn alive(&mut self, ready: bool) {
        let w = HostWord {
            count: ready as u32,
            ..word(self.run, &self.host, WordKind::Alive)
        };
        self.say(w);
    }

    /// Starts `desc`'s actors (this host's share) and serves the
    /// supervisor until it says stop; a supervisor silent for longer than
    /// the patience ends the host too.
    pub fn serve(&mut self, desc: Descriptor, opts: LaunchOptions) -> Result<(), AgentError> {
        let mut launcher = Launcher::start(desc, opts).map_err(AgentError::Launch)?;
        eprintln!(
            "host {}: {} actors ready; waiting for the supervisor's orders",
            self.host,
            launcher.descriptor().actors.len()
        );
        let started = Instant::now();
        let mut heard: Option<Instant> = None;
        let mut beaten = Instant::now() - WORD_PERIOD;
        loop {
            if crate::signal::termination_requested() {
                launcher.shutdown();
                return Err(AgentError::Interrupted);
            }
            if beaten.elapsed() >= WORD_PERIOD {
                beaten = Instant::now();
                self.alive(true);
            }
            for event in launcher.poll(Duration::from_millis(10)) {
                eprintln!("host {}: {event}", self.host);
                if let Some(w) = word_of(self.run, &self.host, &event) {
                    self.say(w);
                }
                if let LauncherEvent::GaveUp { actor, reason } = event {
                    // Let the supervisor hear it before this host ends.
                    std::thread::sleep(3 * WORD_PERIOD);
                    launcher.shutdown();
                    return Err(AgentError::GaveUp { actor, reason });
                }
            }
            let orders = match self.take_orders(&launcher) {
                Ok(orders) => orders,
                Err(e) => {
                    launcher.shutdown();
                    return Err(AgentError::Port(e));
                }
            };
            if orders.stop {
                launcher.shutdown();
                return Ok(());
            }
            if orders.heard {
                heard = Some(Instant::now());
            }
            let silent = heard.unwrap_or(started).elapsed();
            if heard.is_some() && silent > self.patience {
                launcher.shutdown();
                return Err(AgentError::SupervisorSilent(silent));
            }
        }
    }

    /// Carries out the supervisor's orders that arrived.
    fn take_orders(&mut self, launcher: &Launcher) -> Result<Orders, PortError> {
        let mut orders = Orders::default();
        while let Some(o) = self.orders.receive()? {
            if o.run != self.run {
                continue;
            }
            let (Ok(host), Ok(actor)) = (unpadded(&o.host, "host"), unpadded(&o.actor, "actor"))
            else {
                eprintln!(
                    "host {}: an order with a malformed name; ignored",
                    self.host
                );
                continue;
            };
            if !(host.is_empty() || host == self.host) {
                continue;
            }
            orders.heard = true;
            match o.kind {
                k if k == OrderKind::Alive as u32 => {}
                k if k == OrderKind::Stop as u32 => orders.stop = true,
                k if k == OrderKind::Signal as u32 => match launcher.signal(&actor, o.signal) {
                    Some(pid) => eprintln!("host {}: signal {} to `{actor}` (pid {pid}), as the supervisor asked", self.host, o.signal),
                    None => eprintln!("host {}: the supervisor asked to signal `{actor}`, which is not running here", self.host),
                },
                other => eprintln!("host {}: an order of kind {other}; ignored", self.host),
            }
        }
        Ok(orders)
    }
}

/// What a round of orders asked.
#[derive(Debug, Default)]
struct Orders {
    /// The supervisor was heard.
    heard: bool,
    /// The run is over.
    stop: bool,
}
