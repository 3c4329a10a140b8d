//! The execution phase: one test per rule of `machine/execute.rs`.

use super::*;
use vantage_episode::execution::HOLD_MARGIN;
use vantage_schemas::{ExecutionFailure, GraspPlan, Pose, Text, MAX_PLANS};

/// A plan whose contacts are 5 cm apart along x, starting at `x`.
fn plan_at(x: f64, checked: bool) -> GraspPlan {
    GraspPlan {
        gripper_pose: Pose {
            position_m: [x + 0.025, 0.0, 0.05],
            ..Pose::IDENTITY
        },
        contacts_m: [[x, 0.0, 0.05], [x + 0.05, 0.0, 0.05]],
        width_m: 0.05,
        margin: if checked { 2.0 } else { 0.0 },
        quality_deg: 170.0,
        checked: checked as u32,
        _pad: 0,
    }
}

/// The grasp report for `req`: good or not, with `plans`.
fn planned(req: &CycleRequest, good: bool, plans: &[GraspPlan]) -> Event {
    let Event::Grasp(mut g) = grasp(req, good, Direction::N) else {
        unreachable!()
    };
    g.plan_count = plans.len() as u32;
    g.plans[..plans.len()].copy_from_slice(plans);
    assert!(plans.len() <= MAX_PLANS);
    Event::Grasp(g)
}

/// Motion's report on the Execute request `req`.
fn report(req: &CycleRequest, failure: ExecutionFailure, moved: bool) -> Event {
    Event::Execution(Box::new(ExecutionReport {
        tag: req.tag,
        execution: req.execution,
        held: (failure == ExecutionFailure::None) as u32,
        failure: failure as u32,
        moved: moved as u32,
        lift_m: 0.1,
        reason: Text::new(failure.name()),
        ..Default::default()
    }))
}

/// `actor` dies and is back: what the machine does then.
fn restart(m: &mut EpisodeMachine, actor: &str, stateful: bool) -> Vec<Action> {
    m.handle(Event::Died {
        actor: actor.into(),
    });
    m.handle(Event::Restarted {
        actor: actor.into(),
        stateful,
    })
}

fn executes(actions: &[Action], plan: &GraspPlan, execution: u32) -> CycleRequest {
    let r = issued(actions);
    assert_eq!(r.kind().unwrap(), RequestKind::Execute);
    assert_eq!(r.execution, execution);
    assert_eq!(r.gripper_pose, plan.gripper_pose);
    assert_eq!(r.width_m, plan.width_m);
    r
}

#[test]
fn a_found_grasp_is_executed_and_a_hold_ends_the_episode() {
    let mut m = executing(5);
    let r0 = issued(&m.start());
    let plans = [plan_at(0.0, true), plan_at(0.1, true)];
    let actions = m.handle(planned(&r0, true, &plans));
    assert!(matches!(actions[0], Action::CycleDone { .. }));
    let x1 = executes(&actions, &plans[0], 1);
    assert_eq!(x1.tag.cycle, 0, "executed from the view that found it");
    let actions = m.handle(report(&x1, ExecutionFailure::None, false));
    assert_eq!(actions[0], Action::Executed);
    let o = finished(&actions);
    assert_eq!(o.success_after, Some(0), "found is the loop's verdict");
    let x = o.execution.expect("executed");
    assert!(x.held);
    assert_eq!(x.attempts.len(), 1);
    assert_eq!(
        (x.attempts[0].failure.as_deref(), x.attempts[0].margin),
        (None, 2.0)
    );
}

