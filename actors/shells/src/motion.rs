//! The motion actor: owns the rapier world of the episode and moves the
//! camera on the viewsphere as the supervisor's requests ask.

use crate::config_params::param;
use crate::shell::{say, Actor, Ports};
use crate::wire::{from_pose, object_by_id, to_pose};
use crate::{topics, ActorKind, ShellError};
use nalgebra::{Isometry3, Point3};
use std::cell::RefCell;
use std::rc::Rc;
use vantage_episode::execution::object_moved;
use vantage_episode::{initial_sphere, settle_trial, EpisodeConfig, Stream};
use vantage_physics::{Failure, MoveError, PhysicsError, PlannedMove, World};
use vantage_runtime::descriptor::{ParamKind, ParamSpec, ParamValue, Params};
use vantage_runtime::port::{Publisher, Subscriber};
use vantage_scene::viewsphere::{View, Viewsphere};
use vantage_schemas::{
    ArmState, CameraState, CycleRequest, Direction, ExecutionFailure, ExecutionReport, RequestKind,
    Stage, Tag, Text, Validate,
};

/// Spacing of the waypoints of a camera move along the viewsphere arc, degrees.
pub const ARC_STEP_DEG: f64 = 2.0;

/// The motion actor.
pub struct Motion {
    camera: Publisher<CameraState>,
    executed: Publisher<ExecutionReport>,
    /// The arm's joint states, published from inside the world's steps.
    arm: Rc<RefCell<ArmFeed>>,
    config: EpisodeConfig,
    check_reach: bool,
    episode: Option<Episode>,
}

/// What motion holds of the episode it serves.
struct Episode {
    key: (u64, u32, u32, u64),
    world: World,
    object_id: u32,
    object_pose: Isometry3<f64>,
    start: View,
    view: View,
    /// The last cycle served, and what was sent for it (a repeat is answered again).
    served: Option<(u32, CameraState)>,
    /// The last grasp executed (cycle, execution) and its report, likewise.
    executed: Option<((u32, u32), ExecutionReport)>,
}

/// Where the world's observer publishes the arm's joint angles, and the
/// tag of the request being served.
struct ArmFeed {
    publisher: Publisher<ArmState>,
    tag: Tag,
    /// A viewsphere step is being driven (only such a move is resumed).
    stepping: bool,
    /// A driven step or a grasp is under way: a later request stops it.
    watching: bool,
    /// A second subscriber to the requests, read during a driven step or a
    /// grasp: a request of a later attempt or episode (a replay after
    /// fusion's death) makes what is under way worthless, so it stops and
    /// the event loop serves that request at once instead of seconds later.
    watch: Subscriber<CycleRequest>,
    /// The latest (run, episode, attempt) the watch has read.
    latest: Option<(u64, u32, u32)>,
}

impl ArmFeed {
    /// Publishes the joint angles of a step; says whether what is under
    /// way may go on.
    fn send(&mut self, q: &[f64; 6]) -> bool {
        if self.stepping {
            let state = ArmState {
                tag: self.tag,
                q: *q,
            };
            if let Err(e) = self.publisher.send(state) {
                say(format_args!("arm state not sent: {e}"));
            }
        }
        !(self.watching && self.superseded())
    }

    /// Whether a request later than the one served has arrived, now or
    /// before (the watch may have read it while an older request ran).
    fn superseded(&mut self) -> bool {
        loop {
            match self.watch.receive() {
                Ok(Some(r)) if r.validate().is_ok() => {
                    let seen = (r.tag.run, r.tag.episode, r.tag.attempt);
                    let same_run = self.latest.is_some_and(|l| l.0 == seen.0);
                    if !same_run || self.latest.is_some_and(|l| seen > l) {
                        self.latest = Some(seen);
                    }
                }
                Ok(Some(_)) => {}
                Ok(None) => break,
                Err(e) => {
                    say(format_args!("requests not watched: {e}"));
                    break;
                }
            }
        }
        let t = self.tag;
        self.latest
            .is_some_and(|l| l.0 == t.run && (l.1, l.2) > (t.episode, t.attempt))
    }
}

/// Says that the `what` request `t` asked for stopped after `ran_s` for a
/// later attempt; it has no answer.
fn say_superseded(t: &Tag, what: &str, ran_s: f64) -> Result<(), ShellError> {
    say(format_args!(
        "episode {} cycle {} (attempt {}): the {what} stopped after {ran_s:.2} s, for a later attempt (the episode's replay)",
        t.episode, t.cycle, t.attempt
    ));
    Ok(())
}

