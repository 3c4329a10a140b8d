//! One test per recovery rule, without processes.

use super::*;
use vantage_schemas::{ArmState, NoticeReason};

const RUN: u64 = 77;

fn machine(max_steps: usize, driven: bool) -> EpisodeMachine {
    EpisodeMachine::new(
        EpisodeSpec {
            index: 3,
            object_id: 1,
            object: "drill".into(),
            seed: 42,
            start: [0.5, 1.0],
        },
        MachineConfig {
            run: RUN,
            max_steps,
            driven,
            max_attempts: 4,
            max_timeouts: 10,
            execute: false,
            explore_for_hold: false,
        },
    )
}

/// A machine that executes the grasp it finds.
fn executing(max_steps: usize) -> EpisodeMachine {
    let mut m = machine(max_steps, false);
    m.config.execute = true;
    m
}

/// The single request among `actions`.
fn issued(actions: &[Action]) -> CycleRequest {
    let reqs: Vec<CycleRequest> = actions
        .iter()
        .filter_map(|a| match a {
            Action::Issue(r) => Some(*r),
            _ => None,
        })
        .collect();
    assert_eq!(reqs.len(), 1, "expected one request in {actions:?}");
    reqs[0]
}

fn finished(actions: &[Action]) -> Outcome {
    actions
        .iter()
        .find_map(|a| match a {
            Action::Finish(o) => Some(o.clone()),
            _ => None,
        })
        .unwrap_or_else(|| panic!("no Finish in {actions:?}"))
}

/// The grasp answer to `req`: good or not, the move motion made, a quality.
fn grasp(req: &CycleRequest, good: bool, made: Direction) -> Event {
    Event::Grasp(Box::new(GraspReport {
        tag: req.tag,
        success: good as u32,
        quality_deg: if good {
            160.0
        } else {
            100.0 + req.tag.cycle as f64
        },
        made: made.index() as u32,
        first_centroid: [0.1, 0.2, 0.05],
        ..Default::default()
    }))
}

fn direction(req: &CycleRequest, d: Direction) -> Event {
    Event::Direction(DirectionReport {
        tag: req.tag,
        direction: d.index() as u32,
        _pad: 0,
    })
}

fn notice(req: &CycleRequest, reason: NoticeReason) -> Event {
    Event::Notice(Notice {
        tag: req.tag,
        reason: reason as u32,
        _pad: 0,
    })
}

/// Answers `req` with a bad grasp (motion made the move it was asked) and
/// direction `d`; returns the next request.
fn step(m: &mut EpisodeMachine, req: &CycleRequest, d: Direction) -> CycleRequest {
    let made = Direction::from_index(req.direction).unwrap();
    assert!(
        m.handle(grasp(req, false, made)).is_empty(),
        "waits for the direction"
    );
    issued(&m.handle(direction(req, d)))
}

#[test]
fn a_clean_episode_starts_moves_and_ends_at_the_first_good_grasp() {
    let mut m = machine(5, false);
    let r0 = issued(&m.start());
    assert_eq!(r0.kind().unwrap(), RequestKind::Start);
    assert_eq!((r0.tag.cycle, r0.tag.attempt, r0.tag.run), (0, 1, RUN));
    assert_eq!(r0.initial_theta_rad, 0.5);
    let r1 = step(&mut m, &r0, Direction::N);
    assert_eq!(r1.kind().unwrap(), RequestKind::Step);
    assert_eq!(
        (r1.tag.cycle, r1.direction),
        (1, Direction::N.index() as u32)
    );
    // The viewsphere is re-centred on the first view's centroid.
    assert_eq!(r1.centre_m, [0.1, 0.2, 0.05]);
    let actions = m.handle(grasp(&r1, true, Direction::N));
    assert!(matches!(
        actions[0],
        Action::CycleDone {
            direction: None,
            ..
        }
    ));
    let o = finished(&actions);
    assert_eq!((o.hard, o.success_after, o.attempts), (true, Some(1), 1));
    assert_eq!(o.asked, vec![Direction::N]);
    assert_eq!(o.made, vec![Direction::N]);
    assert_eq!(o.qualities, vec![100.0, 160.0]);
    assert_eq!(o.failure, None);
    assert!(
        m.handle(Event::Timeout).is_empty(),
        "a finished episode is over"
    );
}

