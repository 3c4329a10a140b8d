//! `vantage bench bridge`: a cloud to a process on another iceoryx2 system
//! through two bridges (iceoryx2's link over Zenoh, on loopback), beside the
//! same clouds zero-copy to a process on this system and copied over a
//! plain TCP socket on loopback; one run, one receiver that blocks as the
//! actors do.
//!
//! Latency runs from the moment the sender's cloud is complete to the
//! moment the receiver holds it (one machine, so both read the same
//! CLOCK_MONOTONIC); the receiver checks every point and the sender checks
//! its receipt.

use std::collections::BTreeSet;
use std::io::{BufRead, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use vantage_bridge::{Bridge, Endpoints};
use vantage_runtime::latency::LatencyRecorder;
use vantage_runtime::port::{
    Publisher, SlicePublisher, SliceSubscriber, Subscriber, TopicOptions, Watch, Watcher,
};
use vantage_runtime::{iox, RunId};
use vantage_schemas::{checksum, monotonic_ns, pattern_point, CloudHeader, CloudReceipt, Point};

const SIZES: [usize; 3] = [1_000, 100_000, 300_000];
const WARMUP: usize = 10;
const CLOUD: &str = "bench/cloud";
const RECEIPT: &str = "bench/receipt";
const END: u64 = u64::MAX;
const TIMEOUT: Duration = Duration::from_secs(20);
const POINT_BYTES: usize = std::mem::size_of::<Point>();

fn topic() -> TopicOptions {
    TopicOptions {
        subscriber_buffer: 2,
        history: 0,
        max_subscribers: 4,
        max_publishers: 4,
    }
}

/// The two systems' prefixes and roots, side by side under this user's.
fn domain(name: &str) -> (String, std::path::PathBuf) {
    let prefix = format!("{}{name}_", vantage_runtime::private::prefix());
    (prefix, vantage_runtime::private::root().join(name))
}

/// A free TCP port on loopback (bound, read, let go).
fn free_port() -> anyhow::Result<u16> {
    Ok(TcpListener::bind("127.0.0.1:0")?.local_addr()?.port())
}

fn bridge(run: &RunId, listen: Option<u16>, connect: Option<u16>) -> anyhow::Result<Bridge> {
    let locator = |p: u16| format!("tcp/127.0.0.1:{p}");
    let endpoints = Endpoints {
        listen: listen.map(locator).into_iter().collect(),
        connect: connect.map(locator).into_iter().collect(),
        scouting: false,
    };
    let allow: BTreeSet<String> = [CLOUD, RECEIPT].iter().map(|t| run.service(t)).collect();
    let run = run.clone();
    let open = Box::new(
        move |node: &iox::IoxNode| -> Result<Vec<Box<dyn Watch>>, _> {
            Ok(vec![
                Box::new(Watcher::<SliceSubscriber<CloudHeader, Point>>::slices(
                    node,
                    &run,
                    CLOUD,
                    topic(),
                )?) as Box<dyn Watch>,
                Box::new(Watcher::<Subscriber<CloudReceipt>>::fixed(
                    node,
                    &run,
                    RECEIPT,
                    topic(),
                )?),
            ])
        },
    );
    Ok(Bridge::start(&endpoints, allow, open)?)
}

/// The peer process in system `system`; it waits on the cloud topic and,
/// after the end marker, on the TCP socket at `tcp` when given.
fn spawn_peer(
    run: &RunId,
    (prefix, root): &(String, std::path::PathBuf),
    bridge_to: Option<u16>,
    tcp: Option<u16>,
) -> anyhow::Result<Child> {
    let mut cmd = Command::new(std::env::current_exe()?);
    cmd.args(["bench-peer", "bridge", "--run", run.as_str()])
        .env("VANTAGE_IOX_PREFIX", prefix)
        .env("VANTAGE_IOX_ROOT", root)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit());
    if let Some(p) = bridge_to {
        cmd.args(["--connect", &p.to_string()]);
    }
    if let Some(p) = tcp {
        cmd.args(["--tcp", &p.to_string()]);
    }
    let mut child = cmd
        .spawn()
        .map_err(|e| anyhow::anyhow!("starting the receiver: {e}"))?;
    let mut ready = String::new();
    if let Some(out) = child.stdout.as_mut() {
        let _ = std::io::BufReader::new(out).read_line(&mut ready);
    }
    if ready.trim() != vantage_runtime::READY_LINE {
        let _ = child.kill();
        let _ = child.wait();
        anyhow::bail!("the receiver process did not start");
    }
    Ok(child)
}

