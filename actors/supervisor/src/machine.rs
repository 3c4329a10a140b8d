//! One episode of the closed loop as a pure state machine.
//!
//! The machine issues cycle requests and takes the answers that come back.
//! Recovery rules, each a unit test below:
//! - a stateless actor (sensor, grasp, encoder, policy) died and restarted:
//!   the current cycle is issued again (motion and fusion answer a repeat
//!   from memory);
//! - a stateful actor (motion, fusion) restarted: its world or cloud is
//!   gone, so the episode is replayed from its start under a new attempt,
//!   with the directions already chosen;
//! - a cycle timed out, or fusion rejected a corrupt cloud: replay;
//! - fusion found no table plane or no object (a valid frame that gives the
//!   same result every time): the episode ends as a recorded failure;
//! - answers to older attempts or cycles, and answers while an actor is
//!   down, are dropped (the re-issue brings fresh ones);
//! - after `max_attempts` attempts the machine gives up on the episode.
//!
//! It reads no clock: the driver stamps requests and times cycles.

mod execute;

pub use execute::{ExecutedGrasp, ExecutionRecord};
use vantage_episode::execution::explore_on;
use vantage_episode::{end_after, EpisodeEnd};
use vantage_schemas::{
    ArmState, CycleRequest, Direction, DirectionReport, ExecutionReport, GraspReport, Notice,
    NoticeReason, RequestKind, Tag,
};

/// Executions of an episode's grasp that faults may cut off in a realtime
/// run before the episode is recorded with its verdict and the reason.
pub const MAX_CUT_EXECUTIONS: u32 = 3;

/// The episode to run.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeSpec {
    /// Index in the run's plan.
    pub index: usize,
    /// The built-in object's index in the library.
    pub object_id: u32,
    /// Its name, for records.
    pub object: String,
    /// The trial's seed.
    pub seed: u64,
    /// The initial view (theta, phi), radians.
    pub start: [f64; 2],
}

/// Settings the machine needs from the run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MachineConfig {
    /// The run's id as a number (every tag carries it).
    pub run: u64,
    /// Moves before the episode counts as a failure.
    pub max_steps: usize,
    /// Drive the arm (realtime) rather than place the camera (lockstep).
    pub driven: bool,
    /// Attempts at one episode before giving up.
    pub max_attempts: u32,
    /// Cycle timeouts in a row at the same cycle before giving up: an actor
    /// that rejects its input every time, answers wrongly or hangs must not
    /// make the run retry for its every attempt.
    pub max_timeouts: u32,
    /// Execute the grasp an episode found (found and held are recorded apart).
    pub execute: bool,
    /// With execution: a hard episode explores on past its good grasp until
    /// the planner expects a grasp to hold (`execution::explore_on`).
    pub explore_for_hold: bool,
}

/// What happened.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// The grasp planner's answer (validated by the driver; boxed, as it
    /// carries the planned grasps).
    Grasp(Box<GraspReport>),
    /// The policy's direction (validated by the driver).
    Direction(DirectionReport),
    /// Motion's report of an executed grasp (validated by the driver; boxed
    /// for its texts).
    Execution(Box<ExecutionReport>),
    /// The arm's joint angles during a driven move (validated by the driver).
    Arm(ArmState),
    /// An actor could not serve a cycle (validated by the driver).
    Notice(Notice),
    /// An actor process died.
    Died {
        /// Its name.
        actor: String,
    },
    /// A dead actor is running again.
    Restarted {
        /// Its name.
        actor: String,
        /// Whether it holds episode state (motion's world, fusion's cloud).
        stateful: bool,
    },
    /// The current request got no answer in time.
    Timeout,
}

/// What the driver must do.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    /// Send this request (the driver stamps its send time).
    Issue(CycleRequest),
    /// A cycle is complete: the stamps of its grasp report and, when a move
    /// follows, of its direction.
    CycleDone {
        /// The grasp report's tag.
        grasp: Tag,
        /// The direction's tag, None for the episode's last cycle.
        direction: Option<Tag>,
    },
    /// The first answer after a death: the recovery is over.
    Recovered,
    /// An executed grasp's report came in (the driver times the execution).
    Executed,
    /// The episode is over.
    Finish(Outcome),
    /// The episode cannot be finished.
    GiveUp(String),
}

