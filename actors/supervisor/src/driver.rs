//! The driver: the episode machine bound to the runtime's ports and the
//! launcher. It sleeps on the ports' events (the runtime's event loop); a
//! 10 ms tick reads the launcher's process events, fires due kills and
//! checks the cycle timeout.

use crate::chaos::{self, ChaosSpec, KillSchedule};
use crate::error::write_json;
use crate::fleet::Fleet;
use crate::hosts::HOST_LOST_LIMIT;
use crate::journal::{self, Journal, RunEpisode};
use crate::lock::RunLock;
use crate::machine::{Action, EpisodeMachine, EpisodeSpec, Event, MachineConfig, Owed};
use crate::plan::{digest, Clock, Plan, PlanSource, RecordPlan};
use crate::recovery::Recoveries;
use crate::stages::{record_cycle, FRAME_NS};
use crate::summary::{RunSummary, StageStats};
use crate::SupervisorError;
use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use vantage_episode::{initial_sphere, EpisodeConfig, Stream};
use vantage_runtime::descriptor::{ActorEntry, Descriptor, ParamValue};
use vantage_runtime::event_loop::{self, Exit, Flow, Wake};
use vantage_runtime::latency::{ChromeTrace, LatencyRecorder};
use vantage_runtime::launcher::{LaunchOptions, Launcher, LauncherEvent};
use vantage_runtime::port::{Publisher, Subscriber, Wakeable};
use vantage_runtime::remote::RemoteHosts;
use vantage_runtime::{iox, RunId};
use vantage_scene::objects::{self, Split};
use vantage_schemas::{
    monotonic_ns, ArmState, CycleRequest, DirectionReport, ExecutionReport, GraspReport, Notice,
    Probe, RequestKind, Stage, Tag, Validate,
};
use vantage_shells::topics::{self, probe_topic, small_topic};
use vantage_shells::ActorKind;

/// Attempts at one episode before the run gives up on it.
pub const MAX_ATTEMPTS: u32 = 50;

/// Cycle timeouts in a row before the run gives up on an episode (faults
/// make replays, not timeouts: a restarted actor answers).
pub const MAX_TIMEOUTS: u32 = 3;

/// Cycle timeouts in a row after which the parts that owe the answer are
/// restarted (one try is left for the restarted parts).
const RESTART_AFTER_TIMEOUTS: u32 = MAX_TIMEOUTS - 1;

/// The least time an executed grasp gets before it is taken for lost:
/// driven in real time, pre-grasp, approach, close, lift and hold take
/// about 10 s.
const EXECUTE_TIMEOUT: Duration = Duration::from_secs(60);

/// How often the driver looks at the launcher, the kill schedule and the
/// cycle timeout while it sleeps on the ports.
const TICK: Duration = Duration::from_millis(10);

/// What `vantage run` was asked.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The launch descriptor.
    pub launch: PlanSource,
    /// Episodes (default: two per object).
    pub episodes: Option<usize>,
    /// Built-in object names (default: the test objects).
    pub objects: Option<Vec<String>>,
    /// The run's seed.
    pub seed: u64,
    /// Overrides the descriptor's clock.
    pub clock: Option<Clock>,
    /// Overrides the descriptor's `[chaos]` table.
    pub chaos: Option<String>,
    /// The run folder (default: runs/run-ID).
    pub out: Option<PathBuf>,
    /// Continue the run in this folder instead.
    pub resume: Option<PathBuf>,
    /// A cycle without an answer for this long is replayed.
    pub cycle_timeout: Duration,
    /// Execute each episode's found grasp with the arm.
    pub execute: bool,
    /// With execution: a hard episode explores on past its good grasp until
    /// the planner expects a grasp to hold (`vantage_episode::execution::explore_on`).
    pub explore_for_hold: bool,
    /// Record the run (None: no recording).
    pub record: Option<RecordPlan>,
    /// Run only these episodes of the plan (None: all). A replay runs the
    /// episodes its recording holds whole.
    pub only: Option<BTreeSet<usize>>,
    /// With a descriptor across hosts: this host, the supervisor's.
    pub host: Option<String>,
}

/// A finished run: its summary and the latencies behind it.
pub struct RunReport {
    /// The summary.
    pub summary: RunSummary,
    /// Every stage's samples.
    pub latency: LatencyRecorder,
    /// Every stage as a span, for Perfetto.
    pub trace: ChromeTrace,
    /// The run folder.
    pub out: PathBuf,
}

impl std::fmt::Debug for RunReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunReport")
            .field("summary", &self.summary)
            .field("out", &self.out)
            .finish_non_exhaustive()
    }
}

impl RunReport {
    /// Writes latency/*.hgrm, trace.json and summary.json into the run folder.
    pub fn write(&self) -> Result<(), SupervisorError> {
        let out = &self.out;
        self.latency
            .write_histograms(&out.join("latency"))
            .map_err(SupervisorError::file(out.join("latency")))?;
        self.trace
            .write(&out.join("trace.json"))
            .map_err(SupervisorError::file(out.join("trace.json")))?;
        write_json(&out.join("summary.json"), &self.summary)
    }
}

/// A plan checked and ready to launch.
struct Prepared {
    plan: Plan,
    desc: Descriptor,
    out: PathBuf,
    recorded: journal::Recorded,
    ids: Vec<u32>,
    chaos: ChaosSpec,
    method: String,
    /// The episodes to run, when not all of them.
    only: Option<BTreeSet<usize>>,
    /// Held for the whole run: one run per folder.
    _lock: RunLock,
}

impl Prepared {
    /// The plan's episodes this run is to finish.
    fn wanted(&self) -> impl Iterator<Item = usize> + '_ {
        wanted(self.plan.episodes, self.only.as_ref())
    }
}

