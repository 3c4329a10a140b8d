//! External actors: a descriptor names any executable with `kind =
//! "external"` and `command`; the launcher runs and supervises it as a
//! built-in actor (ready line, heartbeat, restart policy). Here the
//! external sink is the vantage binary itself, started by its command line,
//! reading the built-in source's clouds in place; and a shell script that
//! speaks the ready and heartbeat protocol.

use crate::common;
use crate::supervision::{next, receipts};

use common::{alive, output_within, temp_dir, write, Launch, LIMIT};
use std::process::Command;
use std::time::{Duration, Instant};
use vantage_runtime::RunId;

fn descriptor(extra: &str) -> String {
    format!(
        r#"[run]
ready_timeout_s = 5
stop_timeout_s = 2

[actors.source]
kind = "cloud-source"
restart = "always"

[actors.source.params]
points = 20000
capacity = 20000
rate_hz = 50.0

[actors.sink]
kind = "external"
restart = "always"
backoff_initial_ms = 20
command = ["{exe}", "actor", "cloud-sink", "--run", "{{run}}", "--name", "{{name}}", "--params", "{{}}"]
{extra}"#,
        exe = common::EXE
    )
}

#[test]
fn an_external_actor_reads_the_same_zero_copy_topics_and_is_restarted_when_killed() {
    let dir = temp_dir("ext");
    let shell = r#"
[actors.script]
kind = "external"
restart = "always"
backoff_initial_ms = 20
command = ["sh", "-c", "echo vantage-actor-ready; echo \"script $VANTAGE_ACTOR of $VANTAGE_RUN: $VANTAGE_PARAMS\" >&2; while :; do echo vantage-actor-alive; sleep 0.1; done"]

[actors.script.params]
gain = 2.5
label = "left"
"#;
    let desc = write(&dir, "external.toml", &descriptor(shell));
    let run = RunId::new(&common::run_id("ex")).unwrap();
    let mut launch = Launch::start(&desc, run.as_str());
    assert!(
        launch
            .wait_for("actors ready", Duration::from_secs(30))
            .is_some(),
        "{:?}",
        launch.seen
    );
    let said = launch
        .wait_for("script script of", Duration::from_secs(5))
        .expect("the script got its name, run and params");
    assert!(
        said.contains(run.as_str()) && said.contains(r#""gain":2.5"#),
        "{said}"
    );
    let (_node, sub) = receipts(&run);
    let first = next(&sub, Duration::from_secs(5)).expect("the external sink reads the clouds");
    // Killed, it is started again by its command line and reads again.
    let pid = first.receiver_pid;
    unsafe { libc::kill(pid as i32, libc::SIGKILL) };
    let deadline = Instant::now() + Duration::from_secs(5);
    let back = loop {
        let r = next(&sub, Duration::from_secs(3)).expect("receipts flow again after the kill");
        if r.receiver_pid != pid || Instant::now() > deadline {
            break r;
        }
    };
    assert_ne!(back.receiver_pid, pid);
    assert!(!alive(pid));
    assert!(launch
        .wait_for("actor `sink` restarted as pid", Duration::from_secs(2))
        .is_some());
    drop(launch);
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn an_external_actor_that_never_says_ready_is_named_and_bad_commands_are_refused() {
    let dir = temp_dir("ext-bad");
    let launch = |name: &str, extra: &str| {
        let desc = write(&dir, name, &descriptor(extra));
        let out = output_within(
            Command::new(common::EXE)
                .args(["launch", "--for", "10"])
                .arg(&desc),
            LIMIT,
        );
        (
            out.status.success(),
            String::from_utf8_lossy(&out.stderr).to_string(),
        )
    };
    let silent = "\n[actors.mute]\nkind = \"external\"\ncommand = [\"sleep\", \"60\"]\n";
    let (ok, says) = launch("mute.toml", silent);
    assert!(!ok);
    assert!(
        says.contains("mute") && says.contains("not ready"),
        "{says}"
    );
    for (extra, expected) in [
        ("\n[actors.x]\nkind = \"external\"\n", "needs `command"),
        (
            "\n[actors.x]\nkind = \"external\"\ncommand = []\n",
            "non-empty array",
        ),
        (
            "\n[actors.x]\nkind = \"external\"\ncommand = [\"a\", 3]\n",
            "non-empty array",
        ),
        (
            "\n[actors.x]\nkind = \"cloud-sink\"\ncommand = [\"a\"]\n",
            "only `kind = \"external\"`",
        ),
        (
            "\n[actors.x]\nkind = \"externel\"\ncommand = [\"a\"]\n",
            "did you mean `external`",
        ),
    ] {
        let (ok, says) = launch("bad.toml", extra);
        assert!(!ok, "{extra} was accepted");
        assert!(
            says.contains(expected) && says.contains("bad.toml"),
            "{extra}: {says}"
        );
    }
    let missing = "\n[actors.x]\nkind = \"external\"\ncommand = [\"./no-such-program\"]\n";
    let (ok, says) = launch("missing.toml", missing);
    assert!(!ok);
    assert!(says.contains("no-such-program"), "{says}");
    std::fs::remove_dir_all(dir).ok();
}

/// The default dataflow with its policy replaced by an external actor: the
/// vantage binary's own policy, started by its command line.
fn external_policy_descriptor() -> String {
    let text = vantage_shells::builtin_descriptor("default").unwrap();
    let start = text.find("[actors.policy]").unwrap();
    let external = format!(
        r#"[actors.policy]
kind = "external"
role = "policy"
restart = "always"
backoff_initial_ms = 10
command = ["{exe}", "actor", "policy", "--run", "{{run}}", "--name", "{{name}}", "--params", "{{}}"]

[actors.policy.params]
method = "policy"
"#,
        exe = common::EXE
    );
    format!("{}{external}", &text[..start])
}

/// The journal of a 4-episode lockstep run (seed 3) of `launch` (else the
/// default dataflow), episode by episode, without its timings; with
/// `chaos`, at least one policy restart is required.
pub fn lockstep_journal(
    out: &std::path::Path,
    launch: Option<&std::path::Path>,
    chaos: Option<&str>,
    env: &[(&str, &std::ffi::OsStr)],
) -> Vec<serde_json::Value> {
    let mut cmd = Command::new(common::EXE);
    cmd.args([
        "run",
        "--clock",
        "lockstep",
        "--episodes",
        "4",
        "--seed",
        "3",
        "--no-record",
        "--json",
        "--out",
    ])
    .arg(out)
    .envs(env.iter().copied());
    if let Some(l) = launch {
        cmd.arg("--launch").arg(l);
    }
    if let Some(c) = chaos {
        cmd.args(["--chaos", c]);
    }
    let done = output_within(&mut cmd, LIMIT);
    assert!(
        done.status.success(),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    if chaos.is_some() {
        let doc: serde_json::Value = serde_json::from_slice(&done.stdout).unwrap();
        assert!(
            doc["restarts"]["policy"].as_u64() >= Some(1),
            "no kill came: {doc}"
        );
    }
    common::journal_without_timings(out)
}

#[test]
fn an_external_policy_runs_the_closed_loop_with_the_built_in_policy_s_outcomes() {
    let dir = temp_dir("ext-loop");
    let desc = write(&dir, "external_policy.toml", &external_policy_descriptor());
    let run = |out: &str, launch, chaos| lockstep_journal(&dir.join(out), launch, chaos, &[]);
    let built_in = run("built-in", None, None);
    assert_eq!(run("external", Some(&desc), None), built_in);
    // Killed in turn, the external policy is restarted and nothing changes.
    assert_eq!(
        run(
            "killed",
            Some(&desc),
            Some("kill=policy,every=300ms,times=3")
        ),
        built_in
    );
    // A role that is no part of the loop is refused by name.
    let bad = write(
        &dir,
        "bad_role.toml",
        &external_policy_descriptor().replace("role = \"policy\"", "role = \"polcy\""),
    );
    let out = output_within(
        Command::new(common::EXE)
            .args(["run", "--clock", "lockstep", "--episodes", "1", "--launch"])
            .arg(&bad),
        LIMIT,
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && stderr.contains("role `polcy`"),
        "{stderr}"
    );
    std::fs::remove_dir_all(dir).ok();
}