/// What one request did to the view.
struct Moved {
    asked: u32,
    made: u32,
    replaced: u32,
    move_s: f64,
}

impl Actor for Motion {
    const KIND: ActorKind = ActorKind::Motion;
    type Inbox = Subscriber<CycleRequest>;

    fn describe() -> (&'static str, Vec<ParamSpec>) {
        let check_reach = param(
            "check_reach",
            ParamKind::Bool,
            ParamValue::Bool(true),
            None,
            "refuse views the arm's inverse kinematics cannot reach",
        );
        (
            "owns the rapier world; moves the camera on the viewsphere",
            vec![check_reach],
        )
    }

    fn open(ports: &Ports<'_>, params: &Params) -> Result<(Self::Inbox, Self), ShellError> {
        let requests = ports.subscriber(topics::REQUEST, topics::small_topic())?;
        let motion = Motion {
            camera: ports.publisher(topics::CAMERA, topics::small_topic())?,
            executed: ports.publisher(topics::EXECUTED, topics::small_topic())?,
            arm: Rc::new(RefCell::new(ArmFeed {
                publisher: ports.publisher(topics::ARM, topics::small_topic())?,
                tag: Tag::default(),
                stepping: false,
                watching: false,
                watch: ports.subscriber(topics::REQUEST, topics::small_topic())?,
                latest: None,
            })),
            config: EpisodeConfig::new(),
            check_reach: params.boolean("check_reach")?,
            episode: None,
        };
        Ok((requests, motion))
    }

    fn handle(&mut self, req: CycleRequest) -> Result<(), ShellError> {
        {
            let mut feed = self.arm.borrow_mut();
            feed.tag = req.tag;
            let kind = req.kind()?;
            feed.stepping = kind == RequestKind::Step && req.driven == 1;
            feed.watching = feed.stepping || kind == RequestKind::Execute;
            // Requests queued behind this one may already be later: then
            // the supervisor has given up on it (a replay), and so does motion.
            if feed.superseded() {
                let t = req.tag;
                say(format_args!(
                    "episode {} cycle {} (attempt {}): not served, a later attempt was asked for",
                    t.episode, t.cycle, t.attempt
                ));
                return Ok(());
            }
        }
        let started_s = self.episode.as_mut().map(|ep| {
            ep.world.clear_halt();
            ep.world.time_s()
        });
        let ran_s = |ep: &Option<Episode>| {
            ep.as_ref().map_or(0.0, |e| e.world.time_s()) - started_s.unwrap_or(0.0)
        };
        if req.kind()? == RequestKind::Execute {
            return match self.execute(&req) {
                Err(ShellError::Physics(PhysicsError::Halted)) => {
                    say_superseded(&req.tag, "grasp", ran_s(&self.episode))
                }
                report => Ok(self.executed.send(report?)?),
            };
        }
        match self.serve(&req) {
            Err(ShellError::Move(MoveError::Halted { .. })) => {
                say_superseded(&req.tag, "move", ran_s(&self.episode))
            }
            state => Ok(self.camera.send(state?)?),
        }
    }
}

impl Motion {
    fn serve(&mut self, req: &CycleRequest) -> Result<CameraState, ShellError> {
        let t = req.tag;
        let key = (t.run, t.episode, t.attempt, t.seed);
        let current = self.episode.as_mut().filter(|e| e.key == key);
        if let Some((_, sent)) = current
            .and_then(|e| e.served)
            .filter(|(c, _)| *c == t.cycle)
        {
            // A re-issued request: answer again, do not move again.
            let mut again = sent;
            again.tag.stamps_ns = t.stamps_ns;
            again.tag.stamp(Stage::Motion);
            return Ok(again);
        }
        let kind = req.kind()?;
        let moved = match kind {
            RequestKind::Start => self.start(req, key)?,
            RequestKind::Step => self.step(req, key)?,
            // A look after a failed grasp: the same view, the object where
            // the grasp left it.
            _ => Moved {
                asked: 0,
                made: 0,
                replaced: 0,
                move_s: 0.0,
            },
        };
        let ep = self.episode.as_mut().filter(|e| e.key == key);
        let ep = ep.ok_or(ShellError::NotStarted)?;
        let camera_pose = if req.driven == 1 {
            ep.world.camera_pose()
        } else {
            sphere_of(req, &self.config).camera_pose(&ep.view)
        };
        let mut tag = t;
        tag.stamp(Stage::Motion);
        let state = CameraState {
            tag,
            object_id: ep.object_id,
            replaced: moved.replaced,
            object_pose: to_pose(&ep.object_pose),
            camera_pose: to_pose(&camera_pose),
            view_rad: [ep.view.theta_rad, ep.view.phi_rad],
            start_rad: [ep.start.theta_rad, ep.start.phi_rad],
            asked: moved.asked,
            made: moved.made,
            move_s: moved.move_s,
            fresh: (kind == RequestKind::Look) as u32,
            _pad: 0,
        };
        ep.served = Some((t.cycle, state));
        Ok(state)
    }