/// Episodes 0..`episodes`, or those of them in `only`.
fn wanted(episodes: usize, only: Option<&BTreeSet<usize>>) -> impl Iterator<Item = usize> + '_ {
    (0..episodes).filter(move |i| only.is_none_or(|o| o.contains(i)))
}

/// Runs the closed loop: launches the descriptor's actors, runs every
/// planned episode not yet in the journal, shuts the actors down.
pub fn run(opts: &RunOptions) -> Result<RunReport, SupervisorError> {
    // One id names the run's folder and, on one host, its services.
    let generated = RunId::generate();
    let p = prepare(opts, &generated)?;
    let share = match &opts.host {
        Some(host) => Some(crate::hosts::share(&p.desc, host)?),
        None if !p.desc.hosts.is_empty() => {
            let names: Vec<&str> = p.desc.hosts.iter().map(|h| h.name.as_str()).collect();
            return Err(SupervisorError::Hosts(format!(
                "{} spans hosts ({}): run it with --host NAME on each",
                p.desc.path.display(),
                names.join(", ")
            )));
        }
        None => None,
    };
    if let Some(share) = share.as_ref().filter(|s| !s.host.supervisor) {
        return Err(SupervisorError::Hosts(format!(
            "host `{}` runs no supervisor: serve it with `crate::hosts::serve_host`",
            share.host.name
        )));
    }
    if share.is_some() && p.wanted().all(|i| p.recorded.done.contains_key(&i)) {
        // On one host the actors start and stop in a moment; across hosts
        // the other hosts would be waited for, for nothing.
        return Err(SupervisorError::Hosts(format!(
            "{}: all {} episodes are done; nothing to continue, so the other hosts are not waited for",
            p.out.display(),
            p.plan.episodes
        )));
    }
    let run = share.as_ref().map_or(generated, |s| s.run.clone());
    let bridge = match share.as_ref().map(crate::hosts::start_bridge).transpose() {
        Ok(bridge) => bridge,
        Err(e) => {
            // Nothing ran: a new run's folder is left without its plan, so
            // the same --out with other options is not refused afterwards.
            if opts.resume.is_none() && p.recorded.done.is_empty() {
                std::fs::remove_file(p.out.join("run.json")).ok();
            }
            return Err(e);
        }
    };
    let local = match &share {
        Some(share) => crate::hosts::local_part(&p.desc, share),
        None => p.desc.clone(),
    };
    let exe = std::env::current_exe().map_err(SupervisorError::Executable)?;
    let started = Instant::now();
    let launcher = Launcher::start(
        local,
        LaunchOptions {
            exe,
            run: run.clone(),
            extra_args: Vec::new(),
        },
    )?;
    // The node outlives its ports (they are dropped first, in reverse order).
    let node = iox::node("supervisor")?;
    let mut fleet = match (share, bridge) {
        (Some(share), Some(bridge)) => {
            let link = crate::hosts::LINK_TIMEOUT;
            let mut remote = RemoteHosts::open(&node, &run, &share.others, link)?;
            remote
                .wait_ready(p.desc.ready_timeout)
                .map_err(SupervisorError::Hosts)?;
            Fleet::across(launcher, remote, bridge)
        }
        _ => Fleet::local(launcher),
    };
    eprintln!(
        "run {run}: {} actors ready after {:.0} ms; {} episodes ({} done before), {} clock, method {}, journal {}",
        p.desc.actors.len(),
        started.elapsed().as_secs_f64() * 1e3,
        p.plan.episodes,
        p.recorded.done.len(),
        p.plan.clock.name(),
        p.method,
        Journal::path_in(&p.out).display()
    );
    let result = Ports::open(&node, &run).and_then(|ports| {
        Ok(Supervise::new(&mut fleet, &run, &p, opts.cycle_timeout)?.run_all(&ports))
    });
    let restarts: BTreeMap<String, u32> = fleet.restarts().into_iter().collect();
    fleet.shutdown();
    let (mut acc, ended) = result?;
    acc.episodes.sort_by_key(|e| e.index);
    let mut report = acc.report(&p, &run, restarts, started.elapsed().as_secs_f64());
    match ended {
        Ok(()) => Ok(report),
        // What was finished is reported (and, by the caller, written) too.
        Err(cause) => {
            report.summary.stopped = Some(cause.to_string());
            Err(SupervisorError::Unfinished {
                report: Box::new(report),
                cause: Box::new(cause),
            })
        }
    }
}

/// The closed-loop part an actor plays: its kind's (replay's motion plays
/// motion's), or an external actor's `role`.
pub(crate) fn part_of(a: &ActorEntry) -> Option<ActorKind> {
    match a.command {
        Some(_) => a.role.as_deref().and_then(ActorKind::from_name),
        None => ActorKind::from_name(&a.kind).map(ActorKind::role),
    }
}

/// An external actor's role must name a part of the closed loop.
fn check_roles(desc: &Descriptor) -> Result<(), SupervisorError> {
    for a in desc.actors.iter().filter(|a| a.command.is_some()) {
        let Some(role) = &a.role else { continue };
        let known = ActorKind::CLOSED_LOOP.map(ActorKind::name);
        if !known.contains(&role.as_str()) {
            return Err(SupervisorError::BadRole {
                actor: a.name.clone(),
                role: role.clone(),
                known: known.join(", "),
            });
        }
    }
    Ok(())
}

