//! Spawns a descriptor's actors as child processes, waits until each is ready,
//! restarts the ones that die by their policy, and tears all of them down on
//! exit or signal.
//!
//! No child outlives the launcher: each child asks the kernel for SIGKILL when
//! its parent dies (PR_SET_PDEATHSIG), which also covers a SIGKILLed launcher.
//! The kernel sends that signal when the *thread* that forked the child ends,
//! so a [`Launcher`] is driven from one long-lived thread (the one that created
//! it); it is deliberately not `Send`.

use crate::descriptor::{ActorEntry, Descriptor, RestartMode};
use crate::iox::{self, IoxError, RunId};
use crossbeam_channel::{Receiver, Sender};
use std::collections::VecDeque;
use std::io::BufRead;
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::PathBuf;
use std::process::{Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// How an actor process ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExitInfo {
    /// Exited with this status code (-1 when the status could not be read).
    Code(i32),
    /// Killed by this signal number.
    Signal(i32),
}

impl ExitInfo {
    fn from_status(status: ExitStatus) -> Self {
        match (status.code(), status.signal()) {
            (Some(c), _) => ExitInfo::Code(c),
            (None, Some(s)) => ExitInfo::Signal(s),
            (None, None) => ExitInfo::Code(-1),
        }
    }

    /// Whether the process exited with code 0.
    pub fn is_success(self) -> bool {
        self == ExitInfo::Code(0)
    }
}

impl std::fmt::Display for ExitInfo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ExitInfo::Code(c) => write!(f, "exit code {c}"),
            ExitInfo::Signal(s) => write!(f, "killed by signal {s}"),
        }
    }
}

/// What the launcher tells the supervisor loop.
#[derive(Debug, Clone, PartialEq)]
pub enum LauncherEvent {
    /// An actor process died; `restart_in` is the backoff before it is started
    /// again, `None` when it will not be.
    Died {
        /// Instance name of the actor.
        actor: String,
        /// Pid of the process that died.
        pid: u32,
        /// How it ended.
        exit: ExitInfo,
        /// Delay before the restart; `None` when it will not be restarted.
        restart_in: Option<Duration>,
    },
    /// A restarted actor is ready again; `downtime` runs from its death.
    Restarted {
        /// Instance name of the actor.
        actor: String,
        /// Pid of the new process.
        pid: u32,
        /// Restarts of this actor so far, this one included.
        restarts: u32,
        /// Time from its death until it was ready again.
        downtime: Duration,
    },
    /// An actor is dead for good: its policy is `never`, or it used up its restarts.
    GaveUp {
        /// Instance name of the actor.
        actor: String,
        /// Why: the policy, the restart limit, or a failed spawn.
        reason: String,
    },
    /// An actor ended with exit code 0 under policy `on-failure`: its work is done.
    Finished {
        /// Instance name of the actor.
        actor: String,
    },
    /// A ready actor sent no heartbeat for longer than the descriptor's
    /// `heartbeat_timeout_s` (stopped, or frozen): it was killed, and its
    /// death follows as a `Died` event.
    Unresponsive {
        /// Instance name of the actor.
        actor: String,
        /// How long it had been silent.
        silent: Duration,
    },
    /// A restarted actor not ready within the ready timeout; killed.
    NeverReady {
        /// Instance name of the actor.
        actor: String,
        /// How long it had been starting.
        waited: Duration,
    },
    /// Another host of the dataflow went silent (its bridge stopped, its
    /// machine, the network): its actors are out of reach.
    HostLost {
        /// The host's name.
        host: String,
        /// How long it had been silent.
        silent: Duration,
        /// Its actors.
        actors: Vec<String>,
    },
    /// A lost host is heard from again.
    HostBack {
        /// The host's name.
        host: String,
        /// Its actors.
        actors: Vec<String>,
    },
    /// iceoryx2 reported dead nodes whose resources were removed.
    CleanedDeadNodes {
        /// Name and pid of each dead node of this launcher's actors whose
        /// resources were removed.
        nodes: Vec<(String, u32)>,
        /// The same for dead nodes of other processes (another run's
        /// actors, a crashed tool): the clean-up is for everyone.
        others: Vec<(String, u32)>,
    },
}