    /// Settles the request's object and places the camera at its first view.
    fn start(
        &mut self,
        req: &CycleRequest,
        key: (u64, u32, u32, u64),
    ) -> Result<Moved, ShellError> {
        let object = object_by_id(req.object_id)?;
        let settled = settle_trial(&object, req.tag.seed, &self.config)?;
        let start = View {
            theta_rad: req.initial_theta_rad,
            phi_rad: req.initial_phi_rad,
        };
        let mut ep = Episode {
            key,
            world: settled.world,
            object_id: req.object_id,
            object_pose: settled.pose,
            start,
            view: start,
            served: None,
            executed: None,
        };
        let feed = Rc::clone(&self.arm);
        ep.world
            .set_observer(Some(Box::new(move |q| feed.borrow_mut().send(q))));
        if req.driven == 1 {
            // Settled as fast as the machine steps (as in lockstep, so the
            // object rests where the evaluator's does); from here on
            // physics is paced by the wall clock.
            ep.world.config.clock = vantage_physics::Clock::Realtime;
            // The first view is placed: driving there from home would
            // sweep the arm past its base for 10 to 19 s.
            let camera = initial_sphere(&self.config).camera_pose(&start);
            ep.world.move_camera(&camera, true)?;
        }
        self.episode = Some(ep);
        Ok(Moved {
            asked: 0,
            made: 0,
            replaced: 0,
            move_s: 0.0,
        })
    }

    /// Moves one step in the requested direction, or a replacement for it.
    fn step(&mut self, req: &CycleRequest, key: (u64, u32, u32, u64)) -> Result<Moved, ShellError> {
        let t = req.tag;
        let ep = self.episode.as_mut().filter(|e| e.key == key);
        let ep = ep.ok_or(ShellError::NotStarted)?;
        let sphere = sphere_of(req, &self.config);
        let asked = Direction::from_index(req.direction)?;
        if req.resume == 1 {
            // A move the last motion process lost: the arm is where it last
            // reported, and goes on from there rather than again.
            let limits = ep.world.config.arm.limits_rad;
            let within = req
                .resume_q
                .iter()
                .zip(limits)
                .all(|(a, [lo, hi])| *a >= lo && *a <= hi);
            if !within {
                return Err(ShellError::BadResume(req.resume_q));
            }
            ep.world.set_joints_kinematic(&req.resume_q);
            say(format_args!(
                "episode {} cycle {}: resuming the move from the arm's last joint state",
                t.episode, t.cycle
            ));
        }
        let (world, check_reach, driven) = (&ep.world, self.check_reach, req.driven == 1);
        let from = sphere.direction_to(&Point3::from(world.camera_pose().translation.vector));
        // Reach is judged from the home configuration, as the in-process
        // engine judges it, so both refuse the same moves; a driven move
        // must also have a clear route there (kept, to drive the one chosen).
        let mut routes: Vec<(View, PlannedMove)> = Vec::new();
        let reach = |v: &View| {
            let flange = world.flange_for_camera(&sphere.camera_pose(v));
            let ik = world.solve_ik_from(&flange, &vantage_physics::HOME).is_ok();
            let mut route = || match world.plan_camera_move(&sphere.arc(&from, v, ARC_STEP_DEG)) {
                Ok(planned) => {
                    routes.push((*v, planned));
                    true
                }
                Err(_) => false,
            };
            !check_reach || (ik && (!driven || route()))
        };
        let mut rng = Stream::Replace {
            k: t.cycle as usize - 1,
        }
        .rng(t.seed);
        let outcome = sphere
            .move_or_replace(&ep.view, asked, &mut rng, reach)
            .ok_or(ShellError::NoMove)?;
        ep.view = outcome.view();
        let move_s = if driven {
            let moved = match routes.iter().find(|(v, _)| *v == ep.view) {
                Some((_, planned)) => {
                    let goal = sphere.camera_pose(&ep.view);
                    ep.world.drive_camera_move(planned, &goal)?
                }
                // Not planned while choosing (reach not checked): plan now.
                None => {
                    let arc = sphere.arc(&from, &ep.view, ARC_STEP_DEG);
                    ep.world.move_camera_along(&arc)?
                }
            };
            ep.world.observe();
            moved.sim_s
        } else {
            0.0
        };
        let made = outcome.direction();
        Ok(Moved {
            asked: asked.index() as u32,
            made: made.index() as u32,
            replaced: (made != asked) as u32,
            move_s,
        })
    }

