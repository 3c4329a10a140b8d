//! `vantage bench python`: the Python actors beside their Rust counterparts,
//! each measured in the same run.
//!
//! - Clouds: the sender of `bench ipc` loans, writes and sends clouds of 1k
//!   to 300k points; the receiver is in turn the Rust peer of `bench ipc`
//!   (blocking) and `python/examples/cloud_view.py --bench`, which reads
//!   each cloud in place as a numpy array. Latency runs from the stamp just
//!   before `send` to the receiver holding the cloud (for Python: holding
//!   its numpy view). The Rust peer checksums every point; the Python one
//!   compares every point with the test pattern, vectorised.
//! - Policy: the same HAF states go to the Rust policy actor and to
//!   `python/examples/policy_actor.py`; the stage latency is the policy's
//!   stamp minus the encoder's, as in `vantage run`, and the two must choose
//!   the same direction for every state.

use std::io::BufRead;
use std::os::unix::net::UnixListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;
use vantage_runtime::latency::LatencyRecorder;
use vantage_runtime::launcher::external_environment;
use vantage_runtime::port::{Publisher, SlicePublisher, Subscriber, TopicOptions};
use vantage_runtime::{iox, RunId};
use vantage_schemas::{
    checksum, monotonic_ns, pattern_point, CloudHeader, CloudReceipt, DirectionReport, Point,
    Stage, StateMsg, Tag, STATE_LEN,
};
use vantage_shells::topics;

const SIZES: [usize; 4] = [1_000, 10_000, 100_000, 300_000];
const WARMUP: usize = 20;
const TIMEOUT: Duration = Duration::from_secs(10);
const BENCH_TOPIC: TopicOptions = TopicOptions {
    subscriber_buffer: 2,
    history: 0,
    max_subscribers: 1,
    max_publishers: 1,
};

/// Where the Python examples are: `dir`, else `python/` here, else the
/// repository the binary was built in (`target/*/vantage` -> `python/`).
fn python_dir(dir: Option<&Path>) -> anyhow::Result<PathBuf> {
    let exe_repo = std::env::current_exe()
        .ok()
        .and_then(|e| Some(e.parent()?.parent()?.parent()?.join("python")));
    let candidates: Vec<PathBuf> = match dir {
        Some(d) => vec![d.to_path_buf()],
        None => std::iter::once(PathBuf::from("python"))
            .chain(exe_repo)
            .collect(),
    };
    candidates
        .iter()
        .find(|d| d.join("examples/policy_actor.py").is_file())
        .cloned()
        .ok_or_else(|| {
            anyhow::anyhow!(
                "no examples/policy_actor.py under {}: give the repository's python/ folder with --python-dir",
                candidates.iter().map(|d| d.display().to_string()).collect::<Vec<_>>().join(" or ")
            )
        })
}

/// A started actor process that said it is ready; killed when dropped.
struct Peer {
    child: Child,
    what: String,
}

impl Peer {
    fn start(mut cmd: Command, what: &str, run: &RunId) -> anyhow::Result<Peer> {
        let params = r#"{"method":"policy"}"#;
        external_environment(&mut cmd, run.as_str(), "bench-peer", params)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit());
        let mut child = cmd
            .spawn()
            .map_err(|e| anyhow::anyhow!("starting {what}: {e}"))?;
        let Some(out) = child.stdout.take() else {
            return Err(anyhow::anyhow!("{what}: no stdout"));
        };
        let mut lines = std::io::BufReader::new(out).lines();
        let first = lines.next().and_then(Result::ok).unwrap_or_default();
        if first.trim() != vantage_runtime::READY_LINE {
            let _ = child.kill();
            let _ = child.wait();
            return Err(anyhow::anyhow!(
                "{what} did not start (its messages are above; set VANTAGE_PYTHON to an interpreter with python/requirements.txt installed)"
            ));
        }
        // Heartbeats go on; read them so the pipe never fills.
        std::thread::spawn(move || lines.for_each(drop));
        Ok(Peer {
            child,
            what: what.to_string(),
        })
    }

    /// Waits up to `grace` for the peer to end by itself, then asks it to
    /// (SIGTERM); it must end cleanly.
    fn finish(mut self, grace: Duration) -> anyhow::Result<()> {
        let deadline = std::time::Instant::now() + grace;
        while self.child.try_wait()?.is_none() && std::time::Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(5));
        }
        if self.child.try_wait()?.is_none() {
            // SAFETY: kill only sends a signal to our own child's pid.
            unsafe { libc::kill(self.child.id() as i32, libc::SIGTERM) };
        }
        let status = self.child.wait()?;
        match status.success() {
            true => Ok(()),
            false => Err(anyhow::anyhow!("{} ended with {status}", self.what)),
        }
    }
}