pub fn run(json: bool, iterations: usize) -> anyhow::Result<()> {
    let iterations = iterations.max(10);
    let run = RunId::generate();
    // This process is system "bench-a"; its peers are "bench-a" (same
    // memory) and "bench-b" (another system, reached by the bridges).
    let (a, b) = (domain("bench-a"), domain("bench-b"));
    // SAFETY (set_var's contract): no thread has started yet.
    std::env::set_var("VANTAGE_IOX_PREFIX", &a.0);
    std::env::set_var("VANTAGE_IOX_ROOT", &a.1);
    let node = iox::node("bench-bridge")?;
    let max = SIZES[SIZES.len() - 1];
    let clouds: SlicePublisher<CloudHeader, Point> =
        SlicePublisher::new(&node, &run, CLOUD, max, topic())?;
    let receipts: Subscriber<CloudReceipt> = Subscriber::new(&node, &run, RECEIPT, topic())?;
    let mut rec = LatencyRecorder::new();

    let mut local = spawn_peer(&run, &a, None, None)?;
    let measured = measure(&clouds, &receipts, iterations, "zero-copy", &mut rec);
    let _ = local.wait();
    measured?;

    let port = free_port()?;
    let started = Instant::now();
    let _bridge = bridge(&run, Some(port), None)?;
    let tcp = TcpListener::bind("127.0.0.1:0")?;
    let tcp_port = tcp.local_addr()?.port();
    let mut remote = spawn_peer(&run, &b, Some(port), Some(tcp_port))?;
    let first = first_crossing(&clouds, &receipts)?;
    let discovery_ms = started.elapsed().as_secs_f64() * 1e3;
    let measured = measure(&clouds, &receipts, iterations, "bridge", &mut rec)
        .and_then(|()| tcp_copy(&tcp, iterations, &mut rec));
    if measured.is_err() {
        let _ = remote.kill();
    }
    let _ = remote.wait();
    measured?;
    report(&rec, iterations, first, discovery_ms, json)
}

/// Sends small clouds until one crosses: discovery and the bridges' set-up.
fn first_crossing(
    clouds: &SlicePublisher<CloudHeader, Point>,
    receipts: &Subscriber<CloudReceipt>,
) -> anyhow::Result<u64> {
    let deadline = Instant::now() + TIMEOUT;
    let mut seq = 1u64 << 40;
    while Instant::now() < deadline {
        send(clouds, seq, 10)?;
        if let Some(r) = receipts.receive_timeout(Duration::from_millis(50))? {
            while receipts.receive()?.is_some() {}
            return Ok(r.sequence);
        }
        seq += 1;
    }
    anyhow::bail!("no cloud crossed the bridge in {} s", TIMEOUT.as_secs())
}

fn send(clouds: &SlicePublisher<CloudHeader, Point>, seq: u64, n: usize) -> anyhow::Result<()> {
    clouds.send_from_fn(
        n,
        |i| pattern_point(seq, i),
        |h| {
            *h = CloudHeader {
                sequence: seq,
                point_count: n as u32,
                capture_time_ns: monotonic_ns(),
                ..Default::default()
            }
        },
    )?;
    Ok(())
}

fn measure(
    clouds: &SlicePublisher<CloudHeader, Point>,
    receipts: &Subscriber<CloudReceipt>,
    iterations: usize,
    transport: &str,
    rec: &mut LatencyRecorder,
) -> anyhow::Result<()> {
    let mut seq = 0u64;
    for &n in &SIZES {
        for it in 0..WARMUP + iterations {
            let expected = checksum(&(0..n).map(|i| pattern_point(seq, i)).collect::<Vec<_>>());
            send(clouds, seq, n)?;
            let r = loop {
                let r = receipts.receive_timeout(TIMEOUT)?.ok_or_else(|| {
                    anyhow::anyhow!(
                        "{transport}: no receipt for cloud {seq} of {n} points in {} s",
                        TIMEOUT.as_secs()
                    )
                })?;
                // A late receipt of the discovery's clouds.
                if r.sequence < 1 << 40 {
                    break r;
                }
            };
            if r.sequence != seq || r.points != n as u64 || r.checksum != expected {
                anyhow::bail!("{transport}: receipt for cloud {} of {} points, checksum {:#x}; sent {seq} of {n}, {expected:#x}", r.sequence, r.points, r.checksum);
            }
            if it >= WARMUP {
                rec.record(&format!("{transport}-{n}"), r.latency_ns);
            }
            seq += 1;
        }
    }
    clouds.send_from_fn(0, |i| pattern_point(0, i), |h| h.sequence = END)?;
    Ok(())
}