/// Checks everything a run needs before anything is launched or written.
fn prepare(opts: &RunOptions, run: &RunId) -> Result<Prepared, SupervisorError> {
    let (plan, mut desc, out) = match &opts.resume {
        Some(dir) => resumed_plan(dir)?,
        None => new_plan(opts, run)?,
    };
    plan.check()?;
    let ids = object_ids(&plan)?;
    check_roles(&desc)?;
    for kind in ActorKind::CLOSED_LOOP {
        let count = desc
            .actors
            .iter()
            .filter(|a| part_of(a) == Some(kind))
            .count();
        if count != 1 {
            return Err(SupervisorError::NotClosedLoop {
                descriptor: plan.launch.shown(),
                kind: kind.name(),
                count,
            });
        }
    }
    // Across hosts the recorded clouds would all cross the link to the
    // supervisor's host; said once every check has passed.
    let unrecorded = plan.record.is_some() && !desc.hosts.is_empty();
    if let (Some(record), false) = (plan.record, unrecorded) {
        add_recorder(&mut desc, record);
    }
    let names: Vec<String> = desc.actors.iter().map(|a| a.name.clone()).collect();
    let chaos = match &plan.chaos {
        Some(spec) => ChaosSpec::parse(spec, &names)?,
        None => ChaosSpec::default(),
    };
    if chaos.corrupt_rate > 0.0 {
        let sensors = desc.actors.iter_mut();
        for a in sensors.filter(|a| a.kind == ActorKind::Sensor.name()) {
            let rate = ParamValue::Float(chaos.corrupt_rate);
            a.params.0.insert("corrupt_rate".into(), rate);
        }
    }
    check_policy_encoder(&desc)?;
    // Only a plan that passed every check gets a run folder.
    let (lock, recorded) = claim_folder(&plan, &out, opts.resume.is_some())?;
    if unrecorded {
        eprintln!("a dataflow across hosts is not recorded (the fused clouds would cross the link each cycle): no recording.mcap");
    }
    if wanted(plan.episodes, opts.only.as_ref()).all(|i| recorded.done.contains_key(&i)) {
        // Nothing left to run: no recorder, and no empty recording beside
        // the finished one.
        desc.actors.retain(|a| a.kind != ActorKind::Recorder.name());
    }
    point_recorders(&mut desc, &out)?;
    Ok(Prepared {
        method: plan.method.clone(),
        plan,
        desc,
        out,
        recorded,
        ids,
        chaos,
        only: opts.only.clone(),
        _lock: lock,
    })
}

/// The file a run records into, in its folder.
pub const RECORDING_FILE: &str = "recording.mcap";

/// Adds a recorder actor to the descriptor, unless it has one.
fn add_recorder(desc: &mut Descriptor, record: RecordPlan) {
    let kind = ActorKind::Recorder;
    if desc.actors.iter().any(|a| a.kind == kind.name()) {
        return;
    }
    let mut params = vantage_runtime::descriptor::Params::defaults(&kind.spec());
    let stride = ParamValue::Int(record.raw_stride as i64);
    params.0.insert("raw_stride".into(), stride);
    let restart = desc.actors.first().map(|a| a.restart).unwrap_or_default();
    desc.actors.push(vantage_runtime::descriptor::ActorEntry {
        name: kind.name().into(),
        kind: kind.name().into(),
        restart,
        params,
        command: None,
        role: None,
    });
}

/// Points every recorder without a file at the run folder's recording (a
/// resumed run's goes on in recording.1.mcap: `vantage_recording::next_free`).
fn point_recorders(desc: &mut Descriptor, out: &Path) -> Result<(), SupervisorError> {
    let kind = ActorKind::Recorder;
    if !desc.actors.iter().any(|a| a.kind == kind.name()) {
        return Ok(());
    }
    // Absolute: the actor's working directory need not be this one's.
    let dir = std::fs::canonicalize(out).map_err(SupervisorError::file(out))?;
    let file = ParamValue::Str(dir.join(RECORDING_FILE).display().to_string());
    // The plan goes into the recording's metadata, so that the file alone
    // can be replayed.
    let plan = ParamValue::Str(dir.join("run.json").display().to_string());
    for a in desc.actors.iter_mut().filter(|a| a.kind == kind.name()) {
        let unset =
            |key: &str| !matches!(a.params.0.get(key), Some(ParamValue::Str(p)) if !p.is_empty());
        let (no_path, no_plan) = (unset("path"), unset("plan"));
        if no_path {
            a.params.0.insert("path".into(), file.clone());
        }
        if no_plan {
            a.params.0.insert("plan".into(), plan.clone());
        }
    }
    Ok(())
}

/// The plan of a killed run, with its own descriptor, so it continues unchanged.
fn resumed_plan(dir: &Path) -> Result<(Plan, Descriptor, PathBuf), SupervisorError> {
    let mut plan = Plan::load(dir)?;
    let text = plan.launch.text()?;
    if !plan.descriptor_digest.is_empty() && digest(&text) != plan.descriptor_digest {
        return Err(SupervisorError::DescriptorChanged {
            dir: dir.to_path_buf(),
            descriptor: plan.launch.shown(),
        });
    }
    let desc = plan.launch.load()?;
    if plan.method.is_empty() {
        plan.method = policy_method(&desc);
    } else if plan.method != policy_method(&desc) {
        // A hand-edited run.json would label every record with a method
        // the policy actor does not run.
        return Err(SupervisorError::PlanMismatch {
            dir: dir.to_path_buf(),
            fields: format!(
                "method (run.json says {}, the descriptor {})",
                plan.method,
                policy_method(&desc)
            ),
        });
    }
    Ok((plan, desc, dir.to_path_buf()))
}

