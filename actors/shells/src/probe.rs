//! Dataflow probes: a cloud source and a cloud sink. They exercise the runtime
//! end to end (zero-copy slices, wake-ups, restarts) without any perception
//! code, and serve the launcher tests and latency checks.

use crate::config_params::param;
use crate::shell::{say, Actor, NoInput, Ports, Rejected};
use crate::{ActorKind, ShellError};
use std::convert::Infallible;
use std::time::Duration;
use vantage_runtime::descriptor::{ParamKind, ParamSpec, ParamValue, Params};
use vantage_runtime::latency::LatencyRecorder;
use vantage_runtime::port::{Publisher, SlicePublisher, SliceSubscriber, TopicOptions};
use vantage_schemas::{
    checksum, monotonic_ns, pattern_point, Cloud, CloudHeader, CloudReceipt, Point,
};

fn int(name: &'static str, default: i64, lo: f64, hi: f64, doc: &'static str) -> ParamSpec {
    param(
        name,
        ParamKind::Int,
        ParamValue::Int(default),
        Some((lo, hi)),
        doc,
    )
}

fn text(name: &'static str, default: &str, doc: &'static str) -> ParamSpec {
    param(
        name,
        ParamKind::Str,
        ParamValue::Str(default.into()),
        None,
        doc,
    )
}

/// Topic options shared by both ends (iceoryx2 requires that they agree).
pub fn cloud_topic() -> TopicOptions {
    TopicOptions::default()
}

/// Queue sizes of the receipts topic.
pub fn receipt_topic() -> TopicOptions {
    TopicOptions {
        subscriber_buffer: 64,
        ..TopicOptions::default()
    }
}

/// Publishes a test-pattern cloud at a fixed rate.
pub struct CloudSource {
    clouds: SlicePublisher<CloudHeader, Point>,
    run: u64,
    points: usize,
    period: Duration,
    sequence: u64,
}

impl Actor for CloudSource {
    const KIND: ActorKind = ActorKind::CloudSource;
    type Inbox = NoInput;

    fn describe() -> (&'static str, Vec<ParamSpec>) {
        let params = vec![
            text("topic", "cloud", "topic the clouds go to"),
            int("points", 1000, 0.0, 10_000_000.0, "points per cloud"),
            int(
                "capacity",
                300_000,
                1.0,
                10_000_000.0,
                "largest cloud the topic can carry",
            ),
            param(
                "rate_hz",
                ParamKind::Float,
                ParamValue::Float(20.0),
                Some((0.01, 10_000.0)),
                "clouds per second",
            ),
        ];
        ("publishes a test-pattern cloud at a fixed rate", params)
    }

    fn open(ports: &Ports<'_>, params: &Params) -> Result<(NoInput, Self), ShellError> {
        let topic = params.string("topic")?;
        let capacity = params.int("capacity")? as usize;
        let source = CloudSource {
            clouds: ports.cloud_publisher(&topic, capacity, cloud_topic())?,
            run: ports.run().as_u64(),
            points: params.int("points")? as usize,
            period: Duration::from_secs_f64(1.0 / params.float("rate_hz")?),
            sequence: 0,
        };
        Ok((NoInput, source))
    }

    fn handle(&mut self, msg: Infallible) -> Result<(), ShellError> {
        match msg {}
    }

    fn tick_period(&self) -> Option<Duration> {
        Some(self.period)
    }

    fn tick(&mut self) -> Result<(), ShellError> {
        let (seq, points, run) = (self.sequence, self.points, self.run);
        let sent = self.clouds.send_from_fn(
            points,
            |i| pattern_point(seq, i),
            |h| {
                *h = CloudHeader {
                    run,
                    sequence: seq,
                    point_count: points as u32,
                    capture_time_ns: monotonic_ns(),
                    ..Default::default()
                }
            },
        );
        if let Err(e) = sent {
            // An oversized cloud is a configuration error worth reporting, not a crash.
            say(format_args!("{e}"));
        }
        self.sequence += 1;
        Ok(())
    }
}

/// Reads every point of each cloud and publishes a receipt.
pub struct CloudSink {
    receipts: Publisher<CloudReceipt>,
    pid: u32,
    /// What arrived since the last once-a-second line.
    window: LatencyRecorder,
    rejected: u64,
}

impl Actor for CloudSink {
    const KIND: ActorKind = ActorKind::CloudSink;
    type Inbox = SliceSubscriber<CloudHeader, Point>;

    fn describe() -> (&'static str, Vec<ParamSpec>) {
        let params = vec![
            text("topic", "cloud", "topic the clouds come from"),
            text("receipts", "receipts", "topic the receipts go to"),
        ];
        (
            "reads every point of each cloud and publishes a receipt",
            params,
        )
    }

    fn open(ports: &Ports<'_>, params: &Params) -> Result<(Self::Inbox, Self), ShellError> {
        let input = ports.cloud_subscriber(&params.string("topic")?, cloud_topic())?;
        let sink = CloudSink {
            receipts: ports.publisher(&params.string("receipts")?, receipt_topic())?,
            pid: std::process::id(),
            window: LatencyRecorder::new(),
            rejected: 0,
        };
        Ok((input, sink))
    }

    fn handle(&mut self, cloud: Cloud<'_, CloudHeader>) -> Result<(), ShellError> {
        let received = monotonic_ns();
        let sum = checksum(cloud.points());
        let latency_ns = received.saturating_sub(cloud.header().capture_time_ns);
        self.window.record("cloud", latency_ns);
        self.receipt(cloud.header(), cloud.points().len(), sum, received, 1)
    }

    fn reject(&mut self, rejected: Rejected<CloudHeader>) -> Result<(), ShellError> {
        let received = monotonic_ns();
        self.rejected += 1;
        let h = rejected.raw;
        say(format_args!(
            "rejected cloud {}: {}",
            h.sequence, rejected.error
        ));
        self.receipt(&h, rejected.received, 0, received, 0)
    }

    fn tick_period(&self) -> Option<Duration> {
        Some(Duration::from_secs(1))
    }

    /// Once a second, a line on what arrived (nothing when nothing did).
    fn tick(&mut self) -> Result<(), ShellError> {
        if let Some(s) = self.window.summary("cloud") {
            say(format_args!(
                "{} clouds/s read in place and checksummed, {} rejected; send to receipt p50 {:.3} ms, max {:.3} ms",
                s.count, self.rejected, s.p50, s.max
            ));
        }
        self.window = LatencyRecorder::new();
        self.rejected = 0;
        Ok(())
    }
}

impl CloudSink {
    fn receipt(
        &self,
        h: &CloudHeader,
        points: usize,
        checksum: u64,
        received: u64,
        valid: u32,
    ) -> Result<(), ShellError> {
        let receipt = CloudReceipt {
            run: h.run,
            sequence: h.sequence,
            points: points as u64,
            checksum,
            latency_ns: received.saturating_sub(h.capture_time_ns),
            read_ns: monotonic_ns() - received,
            receiver_pid: self.pid,
            valid,
        };
        Ok(self.receipts.send(receipt)?)
    }
}
