//! `vantage eval`: the paper's protocol (docs/method.md section 10) in process.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;
use std::time::Instant;
use vantage_experiments::{evaluate, summarize, Episode, EpisodeConfig, EvalOptions, MethodSet};
use vantage_scene::objects::{self, ObjectModel, Split};

pub struct EvalArgs<'a> {
    pub objects: Option<&'a str>,
    pub trials: usize,
    pub methods: &'a str,
    pub max_steps: usize,
    pub seed: u64,
    pub out: Option<&'a Path>,
    pub json: bool,
    pub threads: Option<usize>,
    pub policy: Option<&'a Path>,
    pub execute: bool,
    pub oracle_depth: usize,
}

/// Objects from a LIST (built-in names or mesh@scale), or the given split.
pub fn objects_or(list: Option<&str>, split: Split) -> Result<Vec<ObjectModel>, String> {
    match list {
        Some(list) => list
            .split(',')
            .map(|s| objects::resolve(s.trim()))
            .collect(),
        None => Ok(objects::library()
            .into_iter()
            .filter(|o| o.split == split)
            .collect()),
    }
}

pub fn threads(requested: Option<usize>) -> usize {
    requested.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    })
}

/// A progress bar on stderr with rate and time left (hidden when stderr is not a terminal).
pub fn progress_bar(len: usize, what: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len as u64);
    if let Ok(style) = indicatif::ProgressStyle::with_template(&format!(
        "{what} {{bar:30}} {{pos}}/{{len}} {{per_sec}} {{elapsed}} elapsed, {{eta}} left"
    )) {
        bar.set_style(style);
    }
    bar
}

