//! `vantage run`: the closed loop across processes. The supervisor launches
//! the six actors of a descriptor, drives METHOD.md's episode loop over
//! their ports, records each episode in a journal (JSON lines, flushed per
//! episode) and times every stage from the stamps the messages carry.
//!
//! Recovery: every draw of an episode derives from its seed and the cycle,
//! and every actor's state is rebuilt from the requests, so when an actor
//! dies (or a cycle times out, or a corrupt message is rejected) the
//! supervisor re-issues the episode's requests from its start under a new
//! attempt number, with the directions already chosen; answers to older
//! attempts are ignored. The replay gives the same outcome as an
//! uninterrupted run.

use crate::launch_cmd::describe;
use std::collections::BTreeMap;
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use vantage_actors::cycle::small_topic;
use vantage_actors::cycle::topics;
use vantage_engine::eval::trial_seed;
use vantage_engine::{initial_sphere, view_stream, EngineConfig};
use vantage_runtime::descriptor::{self, ClockMode, ParamValue};
use vantage_runtime::latency::{ChromeTrace, LatencyRecorder, Summary};
use vantage_runtime::launcher::{LaunchOptions, Launcher, LauncherEvent};
use vantage_runtime::port::{Publisher, Subscriber};
use vantage_runtime::{iox, RunId};
use vantage_schemas::{
    CycleRequest, Direction, DirectionReport, GraspReport, RequestKind, Stage, Tag,
};
use vantage_world::objects::{self, Split};

pub struct RunArgs<'a> {
    pub launch: &'a Path,
    pub episodes: Option<usize>,
    pub objects: Option<&'a str>,
    pub seed: u64,
    pub clock: Option<&'a str>,
    pub chaos: Option<&'a str>,
    pub out: Option<&'a Path>,
    pub resume: Option<&'a Path>,
    pub json: bool,
    pub cycle_timeout_s: f64,
}

/// What a run was asked to do; stored so `--resume` continues the same plan.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
struct Plan {
    launch: PathBuf,
    objects: Vec<String>,
    episodes: usize,
    seed: u64,
    clock: String,
    chaos: Option<String>,
    max_steps: usize,
}

/// One planned episode: the same trial `vantage eval` runs as (object, t).
fn planned(plan: &Plan, i: usize) -> (usize, usize, u64) {
    let o = i % plan.objects.len();
    let t = i / plan.objects.len();
    (o, t, trial_seed(plan.seed, o, t))
}

/// One finished episode, as the journal records it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunEpisode {
    pub index: usize,
    pub object: String,
    pub seed: u64,
    pub method: String,
    pub hard: bool,
    pub success_after: Option<usize>,
    pub qualities: Vec<f32>,
    pub asked: Vec<String>,
    pub made: Vec<String>,
    pub initial_view: [f64; 2],
    /// Attempts it took (1 without faults).
    pub attempts: u32,
    pub elapsed_s: f64,
}

/// A fault-injection plan: `kill=NAME|random,every=DUR|at=DUR` and
/// `corrupt=sensor,rate=R`, clauses separated by `;`.
#[derive(Debug, Clone, Default, PartialEq)]
struct Chaos {
    kill: Option<String>,
    every: Option<Duration>,
    at: Option<Duration>,
    corrupt_rate: f64,
}

fn duration(s: &str) -> Result<Duration, String> {
    let s = s.trim();
    let (num, scale) = if let Some(v) = s.strip_suffix("ms") {
        (v, 1e-3)
    } else if let Some(v) = s.strip_suffix('s') {
        (v, 1.0)
    } else {
        (s, 1.0)
    };
    let v: f64 = num
        .parse()
        .map_err(|_| format!("`{s}` is not a duration (e.g. 500ms, 2s)"))?;
    if !(v.is_finite() && v > 0.0) {
        return Err(format!("`{s}`: a duration must be positive"));
    }
    Ok(Duration::from_secs_f64(v * scale))
}