#[test]
fn after_a_failure_that_left_the_object_the_next_plan_not_near_it_is_tried() {
    let mut m = executing(5);
    let r0 = issued(&m.start());
    // The second plan touches within 1 cm of the first: skipped after it fails.
    let plans = [plan_at(0.0, true), plan_at(0.005, true), plan_at(0.1, true)];
    let x1 = executes(&m.handle(planned(&r0, true, &plans)), &plans[0], 1);
    let x2 = executes(
        &m.handle(report(&x1, ExecutionFailure::Slipped, false)),
        &plans[2],
        2,
    );
    assert_eq!(x2.tag.cycle, 0, "no look: the cloud still shows the object");
    let o = finished(&m.handle(report(&x2, ExecutionFailure::None, false)));
    let x = o.execution.unwrap();
    assert!(x.held);
    assert_eq!(x.attempts[0].failure.as_deref(), Some("slipped"));
    assert!(!x.attempts[1].looked_again);
}

#[test]
fn a_failure_that_moved_the_object_looks_again_and_plans_on_the_look() {
    let mut m = executing(5);
    let r0 = issued(&m.start());
    let r1 = step(&mut m, &r0, Direction::N);
    let plans = [plan_at(0.0, true)];
    let x1 = executes(&m.handle(planned(&r1, true, &plans)), &plans[0], 1);
    let look = issued(&m.handle(report(&x1, ExecutionFailure::Dropped, true)));
    assert_eq!(look.kind().unwrap(), RequestKind::Look);
    assert_eq!((look.tag.cycle, look.execution), (2, 1));
    // A direction from the policy on the look's frame means nothing now.
    assert!(m.handle(direction(&look, Direction::E)).is_empty());
    // On the look, the unchecked found grasp is not offered again.
    let again = [plan_at(0.3, false), plan_at(0.2, true)];
    let x2 = executes(&m.handle(planned(&look, false, &again)), &again[1], 2);
    assert_eq!(x2.tag.cycle, 2);
    let o = finished(&m.handle(report(&x2, ExecutionFailure::Blocked, false)));
    let x = o.execution.unwrap();
    assert!(!x.held);
    assert_eq!(x.attempts.len(), 2);
    assert!(x.attempts[1].looked_again);
    assert_eq!(
        x.stopped.as_deref(),
        Some("no untried grasp with a clear approach")
    );
    assert_eq!(o.qualities.len(), 2, "a look is not a move of the episode");
    assert_eq!(o.success_after, Some(1));
}

#[test]
fn the_found_grasp_is_executed_unchecked_only_when_nothing_was_planned() {
    let mut m = executing(5);
    let r0 = issued(&m.start());
    let found = [plan_at(0.0, false)];
    let x1 = executes(&m.handle(planned(&r0, true, &found)), &found[0], 1);
    let o = finished(&m.handle(report(&x1, ExecutionFailure::Blocked, false)));
    let x = o.execution.unwrap();
    assert_eq!((x.held, x.attempts[0].margin), (false, 0.0));
}

#[test]
fn execution_stops_after_three_grasps() {
    let mut m = executing(5);
    let r0 = issued(&m.start());
    let plans: Vec<GraspPlan> = (0..5).map(|i| plan_at(0.1 * i as f64, true)).collect();
    let mut x = executes(&m.handle(planned(&r0, true, &plans)), &plans[0], 1);
    for (k, next) in plans.iter().enumerate().take(3).skip(1) {
        let actions = m.handle(report(&x, ExecutionFailure::Missed, false));
        x = executes(&actions, next, k as u32 + 1);
    }
    let o = finished(&m.handle(report(&x, ExecutionFailure::Missed, false)));
    let rec = o.execution.unwrap();
    assert_eq!(rec.attempts.len(), 3);
    assert_eq!(rec.stopped.as_deref(), Some("3 attempts failed"));
}