#[test]
fn a_good_initial_view_is_an_easy_case() {
    let mut m = machine(5, false);
    let r0 = issued(&m.start());
    let o = finished(&m.handle(grasp(&r0, true, Direction::N)));
    assert_eq!((o.hard, o.success_after), (false, Some(0)));
}

#[test]
fn the_step_limit_ends_the_episode_as_a_failure() {
    let mut m = machine(2, false);
    let r0 = issued(&m.start());
    let r1 = step(&mut m, &r0, Direction::E);
    let r2 = step(&mut m, &r1, Direction::W);
    let o = finished(&m.handle(grasp(&r2, false, Direction::W)));
    assert_eq!((o.hard, o.success_after), (true, None));
    assert_eq!(o.made, vec![Direction::E, Direction::W]);
    assert_eq!(o.qualities.len(), 3);
}

#[test]
fn a_refused_move_is_recorded_as_made_and_the_direction_may_come_first() {
    let mut m = machine(5, false);
    let r0 = issued(&m.start());
    assert!(m.handle(direction(&r0, Direction::S)).is_empty());
    let r1 = issued(&m.handle(grasp(&r0, false, Direction::N)));
    let o = finished(&m.handle(grasp(&r1, true, Direction::SE)));
    assert_eq!(o.asked, vec![Direction::S]);
    assert_eq!(o.made, vec![Direction::SE]);
}

#[test]
fn answers_to_other_runs_attempts_or_cycles_are_dropped() {
    let mut m = machine(5, false);
    let r0 = issued(&m.start());
    for tweak in [
        |t: &mut Tag| t.run += 1,
        |t: &mut Tag| t.attempt += 1,
        |t: &mut Tag| t.cycle += 1,
        |t: &mut Tag| t.episode += 1,
    ] {
        let mut other = r0;
        tweak(&mut other.tag);
        assert!(m.handle(grasp(&other, true, Direction::N)).is_empty());
        assert!(m.handle(direction(&other, Direction::N)).is_empty());
    }
    assert_eq!(m.counters, Counters::default());
}

#[test]
fn a_stateless_actor_restart_reissues_the_current_cycle() {
    let mut m = machine(5, false);
    let r0 = issued(&m.start());
    let r1 = step(&mut m, &r0, Direction::N);
    assert!(m
        .handle(Event::Died {
            actor: "grasp".into()
        })
        .is_empty());
    assert!(m.waiting());
    // An answer while the actor is down is dropped.
    assert!(m.handle(grasp(&r1, true, Direction::N)).is_empty());
    let again = issued(&m.handle(Event::Restarted {
        actor: "grasp".into(),
        stateful: false,
    }));
    assert_eq!((again.tag.cycle, again.tag.attempt), (1, 1));
    assert_eq!(m.counters.reissued, 1);
    let actions = m.handle(grasp(&again, true, Direction::N));
    assert_eq!(
        actions[0],
        Action::Recovered,
        "the first answer ends the recovery"
    );
    assert_eq!(finished(&actions).success_after, Some(1));
}

#[test]
fn a_stateful_actor_restart_replays_the_episode_with_the_chosen_directions() {
    let mut m = machine(5, true);
    let r0 = issued(&m.start());
    assert_eq!(r0.driven, 1);
    let r1 = step(&mut m, &r0, Direction::N);
    step(&mut m, &r1, Direction::W);
    m.handle(Event::Died {
        actor: "motion".into(),
    });
    let p0 = issued(&m.handle(Event::Restarted {
        actor: "motion".into(),
        stateful: true,
    }));
    assert_eq!((p0.tag.cycle, p0.tag.attempt), (0, 2));
    assert_eq!(p0.driven, 1, "a realtime Start sets the clock");
    // The replay does not wait for the policy: it knows the directions.
    let actions = m.handle(grasp(&p0, false, Direction::N));
    assert_eq!(actions[0], Action::Recovered);
    let p1 = issued(&actions);
    assert_eq!(
        (p1.tag.cycle, p1.direction),
        (1, Direction::N.index() as u32)
    );
    let p2 = issued(&m.handle(grasp(&p1, false, Direction::W)));
    assert_eq!(
        (p2.tag.cycle, p2.direction, p2.driven),
        (2, Direction::W.index() as u32, 1)
    );
    // Past the replayed part, the policy decides again.
    assert!(m.handle(grasp(&p2, false, Direction::W)).is_empty());
    let p3 = issued(&m.handle(direction(&p2, Direction::E)));
    let o = finished(&m.handle(grasp(&p3, true, Direction::E)));
    assert_eq!(o.asked, vec![Direction::N, Direction::W, Direction::E]);
    assert_eq!((o.attempts, o.success_after), (2, Some(3)));
    assert_eq!(m.counters.reissued, 1);
}

