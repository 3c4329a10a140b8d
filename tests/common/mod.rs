//! Helpers for the end-to-end tests: real `vantage` processes, real shared memory.
#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

pub mod bounded;
pub mod python;
pub mod shm;

pub use bounded::{output_within, wait_within, Reaped, LIMIT};
pub use shm::Shm;

pub const EXE: &str = env!("CARGO_BIN_EXE_vantage");

/// `vantage ARGS` run to its end (within [`LIMIT`]).
pub fn vantage(args: &[&str]) -> std::process::Output {
    output_within(Command::new(EXE).args(args), LIMIT)
}

/// A unique run id per test and process.
pub fn run_id(tag: &str) -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .subsec_nanos();
    format!("t{tag}{}x{nanos:x}", std::process::id())
}

/// A run folder's journal, episodes in index order, without what differs
/// between equal runs (`elapsed_s`, `attempts`).
pub fn journal_without_timings(run: &Path) -> Vec<serde_json::Value> {
    let text = std::fs::read_to_string(run.join("episodes.jsonl")).unwrap();
    let mut eps: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    eps.sort_by_key(|e| e["index"].as_u64());
    for e in &mut eps {
        for k in ["elapsed_s", "attempts"] {
            e.as_object_mut().unwrap().remove(k);
        }
    }
    eps
}

/// Starts `vantage ARGS --out OUT`, SIGKILLs it once its journal holds
/// `episodes` lines, and returns how many it holds then (a run that got
/// further than asked leaves less to resume: the caller checks).
pub fn run_killed_after(args: &[&str], out: &Path, episodes: usize) -> usize {
    let mut cmd = Command::new(EXE);
    cmd.args(args).arg("--out").arg(out);
    kill_after(&mut cmd, out, episodes)
}

/// Starts `cmd` (a run into folder `out`), SIGKILLs it once its journal
/// holds `episodes` episodes, and returns how many it holds then.
pub fn kill_after(cmd: &mut Command, out: &Path, episodes: usize) -> usize {
    let lines =
        || std::fs::read_to_string(out.join("episodes.jsonl")).map_or(0, |t| t.lines().count());
    let mut child = Reaped(
        cmd.stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("start vantage run"),
    );
    let deadline = Instant::now() + Duration::from_secs(120);
    while lines() < episodes {
        assert!(
            Instant::now() < deadline,
            "the run never got to {episodes} episodes"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    child.0.kill().unwrap();
    child.0.wait().unwrap();
    lines()
}

pub fn temp_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("vantage-test-{}", run_id(tag)));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `bigbox.obj` in `dir`: a 200 mm cube standing on its face, wider in
/// every rest than the 80 mm gripper opens, so each of its trials is
/// redrawn and finally given up.
pub fn big_box(dir: &Path) -> PathBuf {
    let s = 0.1;
    let mut obj = String::new();
    for x in [-s, s] {
        for y in [-s, s] {
            for z in [0.0, 2.0 * s] {
                obj.push_str(&format!("v {x} {y} {z}\n"));
            }
        }
    }
    for f in [
        [1, 2, 4],
        [1, 4, 3],
        [5, 7, 8],
        [5, 8, 6],
        [1, 5, 6],
        [1, 6, 2],
        [3, 4, 8],
        [3, 8, 7],
        [1, 3, 7],
        [1, 7, 5],
        [2, 6, 8],
        [2, 8, 4],
    ] {
        obj.push_str(&format!("f {} {} {}\n", f[0], f[1], f[2]));
    }
    write(dir, "bigbox.obj", &obj)
}

pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// A `vantage launch` process whose stderr lines are collected.
pub struct Launch {
    pub child: Child,
    lines: mpsc::Receiver<String>,
    pub seen: Vec<String>,
}

impl Launch {
    pub fn start(descriptor: &Path, run: &str) -> Launch {
        Launch::start_in(descriptor, run, None)
    }

    /// [`Launch::start`] on a private shared-memory instance.
    pub fn start_in(descriptor: &Path, run: &str, shm: Option<&Shm>) -> Launch {
        let mut cmd = Command::new(EXE);
        if let Some(shm) = shm {
            shm.apply(&mut cmd);
        }
        let mut child = cmd
            .arg("launch")
            .arg(descriptor)
            .args(["--run", run])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start vantage launch");
        let stderr = child.stderr.take().unwrap();
        let (tx, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines() {
                let Ok(line) = line else { break };
                eprintln!("  | {line}");
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Launch {
            child,
            lines,
            seen: Vec::new(),
        }
    }

    /// Waits until a stderr line contains `needle`; returns it.
    pub fn wait_for(&mut self, needle: &str, timeout: Duration) -> Option<String> {
        if let Some(l) = self.seen.iter().find(|l| l.contains(needle)) {
            return Some(l.clone());
        }
        let deadline = Instant::now() + timeout;
        while let Some(left) = deadline.checked_duration_since(Instant::now()) {
            match self.lines.recv_timeout(left) {
                Ok(line) => {
                    self.seen.push(line.clone());
                    if line.contains(needle) {
                        return Some(line);
                    }
                }
                Err(_) => return None,
            }
        }
        None
    }

    pub fn wait_exit(&mut self, timeout: Duration) -> Option<std::process::ExitStatus> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                return Some(status);
            }
            if Instant::now() >= deadline {
                return None;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    pub fn pid(&self) -> u32 {
        self.child.id()
    }
}

impl Drop for Launch {
    fn drop(&mut self) {
        if self.child.try_wait().ok().flatten().is_none() {
            // SAFETY: our own child.
            unsafe { libc::kill(self.child.id() as i32, libc::SIGTERM) };
            if self.wait_exit(Duration::from_secs(5)).is_none() {
                let _ = self.child.kill();
                let _ = self.child.wait();
            }
        }
    }
}

pub fn alive(pid: u32) -> bool {
    // A zombie still has a /proc entry; its state letter is Z.
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Ok(stat) => stat
            .rsplit(')')
            .next()
            .and_then(|rest| rest.split_whitespace().next())
            .is_some_and(|state| state != "Z" && state != "X"),
        Err(_) => false,
    }
}

/// Pids of every process whose parent is `parent`.
pub fn children_of(parent: u32) -> Vec<u32> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        let Some(pid) = entry
            .file_name()
            .to_str()
            .and_then(|s| s.parse::<u32>().ok())
        else {
            continue;
        };
        if let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) {
            let ppid = stat
                .rsplit(')')
                .next()
                .and_then(|rest| rest.split_whitespace().nth(1))
                .and_then(|p| p.parse::<u32>().ok());
            if ppid == Some(parent) {
                out.push(pid);
            }
        }
    }
    out
}

pub fn probe_descriptor(restart: &str, points: usize, rate_hz: f64) -> String {
    format!(
        r#"[run]
ready_timeout_s = 30
stop_timeout_s = 2

[actors.source]
kind = "cloud-source"
restart = "{restart}"

[actors.source.params]
points = {points}
capacity = {points}
rate_hz = {rate_hz}

[actors.sink]
kind = "cloud-sink"
restart = "{restart}"
backoff_initial_ms = 20
"#
    )
}