fn parse_chaos(spec: &str, actors: &[String]) -> Result<Chaos, String> {
    let mut c = Chaos::default();
    for clause in spec.split(';').filter(|c| !c.trim().is_empty()) {
        let mut target_kind = None;
        for kv in clause.split(',') {
            let (k, v) = kv
                .split_once('=')
                .ok_or_else(|| format!("chaos `{kv}`: expected key=value"))?;
            let (k, v) = (k.trim(), v.trim());
            match k {
                "kill" => {
                    if v != "random" && v != "each" && !actors.iter().any(|a| a == v) {
                        return Err(format!(
                            "chaos kill={v}: no such actor (actors: {}, or random, or each in turn)",
                            actors.join(", ")
                        ));
                    }
                    c.kill = Some(v.to_string());
                    target_kind = Some("kill");
                }
                "corrupt" => {
                    if v != "sensor" {
                        return Err(format!(
                            "chaos corrupt={v}: only the sensor's clouds can be corrupted"
                        ));
                    }
                    target_kind = Some("corrupt");
                }
                "every" => c.every = Some(duration(v).map_err(|e| format!("chaos every: {e}"))?),
                "at" => c.at = Some(duration(v).map_err(|e| format!("chaos at: {e}"))?),
                "rate" => {
                    let r: f64 = v
                        .parse()
                        .map_err(|_| format!("chaos rate={v}: not a number"))?;
                    if !(0.0..=1.0).contains(&r) {
                        return Err(format!("chaos rate={v}: use 0 to 1"));
                    }
                    c.corrupt_rate = r;
                }
                other => {
                    return Err(format!(
                        "chaos: unknown key `{other}` (kill, every, at, corrupt, rate)"
                    ))
                }
            }
        }
        if target_kind == Some("kill") && c.every.is_none() && c.at.is_none() {
            return Err(format!("chaos `{clause}`: kill needs every=DUR or at=DUR"));
        }
        if target_kind.is_none() {
            return Err(format!("chaos `{clause}`: needs kill=... or corrupt=..."));
        }
    }
    Ok(c)
}

fn chaos_from_table(table: &BTreeMap<String, ParamValue>) -> String {
    table
        .iter()
        .map(|(k, v)| match v {
            ParamValue::Str(s) => format!("{k}={s}"),
            ParamValue::Int(i) => format!("{k}={i}"),
            ParamValue::Float(f) => format!("{k}={f}"),
            ParamValue::Bool(b) => format!("{k}={b}"),
        })
        .collect::<Vec<_>>()
        .join(",")
}

/// The episode in flight.
struct Flight {
    index: usize,
    object_id: u32,
    object: String,
    seed: u64,
    start: [f64; 2],
    attempt: u32,
    cycle: u32,
    /// Directions asked at cycles 0, 1, ... (kept across attempts).
    asked: Vec<Direction>,
    qualities: Vec<f32>,
    made: Vec<String>,
    centre: [f64; 3],
    grasp: Option<GraspReport>,
    direction: Option<DirectionReport>,
    issued: Instant,
    started: Instant,
    /// Waiting for a dead actor to come back before re-issuing.
    waiting_for: Vec<String>,
    /// When the last death was seen, for the recovery time.
    died_at: Option<Instant>,
    /// A stateful actor died: the episode must be replayed from its start.
    lost_state: bool,
}

/// Attempts at one episode before the run gives up on it.
const MAX_ATTEMPTS: u32 = 50;

/// Actors whose state a restart loses (the others are pure functions of
/// their input messages).
const STATEFUL: [&str; 2] = ["motion", "fusion"];