#[test]
fn a_driven_move_motion_lost_resumes_from_the_arms_last_joint_state() {
    let mut m = machine(5, true);
    let r0 = issued(&m.start());
    let r1 = step(&mut m, &r0, Direction::N);
    assert_eq!(r1.resume, 0);
    let q = [0.1, 0.2, -0.3, 0.4, 0.5, -0.6];
    // Motion reports the arm during the move of cycle 1, then dies.
    m.handle(Event::Arm(ArmState { tag: r1.tag, q }));
    m.handle(Event::Died {
        actor: "motion".into(),
    });
    let p0 = issued(&m.handle(Event::Restarted {
        actor: "motion".into(),
        stateful: true,
    }));
    assert_eq!(p0.resume, 0, "the first view is placed");
    let p1 = issued(&m.handle(grasp(&p0, false, Direction::N)));
    assert_eq!((p1.tag.cycle, p1.driven, p1.resume), (1, 1, 1));
    assert_eq!(p1.resume_q, q);
    // A state of another episode changes nothing.
    let mut other = r1.tag;
    other.episode += 1;
    m.handle(Event::Arm(ArmState {
        tag: other,
        q: [0.0; 6],
    }));
    let again = issued(&m.handle(Event::Timeout));
    assert_eq!(again.tag.cycle, 0);
    let p1 = issued(&m.handle(grasp(&again, false, Direction::N)));
    assert_eq!(p1.resume_q, q);
}

#[test]
fn two_deaths_wait_for_both_restarts_and_a_stateful_one_wins() {
    let mut m = machine(5, false);
    let r0 = issued(&m.start());
    m.handle(Event::Died {
        actor: "sensor".into(),
    });
    m.handle(Event::Died {
        actor: "fusion".into(),
    });
    assert!(m
        .handle(Event::Restarted {
            actor: "fusion".into(),
            stateful: true
        })
        .is_empty());
    let again = issued(&m.handle(Event::Restarted {
        actor: "sensor".into(),
        stateful: false,
    }));
    assert_eq!(
        (again.tag.cycle, again.tag.attempt),
        (0, r0.tag.attempt + 1)
    );
}

#[test]
fn a_timeout_replays_the_episode() {
    let mut m = machine(5, false);
    let r0 = issued(&m.start());
    let r1 = step(&mut m, &r0, Direction::NE);
    let p0 = issued(&m.handle(Event::Timeout));
    assert_eq!((p0.tag.cycle, p0.tag.attempt), (0, 2));
    assert_eq!(m.counters.reissued, 1);
    // The old attempt's late answer changes nothing.
    assert!(m.handle(grasp(&r1, true, Direction::NE)).is_empty());
}

#[test]
fn a_corrupt_cloud_replays_and_counts_a_rejection() {
    let mut m = machine(5, false);
    let r0 = issued(&m.start());
    let p0 = issued(&m.handle(notice(&r0, NoticeReason::CorruptCloud)));
    assert_eq!(p0.tag.attempt, 2);
    assert_eq!(
        m.counters,
        Counters {
            reissued: 1,
            rejected: 1
        }
    );
    // A notice about the superseded attempt is not acted on twice.
    assert!(m.handle(notice(&r0, NoticeReason::CorruptCloud)).is_empty());
}

#[test]
fn no_table_plane_ends_the_episode_with_its_reason_instead_of_replaying() {
    let mut m = machine(5, false);
    let r0 = issued(&m.start());
    let actions = m.handle(notice(&r0, NoticeReason::NoTablePlane));
    assert!(!actions.iter().any(|a| matches!(a, Action::Issue(_))));
    let o = finished(&actions);
    assert_eq!(o.success_after, None);
    assert_eq!(o.failure.as_deref(), Some("cycle 0: no table plane"));
    assert_eq!(m.counters.reissued, 0);
}

