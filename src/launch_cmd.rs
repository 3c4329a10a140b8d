//! `vantage launch` and `vantage cleanup`.

use std::path::Path;
use std::time::{Duration, Instant};
use vantage_runtime::launcher::{clean_leftovers, LaunchOptions, Launcher, LauncherEvent};
use vantage_runtime::RunId;

pub fn launch(
    path: Option<&Path>,
    run: Option<&str>,
    duration: Option<f64>,
    json: bool,
) -> Result<(), String> {
    // Without a file, the built-in probe descriptor.
    let desc = vantage_supervisor::PlanSource::named(path, "probe")
        .and_then(|s| s.load())
        .map_err(|e| e.to_string())?;
    let run = match run {
        Some(r) => RunId::new(r)?,
        None => RunId::generate(),
    };
    let exe =
        std::env::current_exe().map_err(|e| format!("cannot find the vantage executable: {e}"))?;
    let started = Instant::now();
    let mut launcher = Launcher::start(
        desc,
        LaunchOptions {
            exe,
            run: run.clone(),
            extra_args: Vec::new(),
        },
    )
    .map_err(|e| e.to_string())?;
    eprintln!(
        "run {run}: {} actors ready after {:.0} ms",
        launcher.descriptor().actors.len(),
        started.elapsed().as_secs_f64() * 1e3
    );
    let deadline = duration.map(|s| started + Duration::from_secs_f64(s.max(0.0)));
    let mut log = Vec::new();
    let mut failure = None;
    while !vantage_runtime::signal::termination_requested() {
        if deadline.is_some_and(|d| Instant::now() >= d) {
            break;
        }
        for event in launcher.poll(Duration::from_millis(100)) {
            eprintln!("run {run}: {event}");
            if let LauncherEvent::GaveUp { actor, reason } = &event {
                failure = Some(format!(
                    "actor `{actor}` {reason}: the dataflow was shut down"
                ));
            }
            log.push(event);
        }
        if failure.is_some() || !launcher.any_alive() {
            break;
        }
    }
    let restarts = launcher.restarts();
    launcher.shutdown();
    eprintln!(
        "run {run}: stopped after {:.1} s",
        started.elapsed().as_secs_f64()
    );
    if json {
        let doc = serde_json::json!({
            "run": run.as_str(),
            "elapsed_s": started.elapsed().as_secs_f64(),
            "restarts": restarts.iter().map(|(a, n)| (a.clone(), *n)).collect::<std::collections::BTreeMap<_, _>>(),
            "events": log.iter().map(|e| e.to_string()).collect::<Vec<_>>(),
            "failure": failure,
        });
        println!("{doc}");
    }
    match failure {
        Some(f) => Err(f),
        None => Ok(()),
    }
}

pub fn cleanup() -> Result<(), String> {
    let removed = clean_leftovers(None).map_err(|e| e.to_string())?;
    let (nodes, services) = (removed.nodes, removed.services);
    eprintln!(
        "removed {} dead node(s) and {} orphan service(s)",
        nodes.len(),
        services.len()
    );
    for s in services {
        eprintln!("  {s}");
    }
    Ok(())
}