/// Runs the closed loop; returns the `--json` document.
pub fn run(args: RunArgs) -> Result<serde_json::Value, String> {
    let catalog = vantage_actors::catalog();
    let config = EngineConfig::new();
    // One id names the run's services and, by default, its folder.
    let run = RunId::generate();
    let (plan, out, done, mut desc) = match args.resume {
        Some(dir) => {
            let text = std::fs::read_to_string(dir.join("run.json"))
                .map_err(|e| format!("--resume {}: {e} (is it a run folder?)", dir.display()))?;
            let plan: Plan = serde_json::from_str(&text)
                .map_err(|e| format!("{}: {e}", dir.join("run.json").display()))?;
            let done = read_journal(&dir.join("episodes.jsonl"))?;
            // The killed run's own descriptor, so the plan continues unchanged.
            let desc = descriptor::load(&plan.launch, &catalog).map_err(|e| e.to_string())?;
            (plan, dir.to_path_buf(), done, desc)
        }
        None => {
            let desc = descriptor::load(args.launch, &catalog).map_err(|e| e.to_string())?;
            let objects: Vec<String> = match args.objects {
                Some(list) => list.split(',').map(|s| s.trim().to_string()).collect(),
                None => objects::library()
                    .into_iter()
                    .filter(|o| o.split == Split::Test)
                    .map(|o| o.name)
                    .collect(),
            };
            let clock = match args.clock {
                Some(c @ ("realtime" | "lockstep")) => c.to_string(),
                Some(other) => return Err(format!("--clock {other}: use realtime or lockstep")),
                None => match desc.clock {
                    ClockMode::Realtime => "realtime".into(),
                    ClockMode::Lockstep => "lockstep".into(),
                },
            };
            let chaos = args
                .chaos
                .map(str::to_string)
                .or_else(|| (!desc.chaos.is_empty()).then(|| chaos_from_table(&desc.chaos)));
            let plan = Plan {
                launch: args.launch.to_path_buf(),
                episodes: args.episodes.unwrap_or(2 * objects.len()),
                objects,
                seed: args.seed,
                clock,
                chaos,
                max_steps: config.max_steps,
            };
            let out = match args.out {
                Some(d) => d.to_path_buf(),
                None => PathBuf::from("runs").join(format!("run-{}", run.as_str())),
            };
            (plan, out, BTreeMap::new(), desc)
        }
    };
    // Objects: built-in only (the actors find them by index).
    let library = objects::library();
    let mut ids = Vec::new();
    for name in &plan.objects {
        let id = library.iter().position(|o| &o.name == name).ok_or_else(|| {
            format!("object `{name}`: `vantage run` takes built-in objects (`vantage objects`); meshes work in `vantage eval`")
        })?;
        ids.push(id as u32);
    }
    let actor_names: Vec<String> = desc.actors.iter().map(|a| a.name.clone()).collect();
    let actor_kinds: Vec<(String, String)> = desc
        .actors
        .iter()
        .map(|a| (a.name.clone(), a.kind.clone()))
        .collect();
    for kind in ["motion", "sensor", "fusion", "grasp", "encoder", "policy"] {
        if !desc.actors.iter().any(|a| a.kind == kind) {
            return Err(format!(
                "{}: the closed loop needs an actor of kind `{kind}`",
                args.launch.display()
            ));
        }
    }
    let chaos = match &plan.chaos {
        Some(spec) => parse_chaos(spec, &actor_names)?,
        None => Chaos::default(),
    };
    if chaos.corrupt_rate > 0.0 {
        for a in desc.actors.iter_mut().filter(|a| a.kind == "sensor") {
            a.params
                .0
                .insert("corrupt_rate".into(), ParamValue::Float(chaos.corrupt_rate));
        }
    }
    if args.resume.is_none() {
        // Only a plan that passed every check gets a run folder.
        std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
        std::fs::write(
            out.join("run.json"),
            serde_json::to_string_pretty(&plan).map_err(|e| e.to_string())?,
        )
        .map_err(|e| format!("{}: {e}", out.display()))?;
    }
    let method = desc
        .actors
        .iter()
        .find(|a| a.kind == "policy")
        .and_then(|a| a.params.string("method").ok())
        .unwrap_or_else(|| "policy".into());
    let driven = plan.clock == "realtime";

    let exe =
        std::env::current_exe().map_err(|e| format!("cannot find the vantage executable: {e}"))?;
    let started = Instant::now();
    let mut launcher = Launcher::start(
        desc,
        LaunchOptions {
            exe,
            run: run.clone(),
            extra_args: Vec::new(),
        },
    )
    .map_err(|e| e.to_string())?;
    eprintln!(
        "run {run}: {} actors ready after {:.0} ms; {} episodes ({} done before), {} clock, method {method}, journal {}",
        actor_names.len(),
        started.elapsed().as_secs_f64() * 1e3,
        plan.episodes,
        done.len(),
        plan.clock,
        out.join("episodes.jsonl").display()
    );
    let result = supervise(
        &mut launcher,
        &run,
        &plan,
        &ids,
        &method,
        driven,
        &chaos,
        &actor_kinds,
        &out,
        done,
        Duration::from_secs_f64(args.cycle_timeout_s),
    );
    let restarts = launcher.restarts();
    launcher.shutdown();
    let report = result?;

    // The report.
    let lat = &report.latency;
    eprintln!(
        "{:<22} {:>6} {:>9} {:>9} {:>9} {:>9}",
        "stage (ms)", "count", "p50", "p90", "p99", "max"
    );
    for (stage, s) in lat.summaries() {
        eprintln!(
            "{stage:<22} {:>6} {:>9.3} {:>9.3} {:>9.3} {:>9.3}",
            s.count, s.p50, s.p90, s.p99, s.max
        );
    }
    let succeeded = report
        .episodes
        .iter()
        .filter(|e| e.success_after.is_some())
        .count();
    let hard: Vec<&RunEpisode> = report.episodes.iter().filter(|e| e.hard).collect();
    let hard_ok = hard.iter().filter(|e| e.success_after.is_some()).count();
    eprintln!(
        "{} episodes, {succeeded} with a good grasp ({hard_ok} of {} hard ones); {} cycle overruns of the 33 ms frame; restarts {:?}; {:.1} s",
        report.episodes.len(),
        hard.len(),
        report.overruns,
        restarts,
        started.elapsed().as_secs_f64()
    );
    lat.write_histograms(&out.join("latency"))
        .map_err(|e| format!("{}: {e}", out.display()))?;
    report
        .trace
        .write(&out.join("trace.json"))
        .map_err(|e| format!("{}: {e}", out.display()))?;
    let summaries: BTreeMap<String, Summary> = lat.summaries();
    std::fs::write(
        out.join("latency.svg"),
        crate::figures::latency_bars(&summaries)?,
    )
    .map_err(|e| format!("{}: {e}", out.display()))?;
    let q = |s: Option<&Summary>| serde_json::json!({"count": s.map(|s| s.count), "p50": s.map(|s| s.p50), "p90": s.map(|s| s.p90), "p99": s.map(|s| s.p99), "max": s.map(|s| s.max)});
    let stages: BTreeMap<String, serde_json::Value> = summaries
        .iter()
        .filter(|(k, _)| k.as_str() != "cycle")
        .map(|(k, s)| (k.clone(), q(Some(s))))
        .collect();
    let doc = serde_json::json!({
        "episodes": report.episodes.len(),
        "succeeded": succeeded,
        "hard": hard.len(),
        "hard_succeeded": hard_ok,
        "lost": plan.episodes - report.episodes.len(),
        "restarts": restarts.iter().map(|(a, n)| (a.clone(), *n)).collect::<BTreeMap<_, _>>(),
        "latency_ms": stages,
        "cycle_ms": q(summaries.get("cycle")),
        "overruns": report.overruns,
        "reissued": report.reissued,
        "rejected": report.rejected,
        "kills": report.kills,
        "run": run.as_str(),
        "clock": plan.clock,
        "method": method,
        "out": out.display().to_string(),
        "elapsed_s": started.elapsed().as_secs_f64(),
    });
    std::fs::write(
        out.join("summary.json"),
        serde_json::to_string_pretty(&doc).map_err(|e| e.to_string())?,
    )
    .map_err(|e| format!("{}: {e}", out.display()))?;
    if args.json {
        println!("{doc}");
    }
    Ok(doc)
}