/// The plan the command line asks for.
fn new_plan(
    opts: &RunOptions,
    run: &RunId,
) -> Result<(Plan, Descriptor, PathBuf), SupervisorError> {
    let objects = opts.objects.clone().unwrap_or_else(|| {
        let test = objects::library()
            .into_iter()
            .filter(|o| o.split == Split::Test);
        test.map(|o| o.name).collect()
    });
    let desc = opts.launch.load()?;
    let table_chaos = (!desc.chaos.is_empty()).then(|| chaos::from_table(&desc.chaos));
    let plan = Plan {
        launch: opts.launch.clone(),
        episodes: opts.episodes.unwrap_or(2 * objects.len()),
        objects,
        seed: opts.seed,
        clock: opts.clock.unwrap_or(desc.clock.into()),
        chaos: opts.chaos.clone().or(table_chaos),
        max_steps: EpisodeConfig::new().max_steps,
        method: policy_method(&desc),
        descriptor_digest: digest(&opts.launch.text()?),
        execute: opts.execute,
        explore_for_hold: opts.execute && opts.explore_for_hold,
        record: opts.record,
    };
    let out = match &opts.out {
        Some(d) => d.clone(),
        None => PathBuf::from("runs").join(format!("run-{}", run.as_str())),
    };
    Ok((plan, desc, out))
}

/// Creates and locks the run folder; a folder that already holds a run
/// continues it only when its plan is the same one.
fn claim_folder(
    plan: &Plan,
    out: &Path,
    resuming: bool,
) -> Result<(RunLock, journal::Recorded), SupervisorError> {
    if out.join("results.json").exists() && !out.join("run.json").exists() {
        // An eval folder: its episodes.jsonl is not a run's journal. Refused
        // before the lock, so the folder is left as it was found.
        return Err(SupervisorError::EvalFolder {
            dir: out.to_path_buf(),
            resuming,
        });
    }
    std::fs::create_dir_all(out).map_err(SupervisorError::file(out))?;
    let lock = RunLock::take(out)?;
    let planned = out.join("run.json").exists();
    if !resuming && planned {
        let differ = Plan::load(out)?.differences(plan);
        if !differ.is_empty() {
            return Err(SupervisorError::PlanMismatch {
                dir: out.to_path_buf(),
                fields: differ.join(", "),
            });
        }
        eprintln!("{}: continuing the run planned there", out.display());
    }
    // The journal is checked before run.json is written: a refused run
    // leaves the folder as it found it.
    let recorded = journal::read(&Journal::path_in(out), plan)?;
    if !resuming && !planned {
        plan.save(out)?;
    }
    Ok((lock, recorded))
}

/// A learned policy must have been trained on states of an encoder set up
/// as the descriptor's encoder is; otherwise its choices mean nothing.
fn check_policy_encoder(desc: &Descriptor) -> Result<(), SupervisorError> {
    let of = |kind: ActorKind| desc.actors.iter().find(|a| part_of(a) == Some(kind));
    let (Some(policy), Some(encoder)) = (of(ActorKind::Policy), of(ActorKind::Encoder)) else {
        return Ok(());
    };
    if encoder.command.is_some() {
        // An external encoder's parameters are its own: its states' meaning
        // is unknown here.
        return Ok(());
    }
    let file = match policy.command {
        // An external policy's parameters are its own; one that names its
        // file in `policy_file` (the Python policy) gets the same check.
        Some(_) => match policy.params.string("policy_file") {
            Ok(file) if !file.is_empty() => file,
            _ => return Ok(()),
        },
        None if policy.params.string("method").ok().as_deref() != Some("policy") => return Ok(()),
        None => policy.params.string("policy_file").unwrap_or_default(),
    };
    let (model, origin) = match file.as_str() {
        "" => (vantage_episode::Policy::shipped()?, "(shipped)".to_string()),
        path => (
            vantage_episode::Policy::load(Path::new(path))?,
            file.clone(),
        ),
    };
    let haf = vantage_shells::config_params::config(&encoder.params)?;
    Ok(model.check_encoder(&haf, &origin)?)
}

/// How the descriptor's policy actor chooses.
fn policy_method(desc: &Descriptor) -> String {
    let policy = desc
        .actors
        .iter()
        .find(|a| part_of(a) == Some(ActorKind::Policy));
    let method = policy.and_then(|a| a.params.string("method").ok());
    let external = policy.is_some_and(|a| a.command.is_some());
    method.unwrap_or_else(|| if external { "external" } else { "policy" }.into())
}

/// The library index of each planned object (actors find objects by index).
fn object_ids(plan: &Plan) -> Result<Vec<u32>, SupervisorError> {
    let library = objects::library();
    plan.objects
        .iter()
        .map(|name| {
            let index = library.iter().position(|o| &o.name == name);
            index
                .map(|i| i as u32)
                .ok_or_else(|| SupervisorError::NotBuiltinObject(name.clone()))
        })
        .collect()
}

/// Indices of the supervisor's inputs in its event loop.
const GRASPS: usize = 0;
const DIRECTIONS: usize = 1;
const EXECUTED: usize = 2;
const ARM: usize = 3;
const PROBED: usize = 5;

/// The supervisor's ports.
struct Ports {
    requests: Publisher<CycleRequest>,
    grasps: Subscriber<GraspReport>,
    directions: Subscriber<DirectionReport>,
    notices: Subscriber<Notice>,
    executed: Subscriber<ExecutionReport>,
    arm: Subscriber<ArmState>,
    probes: Publisher<Probe>,
    probed: Subscriber<Probe>,
}

