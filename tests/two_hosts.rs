//! The closed loop across two hosts (`vantage run --host`): two iceoryx2
//! systems on this machine, each its own domain, joined only by their
//! bridges over Zenoh on loopback. Lockstep equals the one-host run, a
//! killed remote actor is restarted by its own host and the episode
//! replayed, a host that goes silent is reported, waited for, and either
//! taken back or, for good, ends the run naming it, and a killed
//! supervisor's run resumes across the hosts.

use crate::common::{self, Reaped, Shm, EXE};
use serde_json::Value;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// launch/two_hosts.toml on a free port of this test's own.
fn descriptor(dir: &Path, name: &str) -> PathBuf {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/launch/two_hosts.toml"
    ))
    .unwrap()
    .replace("127.0.0.1:7447", &format!("127.0.0.1:{port}"));
    common::write(dir, name, &text)
}

/// `vantage run --host compute`, its stderr collected.
struct Compute {
    child: Reaped,
    stderr: Arc<Mutex<String>>,
}

impl Compute {
    fn start(desc: &Path, shm: &Shm) -> Compute {
        let mut cmd = Command::new(EXE);
        shm.apply(&mut cmd);
        let mut child = cmd
            .args(["run", "--launch"])
            .arg(desc)
            .args(["--host", "compute"])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start the compute host");
        let stderr = Arc::new(Mutex::new(String::new()));
        let pipe = child.stderr.take().unwrap();
        let sink = stderr.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(pipe).lines().map_while(Result::ok) {
                let mut s = sink.lock().unwrap();
                s.push_str(&line);
                s.push('\n');
            }
        });
        Compute {
            child: Reaped(child),
            stderr,
        }
    }

    fn pid(&self) -> i32 {
        self.child.0.id() as i32
    }

    /// Waits for the host to end (the supervisor told it to); its status.
    fn ended(&mut self, within: Duration) -> Option<std::process::ExitStatus> {
        common::wait_within(&mut self.child.0, within)
    }

    fn log(&self) -> String {
        self.stderr.lock().unwrap().clone()
    }
}

/// `vantage run --host robot ARGS` on `shm`, to its end.
fn robot(desc: &Path, shm: &Shm, args: &[&str]) -> std::process::Output {
    let mut cmd = Command::new(EXE);
    shm.apply(&mut cmd);
    cmd.args(["run", "--launch"])
        .arg(desc)
        .args(["--host", "robot"])
        .args(args);
    common::output_within(&mut cmd, common::LIMIT)
}

fn journal(dir: &Path) -> Vec<Value> {
    common::journal_without_timings(dir)
}

const OUTCOME: [&str; 6] = [
    "success_after",
    "qualities",
    "made",
    "asked",
    "hard",
    "execution",
];

fn same_outcomes(a: &[Value], b: &[Value]) {
    assert_eq!(a.len(), b.len(), "episodes");
    for (x, y) in a.iter().zip(b) {
        for k in OUTCOME {
            assert_eq!(x[k], y[k], "episode {} field {k}", x["index"]);
        }
    }
}