/// Finished episodes of a journal; a torn last line (the run was killed
/// while writing) is ignored, any other bad line is an error.
fn read_journal(path: &Path) -> Result<BTreeMap<usize, RunEpisode>, String> {
    let mut done = BTreeMap::new();
    let Ok(file) = std::fs::File::open(path) else {
        return Ok(done);
    };
    let lines: Vec<String> = std::io::BufReader::new(file)
        .lines()
        .collect::<Result<_, _>>()
        .map_err(|e| format!("{}: {e}", path.display()))?;
    for (n, line) in lines.iter().enumerate() {
        match serde_json::from_str::<RunEpisode>(line) {
            Ok(e) => {
                done.insert(e.index, e);
            }
            Err(_) if n + 1 == lines.len() => {
                eprintln!("{}:{}: ignoring a torn last line", path.display(), n + 1);
            }
            Err(e) => return Err(format!("{}:{}: {e}", path.display(), n + 1)),
        }
    }
    Ok(done)
}

struct Report {
    episodes: Vec<RunEpisode>,
    latency: LatencyRecorder,
    trace: ChromeTrace,
    overruns: usize,
    reissued: usize,
    rejected: usize,
    kills: usize,
}

#[allow(clippy::too_many_arguments)]
fn supervise(
    launcher: &mut Launcher,
    run: &RunId,
    plan: &Plan,
    ids: &[u32],
    method: &str,
    driven: bool,
    chaos: &Chaos,
    actors: &[(String, String)],
    out: &Path,
    done: BTreeMap<usize, RunEpisode>,
    cycle_timeout: Duration,
) -> Result<Report, String> {
    let err = |e: vantage_runtime::port::PortError| e.to_string();
    let node = iox::node("supervisor").map_err(|e| e.to_string())?;
    let requests: Publisher<CycleRequest> =
        Publisher::new(&node, run, topics::REQUEST, small_topic()).map_err(err)?;
    let grasps: Subscriber<GraspReport> =
        Subscriber::new(&node, run, topics::GRASP, small_topic()).map_err(err)?;
    let directions: Subscriber<DirectionReport> =
        Subscriber::new(&node, run, topics::DIRECTION, small_topic()).map_err(err)?;
    let notices: Subscriber<Tag> =
        Subscriber::new(&node, run, topics::NOTICE, small_topic()).map_err(err)?;
    let mut journal = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(out.join("episodes.jsonl"))
        .map_err(|e| format!("{}: {e}", out.join("episodes.jsonl").display()))?;
    let config = EngineConfig::new();
    let mut report = Report {
        episodes: done.values().cloned().collect(),
        latency: LatencyRecorder::new(),
        trace: ChromeTrace::new(),
        overruns: 0,
        reissued: 0,
        rejected: 0,
        kills: 0,
    };
    let t0 = Instant::now();
    let mut next_kill = chaos.at.or(chaos.every).map(|d| t0 + d);
    let mut chaos_rng = vantage_world::rng::Rng::stream(plan.seed, 0x5eed);
    let mut kills = 0usize;
    let mut kill_pending_recovery = false;
    let kill_targets: Vec<String> = actors.iter().map(|(n, _)| n.clone()).collect();
    let kinds: BTreeMap<String, String> = actors.iter().cloned().collect();

    let issue = |f: &mut Flight, requests: &Publisher<CycleRequest>| -> Result<(), String> {
        let mut tag = Tag {
            run: run.as_u64(),
            episode: f.index as u32,
            cycle: f.cycle,
            attempt: f.attempt,
            seed: f.seed,
            ..Default::default()
        };
        tag.stamp(Stage::Request);
        let (kind, direction) = if f.cycle == 0 {
            (RequestKind::Start, 0)
        } else {
            (
                RequestKind::Step,
                f.asked[f.cycle as usize - 1].index() as u32,
            )
        };
        requests
            .send(CycleRequest {
                tag,
                kind: kind as u32,
                object_id: f.object_id,
                initial_theta_rad: f.start[0],
                initial_phi_rad: f.start[1],
                direction,
                // A replayed move (recovery) is placed, not driven again: the
                // arm got there before, and re-driving would take seconds.
                driven: (driven && f.cycle as usize >= f.asked.len()) as u32,
                centre_m: f.centre,
            })
            .map_err(|e| e.to_string())?;
        f.grasp = None;
        f.direction = None;
        f.issued = Instant::now();
        Ok(())
    };
    let restart_attempt = |f: &mut Flight| {
        f.attempt += 1;
        f.cycle = 0;
    };

    for index in 0..plan.episodes {
        if done.contains_key(&index) {
            continue;
        }
        let (o, _, seed) = planned(plan, index);
        let start = initial_sphere(&config).initial_view(&mut view_stream(seed));
        let mut f = Flight {
            index,
            object_id: ids[o],
            object: plan.objects[o].clone(),
            seed,
            start: [start.theta_rad, start.phi_rad],
            attempt: 1,
            cycle: 0,
            asked: Vec::new(),
            qualities: Vec::new(),
            made: Vec::new(),
            centre: [0.0; 3],
            grasp: None,
            direction: None,
            issued: Instant::now(),
            started: Instant::now(),
            waiting_for: Vec::new(),
            died_at: None,
            lost_state: false,
        };
        issue(&mut f, &requests)?;
        let outcome: (bool, Option<usize>) = loop {
            if f.attempt > MAX_ATTEMPTS {
                // A request that fails the same way every time (an actor
                // reporting an error, not dying) must not loop forever.
                return Err(format!(
                    "episode {} ({}, seed {}): no answer after {MAX_ATTEMPTS} attempts; the actors' messages above say why (finished episodes are in the journal; continue with --resume)",
                    f.index, f.object, f.seed
                ));
            }
            if vantage_runtime::signal::termination_requested() {
                return Err(
                    "interrupted: the finished episodes are in the journal; continue with --resume"
                        .into(),
                );
            }
            // Fault injection.
            if next_kill.is_some_and(|t| Instant::now() >= t) {
                let target = match chaos.kill.as_deref() {
                    Some("random") => kill_targets[chaos_rng.below(kill_targets.len())].clone(),
                    Some("each") => {
                        kills += 1;
                        kill_targets[(kills - 1) % kill_targets.len()].clone()
                    }
                    Some(name) => name.to_string(),
                    None => String::new(),
                };
                if let Some(pid) = launcher.pid(&target) {
                    report.kills += 1;
                    eprintln!("chaos: SIGKILL to `{target}` (pid {pid})");
                    // SAFETY: kill(2) with a child's pid; no memory is involved.
                    unsafe { libc::kill(pid as i32, libc::SIGKILL) };
                }
                // The next kill is scheduled once this one is recovered from,
                // so that every kill is followed by progress.
                next_kill = None;
                kill_pending_recovery = chaos.every.is_some();
            }
            for event in launcher.poll(Duration::ZERO) {
                eprintln!("run {run}: {}", describe(&event));
                match &event {
                    LauncherEvent::Died { actor, .. } => {
                        if !f.waiting_for.contains(actor) {
                            f.waiting_for.push(actor.clone());
                        }
                        f.died_at.get_or_insert_with(Instant::now);
                    }
                    LauncherEvent::Restarted { actor, .. } => {
                        f.waiting_for.retain(|a| a != actor);
                        if let Some(kind) = kinds.get(actor) {
                            if STATEFUL.contains(&kind.as_str()) {
                                f.lost_state = true;
                            }
                        }
                        if f.waiting_for.is_empty() {
                            report.reissued += 1;
                            if std::mem::take(&mut f.lost_state) {
                                // Motion's world or fusion's cloud is gone:
                                // rebuild it by replaying the episode.
                                restart_attempt(&mut f);
                            }
                            // A stateless actor: the current cycle again
                            // (motion and fusion answer a repeat from memory).
                            issue(&mut f, &requests)?;
                        }
                    }
                    LauncherEvent::GaveUp { actor, reason } => {
                        return Err(format!("actor `{actor}` {reason}: the run cannot go on (finished episodes are in the journal)"));
                    }
                    _ => {}
                }
            }
            if !f.waiting_for.is_empty() {
                std::thread::sleep(Duration::from_millis(2));
                continue;
            }
            while let Some(t) = notices.receive().map_err(err)? {
                if t.episode == f.index as u32 && t.attempt == f.attempt && t.run == run.as_u64() {
                    report.rejected += 1;
                    report.reissued += 1;
                    restart_attempt(&mut f);
                    issue(&mut f, &requests)?;
                }
            }
            let current = |t: &Tag, f: &Flight| {
                t.run == run.as_u64()
                    && t.episode == f.index as u32
                    && t.cycle == f.cycle
                    && t.attempt == f.attempt
            };
            while let Some(g) = grasps.receive().map_err(err)? {
                if current(&g.tag, &f) {
                    accept_grasp(&mut f, g, &mut report.latency);
                }
            }
            while let Some(d) = directions.receive().map_err(err)? {
                if current(&d.tag, &f) {
                    f.direction = Some(d);
                }
            }
            if kill_pending_recovery && f.died_at.is_none() && f.grasp.is_some() {
                // Recovered: the next kill comes `every` from now, so each
                // kill is followed by progress.
                kill_pending_recovery = false;
                next_kill = chaos.every.map(|d| Instant::now() + d);
            }
            if f.issued.elapsed() > cycle_timeout {
                eprintln!(
                    "episode {} cycle {}: no answer in {:.1} s; re-issuing from the start",
                    f.index,
                    f.cycle,
                    cycle_timeout.as_secs_f64()
                );
                report.reissued += 1;
                restart_attempt(&mut f);
                issue(&mut f, &requests)?;
                continue;
            }
            let Some(g) = f.grasp else {
                // Wait for the grasp report (the event-driven wait sleeps on the topic).
                if let Some(g) = grasps
                    .receive_timeout(Duration::from_millis(2))
                    .map_err(err)?
                {
                    if current(&g.tag, &f) {
                        accept_grasp(&mut f, g, &mut report.latency);
                    }
                }
                continue;
            };
            let c = f.cycle as usize;
            if f.qualities.len() <= c {
                f.qualities.resize(c + 1, 0.0);
            }
            f.qualities[c] = g.quality_deg as f32;
            if c == 0 {
                f.centre = g.first_centroid;
            } else {
                if f.made.len() < c {
                    f.made.resize(c, String::new());
                }
                f.made[c - 1] = Direction::from_index(g.made)
                    .map(|d| d.name().to_string())
                    .unwrap_or_default();
            }
            let replaying = c < f.asked.len();
            if !replaying {
                if g.success == 1 {
                    record_cycle(&mut report, &g.tag, None, f.index);
                    break (c > 0, Some(c));
                }
                if c == plan.max_steps {
                    record_cycle(&mut report, &g.tag, None, f.index);
                    break (true, None);
                }
            }
            let dir = if replaying {
                Some(f.asked[c])
            } else {
                match f.direction {
                    Some(d) => {
                        if record_cycle(&mut report, &g.tag, Some(&d.tag), f.index) > FRAME_NS {
                            report.overruns += 1;
                        }
                        let d = Direction::from_index(d.direction).map_err(|e| e.to_string())?;
                        f.asked.push(d);
                        Some(d)
                    }
                    None => {
                        if let Some(d) = directions
                            .receive_timeout(Duration::from_millis(2))
                            .map_err(err)?
                        {
                            if current(&d.tag, &f) {
                                f.direction = Some(d);
                            }
                        }
                        None
                    }
                }
            };
            if dir.is_some() {
                f.cycle += 1;
                issue(&mut f, &requests)?;
            }
        };
        let (hard, success_after) = outcome;
        let made = f.made.clone();
        let e = RunEpisode {
            index,
            object: f.object.clone(),
            seed,
            method: method.to_string(),
            hard,
            success_after,
            qualities: f.qualities.clone(),
            asked: f
                .asked
                .iter()
                .take(made.len())
                .map(|d| d.name().to_string())
                .collect(),
            made,
            initial_view: f.start,
            attempts: f.attempt,
            elapsed_s: f.started.elapsed().as_secs_f64(),
        };
        eprintln!(
            "episode {index:>3} {:<18} {:<9} moves {} quality {:>5.1}{}",
            e.object,
            match (e.hard, e.success_after) {
                (false, _) => "easy",
                (true, Some(_)) => "success",
                (true, None) => "failure",
            },
            e.made.len(),
            e.qualities.last().copied().unwrap_or(0.0),
            if e.attempts > 1 {
                format!(" ({} attempts)", e.attempts)
            } else {
                String::new()
            }
        );
        writeln!(
            journal,
            "{}",
            serde_json::to_string(&e).map_err(|e| e.to_string())?
        )
        .and_then(|_| journal.flush())
        .and_then(|_| journal.sync_data())
        .map_err(|e| format!("writing the journal: {e}"))?;
        report.episodes.push(e);
    }
    report.episodes.sort_by_key(|e| e.index);
    Ok(report)
}