impl Ports {
    fn open(node: &iox::IoxNode, run: &RunId) -> Result<Ports, SupervisorError> {
        Ok(Ports {
            requests: Publisher::new(node, run, topics::REQUEST, small_topic())?,
            grasps: Subscriber::new(node, run, topics::GRASP, small_topic())?,
            directions: Subscriber::new(node, run, topics::DIRECTION, small_topic())?,
            notices: Subscriber::new(node, run, topics::NOTICE, small_topic())?,
            executed: Subscriber::new(node, run, topics::EXECUTED, small_topic())?,
            arm: Subscriber::new(node, run, topics::ARM, small_topic())?,
            probes: Publisher::new(node, run, topics::PROBE, probe_topic())?,
            probed: Subscriber::new(node, run, topics::PROBED, probe_topic())?,
        })
    }
}

/// What the run has gathered.
#[derive(Default)]
struct Accum {
    episodes: Vec<RunEpisode>,
    latency: LatencyRecorder,
    trace: ChromeTrace,
    overruns: usize,
    reissued: usize,
    rejected: usize,
    kills: usize,
}

/// Whether a grasp was executed: an execution cut off by faults before its
/// first grasp (realtime) records none.
fn executed(e: &RunEpisode) -> bool {
    e.execution.as_ref().is_some_and(|x| !x.attempts.is_empty())
}

fn held(e: &RunEpisode) -> bool {
    e.execution.as_ref().is_some_and(|x| x.held)
}

fn rate(part: usize, whole: usize) -> Option<f64> {
    (whole > 0).then(|| part as f64 / whole as f64)
}

impl Accum {
    fn report(
        self,
        p: &Prepared,
        run: &RunId,
        restarts: BTreeMap<String, u32>,
        elapsed_s: f64,
    ) -> RunReport {
        let count = |f: &dyn Fn(&RunEpisode) -> bool| self.episodes.iter().filter(|e| f(e)).count();
        let summaries = self.latency.summaries();
        let summary = RunSummary {
            episodes: self.episodes.len(),
            succeeded: count(&|e| e.success_after.is_some()),
            hard: count(&|e| e.hard),
            hard_succeeded: count(&|e| e.hard && e.success_after.is_some()),
            failed: count(&|e| e.failure.is_some()),
            executed: count(&executed),
            held: count(&held),
            held_rate: rate(count(&held), count(&executed)),
            hard_executed: count(&|e| e.hard && executed(e)),
            hard_held: count(&|e| e.hard && held(e)),
            lost: p.wanted().count().saturating_sub(self.episodes.len()),
            restarts,
            latency_ms: summaries
                .iter()
                .filter(|(k, _)| k.as_str() != "cycle")
                .map(|(k, s)| (k.clone(), StageStats::from(s)))
                .collect(),
            cycle_ms: summaries.get("cycle").map(StageStats::from),
            overruns: self.overruns,
            reissued: self.reissued,
            rejected: self.rejected,
            kills: self.kills,
            run: run.as_str().to_string(),
            clock: p.plan.clock.name().to_string(),
            method: p.method.clone(),
            out: p.out.display().to_string(),
            elapsed_s,
            stopped: None,
        };
        RunReport {
            summary,
            latency: self.latency,
            trace: self.trace,
            out: p.out.clone(),
        }
    }
}

/// The run in progress.
struct Supervise<'a> {
    fleet: &'a mut Fleet,
    p: &'a Prepared,
    machine_config: MachineConfig,
    /// Actors whose restart loses episode state.
    stateful: BTreeSet<String>,
    journal: Journal,
    todo: VecDeque<usize>,
    current: Option<(EpisodeMachine, Instant)>,
    /// When the last request went out (a re-issue restarts the wait).
    issued: Instant,
    /// The execution in flight (run, episode, attempt, cycle, execution)
    /// and when it was first requested: another actor's restart re-issues
    /// the same request, and `execute` times the grasp from the first.
    execution_since: Option<((u64, [u32; 4]), Instant)>,
    /// When the death of an actor was seen, CLOCK_MONOTONIC ns, until the
    /// loop answers again.
    died_ns: Option<u64>,
    kill_schedule: KillSchedule,
    /// Chaos freezes (SIGSTOP) rather than kills.
    freeze: bool,
    cycle_timeout: Duration,
    /// The request in flight asks motion to execute a grasp.
    executing: bool,
    /// When the last injected fault was sent, CLOCK_MONOTONIC ns (shared by
    /// every process, so the actors' stamps compare with it), until its recovery.
    fault_ns: Option<u64>,
    /// Each actor's kind, by name.
    kinds: BTreeMap<String, ActorKind>,
    /// When chaos signalled each actor not yet seen dead, CLOCK_MONOTONIC ns.
    faults: BTreeMap<String, u64>,
    /// Dead actors whose first answer is awaited.
    recoveries: Recoveries,
    acc: Accum,
}

impl<'a> Supervise<'a> {
    fn new(
        fleet: &'a mut Fleet,
        run: &RunId,
        p: &'a Prepared,
        cycle_timeout: Duration,
    ) -> Result<Self, SupervisorError> {
        let actors = &p.desc.actors;
        // Random and in-turn kills hit the loop's actors; a recorder is
        // killed only when named.
        let in_loop = |a: &&vantage_runtime::descriptor::ActorEntry| {
            part_of(a).is_some_and(|k| ActorKind::CLOSED_LOOP.contains(&k))
        };
        let names: Vec<String> = actors
            .iter()
            .filter(in_loop)
            .map(|a| a.name.clone())
            .collect();
        let stateful = actors
            .iter()
            .filter(|a| part_of(a).is_some_and(ActorKind::stateful))
            .map(|a| a.name.clone())
            .collect();
        Ok(Supervise {
            fleet,
            machine_config: MachineConfig {
                run: run.as_u64(),
                max_steps: p.plan.max_steps,
                driven: p.plan.clock == Clock::Realtime,
                max_attempts: MAX_ATTEMPTS,
                max_timeouts: MAX_TIMEOUTS,
                execute: p.plan.execute,
                explore_for_hold: p.plan.explore_for_hold,
            },
            stateful,
            journal: Journal::open(&p.out, &p.recorded)?,
            todo: p
                .wanted()
                .filter(|i| !p.recorded.done.contains_key(i))
                .collect(),
            current: None,
            issued: Instant::now(),
            execution_since: None,
            died_ns: None,
            kill_schedule: KillSchedule::new(&p.chaos, names, p.plan.seed, Instant::now()),
            freeze: p.chaos.freeze,
            cycle_timeout,
            executing: false,
            fault_ns: None,
            kinds: actors
                .iter()
                .filter_map(|a| Some((a.name.clone(), part_of(a)?)))
                .collect(),
            recoveries: Recoveries::default(),
            faults: BTreeMap::new(),
            acc: Accum {
                episodes: p.recorded.done.values().cloned().collect(),
                ..Default::default()
            },
            p,
        })
    }