impl Drop for Peer {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn python_command(dir: &Path, script: &str, args: &[&str]) -> Command {
    let mut cmd = Command::new(vantage_runtime::launcher::python_interpreter());
    cmd.arg(dir.join("examples").join(script)).args(args);
    cmd
}

/// The socket the Rust peer connects to once the zero-copy phase ends.
fn socket_path(run: &RunId) -> PathBuf {
    std::env::temp_dir().join(format!("vantage-bench-{}.sock", run.as_str()))
}

/// Sends every size `iterations` times to a receiver that answers each
/// cloud; returns (latency, read) recorders keyed by size.
fn clouds_to(
    receiver: Command,
    what: &str,
    run: &RunId,
    iterations: usize,
    rust_checksums: bool,
) -> anyhow::Result<LatencyRecorder> {
    let node = iox::node("bench-python-pub")?;
    let max = SIZES[SIZES.len() - 1];
    let clouds: SlicePublisher<CloudHeader, Point> =
        SlicePublisher::new(&node, run, "bench/cloud", max, BENCH_TOPIC)?;
    let receipts: Subscriber<CloudReceipt> =
        Subscriber::new(&node, run, "bench/receipt", BENCH_TOPIC)?;
    // The Rust peer copies through a socket after the zero-copy phase;
    // here it finds one that closes at once, and ends.
    let socket = socket_path(run);
    let _ = std::fs::remove_file(&socket);
    let listener = UnixListener::bind(&socket)?;
    let peer = Peer::start(receiver, what, run)?;
    let mut rec = LatencyRecorder::new();
    let mut seq = 0u64;
    for &n in &SIZES {
        for it in 0..WARMUP + iterations {
            let s = seq;
            let expected = rust_checksums
                .then(|| checksum(&(0..n).map(|i| pattern_point(s, i)).collect::<Vec<_>>()));
            clouds.send_from_fn(
                n,
                |i| pattern_point(s, i),
                |h| {
                    *h = CloudHeader {
                        sequence: s,
                        point_count: n as u32,
                        capture_time_ns: monotonic_ns(),
                        ..Default::default()
                    }
                },
            )?;
            let r = receipts
                .receive_timeout(TIMEOUT)?
                .ok_or_else(|| anyhow::anyhow!("{what}: no receipt for cloud {s} of {n} points"))?;
            let seen = r.sequence == s && r.points == n as u64 && r.valid == 1;
            if !seen || expected.is_some_and(|e| e != r.checksum) {
                return Err(anyhow::anyhow!(
                    "{what} saw cloud {} with {} points (valid {}); sent cloud {s} with {n}",
                    r.sequence,
                    r.points,
                    r.valid
                ));
            }
            if it >= WARMUP {
                rec.record(&format!("latency{n}"), r.latency_ns);
                rec.record(&format!("read{n}"), r.read_ns);
            }
            seq += 1;
        }
    }
    clouds.send_from_fn(0, |i| pattern_point(0, i), |h| h.sequence = u64::MAX)?;
    // The Python receiver stops on the end marker; the Rust one connects.
    listener.set_nonblocking(true)?;
    let deadline = std::time::Instant::now() + Duration::from_secs(2);
    while std::time::Instant::now() < deadline {
        if listener.accept().is_ok() {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let _ = std::fs::remove_file(&socket);
    peer.finish(Duration::from_secs(2))?;
    Ok(rec)
}

/// HAF-like states of `len` numbers (the shipped policy's): heights in
/// [0, 1], the two view angles, then (with gains) eight gains in [0, 1].
fn states(count: usize, len: usize) -> Vec<StateMsg> {
    let mut x = 0x2545_f491_4f6c_dd1du64;
    let mut unit = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 40) as f32 / (1u64 << 24) as f32
    };
    (0..count)
        .map(|_| {
            let mut s = StateMsg {
                len: len as u32,
                ..Default::default()
            };
            for (k, v) in s.values.iter_mut().enumerate().take(len) {
                *v = match k {
                    k if k == STATE_LEN - 2 => (unit() * 2.0 - 1.0) * std::f32::consts::PI,
                    k if k == STATE_LEN - 1 => unit() * 1.2,
                    _ => unit(),
                };
            }
            s
        })
        .collect()
}

/// Sends each state to a policy actor; its stage latencies and choices.
fn policy_of(
    actor: Command,
    what: &str,
    run: &RunId,
    states: &[StateMsg],
) -> anyhow::Result<(LatencyRecorder, Vec<u32>)> {
    let node = iox::node("bench-python-enc")?;
    let out: Publisher<StateMsg> =
        Publisher::new(&node, run, topics::STATE, topics::small_topic())?;
    let back: Subscriber<DirectionReport> =
        Subscriber::new(&node, run, topics::DIRECTION, topics::small_topic())?;
    let peer = Peer::start(actor, what, run)?;
    let mut rec = LatencyRecorder::new();
    let mut chosen = Vec::with_capacity(states.len());
    for (k, state) in states.iter().enumerate() {
        let mut tag = Tag {
            episode: k as u32,
            ..Default::default()
        };
        tag.stamp(Stage::Encoder);
        out.send(StateMsg { tag, ..*state })?;
        let r = back
            .receive_timeout(TIMEOUT)?
            .ok_or_else(|| anyhow::anyhow!("{what}: no direction for state {k}"))?;
        if r.tag.episode != k as u32 {
            return Err(anyhow::anyhow!(
                "{what}: answered state {} for {k}",
                r.tag.episode
            ));
        }
        let stamps = r.tag.stamps_ns;
        let stage = stamps[Stage::Policy as usize].saturating_sub(stamps[Stage::Encoder as usize]);
        if k >= WARMUP {
            rec.record("policy", stage);
        }
        chosen.push(r.direction);
    }
    peer.finish(Duration::ZERO)?;
    Ok((rec, chosen))
}

fn ms(rec: &LatencyRecorder, key: &str) -> anyhow::Result<(f64, f64)> {
    let s = rec
        .summary(key)
        .ok_or_else(|| anyhow::anyhow!("no samples for {key}"))?;
    Ok((s.p50, s.p99))
}

pub fn run(
    json: bool,
    iterations: usize,
    state_count: usize,
    dir: Option<&Path>,
) -> anyhow::Result<()> {
    let dir = python_dir(dir)?;
    let exe = std::env::current_exe()?;
    let run = RunId::generate();
    let mut rust_peer = Command::new(&exe);
    rust_peer
        .args([
            "bench-peer",
            "ipc",
            "--run",
            run.as_str(),
            "--wait",
            "block",
            "--socket",
        ])
        .arg(socket_path(&run));
    let rust = clouds_to(rust_peer, "the Rust receiver", &run, iterations, true)?;
    let python = clouds_to(
        python_command(&dir, "cloud_view.py", &["--bench"]),
        "the Python receiver",
        &RunId::generate(),
        iterations,
        false,
    )?;
    let mut rows = Vec::new();
    for n in SIZES {
        let (rp50, rp99) = ms(&rust, &format!("latency{n}"))?;
        let (pp50, pp99) = ms(&python, &format!("latency{n}"))?;
        let (rread, _) = ms(&rust, &format!("read{n}"))?;
        let (pread, _) = ms(&python, &format!("read{n}"))?;
        rows.push(serde_json::json!({
            "points": n,
            "rust_p50_us": rp50 * 1e3, "rust_p99_us": rp99 * 1e3,
            "python_p50_us": pp50 * 1e3, "python_p99_us": pp99 * 1e3,
            "python_over_rust_p50": pp50 / rp50.max(1e-9),
            "rust_read_p50_us": rread * 1e3, "python_read_p50_us": pread * 1e3,
        }));
    }
    let shipped = vantage_episode::Policy::shipped()?;
    let inputs = states(state_count.max(WARMUP + 10), shipped.input_dims);
    let mut policy_actor = Command::new(&exe);
    let policy_run = RunId::generate();
    policy_actor.args([
        "actor",
        "policy",
        "--run",
        policy_run.as_str(),
        "--name",
        "policy",
    ]);
    let (rust_pol, rust_dirs) = policy_of(policy_actor, "the Rust policy", &policy_run, &inputs)?;
    let py_run = RunId::generate();
    let (py_pol, py_dirs) = policy_of(
        python_command(&dir, "policy_actor.py", &[]),
        "the Python policy",
        &py_run,
        &inputs,
    )?;
    let same = rust_dirs
        .iter()
        .zip(&py_dirs)
        .filter(|(a, b)| a == b)
        .count();
    let (r50, r99) = ms(&rust_pol, "policy")?;
    let (p50, p99) = ms(&py_pol, "policy")?;
    let doc = serde_json::json!({
        "clouds": rows,
        "iterations": iterations,
        "policy": {
            "states": inputs.len(),
            "same_direction": same,
            "rust_p50_ms": r50, "rust_p99_ms": r99,
            "python_p50_ms": p50, "python_p99_ms": p99,
        },
        "python": vantage_runtime::launcher::python_interpreter(),
    });
    if json {
        println!("{doc}");
    }
    eprintln!("clouds, receiver blocks (microseconds):");
    eprintln!(
        "{:>8} | {:>9} {:>9} | {:>9} {:>9} | {:>6} | {:>10} {:>10}",
        "points", "rust p50", "rust p99", "py p50", "py p99", "py/rs", "rs read", "py read"
    );
    for r in &rows {
        let f = |k: &str| r[k].as_f64().unwrap_or(0.0);
        eprintln!(
            "{:>8} | {:>9.1} {:>9.1} | {:>9.1} {:>9.1} | {:>5.1}x | {:>10.1} {:>10.1}",
            r["points"].as_u64().unwrap_or(0),
            f("rust_p50_us"),
            f("rust_p99_us"),
            f("python_p50_us"),
            f("python_p99_us"),
            f("python_over_rust_p50"),
            f("rust_read_p50_us"),
            f("python_read_p50_us"),
        );
    }
    eprintln!(
        "policy stage over {} states (ms): rust p50 {r50:.3} p99 {r99:.3}; python p50 {p50:.3} p99 {p99:.3}; same direction {same} of {}",
        inputs.len(),
        inputs.len()
    );
    if same != inputs.len() {
        return Err(anyhow::anyhow!(
            "the Python policy chose differently from the Rust one for {} of {} states",
            inputs.len() - same,
            inputs.len()
        ));
    }
    Ok(())
}
