//! `vantage replay`: a recorded lockstep run fed back without physics gives
//! its outcomes exactly; a raised grasp threshold changes the episodes whose
//! recorded grasp it no longer passes, and nothing the perception saw before;
//! what cannot be replayed is refused by name.

use crate::common;
use crate::recording::{journal, lockstep, ok};

use common::vantage;
use serde_json::Value;
use std::path::Path;

/// Every field of the journal but the wall-clock time.
fn same_outcomes(recorded: &[Value], replayed: &[Value]) {
    assert_eq!(recorded.len(), replayed.len());
    let by_index = |v: &[Value]| {
        let mut v = v.to_vec();
        v.sort_by_key(|e| e["index"].as_u64());
        v
    };
    for (a, b) in by_index(recorded).iter().zip(&by_index(replayed)) {
        let (mut a, mut b) = (a.clone(), b.clone());
        a.as_object_mut().unwrap().remove("elapsed_s");
        b.as_object_mut().unwrap().remove("elapsed_s");
        assert_eq!(a, b, "episode {}", a["index"]);
    }
}

fn replay(recording: &Path, out: &Path, extra: &[&str]) -> Value {
    let mut args = vec!["replay", recording.to_str().unwrap(), "--json", "--out"];
    args.push(out.to_str().unwrap());
    args.extend_from_slice(extra);
    ok(&vantage(&args))
}