    /// Runs the episodes still to do, sleeping on the ports between events.
    /// Runs every planned episode; what was finished comes back also when
    /// the run stopped early, beside why.
    fn run_all(mut self, ports: &Ports) -> (Accum, Result<(), SupervisorError>) {
        match self.next_episode(ports) {
            Ok(true) => {}
            Ok(false) => return (self.acc, Ok(())),
            Err(e) => return (self.acc, Err(e)),
        }
        // In the order of the GRASPS, DIRECTIONS, EXECUTED, ARM, NOTICES and PROBED indices.
        let inputs: [&dyn Wakeable; 6] = [
            &ports.grasps,
            &ports.directions,
            &ports.executed,
            &ports.arm,
            &ports.notices,
            &ports.probed,
        ];
        let exit = event_loop::run(&inputs, Some(TICK), |wake| self.on_wake(wake, ports));
        let ended = match exit {
            Ok(Exit::Stopped) => Ok(()),
            Ok(Exit::Signalled) => Err(SupervisorError::Interrupted),
            Err(event_loop::LoopError::Handler(e)) => Err(e),
            Err(event_loop::LoopError::Port(e)) => Err(e.into()),
            Err(event_loop::LoopError::Wait(e)) => Err(SupervisorError::Wait(e)),
        };
        (self.acc, ended)
    }

    fn on_wake(&mut self, wake: Wake, ports: &Ports) -> Result<Flow, SupervisorError> {
        match wake {
            Wake::Input(GRASPS) => {
                while let Some(g) = ports.grasps.receive()? {
                    if let Some(g) = checked("grasp report", g.tag, g) {
                        self.feed(Event::Grasp(Box::new(g)), ports)?;
                        if self.died_ns.is_none() {
                            self.kill_schedule.progressed(Instant::now());
                        }
                    }
                }
            }
            Wake::Input(DIRECTIONS) => {
                while let Some(d) = ports.directions.receive()? {
                    if let Some(d) = checked("direction", d.tag, d) {
                        self.feed(Event::Direction(d), ports)?;
                    }
                }
            }
            Wake::Input(EXECUTED) => {
                while let Some(r) = ports.executed.receive()? {
                    if let Some(r) = checked("execution report", r.tag, r) {
                        self.feed(Event::Execution(Box::new(r)), ports)?;
                    }
                }
            }
            Wake::Input(ARM) => {
                // Only the latest matters.
                let mut last = None;
                while let Some(a) = ports.arm.receive()? {
                    last = checked("arm state", a.tag, a).or(last);
                }
                if let Some(a) = last {
                    self.feed(Event::Arm(a), ports)?;
                }
            }
            Wake::Input(PROBED) => {
                while let Some(p) = ports.probed.receive()? {
                    let ours = p.tag.run == self.machine_config.run;
                    if let Some(p) = checked("probe", p.tag, p).filter(|_| ours) {
                        self.record_recoveries(&p.tag, "a probe");
                    }
                }
            }
            Wake::Input(_) => {
                while let Some(n) = ports.notices.receive()? {
                    if let Some(n) = checked("notice", n.tag, n) {
                        self.feed(Event::Notice(n), ports)?;
                    }
                }
            }
            Wake::Tick => self.tick(ports)?,
        }
        Ok(if self.current.is_some() {
            Flow::Continue
        } else {
            Flow::Stop
        })
    }