#[test]
fn a_grasp_the_arm_refuses_costs_no_attempt_up_to_five() {
    use vantage_episode::execution::{GRASP_ATTEMPTS, REFUSALS_ALLOWED};
    let run = |failures: &[ExecutionFailure]| {
        let mut m = executing(5);
        let r0 = issued(&m.start());
        let plans: Vec<GraspPlan> = (0..MAX_PLANS)
            .map(|i| plan_at(0.1 * i as f64, true))
            .collect();
        let mut x = executes(&m.handle(planned(&r0, true, &plans)), &plans[0], 1);
        for (k, f) in failures.iter().enumerate() {
            let actions = m.handle(report(&x, *f, false));
            if k + 1 == failures.len() {
                return finished(&actions).execution.unwrap();
            }
            x = executes(&actions, &plans[k + 1], k as u32 + 2);
        }
        unreachable!("the failures end the execution")
    };
    use ExecutionFailure::{Missed, Unreachable};
    let rec = run(&[Unreachable, Missed, Unreachable, Missed, Missed]);
    assert_eq!(rec.attempts.len(), 2 + GRASP_ATTEMPTS);
    assert_eq!(rec.stopped.as_deref(), Some("3 attempts failed"));
    let rec = run(&[Unreachable; REFUSALS_ALLOWED]);
    assert_eq!(
        rec.stopped.as_deref(),
        Some("5 grasps refused by the arm's planner")
    );
}

#[test]
fn motion_restarting_during_execution_replays_the_episode_and_executes_again() {
    let mut m = executing(5);
    let r0 = issued(&m.start());
    let r1 = step(&mut m, &r0, Direction::W);
    let plans = [plan_at(0.0, true)];
    let x1 = executes(&m.handle(planned(&r1, true, &plans)), &plans[0], 1);
    let p0 = issued(&restart(&mut m, "motion", true));
    assert_eq!(
        (p0.kind().unwrap(), p0.tag.attempt),
        (RequestKind::Start, 2)
    );
    // The old attempt's report is dropped.
    assert!(m
        .handle(report(&x1, ExecutionFailure::None, false))
        .is_empty());
    let p1 = issued(&m.handle(grasp(&p0, false, Direction::W)));
    let again = executes(&m.handle(planned(&p1, true, &plans)), &plans[0], 1);
    assert_eq!(again.tag.attempt, 2);
    let o = finished(&m.handle(report(&again, ExecutionFailure::None, false)));
    assert_eq!((o.attempts, o.execution.unwrap().attempts.len()), (2, 1));
}

#[test]
fn a_stateless_restart_during_a_look_sends_the_look_again() {
    let mut m = executing(5);
    let r0 = issued(&m.start());
    let plans = [plan_at(0.0, true)];
    let x1 = executes(&m.handle(planned(&r0, true, &plans)), &plans[0], 1);
    let look = issued(&m.handle(report(&x1, ExecutionFailure::Dropped, true)));
    let again = issued(&restart(&mut m, "grasp", false));
    assert_eq!(again, look);
}

#[test]
fn a_look_that_shows_no_object_stops_execution_but_keeps_the_verdict() {
    let mut m = executing(5);
    let r0 = issued(&m.start());
    let plans = [plan_at(0.0, true)];
    let x1 = executes(&m.handle(planned(&r0, true, &plans)), &plans[0], 1);
    let look = issued(&m.handle(report(&x1, ExecutionFailure::Blocked, true)));
    let o = finished(&m.handle(notice(&look, NoticeReason::NoObject)));
    assert_eq!((o.success_after, o.failure.as_deref()), (Some(0), None));
    let x = o.execution.unwrap();
    assert!(!x.held);
    assert_eq!(
        x.stopped.as_deref(),
        Some("looking again after a failed grasp: no object in the first view")
    );
}

#[test]
fn a_report_for_another_execution_or_cycle_is_dropped() {
    let mut m = executing(5);
    let r0 = issued(&m.start());
    let plans = [plan_at(0.0, true)];
    let x1 = executes(&m.handle(planned(&r0, true, &plans)), &plans[0], 1);
    let mut other = x1;
    other.execution = 2;
    assert!(m
        .handle(report(&other, ExecutionFailure::None, false))
        .is_empty());
    let mut other = x1;
    other.tag.cycle = 1;
    assert!(m
        .handle(report(&other, ExecutionFailure::None, false))
        .is_empty());
    assert!(
        finished(&m.handle(report(&x1, ExecutionFailure::None, false)))
            .execution
            .unwrap()
            .held
    );
}

