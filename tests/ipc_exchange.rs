//! Two processes exchange clouds over shared memory: the test process publishes,
//! a `vantage actor cloud-sink` process reads every point and sends a receipt.

use crate::common;

use std::process::{Command, Stdio};
use std::time::Duration;
use vantage_runtime::port::{Publisher, SlicePublisher, Subscriber, TopicOptions};
use vantage_runtime::{iox, RunId};
use vantage_schemas::{checksum, pattern_point, CloudHeader, CloudReceipt, Point};

fn sink(run: &RunId) -> std::process::Child {
    let mut child = Command::new(common::EXE)
        .args([
            "actor",
            "cloud-sink",
            "--run",
            run.as_str(),
            "--name",
            "sink",
        ])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    let mut line = String::new();
    std::io::BufRead::read_line(
        &mut std::io::BufReader::new(child.stdout.as_mut().unwrap()),
        &mut line,
    )
    .unwrap();
    assert_eq!(line.trim(), vantage_runtime::READY_LINE);
    child
}

fn send(
    p: &SlicePublisher<CloudHeader, Point>,
    seq: u64,
    n: usize,
) -> Result<(), vantage_runtime::port::PortError> {
    p.send_from_fn(
        n,
        |i| pattern_point(seq, i),
        |h| {
            *h = CloudHeader {
                sequence: seq,
                point_count: n as u32,
                ..Default::default()
            }
        },
    )
}

fn receipt(r: &Subscriber<CloudReceipt>, seq: u64) -> CloudReceipt {
    for _ in 0..50 {
        if let Some(rc) = r.receive_timeout(Duration::from_secs(5)).unwrap() {
            if rc.sequence == seq {
                return rc;
            }
        }
    }
    panic!("no receipt for cloud {seq}");
}

#[test]
fn a_300k_point_cloud_arrives_whole_and_oversize_payloads_are_refused() {
    let run = RunId::new(&common::run_id("ipc")).unwrap();
    let node = iox::node("test-ipc").unwrap();
    let capacity = 300_000;
    let publisher: SlicePublisher<CloudHeader, Point> =
        SlicePublisher::new(&node, &run, "cloud", capacity, TopicOptions::default()).unwrap();
    let receipts: Subscriber<CloudReceipt> = Subscriber::new(
        &node,
        &run,
        "receipts",
        TopicOptions {
            subscriber_buffer: 64,
            ..TopicOptions::default()
        },
    )
    .unwrap();
    let mut child = sink(&run);

    // The sink connects on our first send; repeat until a receipt arrives.
    let mut seq = 0;
    let first = loop {
        send(&publisher, seq, 300_000).unwrap();
        if let Some(r) = receipts
            .receive_timeout(Duration::from_millis(500))
            .unwrap()
        {
            break r;
        }
        seq += 1;
        assert!(seq < 20, "the sink never answered");
    };
    let expected: Vec<Point> = (0..300_000)
        .map(|i| pattern_point(first.sequence, i))
        .collect();
    assert_eq!(first.points, 300_000);
    assert_eq!(first.valid, 1);
    assert_eq!(first.checksum, checksum(&expected));
    assert_eq!(first.receiver_pid, child.id());

    // Above capacity: an error with both numbers, nothing sent.
    seq += 1;
    let err = send(&publisher, seq, capacity + 1).unwrap_err().to_string();
    assert!(err.contains("300001") && err.contains("300000"), "{err}");
    assert!(err.contains("exceeds the configured capacity"), "{err}");

    // The receiver keeps running and the next valid cloud arrives whole.
    seq += 1;
    send(&publisher, seq, 1234).unwrap();
    let r = receipt(&receipts, seq);
    let expected: Vec<Point> = (0..1234).map(|i| pattern_point(seq, i)).collect();
    assert_eq!(
        (r.points, r.checksum, r.valid),
        (1234, checksum(&expected), 1)
    );
    assert!(
        child.try_wait().unwrap().is_none(),
        "the sink must still run"
    );

    // A truncated cloud (header says more than the payload has) is rejected
    // with a reason, and the sink still runs.
    seq += 1;
    publisher
        .send_from_fn(
            10,
            |i| pattern_point(seq, i),
            |h| {
                *h = CloudHeader {
                    sequence: seq,
                    point_count: 20,
                    ..Default::default()
                }
            },
        )
        .unwrap();
    assert_eq!(receipt(&receipts, seq).valid, 0);
    assert!(child.try_wait().unwrap().is_none());

    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let status = child.wait().unwrap();
    assert!(
        status.success(),
        "the sink exits cleanly on SIGTERM: {status:?}"
    );
}

#[test]
fn a_process_built_from_other_schemas_is_refused() {
    // Same topic name, different payload type: iceoryx2 compares the versioned
    // type names and refuses the second open.
    let run = RunId::new(&common::run_id("schema")).unwrap();
    let node = iox::node("test-schema").unwrap();
    let _first: Publisher<CloudReceipt> =
        Publisher::new(&node, &run, "x", TopicOptions::default()).unwrap();
    let second = Publisher::<vantage_schemas::DirectionReport>::new(
        &node,
        &run,
        "x",
        TopicOptions::default(),
    );
    let err = second
        .err()
        .expect("incompatible types must be refused")
        .to_string();
    assert!(err.contains("IncompatibleTypes"), "{err}");
}

#[test]
fn two_runs_on_one_machine_never_cross_talk() {
    let a = RunId::new(&common::run_id("xa")).unwrap();
    let b = RunId::new(&common::run_id("xb")).unwrap();
    let node = iox::node("test-crosstalk").unwrap();
    let pub_a: Publisher<CloudReceipt> =
        Publisher::new(&node, &a, "same", TopicOptions::default()).unwrap();
    let pub_b: Publisher<CloudReceipt> =
        Publisher::new(&node, &b, "same", TopicOptions::default()).unwrap();
    let sub_a: Subscriber<CloudReceipt> =
        Subscriber::new(&node, &a, "same", TopicOptions::default()).unwrap();
    let sub_b: Subscriber<CloudReceipt> =
        Subscriber::new(&node, &b, "same", TopicOptions::default()).unwrap();
    pub_a
        .send(CloudReceipt {
            sequence: 1,
            ..Default::default()
        })
        .unwrap();
    pub_b
        .send(CloudReceipt {
            sequence: 2,
            ..Default::default()
        })
        .unwrap();
    let got_a = sub_a
        .receive_timeout(Duration::from_secs(1))
        .unwrap()
        .unwrap();
    let got_b = sub_b
        .receive_timeout(Duration::from_secs(1))
        .unwrap()
        .unwrap();
    assert_eq!((got_a.sequence, got_b.sequence), (1, 2));
    assert!(sub_a.receive().unwrap().is_none());
    assert!(sub_b.receive().unwrap().is_none());
}
