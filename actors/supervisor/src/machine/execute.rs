//! The episode's last phase: executing the grasp it found. The machine
//! asks motion to execute the best planned grasp; after a failure it tries
//! the next one not near a failed grasp, first looking again (fusion
//! started afresh) when the failure moved the object, up to
//! `GRASP_ATTEMPTS` grasps besides those the arm's planner refuses
//! (`attempts_spent`). The same rules as `vantage eval --execute`.

use super::{Action, EpisodeMachine, Phase};
use vantage_episode::execution::{attempts_spent, spent_why};
use vantage_episode::EpisodeEnd;
use vantage_perception::grasp::same_contacts;
use vantage_perception::P3;
use vantage_schemas::{
    CycleRequest, ExecutionFailure, ExecutionReport, GraspPlan, GraspReport, Notice, RequestKind,
};

/// One grasp executed.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ExecutedGrasp {
    /// Why it did not hold (unreachable, blocked, missed, slipped or
    /// dropped); absent when it held.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failure: Option<String>,
    /// What happened, in words.
    pub reason: String,
    /// The planner's margin (1 or more: it expected a hold; 0: the found
    /// grasp, executed although no grasp had a clear approach).
    pub margin: f64,
    /// Whether the view was looked at again before planning it.
    pub looked_again: bool,
    /// How far the object's centre of mass rose, metres.
    pub lift_m: f64,
}

impl ExecutedGrasp {
    /// Whether the arm's planner refused it (it costs no attempt).
    fn refused(&self) -> bool {
        self.failure.as_deref() == Some(ExecutionFailure::Unreachable.name())
    }
}

/// What executing the episode's grasp gave.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ExecutionRecord {
    /// Whether a grasp held.
    pub held: bool,
    /// Every grasp executed, in order.
    pub attempts: Vec<ExecutedGrasp>,
    /// Why execution stopped without a hold.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stopped: Option<String>,
}

/// The execution in progress.
#[derive(Debug, Clone)]
pub(super) struct Executing {
    /// The exploration's verdict.
    end: EpisodeEnd,
    /// The grasp report plans are taken from: the last cycle's, or a look's.
    report: GraspReport,
    /// The grasp in flight.
    chosen: GraspPlan,
    /// Contacts of the grasps that failed.
    failed: Vec<[P3; 2]>,
    attempts: Vec<ExecutedGrasp>,
    looked_again: bool,
    /// The request in flight, sent again after a stateless actor's restart.
    pub(super) request: CycleRequest,
}

impl Executing {
    /// Whether the request in flight is a look (answered by a grasp report).
    pub(super) fn looking(&self) -> bool {
        self.request.kind == RequestKind::Look as u32
    }
}

fn contacts(p: &GraspPlan) -> [P3; 2] {
    p.contacts_m
        .map(|c| P3::new(c[0] as f32, c[1] as f32, c[2] as f32))
}

/// The best plan not near a failed grasp; the unchecked found grasp only
/// before any failure.
fn choose(report: &GraspReport, failed: &[[P3; 2]]) -> Option<GraspPlan> {
    let near_failed = |p: &GraspPlan| failed.iter().any(|f| same_contacts(&contacts(p), f));
    report
        .plans()
        .iter()
        .find(|p| (p.checked == 1 || failed.is_empty()) && !near_failed(p))
        .copied()
}

impl EpisodeMachine {
    /// The exploration ended with a good grasp in `report`: execute it.
    pub(super) fn begin_execution(&mut self, end: EpisodeEnd, report: GraspReport) -> Vec<Action> {
        self.phase = Phase::Execute(Box::new(Executing {
            end,
            report,
            chosen: GraspPlan::default(),
            failed: Vec::new(),
            attempts: Vec::new(),
            looked_again: false,
            request: CycleRequest::default(),
        }));
        self.next_grasp()
    }

    fn executing(&mut self) -> Option<&mut Executing> {
        match &mut self.phase {
            Phase::Execute(x) => Some(x),
            Phase::Explore => None,
        }
    }

    /// Asks motion to execute the next grasp, or ends the episode when none is left.
    fn next_grasp(&mut self) -> Vec<Action> {
        let base = self.request(RequestKind::Execute);
        let Some(x) = self.executing() else {
            return Vec::new();
        };
        let Some(plan) = choose(&x.report, &x.failed) else {
            return self
                .end_execution(false, Some("no untried grasp with a clear approach".into()));
        };
        x.chosen = plan;
        x.request = CycleRequest {
            execution: x.attempts.len() as u32 + 1,
            gripper_pose: plan.gripper_pose,
            width_m: plan.width_m,
            ..base
        };
        vec![Action::Issue(x.request)]
    }

    /// Motion's report of the grasp in flight.
    pub(super) fn executed(&mut self, r: &ExecutionReport) -> Vec<Action> {
        let Some(x) = self
            .executing()
            .filter(|x| x.request.execution == r.execution)
        else {
            return Vec::new();
        };
        if x.looking() {
            return Vec::new();
        }
        let failure = r.failure().ok().filter(|_| r.held == 0);
        x.attempts.push(ExecutedGrasp {
            failure: failure.map(|f| f.name().to_string()),
            reason: r.reason.as_str().to_string(),
            margin: x.chosen.margin,
            looked_again: x.looked_again,
            lift_m: r.lift_m,
        });
        if r.held == 1 {
            return self.end_execution(true, None);
        }
        x.failed.push(contacts(&x.chosen));
        // The evaluator's order: spent attempts end it before a failed
        // recovery does (motion recovers after every failure, not knowing
        // whether another attempt follows).
        let refused = x.attempts.iter().filter(|a| a.refused()).count();
        if attempts_spent(x.attempts.len(), refused) {
            return self.end_execution(false, Some(spent_why(refused)));
        }
        if r.stopped == 1 {
            let why = r.stopped_why.as_str().to_string();
            return self.end_execution(false, Some(why));
        }
        if r.moved == 0 {
            return self.next_grasp();
        }
        // The object moved: the cloud no longer shows it; look again, as
        // the next cycle of the episode.
        x.looked_again = true;
        let execution = x.attempts.len() as u32;
        self.cycle += 1;
        let look = CycleRequest {
            execution,
            ..self.request(RequestKind::Look)
        };
        match self.executing() {
            Some(x) => {
                x.request = look;
                vec![Action::Issue(look)]
            }
            None => Vec::new(),
        }
    }

    /// A look's grasp report: plan the next grasp on it.
    pub(super) fn looked(&mut self, g: &GraspReport) -> Vec<Action> {
        let Some(x) = self.executing().filter(|x| x.looking()) else {
            return Vec::new();
        };
        x.report = *g;
        self.next_grasp()
    }

    /// Fusion could not fuse the look: no further attempt (a corrupt cloud
    /// replays the episode, as while exploring).
    pub(super) fn look_failed(&mut self, n: &Notice, reason: &str) -> Vec<Action> {
        match self.executing() {
            Some(x) if x.looking() && x.request.tag.cycle == n.tag.cycle => {}
            _ => return Vec::new(),
        }
        let why = format!("looking again after a failed grasp: {reason}");
        self.end_execution(false, Some(why))
    }

    pub(super) fn end_execution(&mut self, held: bool, stopped: Option<String>) -> Vec<Action> {
        let Some(x) = self.executing() else {
            return Vec::new();
        };
        let record = ExecutionRecord {
            held,
            attempts: std::mem::take(&mut x.attempts),
            stopped,
        };
        let end = x.end;
        self.finished = true;
        let mut outcome = self.outcome(end, None);
        outcome.execution = Some(record);
        vec![Action::Finish(outcome)]
    }
}
