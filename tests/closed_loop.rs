//! The closed loop across real processes (`vantage run`): lockstep equals
//! `vantage eval`, SIGKILLs of every actor kind change nothing, corrupt
//! clouds are rejected, a killed supervisor resumes, bad inputs are refused.

use crate::common;

use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output};

use common::vantage;

fn ok(out: &Output) -> Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn journal(dir: &Path) -> Vec<Value> {
    std::fs::read_to_string(dir.join("episodes.jsonl"))
        .unwrap_or_default()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// What must not change between runs of the same trials (execution is the
/// grasp's record: held, and each attempt's failure, reason and margin;
/// executed_after the moves made when a hard episode that explored on for
/// a hold executed its grasp).
const OUTCOME: [&str; 7] = [
    "success_after",
    "qualities",
    "made",
    "asked",
    "hard",
    "executed_after",
    "execution",
];

fn same_outcomes(a: &[Value], b: &[Value]) {
    compare(a, b, &OUTCOME);
}

fn same_outcomes_but_execution(a: &[Value], b: &[Value]) {
    compare(a, b, &OUTCOME[..6]);
}

fn compare(a: &[Value], b: &[Value], fields: &[&str]) {
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        for k in fields {
            assert_eq!(x[k], y[k], "episode {} field {k}", x["index"]);
        }
    }
}

/// No process of the run is left and no shared-memory file names it.
fn nothing_left(run: &str) {
    let ps = Command::new("pgrep").args(["-f", run]).output().unwrap();
    assert!(
        ps.stdout.is_empty(),
        "orphans: {}",
        String::from_utf8_lossy(&ps.stdout)
    );
    let stale: Vec<String> = std::fs::read_dir("/dev/shm")
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| n.contains(run))
        .collect();
    assert!(stale.is_empty(), "stale shared memory: {stale:?}");
}

