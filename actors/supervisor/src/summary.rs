//! The typed run summary: `vantage run --json`, summary.json and `vantage
//! bench cycle` all serialise this one type.

use std::collections::BTreeMap;
use vantage_runtime::latency::Summary;

/// Quantiles of one stage, milliseconds.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StageStats {
    /// Samples.
    pub count: u64,
    /// Median.
    pub p50: f64,
    /// 90th percentile.
    pub p90: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest.
    pub max: f64,
}

impl From<&Summary> for StageStats {
    fn from(s: &Summary) -> Self {
        StageStats {
            count: s.count,
            p50: s.p50,
            p90: s.p90,
            p99: s.p99,
            max: s.max,
        }
    }
}

/// What a run did.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunSummary {
    /// Episodes finished (including those of earlier attempts at the run).
    pub episodes: usize,
    /// Episodes that ended with a good grasp.
    pub succeeded: usize,
    /// Episodes whose initial view had no good grasp.
    pub hard: usize,
    /// Hard episodes that ended with a good grasp.
    pub hard_succeeded: usize,
    /// Episodes ended by a deterministic failure (no table plane, no object).
    pub failed: usize,
    /// Episodes whose found grasp was executed.
    pub executed: usize,
    /// Executed episodes in which a grasp held.
    pub held: usize,
    /// `held` over `executed`; None when nothing was executed.
    pub held_rate: Option<f64>,
    /// Hard episodes whose grasp was executed, and of those how many held
    /// (the figures `vantage eval --execute` reports).
    pub hard_executed: usize,
    /// Hard executed episodes in which a grasp held.
    pub hard_held: usize,
    /// Planned episodes not finished.
    pub lost: usize,
    /// Restarts per actor.
    pub restarts: BTreeMap<String, u32>,
    /// Per stage (motion, render, fusion, ..., recovery), milliseconds.
    pub latency_ms: BTreeMap<String, StageStats>,
    /// The cycle, capture to direction; None when no cycle had a move.
    pub cycle_ms: Option<StageStats>,
    /// Cycles over the 33 ms frame.
    pub overruns: usize,
    /// Requests sent again.
    pub reissued: usize,
    /// Corrupt clouds rejected.
    pub rejected: usize,
    /// SIGKILLs sent by the chaos schedule.
    pub kills: usize,
    /// The run's id.
    pub run: String,
    /// realtime or lockstep.
    pub clock: String,
    /// How directions were chosen.
    pub method: String,
    /// The run folder.
    pub out: String,
    /// Wall-clock time of the run.
    pub elapsed_s: f64,
    /// Why the run stopped before its plan was done (an episode or an
    /// actor given up on, a signal); absent for a run that got to its end.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stopped: Option<String>,
}

/// `vantage bench cycle`'s figures, taken from a run's summary.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CycleBench {
    /// The cycle, capture to direction.
    pub cycle_ms: Option<StageStats>,
    /// The time from a death to the first answer after the restart.
    pub recovery_ms: Option<StageStats>,
    /// Every stage.
    pub stages_ms: BTreeMap<String, StageStats>,
    /// Image size.
    pub resolution: [u32; 2],
    /// realtime or lockstep.
    pub clock: String,
    /// Cycles over the 33 ms frame.
    pub overruns: usize,
    /// Restarts per actor.
    pub restarts: BTreeMap<String, u32>,
    /// Episodes run.
    pub episodes: usize,
}

impl CycleBench {
    /// The benchmark's view of a run.
    pub fn from_run(s: &RunSummary, resolution: [u32; 2]) -> Self {
        CycleBench {
            cycle_ms: s.cycle_ms,
            recovery_ms: s.latency_ms.get("recovery").copied(),
            stages_ms: s.latency_ms.clone(),
            resolution,
            clock: s.clock.clone(),
            overruns: s.overruns,
            restarts: s.restarts.clone(),
            episodes: s.episodes,
        }
    }
}