#[test]
fn a_run_that_does_not_execute_ends_at_the_verdict() {
    let mut m = machine(5, false);
    let r0 = issued(&m.start());
    let o = finished(&m.handle(planned(&r0, true, &[plan_at(0.0, true)])));
    assert_eq!(o.execution, None);
}

#[test]
fn an_execution_cut_off_by_faults_again_and_again_ends_a_realtime_episode_with_its_verdict() {
    let mut m = executing(5);
    m.config.driven = true;
    let plans = [plan_at(0.0, true)];
    let mut start = issued(&m.start());
    for cut in 1..=MAX_CUT_EXECUTIONS {
        let x = executes(&m.handle(planned(&start, true, &plans)), &plans[0], 1);
        let actions = restart(&mut m, "motion", true);
        if cut < MAX_CUT_EXECUTIONS {
            start = issued(&actions);
            assert_eq!(start.kind().unwrap(), RequestKind::Start);
            continue;
        }
        let o = finished(&actions);
        assert_eq!(o.success_after, Some(0), "the verdict stands");
        let rec = o.execution.unwrap();
        assert!(!rec.held);
        assert!(rec.stopped.unwrap().contains("cut off 3 times"), "{x:?}");
    }
}

#[test]
fn in_lockstep_a_cut_off_execution_is_made_again() {
    let mut m = executing(5);
    let plans = [plan_at(0.0, true)];
    let mut start = issued(&m.start());
    for _ in 0..MAX_CUT_EXECUTIONS {
        executes(&m.handle(planned(&start, true, &plans)), &plans[0], 1);
        start = issued(&m.handle(Event::Timeout));
        assert_eq!(start.kind().unwrap(), RequestKind::Start);
    }
}

#[test]
fn a_replay_s_grasp_the_recording_lacks_ends_the_episode_found_and_not_executed() {
    let mut m = executing(5);
    let r0 = issued(&m.start());
    let plans = [plan_at(0.0, true)];
    let x1 = executes(&m.handle(planned(&r0, true, &plans)), &plans[0], 1);
    let o = finished(&m.handle(notice(&x1, NoticeReason::NotRecorded)));
    assert_eq!(o.success_after, Some(0), "found stands");
    let x = o.execution.expect("an execution record");
    assert!(!x.held);
    assert!(x.attempts.is_empty(), "nothing was executed");
    assert_eq!(x.stopped.as_deref(), Some(vantage_schemas::NOT_RECORDED));
}

#[test]
fn a_replay_s_move_the_recording_lacks_ends_the_episode_naming_the_direction() {
    let mut m = machine(5, false);
    let r0 = issued(&m.start());
    let r1 = step(&mut m, &r0, Direction::S);
    let o = finished(&m.handle(notice(&r1, NoticeReason::NotRecorded)));
    assert_eq!(o.success_after, None);
    let why = o.failure.unwrap();
    assert!(why.starts_with("cycle 1 (asked S): "), "{why}");
    assert_eq!(
        m.counters.reissued, 0,
        "not replayed: the recording will not change"
    );
}

#[test]
fn a_replay_during_a_grasp_places_the_moves_already_answered() {
    let mut m = executing(5);
    m.config.driven = true;
    let r0 = issued(&m.start());
    let r1 = step(&mut m, &r0, Direction::N);
    assert_eq!(r1.driven, 1);
    let plans = [plan_at(0.0, true)];
    executes(&m.handle(planned(&r1, true, &plans)), &plans[0], 1);
    // Motion dies mid-grasp: the replay places cycle 1, whose view was
    // answered, instead of driving its move again.
    let p0 = issued(&restart(&mut m, "motion", true));
    assert_eq!((p0.tag.cycle, p0.tag.attempt), (0, 2));
    let p1 = issued(&m.handle(grasp(&p0, false, Direction::N)));
    assert_eq!((p1.tag.cycle, p1.driven, p1.resume), (1, 0, 0));
    executes(&m.handle(planned(&p1, true, &plans)), &plans[0], 1);
}

