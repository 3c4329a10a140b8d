//! The actors of a vantage dataflow. Each actor has a pure core (later issues:
//! sensor, fusion, grasp, encoder, policy, motion) and a thin shell that binds
//! it to runtime ports; this crate's [`catalog`] tells the launcher which kinds
//! exist and which parameters each accepts.

pub mod config_params;
pub mod cycle;
pub mod probe;

use vantage_runtime::descriptor::{ActorSpec, Params};
use vantage_runtime::RunId;

/// Every actor kind `vantage actor KIND` can run.
pub fn catalog() -> Vec<ActorSpec> {
    let mut all = vec![probe::source_spec(), probe::sink_spec()];
    all.extend(cycle::specs());
    all
}

/// Runs actor `kind` as this process until it stops or is signalled.
pub fn run(kind: &str, run: &RunId, name: &str, params_json: &str) -> Result<(), String> {
    let catalog = catalog();
    let spec = catalog.iter().find(|s| s.kind == kind).ok_or_else(|| {
        let kinds: Vec<&str> = catalog.iter().map(|s| s.kind).collect();
        format!("unknown actor kind `{kind}` (known: {})", kinds.join(", "))
    })?;
    let params =
        Params::from_json(spec, params_json).map_err(|e| format!("actor `{name}`: {e}"))?;
    match kind {
        "cloud-source" => probe::run_source(run, name, &params),
        "cloud-sink" => probe::run_sink(run, name, &params),
        "motion" => cycle::run_motion(run, name, &params),
        "sensor" => cycle::run_sensor(run, name, &params),
        "fusion" => cycle::run_fusion(run, name, &params),
        "grasp" => cycle::run_grasp(run, name, &params),
        "encoder" => cycle::run_encoder(run, name, &params),
        "policy" => cycle::run_policy(run, name, &params),
        _ => Err(format!(
            "actor kind `{kind}` is in the catalog but has no shell"
        )),
    }
    .map_err(|e| format!("actor `{name}` ({kind}): {e}"))
}