#[test]
fn a_replay_gives_the_recorded_outcomes_and_a_raised_threshold_changes_only_what_it_should() {
    let dir = common::temp_dir("replay");
    let run = dir.join("run");
    let recorded_doc = lockstep(&run, &[]);
    let recording = run.join("recording.mcap");
    let recorded = journal(&run);

    let doc = replay(&recording, &dir.join("same"), &[]);
    let kept: Value =
        serde_json::from_slice(&std::fs::read(dir.join("same/replay.json")).unwrap()).unwrap();
    assert_eq!(
        kept, doc["replay"],
        "the verdict is kept beside the journal"
    );
    assert_eq!(doc["replay"]["compared"], 5, "{doc}");
    assert_eq!(doc["replay"]["same"], 5, "{doc}");
    assert_eq!(doc["succeeded"], recorded_doc["succeeded"]);
    assert_eq!(doc["held"], recorded_doc["held"]);
    same_outcomes(&recorded, &journal(&dir.join("same")));

    // Above the quality of some recorded grasps: those episodes cannot end
    // where they did; every cycle before that ends as recorded.
    let threshold = 175.0;
    let found_quality = |e: &Value| {
        let after = e["success_after"].as_u64()? as usize;
        e["qualities"][after].as_f64()
    };
    let flipped: Vec<u64> = recorded
        .iter()
        .filter(|e| found_quality(e).is_some_and(|q| q < threshold))
        .map(|e| e["index"].as_u64().unwrap())
        .collect();
    assert!(
        !flipped.is_empty(),
        "no recorded grasp below {threshold}: the test proves nothing"
    );
    let set = format!("grasp.quality_threshold_deg={threshold}");
    let raised = dir.join("raised");
    let doc = replay(&recording, &raised, &["--set", &set]);
    let out = vantage(&[
        "replay",
        recording.to_str().unwrap(),
        "--out",
        raised.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("another --set"),
        "a replay folder is not reused for another dataflow: {stderr}"
    );
    let changed: Vec<u64> = doc["replay"]["episodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["index"].as_u64().unwrap())
        .collect();
    for i in &flipped {
        assert!(
            changed.contains(i),
            "episode {i} passed {threshold} as recorded: {doc}"
        );
    }
    let replayed = journal(&raised);
    for a in &recorded {
        let b = replayed.iter().find(|b| b["index"] == a["index"]).unwrap();
        let before = a["success_after"].as_u64().unwrap_or(0) as usize;
        let (qa, qb) = (
            a["qualities"].as_array().unwrap(),
            b["qualities"].as_array().unwrap(),
        );
        assert_eq!(
            qa[..before],
            qb[..before],
            "episode {}: perception changed",
            a["index"]
        );
        if !changed.contains(&a["index"].as_u64().unwrap()) {
            let (mut x, mut y) = (a.clone(), b.clone());
            x.as_object_mut().unwrap().remove("elapsed_s");
            y.as_object_mut().unwrap().remove("elapsed_s");
            assert_eq!(x, y, "an episode reported unchanged differs");
        }
    }
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_resumed_runs_recordings_replay_as_one_and_another_runs_file_is_refused() {
    let dir = common::temp_dir("replay-resumed");
    let run = dir.join("run");
    // Killed once its journal has two episodes, then resumed: the first
    // recording is cut, the rest of the run goes into recording.1.mcap.
    let args = [
        "run",
        "--clock",
        "lockstep",
        "--episodes",
        "20",
        "--seed",
        "4",
    ];
    let done = common::run_killed_after(&args, &run, 2);
    assert!(
        done < 20,
        "the run ended before it was killed: nothing to resume"
    );
    ok(&vantage(&[
        "run",
        "--resume",
        run.to_str().unwrap(),
        "--json",
    ]));
    assert!(run.join("recording.1.mcap").exists());
    // The folder replays every episode either file holds whole, each as
    // the journal has it: all but, at most, the last one the cut file holds
    // (the kill may have come before its last records were written; the
    // resumed run did not make it again).
    let doc = replay(&run, &dir.join("all"), &[]);
    let r = &doc["replay"];
    let cut: Vec<u64> = serde_json::from_value(r["not_recorded"].clone()).unwrap();
    assert!(cut.len() <= 1, "{doc}");
    assert_eq!(
        r["compared"].as_u64().unwrap() + cut.len() as u64,
        20,
        "{doc}"
    );
    assert_eq!(r["same"], r["compared"], "{doc}");
    let recorded: Vec<Value> = journal(&run)
        .into_iter()
        .filter(|e| !cut.contains(&e["index"].as_u64().unwrap()))
        .collect();
    same_outcomes(&recorded, &journal(&dir.join("all")));
    // Either file alone holds only its part.
    let part = replay(&run.join("recording.mcap"), &dir.join("part"), &[]);
    let first = part["replay"]["compared"].as_u64().unwrap();
    assert!(
        first > 0 && first < r["compared"].as_u64().unwrap(),
        "{part}"
    );
    // A recording of another run in the folder is refused by its name.
    let other = dir.join("other");
    lockstep(&other, &[]);
    let stray = run.join("recording.2.mcap");
    std::fs::copy(other.join("recording.mcap"), &stray).unwrap();
    let out = vantage(&[
        "replay",
        run.to_str().unwrap(),
        "--out",
        dir.join("mixed").to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    assert!(
        stderr.contains("recording.2.mcap") && stderr.contains("another run"),
        "{stderr}"
    );
    assert!(
        !dir.join("mixed").exists(),
        "a refused replay leaves no folder"
    );
    // A folder without recordings says so.
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let out = vantage(&["replay", empty.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("holds no recording"), "{stderr}");
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn what_cannot_be_replayed_is_refused_by_name() {
    let dir = common::temp_dir("replay-bad");
    let junk = dir.join("junk.mcap");
    std::fs::write(&junk, b"not a recording").unwrap();
    let refused = |args: &[&str], says: &str| {
        let out = vantage(args);
        let stderr = String::from_utf8_lossy(&out.stderr).to_string();
        assert!(!out.status.success(), "{args:?} was not refused");
        assert!(stderr.contains(says), "{args:?}: {stderr}");
    };
    refused(&["replay", junk.to_str().unwrap()], "not an MCAP file");
    refused(&["replay", "/nonexistent/recording.mcap"], "cannot read");
    let run = dir.join("run");
    ok(&vantage(&[
        "run",
        "--clock",
        "lockstep",
        "--episodes",
        "1",
        "--out",
        run.to_str().unwrap(),
    ]));
    let rec = run.join("recording.mcap");
    let rec = rec.to_str().unwrap();
    refused(
        &["replay", rec, "--set", "gasp.x=1"],
        "did you mean `grasp`",
    );
    refused(
        &["replay", rec, "--set", "grasp.quality_threshhold=1"],
        "did you mean `quality_threshold_deg`",
    );
    refused(
        &["replay", rec, "--set", "grasp.quality_threshold_deg=900"],
        "0 to 180",
    );
    refused(
        &["replay", rec, "--set", "motion.check_reach=false"],
        "from the recording",
    );
    refused(&["replay", rec, "--set", "grasp"], "ACTOR.PARAM=VALUE");
    refused(
        &["replay", rec, "--set", "grasp.quality_threshold_deg=NaN"],
        "found the string \"NaN\"",
    );
    let twice = [
        "replay",
        rec,
        "--set",
        "grasp.quality_threshold_deg=140",
        "--set",
        "grasp.quality_threshold_deg=160",
    ];
    refused(&twice, "set twice");
    refused(
        &["replay", rec, "--set", "recorder.raw_stride=1"],
        "no part in a replay",
    );
    // Not into the recorded run's own folder, nor over a replay of another --set.
    refused(
        &["replay", rec, "--out", run.to_str().unwrap()],
        "holds a run, not a replay",
    );
    refused(&["replay", "/dev/zero"], "not a regular file");
    // A refused replay leaves no folder behind.
    let left: Vec<_> = std::fs::read_dir(&run)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with("replay-"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
    std::fs::remove_dir_all(dir).ok();
}