/// The answer a request waits for, and so the parts that owe it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Owed {
    /// The grasp report: motion (which places or drives the camera and
    /// says where it is), sensor, fusion and grasp.
    Grasp,
    /// The direction: encoder and policy.
    Direction,
    /// The execution report: motion.
    Execution,
    /// The grasp report of a look after a failed grasp: motion, sensor,
    /// fusion and grasp.
    Look,
}

/// How an episode went.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// The initial view had no good grasp.
    pub hard: bool,
    /// Moves until a good grasp; None when none came.
    pub success_after: Option<usize>,
    /// Best quality after the initial view and after each move, degrees.
    pub qualities: Vec<f32>,
    /// Directions asked for.
    pub asked: Vec<Direction>,
    /// Directions made (a refused move is replaced).
    pub made: Vec<Direction>,
    /// Attempts it took (1 without faults).
    pub attempts: u32,
    /// Why the episode ended without the loop's verdict, if it did.
    pub failure: Option<String>,
    /// The grasp's execution, when the episode found one and the run executes.
    pub execution: Option<ExecutionRecord>,
    /// Moves made when the grasp was executed, for a hard episode that
    /// explored on for a hold (`vantage eval --execute` records the same).
    pub executed_after: Option<usize>,
}

/// Where in the episode the machine is.
#[derive(Debug, Clone)]
enum Phase {
    /// Views, fusion, grasp synthesis and moves, until the loop's verdict.
    Explore,
    /// Executing the grasp found (boxed: it holds a whole grasp report).
    Execute(Box<execute::Executing>),
}

/// Counts over the episode, for the run's summary.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counters {
    /// Requests sent again after a death, timeout or rejection.
    pub reissued: usize,
    /// Corrupt clouds rejected by fusion.
    pub rejected: usize,
}

/// One episode in flight.
#[derive(Debug, Clone)]
pub struct EpisodeMachine {
    spec: EpisodeSpec,
    config: MachineConfig,
    attempt: u32,
    cycle: u32,
    /// Directions asked at cycles 0, 1, ... (kept across attempts).
    asked: Vec<Direction>,
    qualities: Vec<f32>,
    made: Vec<Direction>,
    centre_m: [f64; 3],
    /// The search's verdict once a good grasp was found (an episode that
    /// explores on for a hold goes on past it).
    found: Option<EpisodeEnd>,
    /// The last good view's report: execution plans on it.
    last_good: Option<GraspReport>,
    executed_after: Option<usize>,
    grasp: Option<GraspReport>,
    direction: Option<DirectionReport>,
    /// Dead actors not yet back.
    waiting_for: Vec<String>,
    /// A stateful actor restarted since the last issue.
    lost_state: bool,
    /// A death was seen and no answer has come since.
    recovering: bool,
    finished: bool,
    phase: Phase,
    /// The arm's last reported joint angles, with the cycle whose move
    /// they belong to: a replayed episode resumes that move from them.
    arm: Option<(u32, [f64; 6])>,
    /// Executions a replay cut off.
    cut_executions: u32,
    /// Cycle timeouts in a row at one cycle (and phase), and where: a
    /// replay re-answers the cycles before, so only getting further resets it.
    timeouts: u32,
    timeout_at: Option<(u32, bool)>,
    /// What the episode has counted so far.
    pub counters: Counters,
}

impl EpisodeMachine {
    /// A new episode; `start` gives its first actions.
    pub fn new(spec: EpisodeSpec, config: MachineConfig) -> Self {
        Self {
            spec,
            config,
            attempt: 1,
            cycle: 0,
            asked: Vec::new(),
            qualities: Vec::new(),
            made: Vec::new(),
            centre_m: [0.0; 3],
            found: None,
            last_good: None,
            executed_after: None,
            grasp: None,
            direction: None,
            waiting_for: Vec::new(),
            lost_state: false,
            recovering: false,
            finished: false,
            phase: Phase::Explore,
            arm: None,
            cut_executions: 0,
            timeouts: 0,
            timeout_at: None,
            counters: Counters::default(),
        }
    }

    /// Whether a grasp found is being executed (or looked at again).
    pub fn in_execution(&self) -> bool {
        matches!(self.phase, Phase::Execute(_))
    }

    /// The episode being run.
    pub fn spec(&self) -> &EpisodeSpec {
        &self.spec
    }

    /// Whether an actor is down (the driver stops timing the cycle).
    pub fn waiting(&self) -> bool {
        !self.waiting_for.is_empty()
    }

