//! `vantage eval`: the paper's protocol (METHOD.md section 10) in process.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;
use std::time::Instant;
use vantage_engine::{evaluate, summarize, EngineConfig, Episode};
use vantage_world::objects::{self, Split};

pub struct EvalArgs<'a> {
    pub objects: Option<&'a str>,
    pub trials: usize,
    pub methods: &'a str,
    pub max_steps: usize,
    pub seed: u64,
    pub out: Option<&'a Path>,
    pub json: bool,
    pub threads: Option<usize>,
}

pub fn run(args: EvalArgs) -> Result<(), String> {
    let objects = match args.objects {
        Some(list) => list
            .split(',')
            .map(|s| objects::resolve(s.trim()))
            .collect::<Result<Vec<_>, _>>()?,
        None => objects::library()
            .into_iter()
            .filter(|o| o.split == Split::Test)
            .collect(),
    };
    let methods: Vec<String> = args
        .methods
        .split(',')
        .map(|m| m.trim().to_string())
        .collect();
    let mut config = EngineConfig::new();
    if args.max_steps == 0 || args.max_steps > 20 {
        return Err(format!("--max-steps {}: use 1 to 20", args.max_steps));
    }
    config.max_steps = args.max_steps;
    let threads = args.threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let started = Instant::now();
    let episodes = evaluate(&objects, &methods, args.trials, args.seed, threads, &config)?;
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
            serde_json::json!({"objects": per_object, "overall": {"success_at": overall.success_at, "hard_trials": overall.hard_trials, "mean_steps": overall.mean_steps}}),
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
        eprintln!(
            "wrote results.json, episodes.jsonl and results.csv to {}",
            dir.display()
        );
    }
    if args.json {
        println!("{doc}");
    }
    Ok(())
}