    /// Executes the request's grasp; when it fails, lets go, goes back to
    /// the view and lets the object settle, and says whether it moved.
    fn execute(&mut self, req: &CycleRequest) -> Result<ExecutionReport, ShellError> {
        let t = req.tag;
        let key = (t.run, t.episode, t.attempt, t.seed);
        let ep = self.episode.as_mut().filter(|e| e.key == key);
        let ep = ep.ok_or(ShellError::NotStarted)?;
        let id = (t.cycle, req.execution);
        if let Some((_, sent)) = ep.executed.filter(|(done, _)| *done == id) {
            // A re-issued request: the grasp was executed, answer again.
            let mut again = sent;
            again.tag.stamps_ns = t.stamps_ns;
            again.tag.stamp(Stage::Motion);
            return Ok(again);
        }
        let before = ep.world.object_pose().ok_or(PhysicsError::NoObject)?;
        let outcome = ep
            .world
            .execute_grasp(&from_pose(&req.gripper_pose), req.width_m)?;
        let mut tag = t;
        tag.stamp(Stage::Motion);
        let mut report = ExecutionReport {
            tag,
            execution: req.execution,
            held: outcome.held as u32,
            failure: outcome.failure.map_or(0, failure_code),
            lift_m: outcome.lift_m,
            reason: Text::new(&outcome.reason),
            ..Default::default()
        };
        // Motion does not know whether another attempt follows (refusals
        // cost none: vantage_episode::execution::attempts_spent), so it
        // recovers after every failure; after the last, the episode ends
        // and the recovery goes unused.
        if !outcome.held {
            let sphere = sphere_of(req, &self.config);
            let camera = sphere.camera_pose(&ep.view);
            match recover(&mut ep.world, &camera, req.driven == 1, &before) {
                Ok(Some(after)) => {
                    report.moved = 1;
                    ep.object_pose = after;
                }
                Ok(None) => {}
                Err(why) => {
                    report.stopped = 1;
                    report.stopped_why = Text::new(&why);
                }
            }
        }
        ep.executed = Some((id, report));
        Ok(report)
    }
}

/// The sphere a request's camera moves on: the initial one for the first
/// view, then the one centred on the first view's object.
fn sphere_of(req: &CycleRequest, config: &EpisodeConfig) -> Viewsphere {
    if req.tag.cycle == 0 {
        initial_sphere(config)
    } else {
        Viewsphere::new(Point3::from(req.centre_m), config.viewsphere)
    }
}

/// After a failed grasp: open, back to the view, wait for the object to
/// rest. Returns where it rests when it moved, or why no further attempt
/// can be made.
fn recover(
    world: &mut World,
    camera: &Isometry3<f64>,
    driven: bool,
    before: &Isometry3<f64>,
) -> Result<Option<Isometry3<f64>>, String> {
    world.release();
    // Driven back as any move is (a planned route), else on a straight line.
    let back = match driven {
        true => world
            .move_camera_along(&[*camera])
            .or_else(|_| world.move_camera(camera, false)),
        false => world.move_camera(camera, true),
    };
    if let Err(e) = back {
        return Err(format!("the view cannot be reached again: {e}"));
    }
    let after = world
        .settle()
        .map_err(|e| format!("after the failed grasp, {e}"))?;
    Ok(object_moved(before, &after).then_some(after))
}

fn failure_code(f: Failure) -> u32 {
    let f = match f {
        Failure::Unreachable => ExecutionFailure::Unreachable,
        Failure::Blocked => ExecutionFailure::Blocked,
        Failure::Missed => ExecutionFailure::Missed,
        Failure::Slipped => ExecutionFailure::Slipped,
        Failure::Dropped => ExecutionFailure::Dropped,
    };
    f as u32
}
