//! Executing an episode's grasp in physics: plan the grasp most likely to
//! hold from the last view's fused cloud, execute it with the arm, and when
//! it fails re-plan from the current view, looking again when the failed
//! attempt moved the object.

use crate::{Ending, EpisodeConfig, ExperimentError, Explorer, Trial};
use serde::{Deserialize, Serialize};
use vantage_episode::execution::{attempts_spent, object_moved, spent_why};
use vantage_perception::grasp::{plan, plan_unchecked, same_contacts, PlannedGrasp};
use vantage_perception::Grasp;
use vantage_perception::P3;
use vantage_physics::Failure;

/// One executed grasp.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Attempt {
    /// Why it did not hold; absent when it held.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub failure: Option<Failure>,
    /// What happened, in words.
    pub reason: String,
    /// The planner's margin for it (1 or more: it expected a hold). For the
    /// found grasp, executed although no grasp had a clear approach, the
    /// margin of its grip alone.
    pub margin: f32,
    /// Whether the view was looked at again before planning it (the object had moved).
    pub looked_again: bool,
    /// Simulated seconds the grasp took, from the view to the judgement
    /// (the recovery after a failure not included).
    #[serde(default)]
    pub duration_s: f64,
}

/// What executing an episode's grasp gave.
#[derive(Debug, Clone, PartialEq)]
pub struct Execution {
    /// Whether a grasp held.
    pub held: bool,
    /// Every grasp executed, in order.
    pub attempts: Vec<Attempt>,
    /// Why execution stopped without a hold, when no attempt was left to make.
    pub stopped: Option<String>,
}

fn near_failed(p: &PlannedGrasp, failed: &[[P3; 2]]) -> bool {
    failed.iter().any(|f| same_contacts(&p.grasp.contacts, f))
}

/// The grasps worth executing on `fused`, most likely to hold first (none
/// when no pair passes).
pub fn plans_on(
    fused: &vantage_perception::FusionOutput,
    config: &EpisodeConfig,
) -> Vec<PlannedGrasp> {
    plan(fused, &config.grasp, &config.grasp.hold).unwrap_or_default()
}

/// The grip margin of the found grasp `g` on `fused`, its approach unchecked.
pub fn unchecked_margin(
    g: &Grasp,
    fused: &vantage_perception::FusionOutput,
    config: &EpisodeConfig,
) -> f64 {
    plan_unchecked(g, fused, &config.grasp, &config.grasp.hold).margin() as f64
}

/// The next grasp to try: the best plan not near a failed one; with no plan
/// at all, the first attempt executes the grasp the episode found, as the
/// paper's protocol would.
fn choose(
    plans: &[PlannedGrasp],
    found: Option<&Grasp>,
    failed: &[[P3; 2]],
    fused: &vantage_perception::FusionOutput,
    config: &EpisodeConfig,
) -> Option<PlannedGrasp> {
    let best = plans.iter().find(|p| !near_failed(p, failed)).cloned();
    match (best, failed.is_empty(), found) {
        (Some(c), _, _) => Some(c),
        (None, true, Some(g)) => Some(plan_unchecked(g, fused, &config.grasp, &config.grasp.hold)),
        _ => None,
    }
}

/// After a failed attempt: let go, back to the view (kinematically, as every
/// move of the in-process loop), wait for the object to rest, and when it
/// moved, look again from the view with fusion started afresh. Returns
/// whether it looked again, or why the next attempt cannot be made.
fn recover(
    trial: &mut Trial,
    ex: &mut Explorer,
    fused: &mut vantage_perception::FusionOutput,
    before: &nalgebra::Isometry3<f64>,
    config: &EpisodeConfig,
) -> Result<Result<bool, String>, ExperimentError> {
    trial.world.release();
    let camera = ex.sphere.camera_pose(&ex.view);
    if let Err(e) = trial.world.move_camera(&camera, true) {
        return Ok(Err(format!("the view cannot be reached again: {e}")));
    }
    let after = match trial.world.settle() {
        Ok(p) => p,
        Err(e) => return Ok(Err(format!("after the failed grasp, {e}"))),
    };
    if !object_moved(before, &after) {
        return Ok(Ok(false));
    }
    trial.move_object(&after)?;
    ex.forget(config);
    match trial.look(ex, config) {
        Ok(look) => *fused = look.fused,
        // Knocked out of the view (or off the table): nothing to plan on.
        Err(e) => return Ok(Err(format!("looking again after a failed grasp: {e}"))),
    }
    Ok(Ok(true))
}

/// Executes the grasp an episode ended with: at most `GRASP_ATTEMPTS`
/// grasps, each planned from the current view, besides those the arm's
/// planner refuses (`attempts_spent`). The world and the renderer's scene
/// are left as the attempts left them: the caller restores both.
pub fn execute(
    trial: &mut Trial,
    ending: Ending,
    found: Option<&Grasp>,
    config: &EpisodeConfig,
) -> Result<Execution, ExperimentError> {
    let Ending {
        explorer: mut ex,
        mut fused,
        plans,
    } = ending;
    // Planned once per cloud: again only after a look replaced it.
    let mut plans = plans.unwrap_or_else(|| plans_on(&fused, config));
    let mut attempts = Vec::new();
    let mut failed: Vec<[P3; 2]> = Vec::new();
    let mut refused = 0;
    let mut looked_again = false;
    let stop = |attempts, why: String| Execution {
        held: false,
        attempts,
        stopped: Some(why),
    };
    loop {
        let Some(chosen) = choose(&plans, found, &failed, &fused, config) else {
            return Ok(stop(
                attempts,
                "no untried grasp with a clear approach".into(),
            ));
        };
        let before = trial
            .world
            .object_pose()
            .ok_or(vantage_physics::PhysicsError::NoObject)?;
        let pose = chosen.grasp.pose.cast::<f64>();
        let outcome = trial
            .world
            .execute_grasp(&pose, chosen.grasp.width_m as f64)?;
        attempts.push(Attempt {
            failure: outcome.failure,
            reason: outcome.reason,
            margin: chosen.margin(),
            looked_again,
            duration_s: outcome.duration_s,
        });
        if outcome.held {
            return Ok(Execution {
                held: true,
                attempts,
                stopped: None,
            });
        }
        failed.push(chosen.grasp.contacts);
        // Every unreachable failure is the arm's planner refusing the grasp
        // before it moved (World::execute_grasp): it costs no attempt.
        refused += (outcome.failure == Some(Failure::Unreachable)) as usize;
        if attempts_spent(attempts.len(), refused) {
            break; // nothing to recover for
        }
        match recover(trial, &mut ex, &mut fused, &before, config)? {
            Ok(again) => looked_again = again,
            Err(why) => return Ok(stop(attempts, why)),
        }
        if looked_again {
            plans = plans_on(&fused, config);
        }
    }
    Ok(stop(attempts, spent_why(refused)))
}