/// Takes the current cycle's grasp report; the first answer after a death
/// ends the recovery it times.
fn accept_grasp(f: &mut Flight, g: GraspReport, latency: &mut LatencyRecorder) {
    f.grasp = Some(g);
    if let Some(d) = f.died_at.take() {
        latency.record("recovery", d.elapsed().as_nanos() as u64);
    }
}

/// One camera frame at 30 Hz: the cycle's budget.
const FRAME_NS: u64 = 33_333_333;

/// Stage latencies of one completed cycle from the stamps its messages
/// carry; returns the cycle's latency, capture to direction (0 without one).
fn record_cycle(report: &mut Report, grasp: &Tag, direction: Option<&Tag>, episode: usize) -> u64 {
    let s = |t: &Tag, st: Stage| t.stamps_ns[st as usize];
    let mut span = |name: &str, a: u64, b: u64, track: u32| {
        if a > 0 && b >= a {
            report.latency.record(name, b - a);
            report.trace.span(
                track,
                name,
                name,
                a,
                b,
                &[
                    ("episode", serde_json::json!(episode)),
                    ("cycle", serde_json::json!(grasp.cycle)),
                ],
            );
        }
    };
    span(
        "motion",
        s(grasp, Stage::Request),
        s(grasp, Stage::Motion),
        1,
    );
    span(
        "render",
        s(grasp, Stage::Motion),
        s(grasp, Stage::Capture),
        2,
    );
    span(
        "sensor_send",
        s(grasp, Stage::Capture),
        s(grasp, Stage::SensorSend),
        2,
    );
    span(
        "fusion",
        s(grasp, Stage::SensorSend),
        s(grasp, Stage::Fusion),
        3,
    );
    span("grasp", s(grasp, Stage::Fusion), s(grasp, Stage::Grasp), 4);
    span(
        "capture_to_grasp",
        s(grasp, Stage::Capture),
        s(grasp, Stage::Grasp),
        7,
    );
    if let Some(d) = direction {
        span("encoder", s(d, Stage::Fusion), s(d, Stage::Encoder), 5);
        span("policy", s(d, Stage::Encoder), s(d, Stage::Policy), 6);
        // The cycle ends when both the direction and the grasp verdict are in.
        let (a, b) = (
            s(d, Stage::Capture),
            s(d, Stage::Policy).max(s(grasp, Stage::Grasp)),
        );
        span("cycle", a, b, 0);
        return b.saturating_sub(a);
    }
    0
}

