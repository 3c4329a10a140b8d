//! `vantage bench ipc`: zero-copy point clouds over iceoryx2 shared memory
//! against the same clouds copied through a Unix domain socket, measured in
//! one run between two processes.
//!
//! Latency is the time from the moment the sender's cloud is complete (for
//! zero-copy: written in place into the loaned sample, stamped just before
//! `send`; for the socket: in the sender's buffer, stamped just before it is
//! serialised and written) to the moment the receiver holds it (zero-copy: the
//! sample is received; socket: the last byte is read). The receiver then reads
//! every point for a checksum, which the sender verifies; that read is reported
//! separately.
//!
//! The receiver waits in one of two ways, each measured in the same run:
//! `poll` (it spins on the transport, so the figure is the transport's own
//! cost, as iceoryx2's benchmarks measure it) and `block` (it sleeps in the
//! kernel until notified, as the actors do; on a virtual machine this adds the
//! hypervisor's wake-up of an idle vCPU, tens of microseconds, to both transports).

use std::io::{BufRead, Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;
use vantage_runtime::latency::{ChromeTrace, LatencyRecorder};
use vantage_runtime::port::{Publisher, SlicePublisher, SliceSubscriber, Subscriber, TopicOptions};
use vantage_runtime::{iox, RunId};
use vantage_schemas::{checksum, monotonic_ns, pattern_point, CloudHeader, CloudReceipt, Point};

const SIZES: [usize; 4] = [1_000, 10_000, 100_000, 300_000];
const WARMUP: usize = 20;
const CLOUD: &str = "bench/cloud";
const RECEIPT: &str = "bench/receipt";
/// Sequence number that ends the zero-copy phase.
const END: u64 = u64::MAX;
const TIMEOUT: Duration = Duration::from_secs(10);
const POINT_BYTES: usize = std::mem::size_of::<Point>();
/// Socket message header: sequence, stamp, point count.
const HEADER_BYTES: usize = 24;
const RECEIPT_BYTES: usize = 48;

fn topics() -> (TopicOptions, TopicOptions) {
    let cloud = TopicOptions {
        subscriber_buffer: 2,
        history: 0,
        max_subscribers: 1,
        max_publishers: 1,
    };
    (cloud, cloud)
}

fn us(ns: f64) -> f64 {
    ns / 1e3
}

pub fn run(json: bool, iterations: usize, out_dir: Option<&Path>) -> anyhow::Result<()> {
    let iterations = iterations.max(10);
    let run = RunId::generate();
    let socket_path = std::env::temp_dir().join(format!("vantage-bench-{}.sock", run.as_str()));
    let _ = std::fs::remove_file(&socket_path);
    let listener = UnixListener::bind(&socket_path)
        .map_err(|e| anyhow::anyhow!("binding {}: {e}", socket_path.display()))?;

    let node = iox::node("bench-ipc-pub")?;
    let (cloud_opts, receipt_opts) = topics();
    let max = *SIZES.iter().max().unwrap_or(&1);
    let publisher: SlicePublisher<CloudHeader, Point> =
        SlicePublisher::new(&node, &run, CLOUD, max, cloud_opts)?;
    let receipts: Subscriber<CloudReceipt> = Subscriber::new(&node, &run, RECEIPT, receipt_opts)?;

    let mut recording = Recording {
        hist: LatencyRecorder::new(),
        trace: ChromeTrace::new(),
    };
    let mut rows = Vec::new();
    for mode in [Wait::Poll, Wait::Block] {
        // Publisher and socket are reused; the receiver process is new per mode.
        let sender = Sender {
            run: &run,
            socket_path: &socket_path,
            listener: &listener,
            publisher: &publisher,
            receipts: &receipts,
        };
        let measured = spawn_and_measure(&sender, iterations, mode, &mut recording);
        if measured.is_err() {
            let _ = std::fs::remove_file(&socket_path);
        }
        rows.push((mode, measured?));
    }
    let _ = std::fs::remove_file(&socket_path);
    if let Some(dir) = out_dir {
        recording
            .hist
            .write_histograms(dir)
            .and_then(|()| recording.trace.write(&dir.join("trace.json")))
            .map_err(|e| anyhow::anyhow!("writing to {}: {e}", dir.display()))?;
        eprintln!(
            "wrote {} histograms and a trace of {} messages to {}",
            recording.hist.summaries().len(),
            recording.trace.len(),
            dir.display()
        );
    }
    // The contract's fields carry the polling figures (transport cost); the
    // blocking ones sit beside them under their own names.
    let (_, poll) = &rows[0];
    let (_, block) = &rows[1];
    let rows: Vec<serde_json::Value> = poll
        .iter()
        .zip(block)
        .map(|(p, b)| {
            let mut row = p.clone();
            for key in [
                "zero_copy_p50_us",
                "zero_copy_p99_us",
                "copy_p50_us",
                "copy_p99_us",
                "copy_over_zero_copy_p50",
            ] {
                // zero_copy_p50_us -> zero_copy_blocking_p50_us, and so on.
                let blocking = key.replacen("_p", "_blocking_p", 1);
                row[blocking] = b[key].clone();
            }
            row
        })
        .collect();
    if json {
        let doc =
            serde_json::json!({ "sizes": rows, "iterations": iterations, "machine": machine() });
        println!("{doc}");
    }
    for (title, infix) in [("receiver polls", ""), ("receiver blocks", "blocking_")] {
        eprintln!("{title} (latencies in microseconds):");
        eprintln!(
            "{:>8} | {:>10} {:>10} | {:>10} {:>10} | {:>6} | {:>9}",
            "points", "zc p50", "zc p99", "copy p50", "copy p99", "ratio", "read p50"
        );
        for r in &rows {
            let f = |k: &str| r[k.replace("{}", infix)].as_f64().unwrap_or(0.0);
            eprintln!(
                "{:>8} | {:>10.1} {:>10.1} | {:>10.1} {:>10.1} | {:>5.0}x | {:>9.1}",
                r["points"],
                f("zero_copy_{}p50_us"),
                f("zero_copy_{}p99_us"),
                f("copy_{}p50_us"),
                f("copy_{}p99_us"),
                f("copy_over_zero_copy_{}p50"),
                f("zero_copy_read_p50_us"),
            );
        }
    }
    Ok(())
}

/// How the receiver waits for the next cloud.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Wait {
    /// Spin on the subscriber.
    Poll,
    /// Sleep until notified.
    Block,
}

