//! Sharded experiments: `eval` and `gen-data` split with `--shard I/N` (or a
//! scheduler's environment) and put back together by `vantage merge`.

use crate::common;
use std::path::Path;
use std::process::{Command, Output};

fn run(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut cmd = Command::new(common::EXE);
    cmd.args(args);
    for (k, v) in env {
        cmd.env(k, v);
    }
    // The test's own environment must not shard the runs it compares.
    for k in [
        "JOB_COMPLETION_INDEX",
        "JOB_COMPLETIONS",
        "SLURM_ARRAY_TASK_ID",
        "SLURM_ARRAY_TASK_COUNT",
    ] {
        if !env.iter().any(|(name, _)| *name == k) {
            cmd.env_remove(k);
        }
    }
    common::output_within(&mut cmd, common::LIMIT)
}

fn ok(out: &Output) -> String {
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(out.status.success(), "{err}");
    err
}

fn failed(out: &Output) -> String {
    assert!(!out.status.success(), "expected a failure");
    String::from_utf8_lossy(&out.stderr).to_string()
}

/// results.json without what differs between equal runs.
fn figures(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("results.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    for k in ["elapsed_s", "threads"] {
        v.as_object_mut().unwrap().remove(k);
    }
    v
}

#[test]
fn three_eval_shards_merge_into_the_unsharded_evaluation() {
    let dir = common::temp_dir("shard-eval");
    let objects = format!("drill,{},glass", common::big_box(&dir).display());
    let at = |name: &str| dir.join(name).display().to_string();
    let eval = |out: &str, extra: &[&str], env: &[(&str, &str)]| {
        let mut args = vec![
            "eval",
            "--objects",
            &objects,
            "--trials",
            "4",
            "--methods",
            "policy,random",
            "--execute",
            "--seed",
            "5",
            "--out",
            out,
        ];
        args.extend_from_slice(extra);
        run(&args, env)
    };
    ok(&eval(&at("whole"), &[], &[]));
    // Shard 0 from the flag, 1 from a Kubernetes Indexed Job's
    // variables, 2 from a Slurm array counted from 1.
    ok(&eval(&at("s0"), &["--shard", "0/3", "--threads", "1"], &[]));
    let k8s = [("JOB_COMPLETION_INDEX", "1"), ("JOB_COMPLETIONS", "3")];
    let said = ok(&eval(&at("s1"), &[], &k8s));
    assert!(
        said.contains("shard 1/3, from the scheduler's environment"),
        "{said}"
    );
    let slurm = [
        ("SLURM_ARRAY_TASK_ID", "3"),
        ("SLURM_ARRAY_TASK_COUNT", "3"),
        ("SLURM_ARRAY_TASK_MIN", "1"),
    ];
    ok(&eval(&at("s2"), &[], &slurm));

    let merged = run(
        &[
            "merge",
            &at("s2"),
            &at("s0"),
            &at("s1"),
            "--out",
            &at("merged"),
            "--json",
        ],
        &[],
    );
    ok(&merged);
    let whole = figures(&dir.join("whole"));
    assert!(!whole["given_up"].as_array().unwrap().is_empty(), "{whole}");
    assert!(
        whole["methods"]["policy"]["overall"]["executed"]
            .as_u64()
            .unwrap()
            > 0
    );
    assert_eq!(figures(&dir.join("merged")), whole);
    let stdout: serde_json::Value = serde_json::from_slice(&merged.stdout).unwrap();
    assert_eq!(stdout["trials"], 4);
    assert!(stdout.get("shard").is_none(), "{stdout}");
    let journal = |d: &str| std::fs::read_to_string(dir.join(d).join("episodes.jsonl")).unwrap();
    assert_eq!(journal("merged"), journal("whole"));
    // The shards really split the work: each holds a third of the episodes.
    let lines = |d: &str| journal(d).lines().count();
    assert_eq!(lines("s0") + lines("s1") + lines("s2"), lines("whole"));
    assert!(lines("s0") > 0 && lines("s0") < lines("whole"));

    // What cannot be merged is refused, naming the shard.
    let says = failed(&run(&["merge", &at("s0"), &at("s1")], &[]));
    assert!(says.contains("shards [2] of 3 are missing"), "{says}");
    let says = failed(&run(&["merge", &at("s0"), &at("s1"), &at("whole")], &[]));
    assert!(says.contains("whole: not a shard's result"), "{says}");
    ok(&eval(
        &at("other"),
        &["--shard", "2/3", "--max-steps", "4"],
        &[],
    ));
    let says = failed(&run(&["merge", &at("s0"), &at("s1"), &at("other")], &[]));
    assert!(
        says.contains("`max_steps` is 4") && says.contains("other"),
        "{says}"
    );
    // A shard of a mesh scaled otherwise is another object.
    let scaled = format!("drill,{}@1.5,glass", common::big_box(&dir).display());
    let mut args = vec!["eval", "--objects", &scaled, "--trials", "4"];
    let other_mesh = at("scaled");
    args.extend(["--methods", "policy,random", "--execute", "--seed", "5"]);
    args.extend(["--shard", "2/3", "--out", &other_mesh]);
    ok(&run(&args, &[]));
    let says = failed(&run(&["merge", &at("s0"), &at("s1"), &other_mesh], &[]));
    assert!(says.contains("`objects' identities`"), "{says}");
    // An episode edited after its results.json was written.
    let edited = journal("s2").replacen("\"hard\":true", "\"hard\":false", 1);
    std::fs::write(dir.join("s2").join("episodes.jsonl"), &edited).unwrap();
    let says = failed(&run(&["merge", &at("s0"), &at("s1"), &at("s2")], &[]));
    assert!(
        says.contains("its figures are not the ones its episodes.jsonl gives"),
        "{says}"
    );
    // A shard cut short (killed before its last trial) is refused.
    let cut = journal("s1");
    let kept: Vec<&str> = cut.lines().collect();
    std::fs::write(
        dir.join("s1").join("episodes.jsonl"),
        kept[..kept.len() - 1].join("\n"),
    )
    .unwrap();
    let says = failed(&run(&["merge", &at("s0"), &at("s1"), &at("s2")], &[]));
    assert!(
        says.contains("did not finish") && says.contains("s1"),
        "{says}"
    );
    let says = failed(&run(&["eval", "--shard", "3/3", "--trials", "1"], &[]));
    assert!(
        says.contains("--shard: shard 3 of 3 is out of range"),
        "{says}"
    );
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn three_gen_data_shards_merge_into_the_unsharded_file_byte_for_byte() {
    let dir = common::temp_dir("shard-data");
    let at = |name: &str| dir.join(name).display().to_string();
    let gen = |out: &str, extra: &[&str]| {
        let mut args = vec!["gen-data", "--per-object", "4", "--seed", "2", "--out", out];
        args.extend_from_slice(extra);
        run(&args, &[])
    };
    ok(&gen(&at("whole.ds"), &[]));
    for i in 0..3 {
        let shard = format!("{i}/3");
        ok(&gen(
            &at(&format!("s{i}.ds")),
            &["--shard", &shard, "--threads", "1"],
        ));
    }
    let parts = [at("s1.ds"), at("s2.ds"), at("s0.ds")];
    let mut args = vec!["merge"];
    args.extend(parts.iter().map(String::as_str));
    let out = at("merged.ds");
    args.extend(["--out", &out]);
    ok(&run(&args, &[]));
    let bytes = |name: &str| std::fs::read(dir.join(name)).unwrap();
    assert!(
        bytes("merged.ds") == bytes("whole.ds"),
        "the merge differs from the whole run"
    );
    assert!(bytes("s0.ds").len() < bytes("whole.ds").len());
    // The merge never writes over a shard: by its name, nor by a hard
    // link's, and the shard is left as it was.
    std::fs::hard_link(dir.join("s1.ds"), dir.join("link.ds")).unwrap();
    for target in ["s0.ds", "link.ds"] {
        let (a, b, c, out) = (at("s0.ds"), at("s1.ds"), at("s2.ds"), at(target));
        let says = failed(&run(&["merge", &a, &b, &c, "--out", &out], &[]));
        assert!(
            says.contains("that is one of the shards"),
            "{target}: {says}"
        );
    }
    assert!(bytes("link.ds").len() < bytes("whole.ds").len());
    std::fs::remove_dir_all(dir).ok();
}

/// A fenced block of docs/cluster.md: the first one opened with `fence`.
fn doc_block(fence: &str) -> String {
    let doc =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/cluster.md")).unwrap();
    let start = doc
        .find(fence)
        .unwrap_or_else(|| panic!("no {fence} block"))
        + fence.len();
    let end = start + doc[start..].find("\n```").unwrap();
    doc[start..end].to_string()
}

/// docs/cluster.md's Kubernetes command and Slurm script, run as their
/// scheduler runs them (its variables set, `vantage` on the PATH), on a
/// small workload: the shards they write merge into the unsharded result.
#[test]
fn the_cluster_scripts_in_the_docs_write_shards_that_merge() {
    let dir = common::temp_dir("shard-docs");
    let bin = Path::new(common::EXE)
        .parent()
        .unwrap()
        .display()
        .to_string();
    let path = format!("{bin}:{}", std::env::var("PATH").unwrap_or_default());
    let small = "--trials 2 --objects glass,drill --methods random";
    let full = "--trials 200 --execute";
    let yaml = doc_block("```yaml");
    // The container's shell script: the block under `args: - |`, dedented.
    let script: Vec<&str> = yaml
        .lines()
        .skip_while(|l| !l.trim_end().ends_with("- |"))
        .skip(1)
        .take_while(|l| l.starts_with("              "))
        .map(|l| &l[14..])
        .collect();
    let k8s = script
        .join("\n")
        .replace("/results", &dir.join("k8s").display().to_string());
    assert!(k8s.contains(full), "{k8s}");
    let k8s = k8s.replace(full, small);
    std::fs::create_dir_all(dir.join("k8s/eval")).unwrap();
    let slurm = doc_block("```bash").replace(full, small);
    for i in 0..3 {
        let index = i.to_string();
        let mut cmd = Command::new("/bin/sh");
        cmd.args(["-c", &k8s])
            .env("PATH", &path)
            .env("JOB_COMPLETION_INDEX", &index)
            .env("JOB_COMPLETIONS", "3");
        let out = common::output_within(&mut cmd, common::LIMIT);
        ok(&out);
        let mut cmd = Command::new("bash");
        cmd.args(["-c", &slurm])
            .current_dir(&dir)
            .env("PATH", &path)
            .env("SLURM_ARRAY_JOB_ID", "77")
            .env("SLURM_ARRAY_TASK_ID", &index)
            .env("SLURM_ARRAY_TASK_COUNT", "3")
            .env("SLURM_ARRAY_TASK_MIN", "0");
        let out = common::output_within(&mut cmd, common::LIMIT);
        ok(&out);
    }
    let whole = dir.join("whole").display().to_string();
    let mut args = vec![
        "eval",
        "--trials",
        "2",
        "--objects",
        "glass,drill",
        "--methods",
        "random",
    ];
    args.extend(["--out", &whole]);
    ok(&run(&args, &[]));
    for shards in ["k8s/eval", "results/eval-77"] {
        let merged = dir.join(format!("{shards}/merged"));
        let mut cmd = Command::new("bash");
        cmd.args([
            "-c",
            &format!(
                "vantage merge {}/shard-* --out {}",
                dir.join(shards).display(),
                merged.display()
            ),
        ])
        .env("PATH", &path);
        ok(&common::output_within(&mut cmd, common::LIMIT));
        assert_eq!(figures(&merged), figures(&dir.join("whole")), "{shards}");
    }
    std::fs::remove_dir_all(dir).ok();
}
