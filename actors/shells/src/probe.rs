//! Dataflow probes: a cloud source and a cloud sink. They exercise the runtime
//! end to end (zero-copy slices, wake-ups, restarts) without any perception
//! code, and serve the launcher tests and latency checks.

use std::cell::Cell;
use std::time::Duration;
use vantage_runtime::descriptor::{ActorSpec, ParamKind, ParamSpec, ParamValue, Params};
use vantage_runtime::event_loop::{self, Flow, Wake};
use vantage_runtime::latency::LatencyRecorder;
use vantage_runtime::port::{Publisher, SlicePublisher, SliceSubscriber, TopicOptions, Wakeable};
use vantage_runtime::{iox, RunId};
use vantage_schemas::{
    checksum, monotonic_ns, pattern_point, validate_cloud, CloudHeader, CloudReceipt, Point,
};

fn int(name: &'static str, default: i64, lo: f64, hi: f64, doc: &'static str) -> ParamSpec {
    ParamSpec {
        name,
        kind: ParamKind::Int,
        default: ParamValue::Int(default),
        range: Some((lo, hi)),
        doc,
    }
}

fn text(name: &'static str, default: &str, doc: &'static str) -> ParamSpec {
    ParamSpec {
        name,
        kind: ParamKind::Str,
        default: ParamValue::Str(default.to_string()),
        range: None,
        doc,
    }
}

pub fn source_spec() -> ActorSpec {
    ActorSpec {
        kind: "cloud-source",
        doc: "publishes a test-pattern cloud at a fixed rate",
        params: vec![
            text("topic", "cloud", "topic the clouds go to"),
            int("points", 1000, 0.0, 10_000_000.0, "points per cloud"),
            int(
                "capacity",
                300_000,
                1.0,
                10_000_000.0,
                "largest cloud the topic can carry",
            ),
            ParamSpec {
                name: "rate_hz",
                kind: ParamKind::Float,
                default: ParamValue::Float(20.0),
                range: Some((0.01, 10_000.0)),
                doc: "clouds per second",
            },
        ],
    }
}

pub fn sink_spec() -> ActorSpec {
    ActorSpec {
        kind: "cloud-sink",
        doc: "reads every point of each cloud and publishes a receipt",
        params: vec![
            text("topic", "cloud", "topic the clouds come from"),
            text("receipts", "receipts", "topic the receipts go to"),
        ],
    }
}

/// Topic options shared by both ends (iceoryx2 requires that they agree).
pub fn cloud_topic() -> TopicOptions {
    TopicOptions::default()
}

pub fn receipt_topic() -> TopicOptions {
    TopicOptions {
        subscriber_buffer: 64,
        ..TopicOptions::default()
    }
}

pub fn run_source(run: &RunId, name: &str, params: &Params) -> Result<(), String> {
    let topic = params.string("topic")?;
    let points = params.int("points")? as usize;
    let capacity = params.int("capacity")? as usize;
    let period = Duration::from_secs_f64(1.0 / params.float("rate_hz")?);
    let node = iox::node(name).map_err(|e| e.to_string())?;
    let publisher: SlicePublisher<CloudHeader, Point> =
        SlicePublisher::new(&node, run, &topic, capacity, cloud_topic())
            .map_err(|e| e.to_string())?;
    vantage_runtime::announce_ready();
    let sequence = Cell::new(0u64);
    let run_u64 = run.as_u64();
    let inputs: [&dyn Wakeable; 0] = [];
    event_loop::run(&inputs, Some(period), |wake| {
        if wake == Wake::Tick {
            let seq = sequence.get();
            let sent = publisher.send_from_fn(
                points,
                |i| pattern_point(seq, i),
                |h| {
                    *h = CloudHeader {
                        run: run_u64,
                        sequence: seq,
                        point_count: points as u32,
                        capture_time_ns: monotonic_ns(),
                        ..Default::default()
                    }
                },
            );
            if let Err(e) = sent {
                // An oversized cloud is a configuration error worth reporting, not a crash.
                eprintln!("[{name}] {e}");
            }
            sequence.set(seq + 1);
        }
        Ok::<Flow, String>(Flow::Continue)
    })
    .map(|_| ())
    .map_err(|e| e.to_string())
}

pub fn run_sink(run: &RunId, name: &str, params: &Params) -> Result<(), String> {
    let node = iox::node(name).map_err(|e| e.to_string())?;
    let input: SliceSubscriber<CloudHeader, Point> =
        SliceSubscriber::new(&node, run, &params.string("topic")?, cloud_topic())
            .map_err(|e| e.to_string())?;
    let receipts: Publisher<CloudReceipt> =
        Publisher::new(&node, run, &params.string("receipts")?, receipt_topic())
            .map_err(|e| e.to_string())?;
    vantage_runtime::announce_ready();
    let pid = std::process::id();
    let inputs: [&dyn Wakeable; 1] = [&input];
    // Once a second, a line on what arrived (nothing when nothing did).
    let mut window = LatencyRecorder::new();
    let mut rejected = 0u64;
    event_loop::run(&inputs, Some(Duration::from_secs(1)), |wake| {
        if wake == Wake::Tick {
            if let Some(s) = window.summary("cloud") {
                eprintln!(
                    "[{name}] {} clouds/s read in place and checksummed, {rejected} rejected; send to receipt p50 {:.3} ms, max {:.3} ms",
                    s.count, s.p50, s.max
                );
            }
            window = LatencyRecorder::new();
            rejected = 0;
            return Ok(Flow::Continue);
        }
        while let Some(sample) = input.receive().map_err(|e| e.to_string())? {
            let received = monotonic_ns();
            let header = *sample.header();
            let points = sample.payload();
            let (valid, sum) = match validate_cloud(&header, points) {
                Ok(()) => (1, checksum(points)),
                Err(reason) => {
                    rejected += 1;
                    eprintln!("[{name}] rejected cloud {}: {reason}", header.sequence);
                    (0, 0)
                }
            };
            let read_ns = monotonic_ns() - received;
            let latency_ns = received.saturating_sub(header.capture_time_ns);
            if valid == 1 {
                window.record("cloud", latency_ns);
            }
            receipts
                .send(CloudReceipt {
                    run: header.run,
                    sequence: header.sequence,
                    points: points.len() as u64,
                    checksum: sum,
                    latency_ns,
                    read_ns,
                    receiver_pid: pid,
                    valid,
                })
                .map_err(|e| e.to_string())?;
        }
        Ok::<Flow, String>(Flow::Continue)
    })
    .map(|_| ())
    .map_err(|e| e.to_string())
}