impl Wait {
    fn arg(self) -> &'static str {
        match self {
            Wait::Poll => "poll",
            Wait::Block => "block",
        }
    }
}

/// The sending side's ports and socket, shared by both receiver modes.
struct Sender<'a> {
    run: &'a RunId,
    socket_path: &'a Path,
    listener: &'a UnixListener,
    publisher: &'a SlicePublisher<CloudHeader, Point>,
    receipts: &'a Subscriber<CloudReceipt>,
}

fn spawn_and_measure(
    tx: &Sender,
    iterations: usize,
    mode: Wait,
    out: &mut Recording,
) -> anyhow::Result<Vec<serde_json::Value>> {
    let Sender {
        run,
        socket_path,
        listener,
        publisher,
        receipts,
    } = *tx;
    let exe = std::env::current_exe()?;
    let mut child = Command::new(exe)
        .args([
            "bench-peer",
            "ipc",
            "--run",
            run.as_str(),
            "--wait",
            mode.arg(),
            "--socket",
        ])
        .arg(socket_path)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .map_err(|e| anyhow::anyhow!("starting the receiver process: {e}"))?;
    let mut ready = String::new();
    if let Some(out) = child.stdout.as_mut() {
        let _ = std::io::BufReader::new(out).read_line(&mut ready);
    }
    if ready.trim() != vantage_runtime::READY_LINE {
        let _ = child.kill();
        let _ = child.wait();
        return Err(anyhow::anyhow!("the receiver process did not start"));
    }
    let result = measure(publisher, receipts, listener, iterations, mode, out);
    if result.is_err() {
        let _ = child.kill();
    }
    let _ = child.wait();
    result
}

fn machine() -> serde_json::Value {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_default();
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(0);
    serde_json::json!({ "cpu": cpu, "cores": cores })
}

/// Everything a run measured, for `--out`: histograms and a trace of each message.
struct Recording {
    hist: LatencyRecorder,
    trace: ChromeTrace,
}

impl Recording {
    fn add(
        &mut self,
        mode: Wait,
        transport: &str,
        n: usize,
        start_ns: u64,
        latency_ns: u64,
        seq: u64,
    ) {
        let stage = format!("{}-{transport}-{n}", mode.arg());
        self.hist.record(&stage, latency_ns);
        let track = match transport {
            "zero-copy" => 0,
            _ => 1,
        } + 2 * (mode == Wait::Block) as u32;
        let name = format!("{transport} ({} receiver)", mode.arg());
        self.trace.span(
            track,
            &name,
            &format!("{n} points"),
            start_ns,
            start_ns + latency_ns,
            &[("sequence", seq.into())],
        );
    }
}