fn lockstep(out: &Path) -> Vec<String> {
    [
        "--clock",
        "lockstep",
        "--episodes",
        "5",
        "--seed",
        "7",
        "--json",
        "--out",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain([out.display().to_string()])
    .collect()
}

/// The lockstep run on one host, into `dir`/one, for the runs across hosts
/// to equal.
fn one_host_run(dir: &Path) -> PathBuf {
    let one = dir.join("one");
    let args = lockstep(&one);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let single = common::vantage(&[&["run"], &args[..]].concat());
    assert!(
        single.status.success(),
        "{}",
        String::from_utf8_lossy(&single.stderr)
    );
    one
}

#[test]
fn two_hosts_in_lockstep_equal_one_host_and_recover_a_remote_kill() {
    let dir = common::temp_dir("hosts");
    let one = one_host_run(&dir);

    // Plain, then with the supervisor asking the other host to SIGKILL
    // fusion and then grasp mid-run.
    for (tag, chaos) in [
        ("plain", None),
        ("killed", Some("kill=fusion,every=500ms,times=3")),
    ] {
        let shm = Shm::private(&format!("h{tag}"));
        let desc = descriptor(&dir, &format!("two_{tag}.toml"));
        let mut compute = Compute::start(&desc, &shm);
        let out = dir.join(tag);
        let mut args = lockstep(&out);
        if let Some(spec) = chaos {
            args.extend(["--chaos".to_string(), spec.to_string()]);
        }
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let run = robot(&desc, &shm, &args);
        let err = String::from_utf8_lossy(&run.stderr);
        assert!(
            run.status.success(),
            "robot: {err}\ncompute: {}",
            compute.log()
        );
        let status = compute.ended(Duration::from_secs(20));
        assert!(
            status.is_some_and(|s| s.success()),
            "the compute host did not end when the run did: {status:?}\n{}",
            compute.log()
        );
        same_outcomes(&journal(&one), &journal(&out));
        let doc: Value = serde_json::from_slice(&run.stdout).unwrap();
        assert_eq!(doc["episodes"], 5, "{doc}");
        if chaos.is_some() {
            // A remote actor's death is reported across the link, its host
            // restarts it, and the episode goes on.
            let log = compute.log();
            assert!(log.contains("as the supervisor asked"), "{log}");
            let remote_restart = ["fusion", "grasp", "encoder", "policy"]
                .iter()
                .any(|a| err.contains(&format!("actor `{a}` restarted as pid")));
            assert!(remote_restart, "no remote restart reported:\n{err}");
        }
    }
}

#[test]
fn a_run_across_hosts_whose_supervisor_was_killed_resumes_on_the_same_other_host() {
    let dir = common::temp_dir("hostresume");
    let one = one_host_run(&dir);

    let shm = Shm::private("hresume");
    let desc = descriptor(&dir, "two_resumed.toml");
    let mut compute = Compute::start(&desc, &shm);
    let out = dir.join("resumed");
    let mut cmd = Command::new(EXE);
    shm.apply(&mut cmd);
    cmd.args(["run", "--launch"])
        .arg(&desc)
        .args(["--host", "robot"])
        .args(lockstep(&out));
    // SIGKILL: the supervisor's host and its actors die; the compute host
    // and its actors wait for a supervisor.
    let before = common::kill_after(&mut cmd, &out, 2);
    assert!(before < 5, "finished before the kill; nothing to resume");
    let mut cmd = Command::new(EXE);
    shm.apply(&mut cmd);
    cmd.args(["run", "--resume"])
        .arg(&out)
        .args(["--host", "robot", "--json"]);
    let run = common::output_within(&mut cmd, common::LIMIT);
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        run.status.success(),
        "robot: {err}\ncompute: {}",
        compute.log()
    );
    assert!(err.contains(&format!("({before} done before)")), "{err}");
    let status = compute.ended(Duration::from_secs(20));
    assert!(
        status.is_some_and(|s| s.success()),
        "the compute host did not end with the resumed run: {status:?}\n{}",
        compute.log()
    );
    let mut resumed = journal(&out);
    resumed.sort_by_key(|e| e["index"].as_u64());
    let indices: Vec<u64> = resumed
        .iter()
        .map(|e| e["index"].as_u64().unwrap())
        .collect();
    assert_eq!(indices, [0, 1, 2, 3, 4], "every episode exactly once");
    same_outcomes(&journal(&one), &resumed);
    // A finished run has nothing to resume: said at once, no host awaited.
    let mut cmd = Command::new(EXE);
    shm.apply(&mut cmd);
    cmd.args(["run", "--resume"])
        .arg(&out)
        .args(["--host", "robot"]);
    let again = common::output_within(&mut cmd, Duration::from_secs(10));
    let err = String::from_utf8_lossy(&again.stderr);
    assert!(!again.status.success(), "{err}");
    assert!(err.contains("all 5 episodes are done"), "{err}");
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_silent_host_is_reported_taken_back_and_for_good_ends_the_run() {
    let dir = common::temp_dir("hostcut");
    let shm = Shm::private("hcut");
    let desc = descriptor(&dir, "two_cut.toml");
    let mut compute = Compute::start(&desc, &shm);
    let out = dir.join("cut");
    let args = lockstep(&out);
    let args: Vec<String> = args
        .into_iter()
        .map(|a| if a == "5" { "40".into() } else { a })
        .collect();
    let mut cmd = Command::new(EXE);
    shm.apply(&mut cmd);
    cmd.args(["run", "--launch"])
        .arg(&desc)
        .args(["--host", "robot"])
        .args(&args);
    let mut robot = Reaped(
        cmd.stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let pipe = robot.0.stderr.take().unwrap();
    let log = Arc::new(Mutex::new(String::new()));
    let sink = log.clone();
    std::thread::spawn(move || {
        for line in BufReader::new(pipe).lines().map_while(Result::ok) {
            let mut s = sink.lock().unwrap();
            s.push_str(&line);
            s.push('\n');
        }
    });
    let episodes =
        || std::fs::read_to_string(out.join("episodes.jsonl")).map_or(0, |t| t.lines().count());
    let wait = |what: &str, done: &dyn Fn() -> bool| {
        let deadline = Instant::now() + Duration::from_secs(120);
        while !done() {
            assert!(
                Instant::now() < deadline,
                "never {what}:\n{}",
                log.lock().unwrap()
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    };
    wait("finished an episode", &|| episodes() >= 1);
    // The compute host's launcher and bridge stop (its actors run on):
    // the link is cut. Back after 3 s, the run goes on.
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(compute.pid(), libc::SIGSTOP) };
    wait("reported the silence", &|| {
        log.lock()
            .unwrap()
            .contains("host `compute` not heard from")
    });
    std::thread::sleep(Duration::from_secs(2));
    unsafe { libc::kill(compute.pid(), libc::SIGCONT) };
    wait("heard the host again", &|| {
        log.lock()
            .unwrap()
            .contains("host `compute` is heard from again")
    });
    let before = episodes();
    wait("went on after the host came back", &|| episodes() > before);
    // Now for good: the host and its actors die, and after its grace the
    // run stops, naming the host, with every finished episode kept.
    let _ = compute.child.0.kill();
    let status = common::wait_within(&mut robot.0, Duration::from_secs(60)).expect("the run ended");
    let text = log.lock().unwrap().clone();
    assert!(!status.success(), "{text}");
    assert!(
        text.contains("error: host `compute` not heard from for"),
        "{text}"
    );
    let kept = episodes();
    assert!(kept > before, "{text}");
    assert_eq!(journal(&out).len(), kept);
}