impl std::fmt::Display for LauncherEvent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let text = match self {
            LauncherEvent::Died {
                actor,
                pid,
                exit,
                restart_in,
            } => match restart_in {
                Some(d) => format!(
                    "actor `{actor}` (pid {pid}) died ({exit}); restarting in {} ms",
                    d.as_millis()
                ),
                None => format!("actor `{actor}` (pid {pid}) died ({exit})"),
            },
            LauncherEvent::Restarted {
                actor,
                pid,
                restarts,
                downtime,
            } => format!(
                "actor `{actor}` restarted as pid {pid} (restart {restarts}, down {:.0} ms)",
                downtime.as_secs_f64() * 1e3
            ),
            LauncherEvent::GaveUp { actor, reason } => {
                format!("actor `{actor}` {reason}: giving up")
            }
            LauncherEvent::Finished { actor } => format!("actor `{actor}` finished"),
            LauncherEvent::Unresponsive { actor, silent } => format!(
                "actor `{actor}` sent no heartbeat for {:.0} ms: killed as frozen",
                silent.as_secs_f64() * 1e3
            ),
            LauncherEvent::NeverReady { actor, waited } => format!(
                "actor `{actor}` not ready {:.1} s after its restart (ready_timeout_s in [run]): killed",
                waited.as_secs_f64()
            ),
            LauncherEvent::HostLost { host, silent, actors } => format!(
                "host `{host}` not heard from for {:.0} ms: its bridge stopped, its machine, or the network between; its actors ({}) are out of reach",
                silent.as_secs_f64() * 1e3,
                actors.join(", ")
            ),
            LauncherEvent::HostBack { host, .. } => {
                format!("host `{host}` is heard from again")
            }
            LauncherEvent::CleanedDeadNodes { nodes, others } => {
                let list = |v: &[(String, u32)]| -> String {
                    let named: Vec<String> =
                        v.iter().map(|(n, p)| format!("{n} (pid {p})")).collect();
                    named.join(", ")
                };
                match (nodes.is_empty(), others.is_empty()) {
                    (false, true) => format!("removed stale resources of dead nodes: {}", list(nodes)),
                    (true, _) => format!(
                        "removed stale resources of dead nodes of other processes (not this run's): {}",
                        list(others)
                    ),
                    (false, false) => format!(
                        "removed stale resources of dead nodes: {}; and of other processes' (not this run's): {}",
                        list(nodes),
                        list(others)
                    ),
                }
            }
        };
        f.write_str(&text)
    }
}

/// Reports removed dead nodes, this launcher's actors' (`own`: their
/// pids) apart from other processes'.
fn push_cleaned(
    own: &std::collections::HashSet<u32>,
    removed: Vec<(String, u32)>,
    events: &mut Vec<LauncherEvent>,
) {
    if removed.is_empty() {
        return;
    }
    let (nodes, others) = removed.into_iter().partition(|(_, pid)| own.contains(pid));
    events.push(LauncherEvent::CleanedDeadNodes { nodes, others });
}

/// Why a dataflow could not be started.
#[derive(Debug)]
pub enum LaunchError {
    /// Cleaning the shared memory of earlier runs failed.
    Cleanup(IoxError),
    /// The actor's process could not be spawned.
    Spawn {
        /// Instance name of the actor.
        actor: String,
        /// The command that failed (`EXE actor KIND`).
        command: String,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// An actor exited before it announced it was ready.
    EndedEarly {
        /// Instance name of the actor.
        actor: String,
        /// How it ended.
        exit: ExitInfo,
    },
    /// Another live dataflow already uses this run id.
    RunInUse(String),
    /// Actors did not announce readiness within the descriptor's timeout.
    NotReady {
        /// Instance names of the actors not ready.
        actors: Vec<String>,
        /// The ready timeout that passed, seconds.
        timeout_s: f64,
    },
}

impl std::fmt::Display for LaunchError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LaunchError::Cleanup(e) => write!(f, "cleaning up earlier runs: {e}"),
            LaunchError::Spawn {
                actor,
                command,
                source,
            } => write!(f, "cannot start actor `{actor}` ({command}): {source}"),
            LaunchError::EndedEarly { actor, exit } => write!(
                f,
                "actor `{actor}` ended before it was ready ({exit}); its messages are above"
            ),
            LaunchError::RunInUse(run) => write!(
                f,
                "run `{run}` is live (another launch uses it): stop that one first (a run across hosts is named after its descriptor's file, so two runs of one descriptor on one host collide)"
            ),
            LaunchError::NotReady { actors, timeout_s } => {
                let names: Vec<String> = actors.iter().map(|a| format!("`{a}`")).collect();
                write!(
                    f,
                    "{} not ready after {timeout_s:.1} s (ready_timeout_s in [run])",
                    names.join(", ")
                )
            }
        }
    }
}

