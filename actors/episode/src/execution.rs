//! Rules of grasp execution that the in-process evaluator and the closed
//! loop share, so that both execute an episode's grasp alike.

use crate::EpisodeEnd;
use nalgebra::Isometry3;

/// Grasps executed at most per episode: the first and two re-plans.
pub const GRASP_ATTEMPTS: usize = 3;

/// Grasps the arm's planner may refuse per episode (no route: the hand
/// never reached the object) besides the [`GRASP_ATTEMPTS`] executed: a
/// refusal costs no grasp, and the next plan is tried.
pub const REFUSALS_ALLOWED: usize = 5;

/// Whether an episode that tried `tried` grasps, `refused` of them refused
/// by the arm's planner, may try no more.
pub fn attempts_spent(tried: usize, refused: usize) -> bool {
    tried.saturating_sub(refused) >= GRASP_ATTEMPTS || refused >= REFUSALS_ALLOWED
}

/// Why execution stopped once [`attempts_spent`] said so.
pub fn spent_why(refused: usize) -> String {
    if refused >= REFUSALS_ALLOWED {
        format!("{REFUSALS_ALLOWED} grasps refused by the arm's planner")
    } else {
        format!("{GRASP_ATTEMPTS} attempts failed")
    }
}

/// Whether a failed attempt moved the object so far that the fused cloud no
/// longer shows it where it is: more than 5 mm or 3 degrees (half a 7.5 mm
/// voxel is within the cloud's own error).
pub fn object_moved(before: &Isometry3<f64>, after: &Isometry3<f64>) -> bool {
    (before.translation.vector - after.translation.vector).norm() > 0.005
        || before.rotation.angle_to(&after.rotation).to_degrees() > 3.0
}

/// The least grip margin (friction over what the grip must carry, the
/// smaller of lift and torque) at which the planner expects a grasp to hold.
pub const HOLD_MARGIN: f64 = 1.0;

/// Whether an episode whose search ended with `found` (a good grasp after
/// `moves` moves) explores on before executing, when execution does: the
/// episode is hard (the protocol executes nothing else), moves remain, and
/// no grasp in view has a margin of [`HOLD_MARGIN`] (`best_margin`: the
/// best checked plan's, None without one). A grasp the planner expects to
/// slip usually does (of the drill's, 22% held against 82% with a margin of
/// 3), and a further view often shows one nearer the centre of mass.
/// "Found" stays the search's verdict: the paper's criterion is unchanged.
pub fn explore_on(
    found: EpisodeEnd,
    moves: usize,
    max_steps: usize,
    best_margin: Option<f64>,
) -> bool {
    found.hard() && moves < max_steps && best_margin.is_none_or(|m| m < HOLD_MARGIN)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refusals_cost_no_attempt_up_to_their_own_bound() {
        assert!(!attempts_spent(2, 0));
        assert!(attempts_spent(3, 0));
        assert!(!attempts_spent(3, 2));
        assert!(attempts_spent(5, 2));
        assert!(!attempts_spent(4, 4));
        assert!(attempts_spent(5, 5));
    }

    #[test]
    fn a_hard_episode_explores_on_until_a_grasp_is_expected_to_hold_or_moves_run_out() {
        let found = EpisodeEnd::Success { moves: 2 };
        assert!(explore_on(found, 2, 5, None));
        assert!(explore_on(found, 2, 5, Some(0.4)));
        assert!(!explore_on(found, 2, 5, Some(HOLD_MARGIN)));
        assert!(explore_on(found, 4, 5, Some(0.4)));
        assert!(!explore_on(found, 5, 5, Some(0.4)));
        // An easy episode's grasp is not executed by the protocol.
        assert!(!explore_on(EpisodeEnd::Success { moves: 0 }, 0, 5, None));
    }
}