fn measure(
    publisher: &SlicePublisher<CloudHeader, Point>,
    receipts: &Subscriber<CloudReceipt>,
    listener: &UnixListener,
    iterations: usize,
    mode: Wait,
    out: &mut Recording,
) -> anyhow::Result<Vec<serde_json::Value>> {
    let mut zc = LatencyRecorder::new();
    let mut seq = 0u64;
    // Phase 1: zero-copy, every size.
    for &n in &SIZES {
        for it in 0..WARMUP + iterations {
            let expected = checksum(&(0..n).map(|i| pattern_point(seq, i)).collect::<Vec<_>>());
            let s = seq;
            let stamp = std::cell::Cell::new(0);
            publisher.send_from_fn(
                n,
                |i| pattern_point(s, i),
                |h| {
                    *h = CloudHeader {
                        sequence: s,
                        point_count: n as u32,
                        capture_time_ns: {
                            stamp.set(monotonic_ns());
                            stamp.get()
                        },
                        ..Default::default()
                    }
                },
            )?;
            let receipt = receipts.receive_timeout(TIMEOUT)?.ok_or_else(|| {
                anyhow::anyhow!("no receipt for zero-copy cloud {seq} of {n} points")
            })?;
            check(&receipt, seq, n, expected)?;
            if it >= WARMUP {
                zc.record(&format!("zc{n}"), receipt.latency_ns);
                zc.record(&format!("zcread{n}"), receipt.read_ns);
                out.add(mode, "zero-copy", n, stamp.get(), receipt.latency_ns, seq);
            }
            seq += 1;
        }
    }
    publisher.send_from_fn(0, |i| pattern_point(0, i), |h| h.sequence = END)?;
    // Phase 2: the same clouds copied through a Unix domain socket.
    let (mut stream, _) = listener
        .accept()
        .map_err(|e| anyhow::anyhow!("accepting the receiver: {e}"))?;
    stream.set_read_timeout(Some(TIMEOUT))?;
    let mut copy = LatencyRecorder::new();
    let mut buf = Vec::with_capacity(HEADER_BYTES + SIZES[SIZES.len() - 1] * POINT_BYTES);
    for &n in &SIZES {
        for it in 0..WARMUP + iterations {
            let cloud: Vec<Point> = (0..n).map(|i| pattern_point(seq, i)).collect();
            let expected = checksum(&cloud);
            let stamp = monotonic_ns();
            buf.clear();
            buf.extend_from_slice(&seq.to_le_bytes());
            buf.extend_from_slice(&stamp.to_le_bytes());
            buf.extend_from_slice(&(n as u64).to_le_bytes());
            for p in &cloud {
                buf.extend_from_slice(&p.x.to_le_bytes());
                buf.extend_from_slice(&p.y.to_le_bytes());
                buf.extend_from_slice(&p.z.to_le_bytes());
            }
            stream
                .write_all(&buf)
                .map_err(|e| anyhow::anyhow!("socket write: {e}"))?;
            let mut r = [0u8; RECEIPT_BYTES];
            stream
                .read_exact(&mut r)
                .map_err(|e| anyhow::anyhow!("socket receipt: {e}"))?;
            let word =
                |k: usize| u64::from_le_bytes(r[k * 8..k * 8 + 8].try_into().unwrap_or([0; 8]));
            let receipt = CloudReceipt {
                sequence: word(0),
                points: word(1),
                checksum: word(2),
                latency_ns: word(3),
                read_ns: word(4),
                valid: 1,
                ..Default::default()
            };
            check(&receipt, seq, n, expected)?;
            if it >= WARMUP {
                copy.record(&format!("copy{n}"), receipt.latency_ns);
                out.add(mode, "socket-copy", n, stamp, receipt.latency_ns, seq);
            }
            seq += 1;
        }
    }
    drop(stream);
    let mut rows = Vec::new();
    for &n in &SIZES {
        let z = zc
            .summary(&format!("zc{n}"))
            .ok_or_else(|| anyhow::anyhow!("no zero-copy samples"))?;
        let zr = zc
            .summary(&format!("zcread{n}"))
            .ok_or_else(|| anyhow::anyhow!("no read samples"))?;
        let c = copy
            .summary(&format!("copy{n}"))
            .ok_or_else(|| anyhow::anyhow!("no copy samples"))?;
        // Summaries are in ms; the contract wants microseconds.
        rows.push(serde_json::json!({
            "points": n,
            "zero_copy_p50_us": us(z.p50 * 1e6),
            "zero_copy_p99_us": us(z.p99 * 1e6),
            "copy_p50_us": us(c.p50 * 1e6),
            "copy_p99_us": us(c.p99 * 1e6),
            "zero_copy_read_p50_us": us(zr.p50 * 1e6),
            "copy_over_zero_copy_p50": c.p50 / z.p50.max(1e-9),
            "samples": z.count,
        }));
    }
    Ok(rows)
}

