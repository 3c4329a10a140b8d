//! `vantage eval` as a user runs it: its JSON fields, figures and files.

use crate::common;

use std::path::Path;
use std::process::Command;

#[test]
fn eval_on_two_objects_and_five_trials_has_the_contract_fields() {
    let dir = common::temp_dir("eval");
    let out = common::output_within(
        Command::new(common::EXE)
            .args([
                "eval",
                "--objects",
                "drill,glass",
                "--trials",
                "5",
                "--methods",
                "policy,random,heuristic,infogain,oracle",
                "--oracle-depth",
                "1",
                "--seed",
                "3",
                "--json",
                "--out",
            ])
            .arg(&dir),
        common::LIMIT,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let methods = ["policy", "random", "heuristic", "infogain", "oracle"];
    for m in methods {
        for o in ["drill", "glass"] {
            let s = &v["methods"][m]["objects"][o];
            assert!(s["hard_trials"].as_u64().unwrap() <= 5, "{s}");
            let at = s["success_at"].as_array().unwrap();
            assert_eq!(at.len(), 5);
            assert!(at
                .iter()
                .all(|x| (0.0..=1.0).contains(&x.as_f64().unwrap())));
            // A mean of the successes' moves, or null when none succeeded.
            let succeeded = at.last().unwrap().as_f64().unwrap() > 0.0;
            match s["mean_steps"].as_f64() {
                Some(m) => assert!(succeeded && (1.0..=5.0).contains(&m), "{s}"),
                None => assert!(!succeeded && s["mean_steps"].is_null(), "{s}"),
            }
        }
        assert_eq!(
            v["methods"][m]["overall"]["success_at"]
                .as_array()
                .unwrap()
                .len(),
            5
        );
    }
    for o in ["drill", "glass"] {
        let r = v["hard_case_rate"][o].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&r));
    }
    assert!(v["elapsed_s"].as_f64().unwrap() > 0.0);
    // A method given twice, and no threads, are refused before any trial.
    for (flag, value, says) in [
        ("--methods", "random,random", "`random` is given twice"),
        ("--threads", "0", "use at least 1"),
    ] {
        let out = common::output_within(
            Command::new(common::EXE).args(["eval", "--trials", "1", flag, value]),
            common::LIMIT,
        );
        let e = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && e.contains(says), "{e}");
    }
    // A file where the results folder should be (with a '/' or without),
    // or a link to nothing, is named as such.
    let dangling = dir.join("nowhere");
    std::os::unix::fs::symlink(dir.join("missing"), &dangling).unwrap();
    let file = dir.join("results.json");
    let slashed = format!("{}/", file.display());
    for (out_dir, says) in [
        (file.as_path(), "a file, not a folder"),
        (Path::new(&slashed), "a file, not a folder"),
        (dangling.as_path(), "a symbolic link to nothing"),
    ] {
        let out = common::output_within(
            Command::new(common::EXE)
                .args(["eval", "--trials", "1", "--out"])
                .arg(out_dir),
            common::LIMIT,
        );
        let e = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && e.contains(says), "{e}");
    }
    std::fs::remove_file(&dangling).unwrap();
    for f in [
        "results.json",
        "episodes.jsonl",
        "results.csv",
        "success_after_max_steps.svg",
        "success_vs_moves.svg",
    ] {
        assert!(dir.join(f).exists(), "{f} missing");
    }
    let svg = std::fs::read_to_string(dir.join("success_vs_moves.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("drill") && svg.contains("infogain"));
    let lines = std::fs::read_to_string(dir.join("episodes.jsonl")).unwrap();
    assert_eq!(lines.lines().count(), 2 * 5 * methods.len());
    // Every method saw the same trials, and the oracle is never slower than
    // another method within its depth.
    let eps: Vec<serde_json::Value> = lines
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    for trial in eps.chunks(methods.len()) {
        let oracle = &trial[4];
        assert_eq!(oracle["method"], "oracle");
        for e in trial {
            assert_eq!(e["initial_view"], oracle["initial_view"]);
            assert_eq!(e["hard"], oracle["hard"]);
            if e["success_after"] == 1 {
                assert_eq!(oracle["success_after"], 1, "{e} vs {oracle}");
            }
        }
    }

    // Unknown methods and objects are refused with a clear message.
    let bad = common::output_within(
        Command::new(common::EXE).args(["eval", "--methods", "oracel", "--trials", "1"]),
        common::LIMIT,
    );
    assert!(!bad.status.success());
    let says = String::from_utf8_lossy(&bad.stderr);
    assert!(
        says.contains("invalid value 'oracel'") && says.contains("oracle"),
        "{says}"
    );
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_trial_that_cannot_be_set_up_is_recorded_and_redrawn_and_the_rest_is_kept() {
    let dir = common::temp_dir("redraw");
    // 200 mm wide in every rest: no pose the 80 mm gripper could grasp.
    let mesh = common::big_box(&dir);
    let out = dir.join("results");
    let run = common::output_within(
        Command::new(common::EXE)
            .args([
                "eval",
                "--trials",
                "2",
                "--methods",
                "random",
                "--json",
                "--objects",
            ])
            .arg(format!("{},glass", mesh.display()))
            .arg("--out")
            .arg(&out),
        common::LIMIT,
    );
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let doc: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(
        doc["given_up"],
        serde_json::json!([["bigbox", 0], ["bigbox", 1]])
    );
    let replaced = doc["replaced"].as_array().unwrap();
    assert_eq!(
        replaced.len(),
        2 * 11,
        "every draw of both trials is recorded"
    );
    assert!(replaced[0]["reason"]
        .as_str()
        .unwrap()
        .contains("cannot be grasped"));
    // The glass's trials ran and are kept.
    let lines = std::fs::read_to_string(out.join("episodes.jsonl")).unwrap();
    assert_eq!(lines.lines().count(), 2);
    // An unusable --out is refused before any trial runs.
    let started = std::time::Instant::now();
    let bad = common::output_within(
        Command::new(common::EXE).args(["eval", "--trials", "200", "--out", "/proc/vantage-x"]),
        common::LIMIT,
    );
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--out /proc/vantage-x"));
    assert!(
        started.elapsed().as_secs() < 10,
        "the trials ran before --out was checked"
    );
    std::fs::remove_dir_all(dir).ok();
}