#[test]
fn a_stateless_restart_during_a_grasp_sends_the_same_execute_again() {
    let mut m = executing(5);
    let r0 = issued(&m.start());
    let plans = [plan_at(0.0, true)];
    let x1 = executes(&m.handle(planned(&r0, true, &plans)), &plans[0], 1);
    // Fusion plays no part in a grasp: the driver passes its restart here
    // as stateless, and the grasp's request goes out again unchanged.
    let again = issued(&restart(&mut m, "fusion", false));
    assert_eq!(again, x1);
}

/// A checked plan with the planner's grip `margin`.
fn plan_with(x: f64, margin: f64) -> GraspPlan {
    GraspPlan {
        margin,
        ..plan_at(x, true)
    }
}

/// A machine that executes and explores on for a hold.
fn exploring_for_hold(max_steps: usize) -> EpisodeMachine {
    let mut m = executing(max_steps);
    m.config.explore_for_hold = true;
    m
}

#[test]
fn exploring_for_a_hold_moves_on_past_a_grasp_expected_to_slip_also_through_a_replay() {
    let mut m = exploring_for_hold(5);
    let r0 = issued(&m.start());
    let r1 = step(&mut m, &r0, Direction::N);
    // Cycle 1 is good, but its best plan is expected to slip: a move follows.
    let slip = [plan_with(0.0, 0.4)];
    let waits = m.handle(planned(&r1, true, &slip));
    assert!(waits.is_empty(), "waits for the direction: {waits:?}");
    let r2 = issued(&m.handle(direction(&r1, Direction::E)));
    assert_eq!((r2.kind().unwrap(), r2.tag.cycle), (RequestKind::Step, 2));
    // Fusion dies: the replay places cycles 0 and 1 and does not stop at 1.
    let q0 = issued(&restart(&mut m, "fusion", true));
    assert_eq!((q0.tag.cycle, q0.tag.attempt), (0, 2));
    let q1 = issued(&m.handle(grasp(&q0, false, Direction::N)));
    let q2 = issued(&m.handle(planned(&q1, true, &slip)));
    assert_eq!((q2.kind().unwrap(), q2.tag.cycle), (RequestKind::Step, 2));
    // Cycle 2 shows a grasp expected to hold: it is executed from there.
    let hold = [plan_with(0.1, HOLD_MARGIN)];
    let x = executes(&m.handle(planned(&q2, true, &hold)), &hold[0], 1);
    let o = finished(&m.handle(report(&x, ExecutionFailure::None, false)));
    assert_eq!((o.success_after, o.executed_after), (Some(1), Some(2)));
    assert_eq!(o.made.len(), 2);
}

#[test]
fn exploring_for_a_hold_ends_at_the_step_limit_with_the_last_good_views_plan() {
    let mut m = exploring_for_hold(2);
    let r0 = issued(&m.start());
    let r1 = step(&mut m, &r0, Direction::N);
    let slip = [plan_with(0.0, 0.4)];
    m.handle(planned(&r1, true, &slip));
    let r2 = issued(&m.handle(direction(&r1, Direction::E)));
    // The last view shows no good grasp: the last good view's plan is tried.
    let x = executes(&m.handle(planned(&r2, false, &[])), &slip[0], 1);
    let o = finished(&m.handle(report(&x, ExecutionFailure::Slipped, false)));
    assert_eq!((o.success_after, o.executed_after), (Some(1), Some(2)));
    // Without the rule the same episode executes at its first good view.
    let mut m = executing(2);
    let r0 = issued(&m.start());
    let r1 = step(&mut m, &r0, Direction::N);
    let x = executes(&m.handle(planned(&r1, true, &slip)), &slip[0], 1);
    let o = finished(&m.handle(report(&x, ExecutionFailure::None, false)));
    assert_eq!((o.success_after, o.executed_after), (Some(1), None));
}