impl std::error::Error for LaunchError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            LaunchError::Cleanup(e) => Some(e),
            LaunchError::Spawn { source, .. } => Some(source),
            _ => None,
        }
    }
}

enum Msg {
    Ready {
        idx: usize,
        generation: u64,
    },
    Alive {
        idx: usize,
        generation: u64,
    },
    Exited {
        idx: usize,
        generation: u64,
        exit: ExitInfo,
    },
}

/// A death this soon after the process started counts toward a crash loop.
const CRASH_LOOP: Duration = Duration::from_secs(1);

/// The delay before a restart after `quick_deaths` deaths in a row, each
/// within `CRASH_LOOP` of its start: the initial delay, doubled for each
/// such death after the first, at most `backoff_max`.
fn backoff(policy: &crate::descriptor::RestartPolicy, quick_deaths: u32) -> Duration {
    let factor = 1u32 << quick_deaths.saturating_sub(1).min(16);
    policy
        .backoff_initial
        .saturating_mul(factor)
        .min(policy.backoff_max)
}

struct ActorProc {
    entry: ActorEntry,
    pid: Option<u32>,
    generation: u64,
    ready: bool,
    /// Deaths inside the restart window, for the restart limit.
    deaths: VecDeque<Instant>,
    /// Deaths in a row within `CRASH_LOOP` of their start: the backoff's exponent.
    quick_deaths: u32,
    /// When the current process was started.
    started_at: Instant,
    restarts: u32,
    restart_at: Option<Instant>,
    died_at: Option<Instant>,
    gave_up: bool,
    /// The last heartbeat (or the ready line) of the current process.
    alive_at: Instant,
    /// Killed for silence; its exit is still to come.
    silenced: bool,
}

/// Options for starting a dataflow.
#[derive(Debug, Clone)]
pub struct LaunchOptions {
    /// The `vantage` executable to run as `EXE actor KIND ...`.
    pub exe: PathBuf,
    /// The run every actor joins (passed as `--run`).
    pub run: RunId,
    /// Extra arguments appended to every actor's command line.
    pub extra_args: Vec<String>,
}

/// A running dataflow.
pub struct Launcher {
    run: RunId,
    desc: Descriptor,
    opts: LaunchOptions,
    actors: Vec<ActorProc>,
    tx: Sender<Msg>,
    rx: Receiver<Msg>,
    last_node_scan: Instant,
    /// Pids of every actor process this launcher started: a dead node
    /// with one of them is this run's.
    own_pids: std::collections::HashSet<u32>,
    /// When liveness was last judged (see `silence_frozen`).
    last_liveness_check: Instant,
    shut_down: bool,
    /// Raw pointers are !Send: the launcher must stay on the thread that forked
    /// its children (see the module docs).
    _not_send: std::marker::PhantomData<*const ()>,
}

/// What [`clean_leftovers`] removed.
#[derive(Debug, Default, Clone, PartialEq, Eq)]
pub struct Leftovers {
    /// Dead nodes (name, pid) whose resources were removed.
    pub nodes: Vec<(String, u32)>,
    /// Orphan services removed.
    pub services: Vec<String>,
}