    /// The first request.
    pub fn start(&mut self) -> Vec<Action> {
        self.issue()
    }

    /// Takes one event; returns what to do.
    pub fn handle(&mut self, event: Event) -> Vec<Action> {
        if self.finished {
            return Vec::new();
        }
        match event {
            Event::Arm(a) => {
                let t = a.tag;
                if (t.run, t.episode) == (self.config.run, self.spec.index as u32) {
                    self.arm = Some((t.cycle, a.q));
                }
                Vec::new()
            }
            Event::Died { actor } => {
                if !self.waiting_for.contains(&actor) {
                    self.waiting_for.push(actor);
                }
                self.recovering = true;
                Vec::new()
            }
            Event::Restarted { actor, stateful } => self.restarted(&actor, stateful),
            // Answers while an actor is down are dropped: the re-issue after
            // its restart brings fresh ones.
            _ if self.waiting() => Vec::new(),
            Event::Timeout => self.timed_out(),
            Event::Notice(n) => self.notice(&n),
            Event::Grasp(_) if self.grasp.is_some() && matches!(self.phase, Phase::Explore) => {
                Vec::new()
            }
            Event::Grasp(g) if self.current(&g.tag) => {
                let mut actions = self.recovered();
                if matches!(self.phase, Phase::Explore) {
                    self.grasp = Some(*g);
                    actions.extend(self.advance());
                } else {
                    actions.extend(self.looked(&g));
                }
                actions
            }
            // The first answer to a request counts; a repeat (an external
            // actor answering twice) is dropped.
            Event::Direction(_) if self.direction.is_some() => Vec::new(),
            Event::Direction(d) if self.current(&d.tag) && matches!(self.phase, Phase::Explore) => {
                self.direction = Some(d);
                self.advance()
            }
            Event::Execution(r) if self.current(&r.tag) => {
                let mut actions = self.recovered();
                let next = self.executed(&r);
                if !next.is_empty() {
                    actions.push(Action::Executed);
                }
                actions.extend(next);
                actions
            }
            Event::Grasp(_) | Event::Direction(_) | Event::Execution(_) => Vec::new(),
        }
    }

    /// `Recovered` when this is the first answer after a death.
    fn recovered(&mut self) -> Vec<Action> {
        match std::mem::take(&mut self.recovering) {
            true => vec![Action::Recovered],
            false => Vec::new(),
        }
    }

    fn restarted(&mut self, actor: &str, stateful: bool) -> Vec<Action> {
        self.waiting_for.retain(|a| a != actor);
        self.lost_state |= stateful;
        if self.waiting() {
            return Vec::new();
        }
        if std::mem::take(&mut self.lost_state) {
            // Motion's world or fusion's cloud is gone: rebuild it by
            // replaying the episode.
            return self.replay();
        }
        self.counters.reissued += 1;
        self.issue()
    }

    fn notice(&mut self, n: &Notice) -> Vec<Action> {
        let t = &n.tag;
        let this_attempt = (t.run, t.episode, t.attempt)
            == (self.config.run, self.spec.index as u32, self.attempt);
        let Ok(reason) = n.reason() else {
            return Vec::new();
        };
        if !this_attempt {
            return Vec::new();
        }
        if reason.replayable() {
            self.counters.rejected += 1;
            return self.replay();
        }
        if let Phase::Execute(x) = &self.phase {
            if reason == NoticeReason::NotRecorded && !x.looking() {
                // A replay's grasp the run never executed: no verdict.
                return self.end_execution(false, Some(reason.name().to_string()));
            }
            return self.look_failed(n, reason.name());
        }
        // The same frames give the same answer: replaying cannot help.
        self.finished = true;
        let asked = match (reason, t.cycle as usize) {
            (NoticeReason::NotRecorded, c) if c > 0 && c <= self.asked.len() => {
                format!(" (asked {})", self.asked[c - 1].name())
            }
            _ => String::new(),
        };
        vec![Action::Finish(self.outcome(
            EpisodeEnd::Failure,
            Some(format!("cycle {}{asked}: {}", t.cycle, reason.name())),
        ))]
    }

    fn current(&self, t: &Tag) -> bool {
        (t.run, t.episode, t.cycle, t.attempt)
            == (
                self.config.run,
                self.spec.index as u32,
                self.cycle,
                self.attempt,
            )
    }