#[test]
fn lockstep_equals_eval_and_survives_kills_and_corruption() {
    let dir = common::temp_dir("loop");
    // The reference: the in-process evaluator on the same trials (5 objects
    // x 4; seed 13's have two episodes that explore on for a hold).
    let eval = dir.join("eval");
    ok(&vantage(&[
        "eval",
        "--trials",
        "4",
        "--methods",
        "policy",
        "--seed",
        "13",
        "--execute",
        "--json",
        "--out",
        eval.to_str().unwrap(),
    ]));
    let reference: Vec<Value> = std::fs::read_to_string(eval.join("episodes.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();

    let run = |tag: &str, extra: &[&str]| -> (Value, Vec<Value>, String) {
        let out_dir = dir.join(tag);
        let mut args = vec![
            "run",
            "--clock",
            "lockstep",
            "--episodes",
            "20",
            "--seed",
            "13",
            "--json",
            "--out",
            out_dir.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let out = vantage(&args);
        let doc = ok(&out);
        (
            doc,
            journal(&out_dir),
            String::from_utf8_lossy(&out.stderr).to_string(),
        )
    };
    let (doc, plain, _) = run("plain", &[]);
    assert_eq!(doc["episodes"], 20);
    assert_eq!(doc["lost"], 0);
    assert!(doc["cycle_ms"]["p99"].as_f64().unwrap() > 0.0);
    for stage in [
        "motion", "render", "fusion", "grasp", "encoder", "policy", "execute",
    ] {
        assert!(
            doc["latency_ms"][stage]["p50"].as_f64().is_some(),
            "{stage} missing: {doc}"
        );
    }
    // Episode i of the run is trial i / 5 of object i % 5; eval lists object-major.
    let by_eval: Vec<Value> = (0..20)
        .map(|i| reference[(i % 5) * 4 + i / 5].clone())
        .collect();
    for (r, e) in plain.iter().zip(&by_eval) {
        assert_eq!(r["seed"], e["seed"]);
        assert_eq!(r["object"], e["object"]);
    }
    same_outcomes_but_execution(&plain, &by_eval);
    // Both explored on past a grasp expected to slip, in the same episodes.
    let explored_on = plain
        .iter()
        .filter(|r| r["executed_after"].as_u64() > r["success_after"].as_u64())
        .count();
    assert!(explored_on >= 1, "no episode explored on for a hold");
    // eval executes hard trials only (the protocol counts no others); the
    // run executes every grasp found. Where both executed, the same grasps
    // were tried with the same results.
    let mut compared = 0;
    for (r, e) in plain.iter().zip(&by_eval) {
        let found = r["success_after"].is_number();
        assert_eq!(r["execution"].is_object(), found, "{r}");
        if e["hard"] == true && found {
            assert_eq!(r["execution"]["held"], e["held"], "{r}\n{e}");
            let failures = |v: &Value| -> Vec<Value> {
                let list = v.as_array().cloned().unwrap_or_default();
                list.iter().map(|a| a["failure"].clone()).collect()
            };
            assert_eq!(
                failures(&r["execution"]["attempts"]),
                failures(&e["attempts"]),
                "{r}\n{e}"
            );
            compared += 1;
        }
    }
    assert!(compared >= 10, "only {compared} executions compared");
    let executed = plain.iter().filter(|r| r["execution"].is_object()).count();
    assert_eq!(doc["executed"], executed);
    let held = plain
        .iter()
        .filter(|r| r["execution"]["held"] == true)
        .count();
    assert_eq!(doc["held"], held);
    for f in [
        "run.json",
        "summary.json",
        "trace.json",
        "latency.svg",
        "latency/cycle.hgrm",
    ] {
        assert!(dir.join("plain").join(f).exists(), "{f} missing");
    }
    nothing_left(doc["run"].as_str().unwrap());

    // SIGKILLs of each actor in turn, each 200 ms after the last recovery.
    // A kill of motion or fusion replays the episode from its start, so an
    // episode longer than the time between two of those never finishes (the
    // run gives up on it after 50 attempts; docs/reliability.md): at 50 ms
    // a drill episode that refused two straight routes before its third
    // grasp did not, and at 100 ms, once rapier's contacts were solved at
    // its own length unit, the drill's episode 3 did not either.
    let (doc, killed, log) = run("chaos", &["--chaos", "kill=each,every=200ms"]);
    assert!(doc["kills"].as_u64().unwrap() >= 10, "{doc}\n{log}");
    for actor in ["motion", "sensor", "fusion", "grasp", "encoder", "policy"] {
        assert!(
            doc["restarts"][actor].as_u64().unwrap() >= 1,
            "{actor} never killed: {doc}"
        );
    }
    assert_eq!(doc["lost"], 0);
    same_outcomes(&killed, &plain);
    assert!(doc["latency_ms"]["recovery"]["p99"].as_f64().unwrap() < 5000.0);
    nothing_left(doc["run"].as_str().unwrap());

    // Corrupt clouds: rejected with a reason, re-issued, the run goes on unchanged.
    let (doc, corrupted, log) = run("corrupt", &["--chaos", "corrupt=sensor,rate=0.3"]);
    assert!(doc["rejected"].as_u64().unwrap() >= 1, "{doc}");
    assert!(log.contains("rejected cloud"), "{log}");
    same_outcomes(&corrupted, &plain);
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_killed_supervisor_resumes_without_repeating_episodes() {
    let dir = common::temp_dir("resume");
    let out_dir = dir.join("run");
    let args = [
        "run",
        "--clock",
        "lockstep",
        "--episodes",
        "8",
        "--seed",
        "5",
    ];
    let before = common::run_killed_after(&args, &out_dir, 3);
    assert!(before < 8, "finished before the kill; nothing to resume");
    let out = vantage(&["run", "--json", "--resume", out_dir.to_str().unwrap()]);
    let doc = ok(&out);
    assert_eq!(doc["lost"], 0);
    let eps = journal(&out_dir);
    let mut idx: Vec<u64> = eps.iter().map(|e| e["index"].as_u64().unwrap()).collect();
    idx.sort();
    assert_eq!(
        idx,
        (0..8).collect::<Vec<u64>>(),
        "every episode exactly once"
    );
    // The same as an uninterrupted run.
    let fresh = dir.join("fresh");
    ok(&vantage(&[
        "run",
        "--clock",
        "lockstep",
        "--episodes",
        "8",
        "--seed",
        "5",
        "--json",
        "--out",
        fresh.to_str().unwrap(),
    ]));
    let mut a = eps.clone();
    a.sort_by_key(|e| e["index"].as_u64());
    same_outcomes(&a, &journal(&fresh));
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn bad_descriptors_and_a_missing_policy_file_are_refused_clearly() {
    let dir = common::temp_dir("badrun");
    let incomplete = common::write(&dir, "partial.toml", "[actors.motion]\nkind = \"motion\"\n");
    let out = vantage(&["run", "--launch", incomplete.to_str().unwrap()]);
    assert!(!out.status.success());
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(
        e.contains("partial.toml") && e.contains("kind `sensor`"),
        "{e}"
    );

    let text = std::fs::read_to_string("launch/default.toml").unwrap();
    let typo = common::write(
        &dir,
        "typo.toml",
        &text.replace("quality_threshold_deg", "quality_treshold_deg"),
    );
    let out = vantage(&["run", "--launch", typo.to_str().unwrap()]);
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && e.contains("typo.toml:") && e.contains("quality_threshold_deg"),
        "{e}"
    );

    let missing = common::write(
        &dir,
        "nopolicy.toml",
        &text.replace(
            "method = \"policy\"\n",
            "method = \"policy\"\npolicy_file = \"policies/none.json\"\n",
        ),
    );
    let out = vantage(&[
        "run",
        "--clock",
        "lockstep",
        "--launch",
        missing.to_str().unwrap(),
        "--out",
        dir.join("r").to_str().unwrap(),
    ]);
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && e.contains("policies/none.json"),
        "{e}"
    );

    let out = vantage(&[
        "run",
        "--chaos",
        "kill=fusoin,every=1s",
        "--out",
        dir.join("r2").to_str().unwrap(),
    ]);
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && e.contains("kill=fusoin"), "{e}");
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_scene_without_a_table_plane_ends_each_episode_as_a_recorded_failure_not_in_replays() {
    let dir = common::temp_dir("noplane");
    let text = std::fs::read_to_string("launch/default.toml").unwrap();
    // No RANSAC hypotheses: fusion never finds the plane, deterministically.
    let blind = common::write(
        &dir,
        "blind.toml",
        &text.replace(
            "voxel_size_m = 0.0075\n",
            "voxel_size_m = 0.0075\nplane_iterations = 0\n",
        ),
    );
    let out_dir = dir.join("r");
    let out = vantage(&[
        "run",
        "--clock",
        "lockstep",
        "--episodes",
        "3",
        "--json",
        "--launch",
        blind.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    let doc = ok(&out);
    assert_eq!(
        (doc["episodes"].as_u64(), doc["failed"].as_u64()),
        (Some(3), Some(3)),
        "{doc}"
    );
    assert_eq!(
        doc["reissued"], 0,
        "a deterministic failure is not replayed"
    );
    for e in journal(&out_dir) {
        assert_eq!(e["failure"], "cycle 0: no table plane", "{e}");
        assert_eq!(e["attempts"], 1);
    }
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn the_binary_runs_from_any_directory_with_the_built_in_policy_and_descriptor() {
    let dir = common::temp_dir("anywhere");
    let out = common::output_within(
        Command::new(common::EXE).current_dir(&dir).args([
            "run",
            "--clock",
            "lockstep",
            "--episodes",
            "2",
            "--json",
        ]),
        common::LIMIT,
    );
    let doc = ok(&out);
    assert_eq!(doc["episodes"], 2);
    let folder = std::path::PathBuf::from(doc["out"].as_str().unwrap());
    let plan: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join(&folder).join("run.json")).unwrap())
            .unwrap();
    assert_eq!(plan["launch"], "builtin:default");
    let out = common::output_within(
        Command::new(common::EXE).current_dir(&dir).args([
            "eval",
            "--trials",
            "1",
            "--objects",
            "glass",
            "--methods",
            "policy",
            "--json",
        ]),
        common::LIMIT,
    );
    assert!(ok(&out)["methods"]["policy"].is_object());
    // A descriptor's relative policy file is found next to the descriptor,
    // whatever the working directory.
    let conf = dir.join("conf");
    std::fs::create_dir_all(&conf).unwrap();
    std::fs::copy("policies/default.json", conf.join("mine.json")).unwrap();
    let text = std::fs::read_to_string("launch/default.toml").unwrap();
    let text = text.replace(
        "[actors.policy.params]",
        "[actors.policy.params]\npolicy_file = \"mine.json\"",
    );
    assert!(
        text.contains("mine.json"),
        "launch/default.toml has no policy params table"
    );
    let desc = common::write(&conf, "d.toml", &text);
    let out = common::output_within(
        Command::new(common::EXE)
            .current_dir(&dir)
            .args([
                "run",
                "--clock",
                "lockstep",
                "--episodes",
                "1",
                "--json",
                "--launch",
            ])
            .arg(desc.strip_prefix(&dir).unwrap()),
        common::LIMIT,
    );
    assert_eq!(ok(&out)["episodes"], 1);
    std::fs::remove_file(conf.join("mine.json")).unwrap();
    let out = common::output_within(
        Command::new(common::EXE)
            .current_dir(&dir)
            .args(["run", "--clock", "lockstep", "--episodes", "1", "--launch"])
            .arg(&desc),
        common::LIMIT,
    );
    let says = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && says.contains("conf/mine.json"),
        "{says}"
    );
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_frozen_actor_is_named_killed_and_restarted_and_outcomes_do_not_change() {
    let dir = common::temp_dir("freeze");
    let run = |name: &str, chaos: Option<&str>| {
        let out = dir.join(name);
        let mut args = vec!["run", "--clock", "lockstep", "--episodes", "10", "--json"];
        args.extend(["--out", out.to_str().unwrap()]);
        if let Some(c) = chaos {
            args.extend(["--chaos", c]);
        }
        let output = vantage(&args);
        let says = String::from_utf8_lossy(&output.stderr).to_string();
        (ok(&output), journal(&out), says)
    };
    let (_, clean, _) = run("clean", None);
    // SIGSTOP: the process lives but answers nothing; only its silent
    // heartbeat gives it away.
    let (doc, frozen, says) = run("frozen", Some("kill=each,every=300ms,signal=stop"));
    assert!(says.contains("chaos: SIGSTOP to"), "{says}");
    assert!(
        says.contains("sent no heartbeat for") && says.contains("killed as frozen"),
        "{says}"
    );
    let restarts: u64 = doc["restarts"]
        .as_object()
        .unwrap()
        .values()
        .map(|v| v.as_u64().unwrap())
        .sum();
    assert!(restarts >= 1, "{doc}");
    assert_eq!(doc["lost"], 0);
    let mut frozen = frozen;
    frozen.sort_by_key(|e| e["index"].as_u64());
    same_outcomes(&clean, &frozen);
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn kills_during_realtime_moves_recover_without_waiting_for_the_move() {
    let dir = common::temp_dir("probe");
    // Kills 1 s after each recovery: one within a second of a process's
    // start counts toward a crash loop, whose restart backoff then grows to
    // 500 ms, and at 400 ms a CI rehearsal slowed by the tests running
    // beside it resumed one move dozens of times without finishing it
    // (docs/reliability.md).
    let run = |victim: &str, flag: &str| {
        let out_dir = dir.join(victim);
        std::fs::remove_dir_all(&out_dir).ok();
        let out = vantage(&[
            "run",
            "--clock",
            "realtime",
            "--episodes",
            "4",
            flag,
            "--chaos",
            &format!("kill={victim},every=1s"),
            "--json",
            "--out",
            out_dir.to_str().unwrap(),
        ]);
        let doc = ok(&out);
        let log = String::from_utf8_lossy(&out.stderr).into_owned();
        assert_eq!(
            (doc["episodes"].as_u64(), doc["lost"].as_u64()),
            (Some(4), Some(0)),
            "{log}"
        );
        assert!(doc["kills"].as_u64().unwrap() >= 3, "{doc}");
        nothing_left(doc["run"].as_str().unwrap());
        (doc, log)
    };
    // A stateless actor is probed once it is ready again: its answer ends
    // the recovery, not the loop's next need of it after a move of seconds.
    let (doc, log) = run("policy", "--no-execute");
    assert!(log.contains("`policy` answered a probe"), "{log}");
    let kills = doc["kills"].as_u64().unwrap();
    let recoveries = doc["latency_ms"]["recovery"]["count"].as_u64().unwrap();
    assert!(
        recoveries + 1 >= kills,
        "{recoveries} recoveries of {kills} kills"
    );
    // Fusion's death replays the episode: the driven move under way stops
    // for the replay's requests rather than run to its end first. A kill
    // lands in a move only when its second falls there (in a CI run on
    // 2026-12-25 none of 7 did), so up to three runs look for one.
    let mut log = String::new();
    for _ in 0..3 {
        log = run("fusion", "--no-execute").1;
        if log.contains("the move stopped after") {
            break;
        }
    }
    assert!(log.contains("the move stopped after"), "{log}");
    assert!(log.contains("for a later attempt"), "{log}");
    assert!(log.contains("`fusion` answered the loop"), "{log}");
    // While a grasp executes fusion's cloud is not needed (a look after a
    // failed grasp starts it afresh): its death replays nothing, it is
    // probed, and the grasp goes on.
    let (doc, log) = run("fusion", "--seed=2");
    assert!(log.contains("`fusion` answered a probe"), "{log}");
    assert!(!log.contains("cut off"), "{log}");
    let executed = journal(&dir.join("fusion"))
        .iter()
        .filter(|e| {
            e["execution"]["attempts"]
                .as_array()
                .is_some_and(|a| !a.is_empty())
        })
        .count();
    assert_eq!(doc["executed"].as_u64(), Some(executed as u64), "{doc}");
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_motion_killed_during_realtime_moves_resumes_them_from_the_arms_state() {
    let dir = common::temp_dir("resume");
    let out = vantage(&[
        "run",
        "--clock",
        "realtime",
        "--episodes",
        "4",
        "--no-execute",
        "--chaos",
        // 1 s, outside the crash-loop window (see the test above).
        "kill=motion,every=1s",
        "--json",
        "--out",
        dir.join("run").to_str().unwrap(),
    ]);
    let doc = ok(&out);
    let log = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        (doc["episodes"].as_u64(), doc["lost"].as_u64()),
        (Some(4), Some(0)),
        "{log}"
    );
    assert!(doc["kills"].as_u64().unwrap() >= 3, "{doc}");
    // At least one kill landed during a driven move, which then went on
    // from where the arm was instead of starting over.
    assert!(
        log.contains("resuming the move from the arm's last joint state"),
        "{log}"
    );
    // Each kill's recovery is timed to the restarted motion's first answer.
    let recovery = &doc["latency_ms"]["recovery"];
    assert!(recovery["count"].as_u64().unwrap() >= 3, "{doc}");
    assert!(log.contains("`motion` answered"), "{log}");
    nothing_left(doc["run"].as_str().unwrap());
    // With execution, kills more often than a grasp takes cut it off: after
    // three, the episode is recorded with its verdict and why it was not
    // executed, and the run goes on.
    let out = vantage(&[
        "run",
        "--episodes",
        "2",
        "--seed",
        "3",
        "--chaos",
        "kill=motion,every=1s",
        "--json",
        "--out",
        dir.join("executing").to_str().unwrap(),
    ]);
    let doc = ok(&out);
    assert_eq!(
        (doc["episodes"].as_u64(), doc["lost"].as_u64()),
        (Some(2), Some(0))
    );
    for e in journal(&dir.join("executing")) {
        let x = &e["execution"];
        assert!(x["held"] == true || x["stopped"].is_string(), "{e}");
    }
    nothing_left(doc["run"].as_str().unwrap());
    std::fs::remove_dir_all(dir).ok();
}