pub fn run(args: EvalArgs) -> Result<(), String> {
    let objects = objects_or(args.objects, Split::Test)?;
    let methods: Vec<String> = args
        .methods
        .split(',')
        .map(|m| m.trim().to_string())
        .collect();
    let mut config = EpisodeConfig::new();
    if args.max_steps == 0 || args.max_steps > 20 {
        return Err(format!("--max-steps {}: use 1 to 20", args.max_steps));
    }
    if args.trials == 0 {
        return Err("--trials 0: use at least 1".into());
    }
    config.max_steps = args.max_steps;
    let set = MethodSet::new(&methods, args.policy, args.oracle_depth)?;
    let threads = threads(args.threads);
    let started = Instant::now();
    let bar = progress_bar(objects.len() * args.trials, "trials");
    let opts = EvalOptions {
        trials: args.trials,
        seed: args.seed,
        threads,
        execute: args.execute,
    };
    let episodes = evaluate(&objects, &set, opts, &config, &|n| {
        bar.set_position(n as u64)
    })?;
    bar.finish_and_clear();
    let elapsed = started.elapsed().as_secs_f64();

    let mut doc_methods = serde_json::Map::new();
    for m in &methods {
        let mine: Vec<&Episode> = episodes.iter().filter(|e| &e.method == m).collect();
        let mut per_object = serde_json::Map::new();
        for o in &objects {
            let eps: Vec<&Episode> = mine
                .iter()
                .copied()
                .filter(|e| e.object == o.name)
                .collect();
            per_object.insert(
                o.name.clone(),
                serde_json::to_value(summarize(&eps, config.max_steps))
                    .map_err(|e| e.to_string())?,
            );
        }
        let overall = summarize(&mine, config.max_steps);
        doc_methods.insert(
            m.clone(),
            serde_json::json!({"objects": per_object, "overall": overall}),
        );
    }
    let mut hard_rate = BTreeMap::new();
    for o in &objects {
        // Hardness depends only on the trial, so any one method's episodes tell it.
        let eps: Vec<&Episode> = episodes
            .iter()
            .filter(|e| e.object == o.name && e.method == methods[0])
            .collect();
        let rate = eps.iter().filter(|e| e.hard).count() as f64 / eps.len().max(1) as f64;
        hard_rate.insert(o.name.clone(), rate);
    }
    let doc = serde_json::json!({
        "methods": doc_methods,
        "hard_case_rate": hard_rate,
        "elapsed_s": elapsed,
        "trials": args.trials,
        "max_steps": config.max_steps,
        "seed": args.seed,
        "threads": threads,
        "execute": args.execute,
        "oracle_depth": args.oracle_depth,
    });

    eprintln!(
        "{:<18} {:<10} {:>5}  success after 1..{} moves (cumulative)  mean moves",
        "object", "method", "hard", config.max_steps
    );
    for o in &objects {
        for m in &methods {
            let s = &doc["methods"][m]["objects"][&o.name];
            let at: Vec<String> = s["success_at"]
                .as_array()
                .map(|a| {
                    a.iter()
                        .map(|v| format!("{:>5.1}%", v.as_f64().unwrap_or(0.0) * 100.0))
                        .collect()
                })
                .unwrap_or_default();
            eprintln!(
                "{:<18} {:<10} {:>5}  {}  {:>5.2}",
                o.name,
                m,
                s["hard_trials"],
                at.join(" "),
                s["mean_steps"].as_f64().unwrap_or(0.0)
            );
        }
    }
    for m in &methods {
        let s = &doc["methods"][m]["overall"];
        let at: Vec<String> = s["success_at"]
            .as_array()
            .into_iter()
            .flatten()
            .map(|v| format!("{:>5.1}%", v.as_f64().unwrap_or(0.0) * 100.0))
            .collect();
        eprintln!(
            "{:<18} {:<10} {:>5}  {}  {:>5.2}",
            "overall",
            m,
            s["hard_trials"],
            at.join(" "),
            s["mean_steps"].as_f64().unwrap_or(0.0)
        );
    }
    if methods.iter().any(|m| m == "oracle") {
        eprintln!(
            "(the oracle searches {} moves deep; its figures beyond move {} repeat move {})",
            args.oracle_depth, args.oracle_depth, args.oracle_depth
        );
    }
    if args.execute {
        for m in &methods {
            let s = &doc["methods"][m]["overall"];
            if let (Some(n), Some(r)) = (s["executed"].as_u64(), s["held_rate"].as_f64()) {
                eprintln!(
                    "executed in physics, {m}: {n} good grasps of hard trials, {:.1}% held",
                    r * 100.0
                );
            }
        }
    }
    for (o, r) in &hard_rate {
        eprintln!("hard-case rate {o}: {:.1}%", r * 100.0);
    }
    eprintln!(
        "{} episodes in {elapsed:.1} s on {threads} threads",
        episodes.len()
    );

    if let Some(dir) = args.out {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let write = |name: &str, bytes: &[u8]| {
            std::fs::write(dir.join(name), bytes)
                .map_err(|e| format!("{}: {e}", dir.join(name).display()))
        };
        write(
            "results.json",
            serde_json::to_string_pretty(&doc)
                .map_err(|e| e.to_string())?
                .as_bytes(),
        )?;
        let mut lines = Vec::new();
        for e in &episodes {
            writeln!(
                lines,
                "{}",
                serde_json::to_string(e).map_err(|e| e.to_string())?
            )
            .map_err(|e| e.to_string())?;
        }
        write("episodes.jsonl", &lines)?;
        let mut csv = String::from("object,method,hard_trials");
        for k in 1..=config.max_steps {
            csv.push_str(&format!(",success_at_{k}"));
        }
        csv.push_str(",mean_steps\n");
        for o in &objects {
            for m in &methods {
                let s = &doc["methods"][m]["objects"][&o.name];
                csv.push_str(&format!("{},{},{}", o.name, m, s["hard_trials"]));
                for v in s["success_at"].as_array().into_iter().flatten() {
                    csv.push_str(&format!(",{:.4}", v.as_f64().unwrap_or(0.0)));
                }
                csv.push_str(&format!(
                    ",{:.3}\n",
                    s["mean_steps"].as_f64().unwrap_or(0.0)
                ));
            }
        }
        write("results.csv", csv.as_bytes())?;
        let names: Vec<String> = objects.iter().map(|o| o.name.clone()).collect();
        write(
            "success_after_max_steps.svg",
            crate::figures::success_bars(&doc, &names, &methods)?.as_bytes(),
        )?;
        write(
            "success_vs_moves.svg",
            crate::figures::success_curves(&doc, &names, &methods, config.max_steps)?.as_bytes(),
        )?;
        eprintln!(
            "wrote results.json, episodes.jsonl, results.csv, success_after_max_steps.svg and success_vs_moves.svg to {}",
            dir.display()
        );
    }
    if args.json {
        println!("{doc}");
    }
    Ok(())
}