    /// Moves on once the cycle's grasp report (and, unless it ends the
    /// episode, its direction) is in.
    fn advance(&mut self) -> Vec<Action> {
        let Some(g) = self.grasp else {
            return Vec::new();
        };
        let c = self.cycle as usize;
        self.record(c, &g);
        let replaying = c < self.asked.len();
        if !replaying {
            if let Some(actions) = self.end_search(c, &g) {
                return actions;
            }
        }
        let mut actions = Vec::new();
        if !replaying {
            let Some(d) = self.direction else {
                return actions;
            };
            let Ok(dir) = Direction::from_index(d.direction) else {
                return actions;
            };
            actions.push(Action::CycleDone {
                grasp: g.tag,
                direction: Some(d.tag),
            });
            self.asked.push(dir);
        }
        self.cycle += 1;
        if self.timeout_at.is_some_and(|(at, _)| self.cycle > at) {
            // Got further than where the answers stopped: a later timeout
            // there is no longer "in a row".
            self.timeouts = 0;
            self.timeout_at = None;
        }
        actions.extend(self.issue());
        actions
    }

    /// Whether cycle `c` ends the search, and what follows: a verdict (a
    /// good grasp, or no moves left) ends it, unless the run explores on
    /// for a hold and the view shows no grasp the planner expects to hold.
    fn end_search(&mut self, c: usize, g: &GraspReport) -> Option<Vec<Action>> {
        let max = self.config.max_steps;
        let end = self.found.or_else(|| end_after(c, g.success == 1, max))?;
        let found = end.success_after().is_some();
        let for_hold = self.config.execute && self.config.explore_for_hold && found;
        if found {
            self.found = Some(end);
        }
        // The best plan's margin; with none whose approach is clear, the
        // found grasp's grip alone (`vantage_perception::grasp::plan_unchecked`).
        let margin = (g.success == 1)
            .then(|| g.plans().first().map(|p| p.margin))
            .flatten();
        if for_hold && explore_on(end, c, max, margin) {
            return None;
        }
        let done = Action::CycleDone {
            grasp: g.tag,
            direction: None,
        };
        if self.config.execute && found {
            if for_hold && end.hard() {
                self.executed_after = Some(c);
            }
            let report = self.last_good.unwrap_or(*g);
            let mut actions = vec![done];
            actions.extend(self.begin_execution(end, report));
            return Some(actions);
        }
        self.finished = true;
        Some(vec![done, Action::Finish(self.outcome(end, None))])
    }

    /// Keeps cycle `c`'s quality, the first view's centroid, the move made
    /// and the last good view's report.
    fn record(&mut self, c: usize, g: &GraspReport) {
        put(&mut self.qualities, c, g.quality_deg as f32);
        if g.success == 1 {
            self.last_good = Some(*g);
        }
        if c == 0 {
            self.centre_m = g.first_centroid;
        } else if let Ok(made) = Direction::from_index(g.made) {
            put(&mut self.made, c - 1, made);
        }
    }

    /// The answer the current request waits for.
    pub fn owed(&self) -> Owed {
        match (&self.phase, &self.grasp) {
            (Phase::Execute(x), _) if x.looking() => Owed::Look,
            (Phase::Execute(_), _) => Owed::Execution,
            (Phase::Explore, None) => Owed::Grasp,
            (Phase::Explore, Some(_)) => Owed::Direction,
        }
    }

    /// Timeouts in a row at the cycle that timed out last.
    pub fn timeouts_in_a_row(&self) -> u32 {
        self.timeouts
    }

    /// The current request went unanswered: replay, unless the same cycle
    /// has gone so several times in a row.
    fn timed_out(&mut self) -> Vec<Action> {
        let here = (self.cycle, matches!(self.phase, Phase::Execute(_)));
        match self.timeout_at == Some(here) {
            true => self.timeouts += 1,
            false => self.timeouts = 1,
        }
        self.timeout_at = Some(here);
        if self.timeouts < self.config.max_timeouts {
            return self.replay();
        }
        self.finished = true;
        let owed = match self.owed() {
            Owed::Execution => "no execution report (motion)",
            Owed::Look => {
                "no grasp report of the look after a grasp (motion, sensor, fusion, grasp)"
            }
            Owed::Grasp => "no grasp report (motion, sensor, fusion, grasp)",
            Owed::Direction => "no direction (encoder, policy)",
        };
        let s = &self.spec;
        vec![Action::GiveUp(format!(
            "episode {} ({}, seed {}), cycle {}: {owed} came in {} tries in a row: an actor rejects its input, answers wrongly or hangs (the `rejected` lines and the actors' messages above say which), or the cycle timeout is shorter than a healthy cycle",
            s.index, s.object, s.seed, self.cycle, self.timeouts
        ))]
    }