    /// The launcher's process events, due kills and the cycle timeout.
    fn tick(&mut self, ports: &Ports) -> Result<(), SupervisorError> {
        let now = Instant::now();
        if let Some(target) = self.kill_schedule.due(now) {
            let (signal, name) = match self.freeze {
                true => (libc::SIGSTOP, "SIGSTOP"),
                false => (libc::SIGKILL, "SIGKILL"),
            };
            if let Some(pid) = self.fleet.signal(&target, signal) {
                self.acc.kills += 1;
                // Recovery is timed from the fault itself: for a freeze that
                // includes the heartbeat's detection (the recorder's is no
                // fault of the loop's).
                if self.kinds.get(&target) != Some(&ActorKind::Recorder) {
                    let now = monotonic_ns();
                    self.fault_ns.get_or_insert(now);
                    self.faults.insert(target.clone(), now);
                }
                match pid {
                    // Another host's launcher was asked to signal it.
                    0 => eprintln!("chaos: {name} to `{target}` (on its host)"),
                    _ => eprintln!("chaos: {name} to `{target}` (pid {pid})"),
                }
            }
        }
        if let Some((host, silent, actors)) = self.fleet.lost_longer_than(HOST_LOST_LIMIT) {
            return Err(SupervisorError::HostLost {
                host,
                silent_s: silent.as_secs_f64(),
                actors: actors.join(", "),
            });
        }
        for event in self.fleet.poll() {
            eprintln!("run {}: {}", self.fleet.run_id(), event);
            // The recorder answers nothing: its death and restart leave
            // the loop alone (the launcher restarts it into a new file).
            let recorder = |a: &str| self.kinds.get(a) == Some(&ActorKind::Recorder);
            match event {
                LauncherEvent::Died { actor, .. } | LauncherEvent::Restarted { actor, .. }
                    if recorder(&actor) => {}
                LauncherEvent::Died { actor, .. } => self.on_died(actor, ports)?,
                LauncherEvent::Restarted { actor, .. } => self.on_restarted(actor, ports)?,
                // Out of reach is as good as dead to the loop; back, they
                // are as restarted: the episode replays what they missed.
                LauncherEvent::HostLost { actors, .. } => {
                    let actors: Vec<String> = actors.into_iter().filter(|a| !recorder(a)).collect();
                    for actor in actors {
                        self.on_died(actor, ports)?;
                    }
                }
                LauncherEvent::HostBack { actors, .. } => {
                    let actors: Vec<String> = actors.into_iter().filter(|a| !recorder(a)).collect();
                    for actor in actors {
                        self.on_restarted(actor, ports)?;
                    }
                }
                LauncherEvent::GaveUp { actor, reason } => {
                    return Err(SupervisorError::GaveUp { actor, reason })
                }
                _ => {}
            }
        }
        let answering = self.current.as_ref().is_some_and(|(m, _)| !m.waiting());
        let timeout = match self.executing {
            // Executing a grasp with the arm takes longer than a cycle.
            true => self.cycle_timeout.max(EXECUTE_TIMEOUT),
            false => self.cycle_timeout,
        };
        if answering && self.issued.elapsed() > timeout {
            eprintln!(
                "cycle: no answer in {} s; replaying the episode from its start",
                timeout.as_secs_f64()
            );
            // What was missing, before the replay's request replaces it.
            let owed = self.current.as_ref().map(|(m, _)| m.owed());
            self.feed(Event::Timeout, ports)?;
            if let Some(owed) = owed {
                self.restart_owing_parts(owed);
            }
        }
        Ok(())
    }

    /// An actor died (or its host is out of reach).
    fn on_died(&mut self, actor: String, ports: &Ports) -> Result<(), SupervisorError> {
        let now = monotonic_ns();
        self.died_ns.get_or_insert(now);
        // Each actor's recovery from its own fault: another's
        // earlier death may still await the loop's answer.
        let since = self.faults.remove(&actor).unwrap_or(now);
        let kind = self.kinds.get(&actor).copied();
        self.recoveries.died(&actor, kind, since);
        self.feed(Event::Died { actor }, ports)?;
        Ok(())
    }

    /// An actor is ready again (or its host is back).
    fn on_restarted(&mut self, actor: String, ports: &Ports) -> Result<(), SupervisorError> {
        // Fault to ready again: detection, clean-up, spawn, handshake.
        if let Some(ns) = self.recoveries.since(&actor, monotonic_ns()) {
            self.acc.latency.record("restart", ns);
        }
        // Fusion's cloud is not needed while a grasp executes: a
        // look after a failed grasp starts fusion afresh.
        let executing = self.current.as_ref().is_some_and(|(m, _)| m.in_execution());
        let fusion = self.kinds.get(&actor) == Some(&ActorKind::Fusion);
        let stateful = self.stateful.contains(&actor) && !(fusion && executing);
        // An actor with no state to rebuild is whole once its loop
        // runs: probe it now rather than wait for the loop to need
        // it. A stateful one recovers by the replay its answers
        // then show.
        match self.recoveries.awaited(&actor) {
            Some(stage) if !stateful => ports
                .probes
                .send(Probe::to(self.machine_config.run, stage))?,
            _ => {}
        }
        self.feed(Event::Restarted { actor, stateful }, ports)?;
        Ok(())
    }

    /// After a second timeout in a row at one cycle, restarts the parts that
    /// owe the answer: a handler that hangs keeps its heartbeat (it comes
    /// from a thread), so only this finds it. A third timeout ends the run.
    fn restart_owing_parts(&mut self, owed: Owed) {
        let Some((machine, _)) = self.current.as_ref() else {
            return;
        };
        if machine.timeouts_in_a_row() != RESTART_AFTER_TIMEOUTS {
            return;
        }
        let parts: &[ActorKind] = match owed {
            // A view is motion's before it is the sensor's: a move that
            // hangs owes the grasp report as much as a hung fusion does.
            Owed::Grasp | Owed::Look => &[
                ActorKind::Motion,
                ActorKind::Sensor,
                ActorKind::Fusion,
                ActorKind::Grasp,
            ],
            Owed::Direction => &[ActorKind::Encoder, ActorKind::Policy],
            Owed::Execution => &[ActorKind::Motion],
        };
        for (name, kind) in &self.kinds {
            if parts.contains(kind) {
                if let Some(pid) = self.fleet.signal(name, libc::SIGKILL) {
                    // Pid 0: another host's launcher was asked to.
                    let whose = match pid {
                        0 => "on its host".to_string(),
                        _ => format!("pid {pid}"),
                    };
                    eprintln!(
                        "cycle: no answer twice; restarting `{name}` ({whose}), which owes it"
                    );
                }
            }
        }
    }

    fn feed(&mut self, event: Event, ports: &Ports) -> Result<(), SupervisorError> {
        let tag = match &event {
            Event::Grasp(g) => Some(g.tag),
            Event::Direction(d) => Some(d.tag),
            Event::Execution(r) => Some(r.tag),
            _ => None,
        };
        if let Some(tag) = tag {
            self.record_recoveries(&tag, "the loop");
        }
        let Some((machine, _)) = self.current.as_mut() else {
            return Ok(());
        };
        let actions = machine.handle(event);
        self.perform(actions, ports)
    }

