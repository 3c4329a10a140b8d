//! The Python actors (python/): the package's own unit tests, the Python
//! policy in the closed loop against the Rust one, a killed Python actor,
//! a Python mirror whose layout differs, and a 300k-point cloud and a
//! depth image read in place by numpy. The interpreter comes from `common::python`, which sets
//! up a virtual environment the first time; nothing here is skipped.

use crate::common;
use crate::external::lockstep_journal;
use common::python::{interpreter, package_dir};
use common::{output_within, temp_dir, LIMIT};
use std::process::Command;
use std::time::Duration;
use vantage_runtime::launcher::external_environment;
use vantage_runtime::port::{SlicePublisher, TopicOptions};
use vantage_runtime::{iox, private, RunId};
use vantage_schemas::{pattern_point, CameraState, Cloud, CloudHeader, FrameHeader, Point};

/// `python ARGS` with the environment an external actor of `run` gets.
fn python(run: &RunId, args: &[&str]) -> Command {
    let mut cmd = Command::new(interpreter());
    cmd.args(args);
    external_environment(&mut cmd, run.as_str(), "py-test", "{}");
    cmd
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

#[test]
fn the_python_package_s_own_tests_pass_and_its_run_ids_are_rust_s() {
    let run = RunId::new("r1a-Zx_9").unwrap();
    let dir = package_dir();
    let out = output_within(
        python(&run, &["-m", "unittest", "discover", "-v", "-s"]).arg(dir.join("tests")),
        LIMIT,
    );
    assert!(
        out.status.success(),
        "{}{}",
        text(&out.stdout),
        text(&out.stderr)
    );
    let code = "import sys; sys.path.insert(0, sys.argv[1]); import vantage; print(vantage.run_id_number(sys.argv[2]))";
    let out = output_within(
        python(&run, &["-c", code]).arg(&dir).arg(run.as_str()),
        LIMIT,
    );
    assert_eq!(
        text(&out.stdout).trim(),
        run.as_u64().to_string(),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn the_python_policy_runs_the_closed_loop_with_the_rust_policy_s_outcomes_also_when_killed() {
    let dir = temp_dir("py-loop");
    let launch = package_dir().join("../launch/python_policy.toml");
    let py = interpreter();
    let env = [("VANTAGE_PYTHON", py.as_os_str())];
    let rust = lockstep_journal(&dir.join("rust"), None, None, &[]);
    let python = lockstep_journal(&dir.join("python"), Some(&launch), None, &env);
    assert_eq!(python, rust);
    // SIGKILLed every 300 ms, the Python policy is restarted and the
    // supervisor replays what it lost: the outcomes do not change.
    let killed = lockstep_journal(
        &dir.join("killed"),
        Some(&launch),
        Some("kill=policy,every=300ms,times=3"),
        &env,
    );
    assert_eq!(killed, rust);
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_python_actor_whose_message_layout_differs_is_refused_naming_the_type() {
    let run = RunId::new(&common::run_id("pylay")).unwrap();
    // The state topic exists with Rust's layout, as in a running loop.
    let node = iox::node("py-layout-test").unwrap();
    let _state: vantage_runtime::port::Subscriber<vantage_schemas::StateMsg> =
        vantage_runtime::port::Subscriber::new(
            &node,
            &run,
            vantage_shells::topics::STATE,
            vantage_shells::topics::small_topic(),
        )
        .unwrap();
    let script = package_dir().join("tests/wrong_layout.py");
    let out = output_within(python(&run, &[]).arg(script), LIMIT);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("vantage.StateMsg.v2") && err.contains("368 bytes") && err.contains("/state"),
        "{err}"
    );
    assert!(!text(&out.stdout).contains("vantage-actor-ready"));
}

/// A Python receiver script of python/tests, started on `topic` of `run`
/// and ready (it has printed the ready line).
struct Receiver {
    child: common::Reaped,
    lines: std::io::Lines<std::io::BufReader<std::process::ChildStdout>>,
}

impl Receiver {
    fn start(run: &RunId, script: &str, topic: &str) -> Self {
        let mut child = python(run, &[])
            .arg(package_dir().join("tests").join(script))
            .arg(topic)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let stdout = child.stdout.take().unwrap();
        let mut lines = std::io::BufRead::lines(std::io::BufReader::new(stdout));
        let ready = lines.next().and_then(Result::ok).unwrap_or_default();
        assert_eq!(ready, vantage_runtime::READY_LINE);
        Self {
            child: common::Reaped(child),
            lines,
        }
    }

    /// The JSON line it reports, once it has exited successfully.
    fn report(mut self) -> serde_json::Value {
        let found = self
            .lines
            .by_ref()
            .map_while(Result::ok)
            .find(|l| l.starts_with('{'));
        let Some(report) = found else {
            // Its own words say why it stopped without a report.
            let mut err = String::new();
            if let Some(mut e) = self.child.0.stderr.take() {
                std::io::Read::read_to_string(&mut e, &mut err).ok();
            }
            panic!("the receiver stopped without reporting what it read: {err}");
        };
        let status = common::bounded::wait_within(&mut self.child.0, Duration::from_secs(30));
        assert!(status.is_some_and(|s| s.success()), "{status:?}");
        serde_json::from_str(&report)
            .unwrap_or_else(|e| panic!("the receiver's report is not JSON ({e}): {report}"))
    }
}

#[test]
fn numpy_reads_a_300k_point_cloud_in_place_from_shared_memory() {
    let run = RunId::new(&common::run_id("pyzc")).unwrap();
    let node = iox::node("py-zero-copy-test").unwrap();
    let n = 300_000;
    let clouds: SlicePublisher<CloudHeader, Point> =
        SlicePublisher::new(&node, &run, "zc/cloud", n, TopicOptions::default()).unwrap();
    let receiver = Receiver::start(&run, "receive_cloud.py", "zc/cloud");
    let sequence = 7;
    clouds
        .send_from_fn(
            n,
            |i| pattern_point(sequence, i),
            |h| {
                h.sequence = sequence;
                h.point_count = n as u32;
            },
        )
        .unwrap();
    let seen = receiver.report();
    assert_eq!(seen["points"], n as u64, "{seen}");
    assert_eq!(seen["equal"], true, "{seen}");
    // The array starts at the sample's address, owns nothing, and that
    // address is shared memory: iceoryx2's segment under /dev/shm.
    assert_eq!(seen["same_address"], true, "{seen}");
    assert_eq!(seen["owndata"], false, "{seen}");
    let mapping = seen["mapping"].as_str().unwrap();
    assert!(
        mapping.starts_with("/dev/shm/") && mapping.contains(&private::prefix()),
        "{seen}"
    );
}

#[test]
fn numpy_reads_a_depth_frame_in_place_and_makes_the_points_rust_makes() {
    let run = RunId::new(&common::run_id("pyfr")).unwrap();
    let node = iox::node("py-frame-test").unwrap();
    let (width, height) = (8usize, 6usize);
    let frames: SlicePublisher<FrameHeader, f32> = SlicePublisher::new(
        &node,
        &run,
        "fr/frame",
        width * height,
        TopicOptions::default(),
    )
    .unwrap();
    let receiver = Receiver::start(&run, "receive_frame.py", "fr/frame");
    // Every third pixel has no return; the others lie between 0.3 and 1.3 m.
    let depth: Vec<f32> = (0..width * height)
        .map(|i| {
            if i % 3 == 0 {
                0.0
            } else {
                0.3 + i as f32 / 48.0
            }
        })
        .collect();
    let header = FrameHeader {
        width: width as u32,
        height: height as u32,
        pixel_count: (width * height) as u32,
        fx: 5.5,
        fy: 5.25,
        cx: 3.9,
        cy: 3.1,
        min_range_m: 0.2,
        max_range_m: 3.0,
        camera: CameraState {
            object_pose: vantage_schemas::Pose::IDENTITY,
            camera_pose: vantage_schemas::Pose::IDENTITY,
            ..Default::default()
        },
        ..Default::default()
    };
    frames
        .send_from_fn(depth.len(), |i| depth[i], |h| *h = header)
        .unwrap();
    let seen = receiver.report();
    assert_eq!(seen["shape"], serde_json::json!([height, width]), "{seen}");
    assert_eq!(seen["same_address"], true, "{seen}");
    assert_eq!(seen["owndata"], false, "{seen}");
    // The same f32 arithmetic on both sides: the points are equal, bit for bit.
    let rust: Vec<[f32; 3]> = Cloud::check(header, &depth)
        .unwrap()
        .camera_points()
        .filter(|p| p.z > 0.0)
        .map(|p| [p.x, p.y, p.z])
        .collect();
    let python: Vec<[f32; 3]> = seen["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            let c = |k: usize| p[k].as_f64().unwrap() as f32;
            [c(0), c(1), c(2)]
        })
        .collect();
    assert_eq!(python.len(), 32);
    assert_eq!(python, rust);
}

/// `python_policy.toml` with its command running `script` (a path).
fn python_policy_running(script: &std::path::Path) -> String {
    let shipped =
        std::fs::read_to_string(package_dir().join("../launch/python_policy.toml")).unwrap();
    let policies = package_dir().join("../policies").display().to_string();
    shipped
        .replace(
            "{dir}/../python/examples/policy_actor.py",
            &script.display().to_string(),
        )
        .replace("{dir}/../policies", &policies)
}

#[test]
fn a_python_policy_that_hangs_is_restarted_after_two_timeouts_and_nothing_changes() {
    let dir = temp_dir("py-hang");
    let marker = dir.join("hung-once");
    // The first process hangs in its handler (its heartbeat thread goes on);
    // the restarted one is the real policy.
    let script = common::write(
        &dir,
        "hang_once.py",
        &format!(
            r#"import os, runpy, sys, time
marker = {marker:?}
if not os.path.exists(marker):
    sys.path.insert(0, {pkg:?})
    import vantage
    from vantage import messages as m
    actor = vantage.Actor()
    actor.publish("direction", m.DirectionReport)
    def hang(sample):
        open(marker, "w").close()
        time.sleep(1000)
    actor.subscribe("state", m.StateMsg, hang)
    actor.run_loop()
else:
    sys.argv = [sys.argv[0]]
    runpy.run_path({real:?}, run_name="__main__")
"#,
            marker = marker.display().to_string(),
            pkg = package_dir().display().to_string(),
            real = package_dir()
                .join("examples/policy_actor.py")
                .display()
                .to_string(),
        ),
    );
    let desc = common::write(&dir, "hang.toml", &python_policy_running(&script));
    let lockstep = |out: &str| {
        let mut cmd = Command::new(common::EXE);
        cmd.args([
            "run",
            "--clock",
            "lockstep",
            "--episodes",
            "2",
            "--seed",
            "3",
        ])
        .args(["--no-record", "--cycle-timeout", "2", "--out"])
        .arg(dir.join(out))
        .env("VANTAGE_PYTHON", interpreter());
        cmd
    };
    let out = output_within(lockstep("hung").arg("--launch").arg(&desc), LIMIT);
    let err = text(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(marker.exists(), "the policy never hung: {err}");
    assert!(
        err.contains("no answer twice; restarting `policy`"),
        "{err}"
    );
    let rust = output_within(&mut lockstep("rust"), LIMIT);
    assert!(rust.status.success(), "{}", text(&rust.stderr));
    assert_eq!(
        common::journal_without_timings(&dir.join("hung")),
        common::journal_without_timings(&dir.join("rust"))
    );
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_python_policy_that_answers_out_of_range_is_refused_and_the_run_ends_saying_why_in_its_summary()
{
    let dir = temp_dir("py-bad");
    let script = common::write(
        &dir,
        "bad_policy.py",
        &format!(
            r#"import sys
sys.path.insert(0, {pkg:?})
import vantage
from vantage import messages as m
actor = vantage.Actor()
out = actor.publish("direction", m.DirectionReport)
def on_state(sample):
    report = m.DirectionReport()
    report.tag = sample.payload().contents.tag
    report.direction = 99
    out.send(report)
actor.subscribe("state", m.StateMsg, on_state)
actor.run_loop()
"#,
            pkg = package_dir().display().to_string()
        ),
    );
    let desc = common::write(&dir, "bad.toml", &python_policy_running(&script));
    let py = interpreter();
    let started = std::time::Instant::now();
    let out = output_within(
        Command::new(common::EXE)
            .args([
                "run",
                "--clock",
                "lockstep",
                "--episodes",
                "2",
                "--no-record",
                "--json",
            ])
            .args(["--cycle-timeout", "2", "--launch"])
            .arg(&desc)
            .arg("--out")
            .arg(dir.join("run"))
            .env("VANTAGE_PYTHON", &py),
        LIMIT,
    );
    let err = text(&out.stderr);
    assert!(!out.status.success());
    // The supervisor validates what the Python actor sent, and gives up
    // after three timeouts at the same cycle rather than retrying for ever.
    assert!(err.contains("`direction` = 99 is outside [0, 7]"), "{err}");
    assert!(
        err.contains("no direction (encoder, policy) came in 3 tries in a row"),
        "{err}"
    );
    // What it finished (nothing) is reported and written all the same,
    // with why it stopped.
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).expect("--json summary");
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("run/summary.json")).unwrap())
            .unwrap();
    assert_eq!(doc, written);
    assert_eq!(
        (doc["episodes"].as_u64(), doc["lost"].as_u64()),
        (Some(0), Some(2))
    );
    let stopped = doc["stopped"].as_str().unwrap_or_default();
    assert!(stopped.contains("3 tries in a row"), "{doc}");
    assert!(
        started.elapsed() < Duration::from_secs(60),
        "{:?}",
        started.elapsed()
    );
    std::fs::remove_dir_all(dir).ok();
}