    /// The episode again from its start, under a new attempt.
    fn replay(&mut self) -> Vec<Action> {
        if matches!(self.phase, Phase::Execute(_)) {
            // An execution in flight starts again once the replay has found
            // the grasp. In realtime, one cut off time after time (faults
            // more often than a grasp's seconds) ends the episode with its
            // verdict; in lockstep a grasp takes milliseconds and is made
            // again exactly, so outcomes do not depend on the faults.
            self.cut_executions += 1;
            if self.config.driven && self.cut_executions >= MAX_CUT_EXECUTIONS {
                let why = format!(
                    "the grasp's execution was cut off {} times (motion or fusion restarted, or no answer in time)",
                    self.cut_executions
                );
                return self.end_execution(false, Some(why));
            }
        }
        self.counters.reissued += 1;
        self.attempt += 1;
        self.cycle = 0;
        self.phase = Phase::Explore;
        self.issue()
    }

    fn issue(&mut self) -> Vec<Action> {
        if self.attempt > self.config.max_attempts {
            // A request that fails the same way every time (an actor
            // reporting an error, not dying) must not loop forever.
            self.finished = true;
            let s = &self.spec;
            return vec![Action::GiveUp(format!(
                "episode {} ({}, seed {}): no answer after {} attempts; the actors' messages above say why",
                s.index, s.object, s.seed, self.config.max_attempts
            ))];
        }
        if let Phase::Execute(x) = &self.phase {
            // A stateless actor restarted during execution: the same request again.
            return vec![Action::Issue(x.request)];
        }
        let c = self.cycle as usize;
        let (kind, direction) = match c {
            0 => (RequestKind::Start, 0),
            _ => (RequestKind::Step, self.asked[c - 1].index() as u32),
        };
        self.grasp = None;
        self.direction = None;
        // A Start is driven in every attempt of a realtime run: it sets the
        // world's clock (its first view is placed either way). A move is
        // driven until its view has been answered: a replay places the
        // cycles already answered, and drives the one a fault cut short.
        let driven = self.config.driven && (c == 0 || c >= self.qualities.len());
        // The move a fault interrupted goes on from where the arm was.
        let resume = self
            .arm
            .filter(|(cycle, _)| driven && c > 0 && *cycle as usize == c && self.attempt > 1);
        vec![Action::Issue(CycleRequest {
            direction,
            // A replayed move (recovery) is placed, not driven again: the
            // arm got there before, and re-driving would take seconds.
            driven: driven as u32,
            resume: resume.is_some() as u32,
            resume_q: resume.map(|(_, q)| q).unwrap_or_default(),
            ..self.request(kind)
        })]
    }

    /// A request of `kind` for the current cycle and attempt.
    fn request(&self, kind: RequestKind) -> CycleRequest {
        let tag = Tag {
            run: self.config.run,
            episode: self.spec.index as u32,
            cycle: self.cycle,
            attempt: self.attempt,
            seed: self.spec.seed,
            ..Default::default()
        };
        CycleRequest {
            tag,
            kind: kind as u32,
            object_id: self.spec.object_id,
            initial_theta_rad: self.spec.start[0],
            initial_phi_rad: self.spec.start[1],
            driven: self.config.driven as u32,
            centre_m: self.centre_m,
            ..Default::default()
        }
    }

    fn outcome(&self, end: EpisodeEnd, failure: Option<String>) -> Outcome {
        Outcome {
            hard: end.hard(),
            success_after: end.success_after(),
            qualities: self.qualities.clone(),
            asked: self.asked.iter().take(self.made.len()).copied().collect(),
            made: self.made.clone(),
            attempts: self.attempt,
            failure,
            execution: None,
            executed_after: self.executed_after,
        }
    }
}

/// Sets element `i`, appending when it is the next one (cycles run in order,
/// and a replay writes the same values again).
fn put<T>(v: &mut Vec<T>, i: usize, value: T) {
    if i < v.len() {
        v[i] = value;
    } else {
        v.push(value);
    }
}

#[cfg(test)]
mod tests;