fn check(r: &CloudReceipt, seq: u64, n: usize, expected: u64) -> anyhow::Result<()> {
    if r.sequence != seq || r.points != n as u64 || r.checksum != expected || r.valid != 1 {
        return Err(anyhow::anyhow!(
            "receiver saw cloud {} with {} points and checksum {:#x}; sent cloud {seq} with {n} points and checksum {expected:#x}",
            r.sequence, r.points, r.checksum
        ));
    }
    Ok(())
}

/// The receiving process.
pub fn peer(run: &str, socket: &Path, wait: Wait) -> anyhow::Result<()> {
    let run = RunId::new(run)?;
    let node = iox::node("bench-ipc-sub")?;
    let (cloud_opts, receipt_opts) = topics();
    let clouds: SliceSubscriber<CloudHeader, Point> =
        SliceSubscriber::new(&node, &run, CLOUD, cloud_opts)?;
    let receipts: Publisher<CloudReceipt> = Publisher::new(&node, &run, RECEIPT, receipt_opts)?;
    vantage_runtime::announce_ready();
    loop {
        let next = match wait {
            Wait::Block => clouds.receive_timeout(TIMEOUT),
            Wait::Poll => poll_until(TIMEOUT, || clouds.receive()),
        };
        let Some(sample) = next? else {
            return Err(anyhow::anyhow!("no cloud from the sender for 10 s"));
        };
        let received = monotonic_ns();
        let header = *sample.header();
        if header.sequence == END {
            break;
        }
        let sum = checksum(sample.payload());
        let read_ns = monotonic_ns() - received;
        receipts.send(CloudReceipt {
            sequence: header.sequence,
            points: sample.payload().len() as u64,
            checksum: sum,
            latency_ns: received.saturating_sub(header.capture_time_ns),
            read_ns,
            valid: 1,
            ..Default::default()
        })?;
    }
    let stream = UnixStream::connect(socket)
        .map_err(|e| anyhow::anyhow!("connecting {}: {e}", socket.display()))?;
    stream.set_nonblocking(wait == Wait::Poll)?;
    let mut stream = Spinning(stream);
    let mut header = [0u8; HEADER_BYTES];
    let mut body = Vec::new();
    loop {
        match stream.read_exact(&mut header) {
            Ok(()) => {}
            // The sender closes the socket when it is done.
            Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => return Ok(()),
            Err(e) => return Err(anyhow::anyhow!("socket read: {e}")),
        }
        let word =
            |k: usize| u64::from_le_bytes(header[k * 8..k * 8 + 8].try_into().unwrap_or([0; 8]));
        let (seq, stamp, n) = (word(0), word(1), word(2) as usize);
        if n > 10_000_000 {
            return Err(anyhow::anyhow!(
                "socket message declares {n} points, more than any benchmark size"
            ));
        }
        body.resize(n * POINT_BYTES, 0);
        stream
            .read_exact(&mut body)
            .map_err(|e| anyhow::anyhow!("socket read: {e}"))?;
        let received = monotonic_ns();
        let points: Vec<Point> = body
            .chunks_exact(POINT_BYTES)
            .map(|c| {
                let f = |k: usize| f32::from_le_bytes([c[k], c[k + 1], c[k + 2], c[k + 3]]);
                Point::new(f(0), f(4), f(8))
            })
            .collect();
        let sum = checksum(&points);
        let read_ns = monotonic_ns() - received;
        let mut r = Vec::with_capacity(RECEIPT_BYTES);
        for w in [
            seq,
            n as u64,
            sum,
            received.saturating_sub(stamp),
            read_ns,
            0,
        ] {
            r.extend_from_slice(&w.to_le_bytes());
        }
        stream
            .write_all(&r)
            .map_err(|e| anyhow::anyhow!("socket write: {e}"))?;
    }
}

/// Spins on `f` until it yields a value or `timeout` passes.
fn poll_until<T, E>(
    timeout: Duration,
    mut f: impl FnMut() -> Result<Option<T>, E>,
) -> Result<Option<T>, E> {
    let deadline = std::time::Instant::now() + timeout;
    loop {
        if let Some(v) = f()? {
            return Ok(Some(v));
        }
        if std::time::Instant::now() >= deadline {
            return Ok(None);
        }
        std::hint::spin_loop();
    }
}

/// A socket whose reads retry on `WouldBlock`: with a non-blocking socket this
/// is the polling receiver, with a blocking one it changes nothing.
struct Spinning(UnixStream);

impl Read for Spinning {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        loop {
            match self.0.read(buf) {
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => std::hint::spin_loop(),
                other => return other,
            }
        }
    }
}

impl Write for Spinning {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        loop {
            match self.0.write(buf) {
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => std::hint::spin_loop(),
                other => return other,
            }
        }
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.0.flush()
    }
}