/// Removes what killed runs left behind: dead nodes' resources, then services
/// of other runs that no living process uses. Returns what it removed.
pub fn clean_leftovers(keep: Option<&RunId>) -> Result<Leftovers, LaunchError> {
    crate::private::ensure().map_err(LaunchError::Cleanup)?;
    let report = iox::remove_dead_nodes().map_err(LaunchError::Cleanup)?;
    let node = iox::node("vantage-cleaner").map_err(LaunchError::Cleanup)?;
    let services = iox::remove_orphan_services(&node, keep).map_err(LaunchError::Cleanup)?;
    Ok(Leftovers {
        nodes: report.removed,
        services,
    })
}

impl Launcher {
    /// Cleans leftovers of earlier killed runs, spawns every actor and waits
    /// until all report ready (or the descriptor's ready timeout passes).
    pub fn start(desc: Descriptor, opts: LaunchOptions) -> Result<Self, LaunchError> {
        crate::signal::install_termination_handler();
        // Joining a live run would mix two dataflows on one set of topics.
        if iox::run_is_live(&opts.run).map_err(LaunchError::Cleanup)? {
            return Err(LaunchError::RunInUse(opts.run.to_string()));
        }
        clean_leftovers(Some(&opts.run))?;
        let (tx, rx) = crossbeam_channel::unbounded();
        let actors = desc
            .actors
            .iter()
            .map(|entry| ActorProc {
                entry: entry.clone(),
                pid: None,
                generation: 0,
                ready: false,
                deaths: VecDeque::new(),
                quick_deaths: 0,
                started_at: Instant::now(),
                restarts: 0,
                restart_at: None,
                died_at: None,
                gave_up: false,
                alive_at: Instant::now(),
                silenced: false,
            })
            .collect();
        let mut launcher = Launcher {
            run: opts.run.clone(),
            desc,
            opts,
            actors,
            tx,
            rx,
            last_node_scan: Instant::now(),
            own_pids: std::collections::HashSet::new(),
            last_liveness_check: Instant::now(),
            shut_down: false,
            _not_send: std::marker::PhantomData,
        };
        for idx in 0..launcher.actors.len() {
            if let Err(e) = launcher.spawn(idx) {
                launcher.shutdown();
                return Err(e);
            }
        }
        let deadline = Instant::now() + launcher.desc.ready_timeout;
        while launcher.actors.iter().any(|a| !a.ready) {
            let now = Instant::now();
            let msg = if now < deadline {
                launcher.rx.recv_timeout(deadline - now).ok()
            } else {
                None
            };
            match msg {
                Some(Msg::Ready { idx, generation })
                    if launcher.actors[idx].generation == generation =>
                {
                    launcher.actors[idx].ready = true;
                }
                Some(Msg::Exited {
                    idx,
                    generation,
                    exit,
                }) if launcher.actors[idx].generation == generation => {
                    let name = launcher.actors[idx].entry.name.clone();
                    launcher.actors[idx].pid = None;
                    launcher.shutdown();
                    return Err(LaunchError::EndedEarly { actor: name, exit });
                }
                Some(Msg::Alive { idx, generation })
                    if launcher.actors[idx].generation == generation =>
                {
                    launcher.actors[idx].alive_at = Instant::now();
                }
                Some(_) => {}
                None => {
                    let actors: Vec<String> = launcher
                        .actors
                        .iter()
                        .filter(|a| !a.ready)
                        .map(|a| a.entry.name.clone())
                        .collect();
                    launcher.shutdown();
                    let timeout_s = launcher.desc.ready_timeout.as_secs_f64();
                    return Err(LaunchError::NotReady { actors, timeout_s });
                }
            }
        }
        Ok(launcher)
    }

    /// The run the dataflow belongs to.
    pub fn run_id(&self) -> &RunId {
        &self.run
    }

    /// The descriptor the dataflow was started from.
    pub fn descriptor(&self) -> &Descriptor {
        &self.desc
    }

    /// Pid of a running actor instance.
    pub fn pid(&self, actor: &str) -> Option<u32> {
        self.actors
            .iter()
            .find(|a| a.entry.name == actor)
            .and_then(|a| a.pid)
    }

    /// Sends SIGKILL to a running actor (fault injection); returns its pid,
    /// or None when it is not running. The death is then seen and handled
    /// like any other: reported as [`LauncherEvent::Died`], restarted by policy.
    pub fn kill(&self, actor: &str) -> Option<u32> {
        self.signal(actor, libc::SIGKILL)
    }

