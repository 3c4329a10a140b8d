//! `vantage bench idle`: CPU use of an idle dataflow (each actor blocked on its
//! input, nothing published), plus the launcher itself: seven probe sinks, or
//! the actors of a descriptor (`--launch launch/default.toml`: the six actors
//! of the closed loop with no supervisor driving them).
//! CPU time comes from /proc/PID/schedstat (nanoseconds on the CPU), read at
//! the start and the end of the window.

use std::path::Path;
use std::time::{Duration, Instant};
use vantage_runtime::descriptor;
use vantage_runtime::launcher::{LaunchOptions, Launcher};
use vantage_runtime::RunId;

const ACTORS: usize = 7;

fn cpu_ns(pid: u32) -> anyhow::Result<u64> {
    // Threads of a process each have their own schedstat; sum them all.
    let dir = format!("/proc/{pid}/task");
    let mut total = 0;
    for task in std::fs::read_dir(&dir).map_err(|e| anyhow::anyhow!("{dir}: {e}"))? {
        let path = task?.path().join("schedstat");
        if let Ok(s) = std::fs::read_to_string(&path) {
            total += s
                .split_whitespace()
                .next()
                .and_then(|v| v.parse::<u64>().ok())
                .unwrap_or(0);
        }
    }
    Ok(total)
}

pub fn run(json: bool, seconds: f64, launch: Option<&Path>) -> anyhow::Result<()> {
    let desc = match launch {
        Some(path) => descriptor::load(path, &vantage_shells::catalog())?,
        None => {
            let mut text = String::from("[run]\nready_timeout_s = 30\n");
            for i in 0..ACTORS {
                text.push_str(&format!(
                    "[actors.idle{i}]\nkind = \"cloud-sink\"\nrestart = \"never\"\n[actors.idle{i}.params]\ntopic = \"idle/in{i}\"\nreceipts = \"idle/out{i}\"\n"
                ));
            }
            descriptor::parse(Path::new("<bench idle>"), &text, &vantage_shells::catalog())?
        }
    };
    let names: Vec<String> = desc.actors.iter().map(|a| a.name.clone()).collect();
    let n = names.len();
    let exe = std::env::current_exe()?;
    let mut launcher = Launcher::start(
        desc,
        LaunchOptions {
            exe,
            run: RunId::generate(),
            extra_args: Vec::new(),
        },
    )?;
    // Let start-up work settle before measuring.
    launcher.poll(Duration::from_millis(500));
    let mut pids: Vec<u32> = names.iter().filter_map(|a| launcher.pid(a)).collect();
    if pids.len() != n {
        launcher.shutdown();
        return Err(anyhow::anyhow!("an actor died during start-up"));
    }
    pids.push(std::process::id());
    let before: Vec<u64> = pids.iter().map(|&p| cpu_ns(p)).collect::<Result<_, _>>()?;
    let start = Instant::now();
    let window = Duration::from_secs_f64(seconds.max(0.5));
    while start.elapsed() < window {
        launcher.poll(window.saturating_sub(start.elapsed()));
    }
    let after: Vec<u64> = pids.iter().map(|&p| cpu_ns(p)).collect::<Result<_, _>>()?;
    let wall = start.elapsed().as_secs_f64();
    launcher.shutdown();
    let per: Vec<f64> = before
        .iter()
        .zip(&after)
        .map(|(b, a)| (a - b) as f64 / 1e9 / wall * 100.0)
        .collect();
    let actors_pct: f64 = per[..n].iter().sum();
    let launcher_pct = per[n];
    if json {
        println!(
            "{}",
            serde_json::json!({
                "processes": n,
                "window_s": wall,
                "actors_cpu_pct_of_one_core": actors_pct,
                "launcher_cpu_pct_of_one_core": launcher_pct,
                "total_cpu_pct_of_one_core": actors_pct + launcher_pct,
            })
        );
    }
    eprintln!(
        "idle dataflow of {n} actors over {wall:.1} s: actors {actors_pct:.3}% of one core, launcher {launcher_pct:.3}%, total {:.3}%",
        actors_pct + launcher_pct
    );
    Ok(())
}