/// `vantage bench cycle`: the default dataflow in realtime mode; the cycle
/// latency (capture to direction) and, with kills, the recovery time.
pub fn bench_cycle(
    episodes: usize,
    kill_every: Option<&str>,
    clock: &str,
    json: bool,
) -> Result<(), String> {
    let out = std::env::temp_dir().join(format!("vantage-bench-cycle-{}", std::process::id()));
    let chaos = kill_every.map(|d| format!("kill=each,every={d}"));
    let doc = run(RunArgs {
        launch: Path::new("launch/default.toml"),
        episodes: Some(episodes),
        objects: None,
        seed: 0,
        clock: Some(clock),
        chaos: chaos.as_deref(),
        out: Some(&out),
        resume: None,
        json: false,
        cycle_timeout_s: 20.0,
    })?;
    std::fs::remove_dir_all(&out).ok();
    let bench = serde_json::json!({
        "p50_ms": doc["cycle_ms"]["p50"],
        "p99_ms": doc["cycle_ms"]["p99"],
        "max_ms": doc["cycle_ms"]["max"],
        "samples": doc["cycle_ms"]["count"],
        "resolution": [640, 480],
        "clock": clock,
        "overruns": doc["overruns"],
        "recovery_ms": doc["latency_ms"]["recovery"],
        "stages_ms": doc["latency_ms"],
        "restarts": doc["restarts"],
        "episodes": doc["episodes"],
    });
    eprintln!(
        "cycle (capture to direction) p50 {} ms, p99 {} ms; recovery {}",
        doc["cycle_ms"]["p50"], doc["cycle_ms"]["p99"], doc["latency_ms"]["recovery"]
    );
    if json {
        println!("{bench}");
    }
    Ok(())
}