    /// Sends `signal` to a running actor (fault injection: SIGSTOP freezes
    /// it, which its silent heartbeat then reveals); returns its pid, or
    /// None when it is not running.
    pub fn signal(&self, actor: &str, signal: i32) -> Option<u32> {
        let pid = self.pid(actor)?;
        // SAFETY: kill(2) on our own child's pid; no memory is involved.
        unsafe { libc::kill(pid as i32, signal) };
        Some(pid)
    }

    /// Restarts so far, per actor instance.
    pub fn restarts(&self) -> Vec<(String, u32)> {
        self.actors
            .iter()
            .map(|a| (a.entry.name.clone(), a.restarts))
            .collect()
    }

    /// True while at least one actor is running or due to restart.
    pub fn any_alive(&self) -> bool {
        self.actors
            .iter()
            .any(|a| a.pid.is_some() || a.restart_at.is_some())
    }

    fn spawn(&mut self, idx: usize) -> Result<(), LaunchError> {
        let a = &mut self.actors[idx];
        a.generation += 1;
        a.ready = false;
        a.silenced = false;
        a.started_at = Instant::now();
        let generation = a.generation;
        let mut cmd = match &a.entry.command {
            Some(argv) => external_command(argv, self.run.as_str(), &a.entry),
            None => {
                let mut cmd = Command::new(&self.opts.exe);
                cmd.arg("actor")
                    .arg(&a.entry.kind)
                    .arg("--run")
                    .arg(self.run.as_str())
                    .arg("--name")
                    .arg(&a.entry.name)
                    .arg("--params")
                    .arg(a.entry.params.to_json())
                    .args(&self.opts.extra_args);
                cmd
            }
        };
        cmd.stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit());
        // SAFETY: getpid has no preconditions.
        let launcher_pid = unsafe { libc::getpid() };
        // SAFETY: only async-signal-safe calls between fork and exec.
        unsafe {
            cmd.pre_exec(move || {
                // Own process group: a terminal's Ctrl-C reaches the launcher,
                // which then stops the actors in order.
                libc::setpgid(0, 0);
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
                // The launcher may have died between fork and prctl.
                if libc::getppid() != launcher_pid {
                    libc::_exit(70);
                }
                Ok(())
            });
        }
        // The command as run, placeholders filled in ({python} named).
        let shown = std::iter::once(cmd.get_program())
            .chain(cmd.get_args())
            .map(|s| s.to_string_lossy())
            .collect::<Vec<_>>()
            .join(" ");
        let shown = match &a.entry.command {
            Some(argv) if argv[0].contains("{python}") => {
                format!("{shown}; the interpreter is VANTAGE_PYTHON's, else python3")
            }
            _ => shown,
        };
        let mut child = cmd.spawn().map_err(|source| LaunchError::Spawn {
            actor: a.entry.name.clone(),
            command: shown,
            source,
        })?;
        a.pid = Some(child.id());
        self.own_pids.insert(child.id());
        let stdout = child.stdout.take();
        let name = a.entry.name.clone();
        let tx = self.tx.clone();
        std::thread::spawn(move || {
            if let Some(stdout) = stdout {
                for line in std::io::BufReader::new(stdout).lines() {
                    let Ok(line) = line else { break };
                    let sent = match line.trim() {
                        crate::READY_LINE => tx.send(Msg::Ready { idx, generation }),
                        crate::ALIVE_LINE => tx.send(Msg::Alive { idx, generation }),
                        _ => Ok(()),
                    };
                    if sent.is_err() {
                        break;
                    }
                    if ![crate::READY_LINE, crate::ALIVE_LINE].contains(&line.trim()) {
                        // Actors log to stderr; anything else on stdout is shown, not lost.
                        eprintln!("[{name}] {line}");
                    }
                }
            }
        });
        let tx = self.tx.clone();
        std::thread::spawn(move || {
            let exit = match child.wait() {
                Ok(status) => ExitInfo::from_status(status),
                Err(_) => ExitInfo::Code(-1),
            };
            let _ = tx.send(Msg::Exited {
                idx,
                generation,
                exit,
            });
        });
        Ok(())
    }

    /// Handles what happened since the last call, for at most `timeout`:
    /// deaths, restarts that are due, readiness of restarted actors, and a
    /// periodic iceoryx2 dead-node scan. Returns the events in order.
    pub fn poll(&mut self, timeout: Duration) -> Vec<LauncherEvent> {
        let mut events = Vec::new();
        if self.shut_down {
            return events;
        }
        let deadline = Instant::now() + timeout;
        loop {
            let now = Instant::now();
            // Wake for the earliest due restart, or the deadline.
            let next_restart = self.actors.iter().filter_map(|a| a.restart_at).min();
            let wake = next_restart.map_or(deadline, |t| t.min(deadline));
            let msg = if wake > now {
                self.rx.recv_timeout(wake - now).ok()
            } else {
                self.rx.try_recv().ok()
            };
            if let Some(msg) = msg {
                self.handle(msg, &mut events);
            }
            // Everything already queued first: a heartbeat waiting in the
            // queue is a live actor, however late this poll comes.
            while let Ok(msg) = self.rx.try_recv() {
                self.handle(msg, &mut events);
            }
            self.silence_frozen(&mut events);
            self.restart_due(&mut events);
            if self.last_node_scan.elapsed() >= Duration::from_millis(500) {
                self.last_node_scan = Instant::now();
                if let Ok(report) = iox::remove_dead_nodes() {
                    push_cleaned(&self.own_pids, report.removed, &mut events);
                }
            }
            if Instant::now() >= deadline || !events.is_empty() {
                // Collect whatever else is already queued without waiting.
                while let Ok(msg) = self.rx.try_recv() {
                    self.handle(msg, &mut events);
                }
                return events;
            }
        }
    }

    /// Kills every ready actor whose heartbeat stopped; its exit then goes
    /// the way of any death (its restart policy applies).
    fn silence_frozen(&mut self, events: &mut Vec<LauncherEvent>) {
        let timeout = self.desc.heartbeat_timeout;
        // A launcher that was not polled for a while (its thread busy or
        // descheduled) saw nothing in that gap: it cannot judge silence
        // across it, so the clocks restart.
        let gap = self.last_liveness_check.elapsed();
        self.last_liveness_check = Instant::now();
        if gap > timeout / 2 {
            for a in &mut self.actors {
                let grace = Instant::now().checked_sub(timeout / 2);
                a.alive_at = a.alive_at.max(grace.unwrap_or(a.alive_at));
            }
        }
        let ready_timeout = self.desc.ready_timeout;
        for a in &mut self.actors {
            // A restarted process that never says it is ready (frozen while
            // starting) is as stuck as a silent one: its limit is the
            // descriptor's ready timeout.
            let starting = a.started_at.elapsed();
            if let Some(pid) = a
                .pid
                .filter(|_| !a.ready && !a.silenced && starting > ready_timeout)
            {
                // SAFETY: as below.
                unsafe { libc::kill(pid as i32, libc::SIGKILL) };
                a.silenced = true;
                events.push(LauncherEvent::NeverReady {
                    actor: a.entry.name.clone(),
                    waited: starting,
                });
                continue;
            }
            let silent = a.alive_at.elapsed();
            let Some(pid) = a.pid.filter(|_| a.ready && !a.silenced && silent > timeout) else {
                continue;
            };
            // SAFETY: kill has no memory preconditions; the pid is our child,
            // not yet reaped (its waiter thread has not reported an exit).
            unsafe { libc::kill(pid as i32, libc::SIGKILL) };
            a.silenced = true;
            events.push(LauncherEvent::Unresponsive {
                actor: a.entry.name.clone(),
                silent,
            });
        }
    }

    fn handle(&mut self, msg: Msg, events: &mut Vec<LauncherEvent>) {
        match msg {
            Msg::Alive { idx, generation } => {
                let a = &mut self.actors[idx];
                if a.generation == generation {
                    a.alive_at = Instant::now();
                }
            }
            Msg::Ready { idx, generation } => {
                let a = &mut self.actors[idx];
                if a.generation != generation {
                    return;
                }
                a.ready = true;
                a.alive_at = Instant::now();
                if let (Some(died), Some(pid)) = (a.died_at.take(), a.pid) {
                    events.push(LauncherEvent::Restarted {
                        actor: a.entry.name.clone(),
                        pid,
                        restarts: a.restarts,
                        downtime: died.elapsed(),
                    });
                }
            }
            Msg::Exited {
                idx,
                generation,
                exit,
            } => {
                let a = &mut self.actors[idx];
                if a.generation != generation {
                    return;
                }
                let pid = a.pid.take().unwrap_or(0);
                a.ready = false;
                let now = Instant::now();
                let policy = a.entry.restart;
                let name = a.entry.name.clone();
                // Its node is dead now: free the resources before anyone reopens them.
                if let Ok(report) = iox::remove_dead_nodes() {
                    push_cleaned(&self.own_pids, report.removed, events);
                }
                let restart = match policy.mode {
                    RestartMode::Never => Err(format!("died ({exit}); restart policy is `never`")),
                    RestartMode::OnFailure if exit.is_success() => {
                        events.push(LauncherEvent::Finished { actor: name });
                        return;
                    }
                    RestartMode::OnFailure | RestartMode::Always => {
                        while a
                            .deaths
                            .front()
                            .is_some_and(|t| now.duration_since(*t) > policy.window)
                        {
                            a.deaths.pop_front();
                        }
                        if a.deaths.len() as u32 >= policy.max_restarts {
                            Err(format!(
                                "died ({exit}) after {} restarts within {:.1} s (max_restarts)",
                                a.deaths.len(),
                                policy.window.as_secs_f64()
                            ))
                        } else {
                            // A process that ran for a while was healthy: it
                            // comes back after the initial delay. Only a
                            // crash loop (deaths soon after each start)
                            // backs off further.
                            let quick = now.duration_since(a.started_at) < CRASH_LOOP;
                            a.quick_deaths = if quick { a.quick_deaths + 1 } else { 0 };
                            Ok(backoff(&policy, a.quick_deaths))
                        }
                    }
                };
                a.deaths.push_back(now);
                a.died_at = Some(now);
                match restart {
                    Ok(delay) => {
                        a.restart_at = Some(now + delay);
                        events.push(LauncherEvent::Died {
                            actor: name,
                            pid,
                            exit,
                            restart_in: Some(delay),
                        });
                    }
                    Err(reason) => {
                        a.gave_up = true;
                        events.push(LauncherEvent::Died {
                            actor: name.clone(),
                            pid,
                            exit,
                            restart_in: None,
                        });
                        events.push(LauncherEvent::GaveUp {
                            actor: name,
                            reason,
                        });
                    }
                }
            }
        }
    }

    fn restart_due(&mut self, events: &mut Vec<LauncherEvent>) {
        let now = Instant::now();
        for idx in 0..self.actors.len() {
            if self.actors[idx].restart_at.is_some_and(|t| t <= now) {
                self.actors[idx].restart_at = None;
                self.actors[idx].restarts += 1;
                if let Err(e) = self.spawn(idx) {
                    let a = &mut self.actors[idx];
                    a.gave_up = true;
                    events.push(LauncherEvent::GaveUp {
                        actor: a.entry.name.clone(),
                        reason: e.to_string(),
                    });
                }
            }
        }
    }

    /// Sends SIGTERM to every actor, waits up to the descriptor's stop timeout,
    /// SIGKILLs the rest and removes what they left in shared memory.
    pub fn shutdown(&mut self) {
        if self.shut_down {
            return;
        }
        self.shut_down = true;
        for a in &mut self.actors {
            a.restart_at = None;
            if let Some(pid) = a.pid {
                // SAFETY: pid is our live child (we have not seen it exit).
                unsafe { libc::kill(pid as i32, libc::SIGTERM) };
            }
        }
        let deadline = Instant::now() + self.desc.stop_timeout;
        let mut killed = false;
        while self.actors.iter().any(|a| a.pid.is_some()) {
            let now = Instant::now();
            if now >= deadline && !killed {
                for a in &self.actors {
                    if let Some(pid) = a.pid {
                        // SAFETY: as above.
                        unsafe { libc::kill(pid as i32, libc::SIGKILL) };
                    }
                }
                killed = true;
            }
            let wait = if killed {
                Duration::from_secs(2)
            } else {
                deadline.saturating_duration_since(now)
            };
            match self.rx.recv_timeout(wait) {
                Ok(Msg::Exited {
                    idx, generation, ..
                }) if self.actors[idx].generation == generation => {
                    self.actors[idx].pid = None;
                }
                Ok(_) => {}
                Err(_) if killed => break,
                Err(_) => {}
            }
        }
        let _ = iox::remove_dead_nodes();
    }
}

