//! Recordings (`vantage run` writes recording.mcap): read back with the mcap
//! crate, every message decodes as its schema says, what they hold matches
//! the journal, `vantage export` writes a cycle's cloud, and a recorder
//! killed mid-run leaves a readable file while the run goes on unchanged.

use crate::common;

use serde_json::Value;
use std::path::Path;
use std::process::Output;
use vantage_recording::{channels, CloudKind, Recording};

use common::vantage;

pub(crate) fn ok(out: &Output) -> Value {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    serde_json::from_slice(&out.stdout).unwrap_or(Value::Null)
}

pub(crate) fn journal(dir: &Path) -> Vec<Value> {
    let text = std::fs::read_to_string(dir.join("episodes.jsonl")).unwrap();
    text.lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

pub(crate) fn lockstep(dir: &Path, extra: &[&str]) -> Value {
    let mut args = vec![
        "run",
        "--clock",
        "lockstep",
        "--episodes",
        "5",
        "--seed",
        "1",
    ];
    args.extend_from_slice(&["--json", "--out", dir.to_str().unwrap()]);
    args.extend_from_slice(extra);
    ok(&vantage(&args))
}

/// The exploration cycles of each episode (cycle < the journal's count of
/// qualities; later ones are looks after a failed grasp) match the journal.
fn cycles_match_journal(rec: &Recording, episodes: &[Value]) {
    let cycles = rec.cycles().unwrap();
    for e in episodes {
        let qualities = e["qualities"].as_array().unwrap();
        let i = e["index"].as_u64().unwrap();
        let explored: Vec<&Value> = cycles
            .iter()
            .filter(|c| c["episode"] == i && c["cycle"].as_u64().unwrap() < qualities.len() as u64)
            .collect();
        assert_eq!(explored.len(), qualities.len(), "episode {i}");
        for (c, q) in explored.iter().zip(qualities) {
            let (a, b) = (c["quality_deg"].as_f64().unwrap(), q.as_f64().unwrap());
            assert!(
                (a - b).abs() < 1e-3,
                "episode {i}: {a} recorded, {b} in the journal"
            );
        }
    }
}

#[test]
fn a_recording_decodes_matches_the_journal_and_exports_clouds() {
    let dir = common::temp_dir("record");
    let doc = lockstep(&dir, &["--record-raw", "16"]);
    let rec = Recording::read(&dir.join("recording.mcap")).unwrap();
    assert_eq!(
        rec.cut_short, None,
        "a finished run's recording is complete"
    );
    assert_eq!(
        rec.metadata.get("run").map(String::as_str),
        doc["run"].as_str()
    );
    assert!(
        rec.messages.iter().all(|m| !m.schema.is_empty()),
        "a channel without a schema"
    );
    rec.check().unwrap();
    let episodes = journal(&dir);
    cycles_match_journal(&rec, &episodes);
    let counts = rec.counts();
    let cycles = counts[channels::CYCLES];
    for topic in [
        channels::OBJECT_CLOUD,
        channels::UNEXPLORED_CLOUD,
        channels::RAW_CLOUD,
        channels::CAMERAS,
        channels::CANDIDATES,
    ] {
        assert_eq!(counts[topic], cycles, "{topic}: {counts:?}");
    }
    let attempts: Vec<&Value> = episodes
        .iter()
        .flat_map(|e| e["execution"]["attempts"].as_array().into_iter().flatten())
        .collect();
    assert!(!attempts.is_empty());
    assert_eq!(counts[channels::EXECUTIONS], attempts.len());
    assert_eq!(counts[channels::CHOSEN], attempts.len());
    let held_recorded = (0..rec.messages.len())
        .filter(|&i| rec.messages[i].topic == channels::EXECUTIONS)
        .filter(|&i| rec.json(i).unwrap()["held"] == true)
        .count();
    assert_eq!(held_recorded as u64, doc["held"].as_u64().unwrap());

    // A cycle's object cloud to PLY: as many points as the planner saw.
    let record = rec
        .cycles()
        .unwrap()
        .into_iter()
        .find(|c| c["cycle"] == 1)
        .unwrap();
    let (e, c) = (
        record["episode"].as_u64().unwrap(),
        record["cycle"].as_u64().unwrap(),
    );
    let points = rec.cloud(e as u32, c as u32, CloudKind::Object).unwrap();
    assert_eq!(
        points.len() as u64,
        record["object_points"].as_u64().unwrap()
    );
    let ply = dir.join("object.ply");
    let (es, cs) = (e.to_string(), c.to_string());
    let out = vantage(&[
        "export",
        dir.join("recording.mcap").to_str().unwrap(),
        "--episode",
        &es,
        "--cycle",
        &cs,
        "--out",
        ply.to_str().unwrap(),
    ]);
    ok(&out);
    assert!(
        String::from_utf8_lossy(&out.stderr).contains(&format!("wrote {} points", points.len()))
    );
    assert!(!rec
        .cloud(e as u32, c as u32, CloudKind::Raw)
        .unwrap()
        .is_empty());
    // Asking for what is not there says so.
    let err = rec.cloud(99, 0, CloudKind::Object).unwrap_err().to_string();
    assert!(err.contains("no cycle 0 of episode 99"), "{err}");
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_killed_recorder_leaves_a_readable_file_and_the_run_goes_on_unchanged() {
    let dir = common::temp_dir("record-kill");
    let plain = dir.join("plain");
    lockstep(&plain, &[]);
    let killed = dir.join("killed");
    let doc = lockstep(&killed, &["--chaos", "kill=recorder,at=500ms"]);
    assert_eq!(doc["kills"], 1, "{doc}");
    assert!(doc["restarts"]["recorder"].as_u64().unwrap() >= 1, "{doc}");
    // Nothing of the loop noticed: no replays, the same episodes.
    assert_eq!(doc["reissued"], 0, "{doc}");
    let (a, b) = (journal(&plain), journal(&killed));
    for (x, y) in a.iter().zip(&b) {
        for k in ["success_after", "qualities", "made", "execution"] {
            assert_eq!(x[k], y[k], "episode {} {k}", x["index"]);
        }
    }
    // The killed recorder's file: every complete chunk, and why it stops.
    let cut = Recording::read(&killed.join("recording.mcap")).unwrap();
    assert!(
        cut.cut_short.is_some(),
        "a killed recorder's file is not finished"
    );
    cut.check().unwrap();
    assert!(!cut.messages.is_empty());
    // Each of the two files replays the episodes it holds whole, as
    // recorded, and lists the others (the one the kill cut, those in the
    // other file); a file that holds no whole episode (the kill came during
    // the first, or the last) says so.
    let mut replayed = 0;
    for (file, cut) in [("recording.mcap", true), ("recording.1.mcap", false)] {
        let rp = killed.join(format!("replay-of-{file}"));
        let path = killed.join(file);
        let out = vantage(&[
            "replay",
            path.to_str().unwrap(),
            "--json",
            "--out",
            rp.to_str().unwrap(),
        ]);
        if !out.status.success() {
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert!(
                stderr.contains("holds no whole episode"),
                "{file}: {stderr}"
            );
            continue;
        }
        let doc: Value = serde_json::from_slice(&out.stdout).unwrap();
        let replay = &doc["replay"];
        assert_eq!(replay["cut_short"].is_string(), cut, "{file}: {doc}");
        let compared = replay["compared"].as_u64().unwrap();
        let absent = replay["not_recorded"].as_array().unwrap().len() as u64;
        assert_eq!(compared + absent, 5, "{file}: {doc}");
        assert_eq!(replay["same"], replay["compared"], "{file}: {doc}");
        replayed += compared;
    }
    assert!(
        replayed >= 3,
        "the two files replayed {replayed} of 5 episodes"
    );
    // Read as one, the folder replays what either file holds whole; the
    // episode the kill split is in neither whole.
    let rp = killed.join("replay-of-folder");
    let (folder, rp) = (killed.to_str().unwrap(), rp.to_str().unwrap());
    let doc = ok(&vantage(&["replay", folder, "--json", "--out", rp]));
    assert_eq!(doc["replay"]["compared"].as_u64(), Some(replayed), "{doc}");
    assert_eq!(doc["replay"]["same"], doc["replay"]["compared"], "{doc}");
    // Its successor wrote the rest into the next free name, finished.
    let next = Recording::read(&killed.join("recording.1.mcap")).unwrap();
    assert_eq!(next.cut_short, None);
    next.check().unwrap();

    // A file with no complete chunk, and one that is no MCAP, are refused.
    let bytes = std::fs::read(killed.join("recording.1.mcap")).unwrap();
    let stub = dir.join("stub.mcap");
    std::fs::write(&stub, &bytes[..40]).unwrap();
    let err = Recording::read(&stub).unwrap_err().to_string();
    assert!(err.contains("not a readable recording"), "{err}");
    // Only the magic bytes: no message, no summary.
    std::fs::write(&stub, &bytes[..8]).unwrap();
    assert!(Recording::read(&stub).is_err());
    // One flipped byte in a chunk's records (the last byte of a middle
    // chunk: not a header, not a message index): its CRC stops the reading.
    let summary = mcap::read::Summary::read(&bytes).unwrap().unwrap();
    let chunk = &summary.chunk_indexes[summary.chunk_indexes.len() / 2];
    let at = (chunk.chunk_start_offset + chunk.chunk_length - 1) as usize;
    let mut flipped = bytes.clone();
    flipped[at] ^= 0xff;
    let damaged = dir.join("damaged.mcap");
    std::fs::write(&damaged, &flipped).unwrap();
    let read = Recording::read(&damaged).unwrap();
    let why = read.cut_short.unwrap_or_default();
    assert!(why.contains("CRC"), "{why}");
    // Export does not overwrite the recording it reads.
    let path = damaged.to_str().unwrap();
    let out = vantage(&[
        "export",
        path,
        "--episode",
        "0",
        "--cycle",
        "0",
        "--out",
        path,
    ]);
    assert!(!out.status.success());
    let said = String::from_utf8_lossy(&out.stderr);
    assert!(said.contains("the recording itself"), "{said}");
    let junk = dir.join("junk.mcap");
    std::fs::write(&junk, b"not a recording").unwrap();
    let out = vantage(&["export", junk.to_str().unwrap()]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("not an MCAP file"), "{stderr}");
    std::fs::remove_dir_all(dir).ok();
}