#[test]
fn a_notice_with_an_unknown_reason_is_ignored() {
    let mut m = machine(5, false);
    let r0 = issued(&m.start());
    let bad = Event::Notice(Notice {
        tag: r0.tag,
        reason: 99,
        _pad: 0,
    });
    assert!(m.handle(bad).is_empty());
}

#[test]
fn the_machine_gives_up_after_its_attempts() {
    let mut m = machine(5, false);
    m.start();
    for _ in 1..4 {
        issued(&m.handle(Event::Timeout));
    }
    let actions = m.handle(Event::Timeout);
    match &actions[..] {
        [Action::GiveUp(why)] => assert!(why.contains("episode 3 (drill, seed 42)"), "{why}"),
        other => panic!("expected GiveUp, got {other:?}"),
    }
}

#[test]
fn getting_past_the_cycle_that_timed_out_starts_the_count_again() {
    let mut m = machine(5, false);
    m.config.max_timeouts = 2;
    m.config.max_attempts = 50;
    let r0 = issued(&m.start());
    m.handle(grasp(&r0, false, Direction::N));
    issued(&m.handle(direction(&r0, Direction::NE)));
    // Cycle 1 times out once; the replay gets past it to cycle 2.
    let r = issued(&m.handle(Event::Timeout));
    let r1 = issued(&m.handle(grasp(&r, false, Direction::N)));
    assert_eq!(r1.tag.cycle, 1);
    m.handle(grasp(&r1, false, Direction::NE));
    let r2 = issued(&m.handle(direction(&r1, Direction::E)));
    assert_eq!(r2.tag.cycle, 2);
    // A corrupt cloud there replays the episode; cycle 1 times out again,
    // but not in a row: a replay, no give-up.
    let r = issued(&m.handle(notice(&r2, NoticeReason::CorruptCloud)));
    let r1 = issued(&m.handle(grasp(&r, false, Direction::N)));
    assert_eq!(r1.tag.cycle, 1);
    let again = m.handle(Event::Timeout);
    assert!(matches!(&again[..], [Action::Issue(_)]), "{again:?}");
}

#[test]
fn the_first_answer_to_a_request_counts_and_a_repeat_is_dropped() {
    let mut m = machine(5, false);
    let r0 = issued(&m.start());
    assert!(m.handle(direction(&r0, Direction::NE)).is_empty());
    // A second, different answer to the same request changes nothing.
    assert!(m.handle(direction(&r0, Direction::S)).is_empty());
    let r1 = issued(&m.handle(grasp(&r0, false, Direction::N)));
    assert_eq!(
        (r1.tag.cycle, r1.direction),
        (1, Direction::NE.index() as u32)
    );
}

#[test]
fn timeouts_in_a_row_at_one_cycle_give_up_naming_the_missing_answer() {
    let mut m = machine(5, false);
    m.config.max_timeouts = 3;
    m.config.max_attempts = 50;
    let r0 = issued(&m.start());
    // A timeout at cycle 0, then one at cycle 1: no two at one cycle.
    let r = issued(&m.handle(Event::Timeout));
    assert_eq!(r.tag.attempt, r0.tag.attempt + 1);
    m.handle(grasp(&r, false, Direction::N));
    let r1 = issued(&m.handle(direction(&r, Direction::N)));
    assert_eq!(r1.tag.cycle, 1);
    let mut r = issued(&m.handle(Event::Timeout));
    // Each replay: cycle 0 is answered again, cycle 1's grasp never comes.
    for _ in 0..2 {
        // The replay keeps the direction chosen: the grasp alone moves on.
        let again = issued(&m.handle(grasp(&r, false, Direction::N)));
        assert_eq!(again.tag.cycle, 1);
        let actions = m.handle(Event::Timeout);
        if let [Action::GiveUp(why)] = &actions[..] {
            assert!(
                why.contains("cycle 1: no grasp report") && why.contains("3 tries in a row"),
                "{why}"
            );
            return;
        }
        r = issued(&actions);
    }
    panic!("no GiveUp after three timeouts at cycle 1");
}

mod execution;