impl Drop for Launcher {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// The interpreter `{python}` stands for in an external command:
/// `$VANTAGE_PYTHON`, else `python3` from PATH.
pub fn python_interpreter() -> String {
    match std::env::var("VANTAGE_PYTHON") {
        Ok(p) if !p.is_empty() => p,
        _ => "python3".to_string(),
    }
}

/// What a built-in actor gets as arguments, given to an external one in its
/// environment: `VANTAGE_RUN`, `VANTAGE_ACTOR`, `VANTAGE_PARAMS` (JSON), the
/// services' name prefix `VANTAGE_SERVICE_PREFIX` (`vantage/RUN/`), and this
/// user's iceoryx2 prefix and root (`VANTAGE_IOX_PREFIX`, `VANTAGE_IOX_ROOT`),
/// so that it opens the same shared memory.
pub fn external_environment<'a>(
    cmd: &'a mut Command,
    run: &str,
    name: &str,
    params_json: &str,
) -> &'a mut Command {
    cmd.env("VANTAGE_RUN", run)
        .env("VANTAGE_ACTOR", name)
        .env("VANTAGE_PARAMS", params_json)
        .env(
            "VANTAGE_SERVICE_PREFIX",
            format!("{}/{run}/", crate::iox::SERVICE_ROOT),
        )
        .env("VANTAGE_IOX_PREFIX", crate::private::prefix())
        .env("VANTAGE_IOX_ROOT", crate::private::root())
}