fn tcp_copy(
    listener: &TcpListener,
    iterations: usize,
    rec: &mut LatencyRecorder,
) -> anyhow::Result<()> {
    let (mut stream, _) = listener.accept()?;
    stream.set_nodelay(true)?;
    stream.set_read_timeout(Some(TIMEOUT))?;
    let mut buf = Vec::new();
    for &n in &SIZES {
        for it in 0..WARMUP + iterations {
            let cloud: Vec<Point> = (0..n).map(|i| pattern_point(it as u64, i)).collect();
            let expected = checksum(&cloud);
            buf.clear();
            buf.extend_from_slice(&monotonic_ns().to_le_bytes());
            buf.extend_from_slice(&(n as u64).to_le_bytes());
            for p in &cloud {
                for c in [p.x, p.y, p.z] {
                    buf.extend_from_slice(&c.to_le_bytes());
                }
            }
            stream.write_all(&buf)?;
            let mut r = [0u8; 16];
            stream.read_exact(&mut r)?;
            let (sum, latency) = (
                u64::from_le_bytes(r[..8].try_into()?),
                u64::from_le_bytes(r[8..].try_into()?),
            );
            if sum != expected {
                anyhow::bail!("tcp: checksum {sum:#x} for {n} points, sent {expected:#x}");
            }
            if it >= WARMUP {
                rec.record(&format!("tcp-{n}"), latency);
            }
        }
    }
    Ok(())
}

fn report(
    rec: &LatencyRecorder,
    iterations: usize,
    first: u64,
    discovery_ms: f64,
    json: bool,
) -> anyhow::Result<()> {
    let _ = first;
    let mut rows = Vec::new();
    eprintln!(
        "{:>8} | {:>18} | {:>18} | {:>18}",
        "points", "zero-copy p50/p99", "bridge p50/p99", "tcp p50/p99"
    );
    for &n in &SIZES {
        let s = |t: &str| {
            rec.summary(&format!("{t}-{n}"))
                .ok_or_else(|| anyhow::anyhow!("no {t} samples at {n} points"))
        };
        let (z, b, t) = (s("zero-copy")?, s("bridge")?, s("tcp")?);
        eprintln!(
            "{n:>8} | {:>8.3} {:>8.3} ms | {:>8.3} {:>8.3} ms | {:>8.3} {:>8.3} ms",
            z.p50, z.p99, b.p50, b.p99, t.p50, t.p99
        );
        rows.push(serde_json::json!({
            "points": n,
            "zero_copy_p50_ms": z.p50, "zero_copy_p99_ms": z.p99,
            "bridge_p50_ms": b.p50, "bridge_p99_ms": b.p99,
            "tcp_p50_ms": t.p50, "tcp_p99_ms": t.p99,
            "samples": b.count,
        }));
    }
    eprintln!("the first cloud crossed {discovery_ms:.0} ms after the bridges started (discovery)");
    if json {
        println!(
            "{}",
            serde_json::json!({ "sizes": rows, "iterations": iterations, "first_crossing_ms": discovery_ms })
        );
    }
    Ok(())
}

/// The receiving process: its own bridge when `connect` is given, then the
/// clouds until the end marker, then the TCP copies when `tcp` is given.
pub fn peer(run: &str, connect: Option<u16>, tcp: Option<u16>) -> anyhow::Result<()> {
    let run = RunId::new(run)?;
    let _bridge = connect.map(|p| bridge(&run, None, Some(p))).transpose()?;
    let node = iox::node("bench-bridge-peer")?;
    let clouds: SliceSubscriber<CloudHeader, Point> =
        SliceSubscriber::new(&node, &run, CLOUD, topic())?;
    let receipts: Publisher<CloudReceipt> = Publisher::new(&node, &run, RECEIPT, topic())?;
    vantage_runtime::announce_ready();
    loop {
        let Some(sample) = clouds.receive_timeout(TIMEOUT)? else {
            anyhow::bail!("no cloud for {} s", TIMEOUT.as_secs());
        };
        let received = monotonic_ns();
        let header = *sample.header();
        if header.sequence == END {
            break;
        }
        receipts.send(CloudReceipt {
            sequence: header.sequence,
            points: sample.payload().len() as u64,
            checksum: checksum(sample.payload()),
            latency_ns: received.saturating_sub(header.capture_time_ns),
            valid: 1,
            ..Default::default()
        })?;
    }
    let Some(port) = tcp else { return Ok(()) };
    let mut stream = TcpStream::connect(("127.0.0.1", port))?;
    stream.set_nodelay(true)?;
    let mut head = [0u8; 16];
    let mut body = Vec::new();
    loop {
        match stream.read_exact(&mut head) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => return Ok(()),
            Err(e) => return Err(e.into()),
        }
        let stamp = u64::from_le_bytes(head[..8].try_into()?);
        let n = u64::from_le_bytes(head[8..].try_into()?) as usize;
        if n > 10_000_000 {
            anyhow::bail!("a message of {n} points, more than any benchmark size");
        }
        body.resize(n * POINT_BYTES, 0);
        stream.read_exact(&mut body)?;
        let received = monotonic_ns();
        let points: Vec<Point> = body
            .chunks_exact(POINT_BYTES)
            .map(|c| {
                let f = |k: usize| f32::from_le_bytes([c[k], c[k + 1], c[k + 2], c[k + 3]]);
                Point::new(f(0), f(4), f(8))
            })
            .collect();
        let mut r = checksum(&points).to_le_bytes().to_vec();
        r.extend_from_slice(&received.saturating_sub(stamp).to_le_bytes());
        stream.write_all(&r)?;
    }
}
