//! `vantage gen-data` and `vantage train` as a user runs them: the dataset
//! does not depend on the thread count, training is reproducible, the
//! policy drives `vantage eval`, and damaged inputs give clear errors.

use crate::common;

use std::path::Path;
use std::process::{Command, Output};

fn vantage(args: &[&str], paths: &[&Path]) -> Output {
    let mut c = Command::new(common::EXE);
    c.args(args);
    for p in paths {
        c.arg(p);
    }
    common::output_within(&mut c, common::LIMIT)
}

/// `train --data D... --out OUT`, which must refuse: what it said.
fn train_refuses(data: &[&Path], out: &Path) -> String {
    let mut paths = Vec::new();
    for (k, d) in data.iter().enumerate() {
        if k > 0 {
            paths.push(Path::new("--data"));
        }
        paths.push(*d);
    }
    paths.extend([Path::new("--out"), out]);
    let run = vantage(&["train", "--data"], &paths);
    assert!(!run.status.success(), "train accepted {data:?}");
    String::from_utf8_lossy(&run.stderr).into_owned()
}

fn ok_out(out: &Output) -> Vec<u8> {
    ok(out);
    out.stdout.clone()
}

fn ok(out: &Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn gen_data_then_train_is_reproducible_and_the_policy_drives_eval() {
    let dir = common::temp_dir("learn");
    let gen = |threads: &str, file: &Path| {
        // No random walks: each direction is judged by its first step only
        // (keeps the test short; the walks are covered in the engine's tests).
        let out = vantage(
            &[
                "gen-data",
                "--objects",
                "square_prism,bowl",
                "--per-object",
                "5",
                "--random-searches",
                "0",
                "--seed",
                "4",
                "--threads",
                threads,
                "--out",
            ],
            &[file],
        );
        ok(&out);
        String::from_utf8_lossy(&out.stderr).to_string()
    };
    let (a, b) = (dir.join("a.vds"), dir.join("b.vds"));
    let log = gen("1", &a);
    assert!(log.contains("10 samples"), "{log}");
    gen("2", &b);
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());

    let (p, q) = (dir.join("p.json"), dir.join("q.json"));
    let out = vantage(&["train", "--json", "--data"], &[&a]);
    assert!(!out.status.success(), "no --out");
    let train = |policy: &Path| {
        let out = vantage(
            &["train", "--json", "--seed", "1", "--data"],
            &[&a, Path::new("--out"), policy],
        );
        ok(&out);
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let report = train(&p);
    assert_eq!(report["samples"], 10);
    assert!(report["cv_accuracy"].as_f64().is_some());
    train(&q);
    assert_eq!(std::fs::read(&p).unwrap(), std::fs::read(&q).unwrap());
    // Beyond the paper: cost regression instead of the classifier.
    let r = dir.join("r.json");
    let out = vantage(
        &["train", "--regress", "--json", "--data"],
        &[&a, Path::new("--out"), &r],
    );
    let v: serde_json::Value = serde_json::from_slice(&ok_out(&out)).unwrap();
    assert_eq!(v["objective"], "regress");
    // The regression's state has the gains by default (60 numbers, a gain
    // weight); the classifier's has not, and refuses them by name.
    let file = |policy: &Path| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(policy).unwrap()).unwrap()
    };
    let (rf, pf) = (file(&r), file(&p));
    assert_eq!(
        (&rf["haf"]["gains"], &rf["input_dims"]),
        (&true.into(), &60.into())
    );
    assert!(
        rf["gain_weight"].as_f64().is_some_and(f64::is_finite),
        "{rf}"
    );
    assert_eq!(
        (&pf["haf"]["gains"], &pf["input_dims"]),
        (&false.into(), &52.into())
    );
    let out = vantage(
        &["train", "--gains", "true", "--data"],
        &[&a, Path::new("--out"), &dir.join("g.json")],
    );
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && e.contains("--regress"), "{e}");
    // Beyond the paper: regression trees on the whole state (version 2),
    // the same file from the same data and seed; they need the costs.
    let forest_with = |min_leaf: &str, out: &Path, extra: &[&str]| {
        let mut args = vec!["train", "--regress", "--forest", "--min-leaf", min_leaf];
        args.extend_from_slice(extra);
        args.push("--data");
        vantage(&args, &[&a, Path::new("--out"), out])
    };
    let forest = |out: &Path, extra: &[&str]| forest_with("2", out, extra);
    let (f, f2) = (dir.join("f.json"), dir.join("f2.json"));
    ok(&forest(&f, &[]));
    ok(&forest(&f2, &[]));
    assert_eq!(std::fs::read(&f).unwrap(), std::fs::read(&f2).unwrap());
    let ff = file(&f);
    assert_eq!(ff["version"], 2);
    assert_eq!(ff["forest"]["trees"].as_array().map(Vec::len), Some(50));
    assert_eq!(rf["version"], 1);
    // --mirror fits on each sample and its mirror image: twice the samples,
    // a different policy, and a note that cross-validation is optimistic.
    let m = dir.join("m.json");
    let out = forest(&m, &["--mirror", "--json"]);
    let e = String::from_utf8_lossy(&out.stderr);
    let v: serde_json::Value = serde_json::from_slice(&ok_out(&out)).unwrap();
    assert_eq!(
        (&v["samples"], &v["mirrored"]),
        (&20.into(), &true.into()),
        "{e}"
    );
    assert!(e.contains("10 samples and their mirror images"), "{e}");
    assert_ne!(std::fs::read(&m).unwrap(), std::fs::read(&f).unwrap());
    assert_eq!(
        file(&f)["report"].get("mirrored"),
        None,
        "left out when false"
    );
    // --cost-cap counts moves up to it (other weights and trees, and the
    // report says so); 1, or the move limit itself, would cap nothing useful.
    let c = dir.join("c.json");
    let out = forest(&c, &["--cost-cap", "2", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&ok_out(&out)).unwrap();
    assert_eq!(v["cost_cap"], 2);
    let (cf, ff) = (file(&c), file(&f));
    assert_ne!(cf["weights"], ff["weights"]);
    assert_ne!(cf["forest"], ff["forest"]);
    assert_eq!(file(&f)["report"].get("cost_cap"), None);
    for cap in ["1", "5"] {
        let e = String::from_utf8_lossy(&forest(&c, &["--cost-cap", cap]).stderr).into_owned();
        assert!(
            e.contains("use 2 to 4 (below the datasets' move limit"),
            "{e}"
        );
    }
    // Leaves of 6: no split in 10 samples, but there is one in 20.
    let t = dir.join("t.json");
    let out = forest_with("6", &t, &[]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("no node can split"));
    let out = forest_with("6", &t, &["--mirror"]);
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success() && !e.contains("no node can split"),
        "{e}"
    );
    // The policy is never written over the dataset it is fitted on.
    let e = train_refuses(&[&a], &a);
    assert!(e.contains("that is the dataset"), "{e}");
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    let out = forest(&dir.join("t.json"), &["--trees", "0"]);
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && e.contains("use 1 to 1000 trees"),
        "{e}"
    );
    let out = vantage(
        &["train", "--forest", "--data"],
        &[&a, Path::new("--out"), &dir.join("t.json")],
    );
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && e.contains("add --regress"), "{e}");
    // The trees' options without --forest would be silently unused.
    let out = vantage(
        &["train", "--regress", "--trees", "7", "--data"],
        &[&a, Path::new("--out"), &dir.join("t.json")],
    );
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && e.contains("--forest"), "{e}");
    // The state's frame: the policy file says which it was fitted on (the
    // camera's by default), and eval encodes the policy's states so.
    let w = dir.join("w.json");
    let out = vantage(
        &["train", "--frame", "world", "--seed", "1", "--data"],
        &[&a, Path::new("--out"), &w],
    );
    ok(&out);
    let frame = |policy: &Path| {
        let file: serde_json::Value =
            serde_json::from_slice(&std::fs::read(policy).unwrap()).unwrap();
        file["haf"]["frame"].clone()
    };
    assert_eq!((frame(&w), frame(&p)), ("world".into(), "camera".into()));
    assert_ne!(std::fs::read(&w).unwrap(), std::fs::read(&p).unwrap());
    let out = vantage(
        &["train", "--frame", "camra", "--data"],
        &[&a, Path::new("--out"), &w],
    );
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && e.contains("camra") && e.contains("camera"),
        "{e}"
    );

    for policy in [&p, &w, &r, &f] {
        let out = vantage(
            &[
                "eval",
                "--objects",
                "glass",
                "--trials",
                "2",
                "--methods",
                "policy,infogain",
                "--json",
                "--policy",
            ],
            &[policy.as_path()],
        );
        let v: serde_json::Value = serde_json::from_slice(&ok_out(&out)).unwrap();
        assert!(v["methods"]["policy"]["objects"]["glass"]["success_at"].is_array());
    }

    // A dataset torn in its last sample (a killed gen-data) keeps the whole
    // samples before it; a damaged one, and a missing policy, name the file
    // and what is wrong.
    let bytes = std::fs::read(&a).unwrap();
    let cut = dir.join("cut.vds");
    std::fs::write(&cut, &bytes[..bytes.len() - 7]).unwrap();
    let out = vantage(
        &["train", "--json", "--data"],
        &[&cut, Path::new("--out"), &dir.join("x.json")],
    );
    ok(&out);
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(
        e.matches("cut.vds").count() == 1
            && e.contains("ignoring the torn last sample")
            && e.contains("sample 9"),
        "{e}"
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["samples"], 9);
    // Training on a damaged copy of `a` fails; what it said.
    let bad = dir.join("bad.vds");
    let refused = |damaged: &[u8]| {
        std::fs::write(&bad, damaged).unwrap();
        train_refuses(&[&bad], &dir.join("x.json"))
    };
    let mut damaged = bytes.clone();
    damaged[3] ^= 0xff;
    let e = refused(&damaged);
    assert!(
        e.contains("bad.vds") && e.contains("not a vantage dataset"),
        "{e}"
    );
    // A damaged point count mid-file reads past the end like a torn last
    // sample, but the samples after it show it is damage: refused, by sample.
    let second = find(&bytes[30..], b"{\"object\":").map(|i| i + 30);
    let second = second.and_then(|i| find(&bytes[i + 1..], b"{\"object\":").map(|j| i + 1 + j));
    let record = second.expect("a second sample");
    let len = u32::from_le_bytes(bytes[record - 4..record].try_into().unwrap()) as usize;
    let mut damaged = bytes.clone();
    // Plausible for a cloud (MAX_POINTS is 20 million), beyond the file.
    let past_the_end = (bytes.len() / 12 + 1) as u32;
    damaged[record + len..record + len + 4].copy_from_slice(&past_the_end.to_le_bytes());
    let e = refused(&damaged);
    assert!(
        e.contains("a length in sample 1") && e.contains("1 whole samples"),
        "{e}"
    );
    // An unexplored point count lowered by one ends sample 0 a point early:
    // sample 1's record is then misread, and the message says that sample 0
    // may be the damaged one.
    let first = find(&bytes[30..], b"{\"object\":").unwrap() + 30;
    let len = u32::from_le_bytes(bytes[first - 4..first].try_into().unwrap()) as usize;
    let u32_at = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
    let unexplored = first + len + 4 + 12 * u32_at(first + len) as usize;
    let mut damaged = bytes.clone();
    let fewer = u32_at(unexplored)
        .checked_sub(1)
        .expect("unexplored points");
    damaged[unexplored..unexplored + 4].copy_from_slice(&fewer.to_le_bytes());
    let e = refused(&damaged);
    assert!(e.contains("a point count in sample 0 is damaged"), "{e}");
    // A step count the labelling cannot give is refused, by sample and field.
    let at = find(&bytes, b"\"steps\":[").expect("a sample's steps") + 9;
    let mut damaged = bytes.clone();
    damaged[at] = b'9';
    let e = refused(&damaged);
    assert!(
        e.contains("sample 0: field `steps[0]` is 9, outside 1 to 5"),
        "{e}"
    );
    // Several datasets are fitted together, in the order given; a copy of
    // one under another name, and one fused at another voxel size, are
    // refused by name and field.
    let c = dir.join("c.vds");
    ok(&vantage(
        &[
            "gen-data",
            "--objects",
            "square_prism",
            "--per-object",
            "5",
            "--random-searches",
            "0",
            "--seed",
            "5",
            "--out",
        ],
        &[&c],
    ));
    let two = dir.join("two.json");
    let out = vantage(
        &["train", "--regress", "--json", "--data"],
        &[&a, Path::new("--data"), &c, Path::new("--out"), &two],
    );
    let v: serde_json::Value = serde_json::from_slice(&ok_out(&out)).unwrap();
    assert_eq!(v["samples"], 15);
    let e = train_refuses(&[&a, &b], &two);
    assert!(
        e.contains("b.vds: sample 0 is the scene of sample 0 of") && e.contains("count double"),
        "{e}"
    );
    let e = train_refuses(&[&a, &a], &two);
    assert!(e.contains("given twice"), "{e}");
    let voxel = b"\"voxel_size_m\":0.0075";
    let at = find(&bytes, voxel).expect("the header's voxel size") + voxel.len() - 1;
    let mut other = bytes.clone();
    other[at] = b'4';
    let four = dir.join("four.vds");
    std::fs::write(&four, &other).unwrap();
    let e = train_refuses(&[&a, &four], &two);
    assert!(
        e.contains("four.vds") && e.contains("voxel_size_m is 0.0074"),
        "{e}"
    );
    // Alone, a voxel size of 0 is refused in the header.
    other[at - 5..at + 1].copy_from_slice(b"0.0000");
    let e = refused(&other);
    assert!(e.contains("the header: field `voxel_size_m` is 0"), "{e}");
    // A hard link to the dataset is the dataset.
    let link = dir.join("link.vds");
    std::fs::hard_link(&b, &link).unwrap();
    let e = train_refuses(&[&b], &link);
    assert!(e.contains("that is the dataset"), "{e}");
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    // An --out that cannot be written fails before the fit, not after it.
    let nowhere = dir.join("missing").join("p.json");
    let e = train_refuses(&[&b], &nowhere);
    assert!(e.contains("p.json") && !e.contains("samples of"), "{e}");
    let out = vantage(
        &["eval", "--trials", "1", "--methods", "policy", "--policy"],
        &[&dir.join("none.json")],
    );
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("none.json"));
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn every_training_shape_in_policies_loads_and_labels() {
    // The shipped policy's reproduction (docs/results.md) labels these
    // meshes: each must load, settle and give a sample.
    let dir = common::temp_dir("shapes");
    let shapes: Vec<String> = std::fs::read_dir("policies/shapes")
        .unwrap()
        .map(|e| e.unwrap().path().display().to_string())
        .filter(|p| p.ends_with(".obj"))
        .collect();
    assert_eq!(shapes.len(), 8, "{shapes:?}");
    let file = dir.join("shapes.vds");
    let list = shapes.join(",");
    let out = vantage(
        &[
            "gen-data",
            "--objects",
            &list,
            "--per-object",
            "1",
            "--random-searches",
            "0",
            "--out",
        ],
        &[&file],
    );
    ok(&out);
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(log.contains("8 samples"), "{log}");
    std::fs::remove_dir_all(dir).ok();
}

/// Where `needle` first occurs in `hay`.
fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}