/// An external actor's process: its command line with `{run}`, `{name}` and
/// `{python}` filled in, and its [`external_environment`].
fn external_command(argv: &[String], run: &str, entry: &crate::descriptor::ActorEntry) -> Command {
    let python = python_interpreter();
    let fill = |s: &String| {
        s.replace("{run}", run)
            .replace("{name}", &entry.name)
            .replace("{python}", &python)
    };
    let mut cmd = Command::new(fill(&argv[0]));
    cmd.args(argv[1..].iter().map(fill));
    external_environment(&mut cmd, run, &entry.name, &entry.params.to_json());
    cmd
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn removed_dead_nodes_of_other_processes_are_not_claimed_as_this_runs() {
        let own: std::collections::HashSet<u32> = [11, 12].into();
        let mut events = Vec::new();
        push_cleaned(&own, Vec::new(), &mut events);
        assert!(events.is_empty(), "nothing removed, nothing said");
        let removed = vec![("fusion".to_string(), 12), ("fusion".to_string(), 99)];
        push_cleaned(&own, removed, &mut events);
        let text = events[0].to_string();
        assert!(
            text.starts_with("removed stale resources of dead nodes: fusion (pid 12); and of other processes' (not this run's): fusion (pid 99)"),
            "{text}"
        );
        let mut events = Vec::new();
        push_cleaned(&own, vec![("sensor".to_string(), 7)], &mut events);
        assert!(events[0]
            .to_string()
            .contains("of other processes (not this run's): sensor (pid 7)"));
    }

    #[test]
    fn only_a_crash_loop_backs_off() {
        let policy = crate::descriptor::RestartPolicy {
            backoff_initial: Duration::from_millis(10),
            backoff_max: Duration::from_millis(500),
            ..Default::default()
        };
        let ms = |n| backoff(&policy, n).as_millis();
        // A healthy process killed: the initial delay, however often.
        assert_eq!(ms(0), 10);
        // Deaths right after each start: doubled, to the bound.
        assert_eq!((ms(1), ms(2), ms(3), ms(4)), (10, 20, 40, 80));
        assert_eq!(ms(12), 500);
    }
}