    /// Ends the recoveries `tag`'s stamps complete; `whom` the answer was to.
    fn record_recoveries(&mut self, tag: &Tag, whom: &str) {
        for (actor, ns) in self.recoveries.answered(tag) {
            eprintln!(
                "`{actor}` answered {whom} {:.0} ms after its fault",
                ns as f64 / 1e6
            );
            self.acc.latency.record("recovery", ns);
        }
    }

    fn perform(&mut self, actions: Vec<Action>, ports: &Ports) -> Result<(), SupervisorError> {
        for action in actions {
            match action {
                Action::Issue(mut req) => {
                    req.tag.stamp(Stage::Request);
                    ports.requests.send(req)?;
                    self.issued = Instant::now();
                    self.executing = req.kind == RequestKind::Execute as u32;
                    if self.executing {
                        let t = req.tag;
                        let key = (t.run, [t.episode, t.attempt, t.cycle, req.execution]);
                        if self.execution_since.map(|(k, _)| k) != Some(key) {
                            self.execution_since = Some((key, self.issued));
                        }
                    }
                }
                Action::Executed => {
                    let since = self.execution_since.take().map_or(self.issued, |(_, t)| t);
                    let ns = since.elapsed().as_nanos() as u64;
                    self.acc.latency.record("execute", ns);
                }
                Action::CycleDone { grasp, direction } => {
                    let ns = record_cycle(
                        &mut self.acc.latency,
                        &mut self.acc.trace,
                        &grasp,
                        direction.as_ref(),
                    );
                    if ns > FRAME_NS {
                        self.acc.overruns += 1;
                    }
                }
                Action::Recovered => {
                    // The loop answers again: `resumed` times that; the
                    // restarted actor's own first answer is `recovery`.
                    let fault = self.fault_ns.take();
                    if let Some(since) = fault.or(self.died_ns.take()) {
                        self.died_ns = None;
                        let ns = monotonic_ns().saturating_sub(since);
                        self.acc.latency.record("resumed", ns);
                    }
                }
                Action::Finish(outcome) => {
                    let Some((machine, started)) = self.current.take() else {
                        continue;
                    };
                    self.acc.reissued += machine.counters.reissued;
                    self.acc.rejected += machine.counters.rejected;
                    let e = RunEpisode::new(
                        machine.spec(),
                        &self.p.method,
                        outcome,
                        started.elapsed().as_secs_f64(),
                    );
                    print_episode(&e);
                    self.journal.append(&e)?;
                    self.acc.episodes.push(e);
                    self.died_ns = None;
                    self.next_episode(ports)?;
                }
                Action::GiveUp(why) => return Err(SupervisorError::Episode(why)),
            }
        }
        Ok(())
    }

    /// Starts the next planned episode; false when none is left.
    fn next_episode(&mut self, ports: &Ports) -> Result<bool, SupervisorError> {
        let Some(index) = self.todo.pop_front() else {
            return Ok(false);
        };
        let (o, _, seed) = self.p.plan.episode(index);
        let start =
            initial_sphere(&EpisodeConfig::new()).initial_view(&mut Stream::InitialView.rng(seed));
        let spec = EpisodeSpec {
            index,
            object_id: self.p.ids[o],
            object: self.p.plan.objects[o].clone(),
            seed,
            start: [start.theta_rad, start.phi_rad],
        };
        let mut machine = EpisodeMachine::new(spec, self.machine_config);
        let first = machine.start();
        self.current = Some((machine, Instant::now()));
        self.perform(first, ports)?;
        Ok(true)
    }
}

/// A received message, or None (logged) when it fails validation.
fn checked<T: Validate>(what: &str, tag: Tag, msg: T) -> Option<T> {
    match msg.validate() {
        Ok(()) => Some(msg),
        Err(e) => {
            let (episode, cycle) = (tag.episode, tag.cycle);
            eprintln!("[supervisor] rejected {what} {episode}/{cycle}: {e}");
            None
        }
    }
}

fn print_episode(e: &RunEpisode) {
    let verdict = match (e.hard, e.success_after, &e.failure) {
        (_, _, Some(_)) => "failed",
        (false, _, _) => "easy",
        (true, Some(_), _) => "success",
        (true, None, _) => "failure",
    };
    let mut notes = String::new();
    if e.attempts > 1 {
        notes += &format!(" ({} attempts)", e.attempts);
    }
    if let Some(why) = &e.failure {
        notes += &format!(" ({why})");
    }
    if let Some(x) = &e.execution {
        let tried = x.attempts.len();
        notes += &match (x.held, x.attempts.last()) {
            (true, _) => format!(", held (grasp {tried})"),
            (false, Some(last)) => format!(", not held after {tried}: {}", last.reason),
            (false, None) => format!(", not executed: {}", x.stopped.as_deref().unwrap_or("")),
        };
    }
    // "found after 2, executed after 3": explored on for a grasp expected
    // to hold; "explored on to 3" when that grasp was never executed.
    let executed = e.execution.as_ref().is_some_and(|x| !x.attempts.is_empty());
    let moves = match (e.success_after, e.executed_after) {
        (Some(found), Some(at)) if at > found && executed => {
            format!("{found}, executed after {at},")
        }
        (Some(found), Some(at)) if at > found => format!("{found}, explored on to {at},"),
        _ => e.made.len().to_string(),
    };
    eprintln!(
        "episode {:>3} {:<18} {verdict:<9} moves {moves} quality {:>5.1}{notes}",
        e.index,
        e.object,
        e.qualities.last().copied().unwrap_or(0.0),
    );
}
