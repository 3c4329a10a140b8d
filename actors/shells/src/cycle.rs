//! The six actor shells of the closed loop: motion, sensor, fusion, grasp,
//! encoder and policy. Each binds one pure core (the same functions the
//! in-process engine calls) to runtime ports; none keeps state that cannot
//! be rebuilt from the messages it receives, so the supervisor recovers a
//! killed actor by replaying the episode's requests.
//!
//! Data path: motion -> `camera` -> sensor -> `frame` (an organised cloud of
//! width x height points, written in place into a loaned sample) -> fusion,
//! which reads the points where they lie -> `fused` -> grasp (-> `grasp`,
//! to the supervisor) and encoder (-> `state`) -> policy (-> `direction`, to
//! the supervisor).

use crate::config_params;
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion};
use std::cell::RefCell;
use vantage_episode::baselines::{heuristic_direction, random_direction};
use vantage_episode::{initial_sphere, scene_at, settle_trial, EpisodeConfig, Policy, Stream};
use vantage_perception::fusion::DepthView;
use vantage_perception::{
    encode, synthesize, Fusion, FusionConfig, FusionError, FusionOutput, GraspConfig, GraspError,
    HafConfig, Plane,
};
use vantage_runtime::descriptor::{ActorSpec, ParamKind, ParamSpec, ParamValue, Params};
use vantage_runtime::event_loop::{self, Flow, Wake};
use vantage_runtime::port::{
    Publisher, SlicePublisher, SliceSubscriber, Subscriber, TopicOptions, Wakeable,
};
use vantage_runtime::{iox, RunId};
use vantage_scene::camera::{Renderer, Scene};
use vantage_scene::objects::{library, ObjectModel};
use vantage_scene::rng::Rng;
use vantage_scene::viewsphere::{View, Viewsphere};
use vantage_schemas::{
    CameraState, CycleRequest, DirectionReport, FrameHeader, FusedHeader, GraspFailure,
    GraspReport, Notice, NoticeReason, Point, Pose, RequestKind, Stage, StateMsg, Tag, Validate,
};

/// The closed loop's topics, shared by the shells and the supervisor.
pub mod topics {
    pub const REQUEST: &str = "request";
    pub const CAMERA: &str = "camera";
    pub const FRAME: &str = "frame";
    pub const FUSED: &str = "fused";
    pub const GRASP: &str = "grasp";
    pub const STATE: &str = "state";
    pub const DIRECTION: &str = "direction";
    /// Rejections (a corrupt message) so the supervisor re-issues at once.
    pub const NOTICE: &str = "notice";
}

/// Largest fused payload: object points and their viewpoints, table, unexplored.
pub const FUSED_CAPACITY: usize = 400_000;

/// Queue sizes for the small messages of the loop (every end must agree).
pub fn small_topic() -> TopicOptions {
    TopicOptions {
        subscriber_buffer: 16,
        history: 0,
        max_subscribers: 6,
        max_publishers: 6,
    }
}

/// Queue sizes for the clouds: a newer cloud supersedes an unread older one.
pub fn cloud_topic() -> TopicOptions {
    TopicOptions {
        subscriber_buffer: 2,
        history: 0,
        max_subscribers: 6,
        max_publishers: 6,
    }
}

fn param(
    name: &'static str,
    kind: ParamKind,
    default: ParamValue,
    range: Option<(f64, f64)>,
    doc: &'static str,
) -> ParamSpec {
    ParamSpec {
        name,
        kind,
        default,
        range,
        doc,
    }
}

pub fn specs() -> Vec<ActorSpec> {
    let mut sensor = config_params::specs::<vantage_scene::camera::CameraConfig>("depth camera");
    sensor.push(param(
        "corrupt_rate",
        ParamKind::Float,
        ParamValue::Float(0.0),
        Some((0.0, 1.0)),
        "fault injection: share of clouds sent corrupt (NaN points or truncated)",
    ));
    vec![
        ActorSpec {
            kind: "motion",
            doc: "owns the rapier world; moves the camera on the viewsphere",
            params: vec![param(
                "check_reach",
                ParamKind::Bool,
                ParamValue::Bool(true),
                None,
                "refuse views the arm's inverse kinematics cannot reach",
            )],
        },
        ActorSpec {
            kind: "sensor",
            doc: "renders the depth cloud of each camera pose, zero-copy to fusion",
            params: sensor,
        },
        ActorSpec {
            kind: "fusion",
            doc: "fuses each cloud into the episode's object, table and unexplored clouds",
            params: config_params::specs::<FusionConfig>("fusion (docs/method.md section 5)"),
        },
        ActorSpec {
            kind: "grasp",
            doc: "antipodal grasp synthesis on the fused cloud",
            params: config_params::specs::<GraspConfig>(
                "grasp synthesis (docs/method.md section 6)",
            ),
        },
        ActorSpec {
            kind: "encoder",
            doc: "the 52-number HAF state of the fused cloud",
            params: config_params::specs::<HafConfig>("HAF encoder (docs/method.md section 7)"),
        },
        ActorSpec {
            kind: "policy",
            doc: "chooses the next direction: the learned policy or a baseline",
            params: vec![
                param(
                    "method",
                    ParamKind::Str,
                    ParamValue::Str("policy".into()),
                    None,
                    "policy, random or heuristic",
                ),
                param(
                    "policy_file",
                    ParamKind::Str,
                    ParamValue::Str(String::new()),
                    None,
                    "the policy file for method `policy` (empty: the shipped policy, built in)",
                ),
            ],
        },
    ]
}

fn err(e: impl std::fmt::Display) -> String {
    e.to_string()
}

pub fn to_pose(iso: &Isometry3<f64>) -> Pose {
    let q = iso.rotation.quaternion();
    Pose {
        position_m: iso.translation.vector.into(),
        orientation_xyzw: [q.i, q.j, q.k, q.w],
    }
}

pub fn from_pose(p: &Pose) -> Isometry3<f64> {
    let [x, y, z, w] = p.orientation_xyzw;
    Isometry3::from_parts(
        Translation3::from(p.position_m),
        UnitQuaternion::new_unchecked(Quaternion::new(w, x, y, z)),
    )
}

/// The object of a request by its built-in index.
pub fn object_by_id(id: u32) -> Result<ObjectModel, String> {
    library()
        .into_iter()
        .nth(id as usize)
        .ok_or_else(|| format!("object id {id} is not in the library (see `vantage objects`)"))
}

fn run_loop(
    inputs: &[&dyn Wakeable],
    handler: impl FnMut(Wake) -> Result<Flow, String>,
) -> Result<(), String> {
    event_loop::run(inputs, None, handler)
        .map(|_| ())
        .map_err(err)
}

// ---------------------------------------------------------------- motion

struct MotionEpisode {
    key: (u64, u32, u32, u64),
    world: vantage_physics::World,
    object_id: u32,
    object_pose: Isometry3<f64>,
    start: View,
    view: View,
    /// The last cycle served, and what was sent for it (a repeat is answered again).
    served: Option<(u32, CameraState)>,
}

pub fn run_motion(run: &RunId, name: &str, params: &Params) -> Result<(), String> {
    let check_reach = params.boolean("check_reach")?;
    let node = iox::node(name).map_err(err)?;
    let requests: Subscriber<CycleRequest> =
        Subscriber::new(&node, run, topics::REQUEST, small_topic()).map_err(err)?;
    let camera: Publisher<CameraState> =
        Publisher::new(&node, run, topics::CAMERA, small_topic()).map_err(err)?;
    vantage_runtime::announce_ready();
    let config = EpisodeConfig::new();
    let mut episode: Option<MotionEpisode> = None;
    let inputs: [&dyn Wakeable; 1] = [&requests];
    run_loop(&inputs, |_| {
        while let Some(req) = requests.receive().map_err(err)? {
            if let Err(e) = req.validate() {
                eprintln!(
                    "[{name}] rejected request {}/{}: {e}",
                    req.tag.episode, req.tag.cycle
                );
                continue;
            }
            match serve_motion(&req, &mut episode, &config, check_reach) {
                Ok(state) => camera.send(state).map_err(err)?,
                Err(e) => eprintln!(
                    "[{name}] episode {} cycle {}: {e}",
                    req.tag.episode, req.tag.cycle
                ),
            }
        }
        Ok(Flow::Continue)
    })
}

fn serve_motion(
    req: &CycleRequest,
    episode: &mut Option<MotionEpisode>,
    config: &EpisodeConfig,
    check_reach: bool,
) -> Result<CameraState, String> {
    let t = req.tag;
    let key = (t.run, t.episode, t.attempt, t.seed);
    let kind = req.kind().map_err(err)?;
    if let Some(ep) = episode.as_ref().filter(|e| e.key == key) {
        if let Some((_, sent)) = ep.served.filter(|(c, _)| *c == t.cycle) {
            // A re-issued request: answer again, do not move again.
            let mut again = sent;
            again.tag.stamps_ns = t.stamps_ns;
            again.tag.stamp(Stage::Motion);
            return Ok(again);
        }
    }
    let driven = req.driven == 1;
    let (asked, made, replaced, move_s);
    match kind {
        RequestKind::Start => {
            let object = object_by_id(req.object_id)?;
            let settled = settle_trial(&object, t.seed, config).map_err(err)?;
            let (world, pose) = (settled.world, settled.pose);
            let start = View {
                theta_rad: req.initial_theta_rad,
                phi_rad: req.initial_phi_rad,
            };
            let mut ep = MotionEpisode {
                key,
                world,
                object_id: req.object_id,
                object_pose: pose,
                start,
                view: start,
                served: None,
            };
            if driven {
                // Settled as fast as the machine steps (as in lockstep, so the
                // object rests where the evaluator's does); from here on
                // physics is paced by the wall clock.
                ep.world.config.clock = vantage_physics::Clock::Realtime;
                // The first view is placed: driving there from home would
                // sweep the arm past its base for 10 to 19 s.
                let camera = initial_sphere(config).camera_pose(&start);
                ep.world.move_camera(&camera, true).map_err(err)?;
            }
            *episode = Some(ep);
            (asked, made, replaced, move_s) = (0, 0, 0, 0.0);
        }
        RequestKind::Step => {
            let ep = episode.as_mut().filter(|e| e.key == key).ok_or(
                "a step for an episode that was not started here (re-issue from its start)",
            )?;
            let sphere = Viewsphere::new(Point3::from(req.centre_m), config.viewsphere);
            let d = vantage_schemas::Direction::from_index(req.direction).map_err(err)?;
            let world = &ep.world;
            // Reach is judged from the home configuration, as the in-process
            // engine judges it, so both refuse the same moves.
            let reach = |v: &View| {
                !check_reach
                    || world
                        .solve_ik_from(
                            &world.flange_for_camera(&sphere.camera_pose(v)),
                            &vantage_physics::HOME,
                        )
                        .is_ok()
            };
            let mut rng = Stream::Replace {
                k: t.cycle as usize - 1,
            }
            .rng(t.seed);
            let outcome = sphere
                .move_or_replace(&ep.view, d, &mut rng, reach)
                .ok_or("no valid move from this view")?;
            ep.view = outcome.view();
            let secs = if driven {
                let r = ep
                    .world
                    .move_camera(&sphere.camera_pose(&ep.view), false)
                    .map_err(err)?;
                r.sim_s
            } else {
                0.0
            };
            (asked, made, replaced, move_s) = (
                d.index() as u32,
                outcome.direction().index() as u32,
                (outcome.direction() != d) as u32,
                secs,
            );
        }
    }
    let ep = episode.as_mut().ok_or("no episode")?;
    let sphere = if t.cycle == 0 {
        initial_sphere(config)
    } else {
        Viewsphere::new(Point3::from(req.centre_m), config.viewsphere)
    };
    let camera_pose = if driven {
        ep.world.camera_pose()
    } else {
        sphere.camera_pose(&ep.view)
    };
    let mut tag = t;
    tag.stamp(Stage::Motion);
    let state = CameraState {
        tag,
        object_id: ep.object_id,
        replaced,
        object_pose: to_pose(&ep.object_pose),
        camera_pose: to_pose(&camera_pose),
        view_rad: [ep.view.theta_rad, ep.view.phi_rad],
        start_rad: [ep.start.theta_rad, ep.start.phi_rad],
        asked,
        made,
        move_s,
    };
    ep.served = Some((t.cycle, state));
    Ok(state)
}

// ---------------------------------------------------------------- sensor

pub fn run_sensor(run: &RunId, name: &str, params: &Params) -> Result<(), String> {
    let camera_config: vantage_scene::camera::CameraConfig = config_params::config(params)?;
    let corrupt_rate = params.float("corrupt_rate")?;
    let node = iox::node(name).map_err(err)?;
    let camera: Subscriber<CameraState> =
        Subscriber::new(&node, run, topics::CAMERA, small_topic()).map_err(err)?;
    let n = (camera_config.width * camera_config.height) as usize;
    let frames: SlicePublisher<FrameHeader, Point> =
        SlicePublisher::new(&node, run, topics::FRAME, n, cloud_topic()).map_err(err)?;
    let mut renderer = Renderer::new(camera_config)?;
    vantage_runtime::announce_ready();
    let intr = renderer.intrinsics();
    let mut scene: Option<((u32, [u64; 7]), Scene)> = None;
    // Chaos draws differ per process on purpose.
    let mut chaos = Rng::new(std::process::id() as u64 ^ vantage_schemas::monotonic_ns());
    let inputs: [&dyn Wakeable; 1] = [&camera];
    run_loop(&inputs, |_| {
        // Only the newest pose matters; older ones are superseded.
        let mut latest = None;
        while let Some(c) = camera.receive().map_err(err)? {
            latest = Some(c);
        }
        let Some(cam) = latest else {
            return Ok(Flow::Continue);
        };
        if let Err(e) = cam.validate() {
            eprintln!(
                "[{name}] rejected camera state {}/{}: {e}",
                cam.tag.episode, cam.tag.cycle
            );
            return Ok(Flow::Continue);
        }
        let pose_key = (cam.object_id, {
            let p = cam.object_pose;
            let mut k = [0u64; 7];
            for (i, v) in p.position_m.iter().chain(&p.orientation_xyzw).enumerate() {
                k[i] = v.to_bits();
            }
            k
        });
        if scene.as_ref().is_none_or(|(k, _)| *k != pose_key) {
            let object = object_by_id(cam.object_id)?;
            let at = scene_at(&object, &from_pose(&cam.object_pose)).map_err(err)?;
            scene = Some((pose_key, at));
        }
        let Some((_, s)) = scene.as_mut() else {
            return Ok(Flow::Continue);
        };
        let mut noise = Stream::Noise {
            frame: cam.tag.cycle as usize,
        }
        .rng(cam.tag.seed);
        let frame = renderer.render(s, &from_pose(&cam.camera_pose), &mut noise)?;
        let mut tag = cam.tag;
        tag.stamp(Stage::Capture);
        let (w, depth) = (frame.width as usize, &frame.depth_m);
        let corrupt = corrupt_rate > 0.0 && chaos.uniform() < corrupt_rate;
        let truncate = corrupt && chaos.uniform() < 0.5;
        let nan_at = if corrupt && !truncate {
            chaos.below(n)
        } else {
            usize::MAX
        };
        let len = if truncate { n / 2 } else { n };
        if corrupt {
            eprintln!(
                "[{name}] chaos: sending cloud {}/{} {}",
                tag.episode,
                tag.cycle,
                if truncate {
                    "truncated"
                } else {
                    "with a NaN point"
                }
            );
        }
        // Written in place into the loaned sample: no copy, no serialisation.
        frames
            .send_from_fn(
                len,
                |i| {
                    let d = depth[i];
                    if i == nan_at {
                        return Point::new(f32::NAN, 0.0, d);
                    }
                    let (u, v) = ((i % w) as f32, (i / w) as f32);
                    Point::new(
                        (u + 0.5 - intr.cx) / intr.fx * d,
                        (v + 0.5 - intr.cy) / intr.fy * d,
                        d,
                    )
                },
                |h| {
                    tag.stamp(Stage::SensorSend);
                    *h = FrameHeader {
                        tag,
                        camera: cam,
                        width: frame.width,
                        height: frame.height,
                        point_count: n as u32,
                        _pad: 0,
                        fx: intr.fx,
                        fy: intr.fy,
                        cx: intr.cx,
                        cy: intr.cy,
                        min_range_m: camera_config.min_range_m,
                        max_range_m: camera_config.max_range_m,
                    }
                },
            )
            .map_err(err)?;
        Ok(Flow::Continue)
    })
}

// ---------------------------------------------------------------- fusion

pub fn run_fusion(run: &RunId, name: &str, params: &Params) -> Result<(), String> {
    let config: FusionConfig = config_params::config(params)?;
    let node = iox::node(name).map_err(err)?;
    let frames: SliceSubscriber<FrameHeader, Point> =
        SliceSubscriber::new(&node, run, topics::FRAME, cloud_topic()).map_err(err)?;
    let fused_out: SlicePublisher<FusedHeader, Point> =
        SlicePublisher::new(&node, run, topics::FUSED, FUSED_CAPACITY, cloud_topic())
            .map_err(err)?;
    let notices: Publisher<Notice> =
        Publisher::new(&node, run, topics::NOTICE, small_topic()).map_err(err)?;
    let notice = |tag: Tag, reason: NoticeReason| Notice {
        tag,
        reason: reason as u32,
        _pad: 0,
    };
    vantage_runtime::announce_ready();
    let mut fusion: Option<((u64, u32, u32), Fusion)> = None;
    let mut last: Option<(Tag, FusionOutput)> = None;
    let mut depth = Vec::new();
    let inputs: [&dyn Wakeable; 1] = [&frames];
    run_loop(&inputs, |_| {
        while let Some(sample) = frames.receive().map_err(err)? {
            let h = *sample.header();
            let points = sample.payload();
            if let Err(e) = h.validate_with(points) {
                eprintln!(
                    "[{name}] rejected cloud {}/{} (attempt {}): {e}",
                    h.tag.episode, h.tag.cycle, h.tag.attempt
                );
                notices
                    .send(notice(h.tag, NoticeReason::CorruptCloud))
                    .map_err(err)?;
                continue;
            }
            let key = (h.tag.run, h.tag.episode, h.tag.attempt);
            let out = match &last {
                // A repeat of the frame just fused: send the same answer.
                Some((t, out)) if t.same_cycle(&h.tag) => out.clone(),
                _ => {
                    if h.tag.cycle == 0 || fusion.as_ref().is_none_or(|(k, _)| *k != key) {
                        if h.tag.cycle != 0 {
                            eprintln!("[{name}] cycle {} of an episode not fused here; waiting for its start", h.tag.cycle);
                            continue;
                        }
                        fusion = Some((key, Fusion::new(config)));
                    }
                    let Some((_, f)) = fusion.as_mut() else {
                        continue;
                    };
                    // Read in place: the depth of each pixel is its point's z.
                    depth.clear();
                    depth.extend(points.iter().map(|p| p.z));
                    let view = DepthView {
                        width: h.width,
                        height: h.height,
                        fx: h.fx,
                        fy: h.fy,
                        cx: h.cx,
                        cy: h.cy,
                        depth: &depth,
                        camera_pose: from_pose(&h.camera.camera_pose),
                        min_range_m: h.min_range_m,
                        max_range_m: h.max_range_m,
                    };
                    match f.add(&view) {
                        Ok(out) => out,
                        Err(e) => {
                            eprintln!("[{name}] cloud {}/{}: {e}", h.tag.episode, h.tag.cycle);
                            // An invalid frame may come right next time; a
                            // valid frame without a table or object never will.
                            let reason = match e {
                                e if e.invalid_frame() => NoticeReason::CorruptCloud,
                                FusionError::NoObject => NoticeReason::NoObject,
                                _ => NoticeReason::NoTablePlane,
                            };
                            notices.send(notice(h.tag, reason)).map_err(err)?;
                            continue;
                        }
                    }
                }
            };
            let mut tag = h.tag;
            tag.stamp(Stage::Fusion);
            let header = FusedHeader {
                tag,
                camera: h.camera,
                plane: [
                    out.plane.normal[0],
                    out.plane.normal[1],
                    out.plane.normal[2],
                    out.plane.d,
                ],
                first_centroid: out.first_centroid.coords.into(),
                frames: out.frames as u32,
                object: out.object.len() as u32,
                table: out.table.len() as u32,
                unexplored: out.unexplored.len() as u32,
                _pad: 0,
            };
            let (o, t) = (out.object.len(), out.table.len());
            let total = 2 * o + t + out.unexplored.len();
            let at = |i: usize| -> Point {
                let p = if i < o {
                    out.object[i]
                } else if i < 2 * o {
                    out.object_views[i - o]
                } else if i < 2 * o + t {
                    out.table[i - 2 * o]
                } else {
                    out.unexplored[i - 2 * o - t]
                };
                Point::new(p.x, p.y, p.z)
            };
            if let Err(e) = fused_out.send_from_fn(total, at, |hh| *hh = header) {
                eprintln!("[{name}] {e}");
            }
            last = Some((h.tag, out));
        }
        Ok(Flow::Continue)
    })
}

/// A fused message back into the cores' plain data.
pub fn fused_output(h: &FusedHeader, points: &[Point]) -> FusionOutput {
    let p3 = |p: &Point| Point3::new(p.x, p.y, p.z);
    let (o, t) = (h.object as usize, h.table as usize);
    FusionOutput {
        object: points[..o].iter().map(p3).collect(),
        object_views: points[o..2 * o].iter().map(p3).collect(),
        table: points[2 * o..2 * o + t].iter().map(p3).collect(),
        plane: Plane {
            normal: [h.plane[0], h.plane[1], h.plane[2]],
            d: h.plane[3],
        },
        unexplored: points[2 * o + t..].iter().map(p3).collect(),
        first_centroid: Point3::from(h.first_centroid),
        frames: h.frames as usize,
    }
}

// ---------------------------------------------------------------- grasp and encoder

fn fused_loop(
    run: &RunId,
    name: &str,
    mut serve: impl FnMut(&FusedHeader, FusionOutput) -> Result<(), String>,
) -> Result<(), String> {
    let node = iox::node(name).map_err(err)?;
    let fused: SliceSubscriber<FusedHeader, Point> =
        SliceSubscriber::new(&node, run, topics::FUSED, cloud_topic()).map_err(err)?;
    vantage_runtime::announce_ready();
    let inputs: [&dyn Wakeable; 1] = [&fused];
    run_loop(&inputs, |_| {
        while let Some(sample) = fused.receive().map_err(err)? {
            let h = *sample.header();
            if let Err(e) = h.validate_with(sample.payload()) {
                eprintln!(
                    "[{name}] rejected fused cloud {}/{}: {e}",
                    h.tag.episode, h.tag.cycle
                );
                continue;
            }
            serve(&h, fused_output(&h, sample.payload()))?;
        }
        Ok(Flow::Continue)
    })
}

pub fn run_grasp(run: &RunId, name: &str, params: &Params) -> Result<(), String> {
    let config: GraspConfig = config_params::config(params)?;
    let node = iox::node(&format!("{name}-out")).map_err(err)?;
    let out: Publisher<GraspReport> =
        Publisher::new(&node, run, topics::GRASP, small_topic()).map_err(err)?;
    fused_loop(run, name, |h, fused| {
        let g = synthesize(&fused, &config);
        let mut tag = h.tag;
        tag.stamp(Stage::Grasp);
        let mut r = GraspReport {
            tag,
            object_points: fused.object.len() as u32,
            made: h.camera.made,
            first_centroid: fused.first_centroid.cast::<f64>().coords.into(),
            view_rad: h.camera.view_rad,
            gripper_pose: Pose::IDENTITY,
            ..Default::default()
        };
        match g {
            Ok(g) => {
                r.success = 1;
                r.quality_deg = g.quality_deg as f64;
                r.gripper_pose = to_pose(&g.pose.cast::<f64>());
                r.width_m = g.width_m as f64;
            }
            Err(e) => {
                r.quality_deg = e.best_quality() as f64;
                r.failure = match e {
                    GraspError::TooFewPoints { .. } => GraspFailure::TooFewPoints,
                    GraspError::NoPairAboveThreshold { .. } => GraspFailure::NoPairAboveThreshold,
                    GraspError::AllCollided { .. } => GraspFailure::AllCollided,
                } as u32;
            }
        }
        out.send(r).map_err(err)
    })
}

pub fn run_encoder(run: &RunId, name: &str, params: &Params) -> Result<(), String> {
    let config: HafConfig = config_params::config(params)?;
    let node = iox::node(&format!("{name}-out")).map_err(err)?;
    let out: Publisher<StateMsg> =
        Publisher::new(&node, run, topics::STATE, small_topic()).map_err(err)?;
    fused_loop(run, name, |h, fused| {
        let c = &h.camera;
        let values = encode(
            &fused,
            c.view_rad[0] - c.start_rad[0],
            c.view_rad[1] - c.start_rad[1],
            &config,
        );
        let mut msg = StateMsg {
            tag: h.tag,
            ..Default::default()
        };
        msg.tag.stamp(Stage::Encoder);
        for (slot, v) in msg.values.iter_mut().zip(values) {
            *slot = v;
        }
        out.send(msg).map_err(err)
    })
}

// ---------------------------------------------------------------- policy

pub fn run_policy(run: &RunId, name: &str, params: &Params) -> Result<(), String> {
    let method = params.string("method")?;
    let policy = match method.as_str() {
        "policy" => {
            // An empty file name means the policy built into the binary.
            let file = params.string("policy_file")?;
            let loaded = if file.is_empty() {
                Policy::shipped()
            } else {
                Policy::load(std::path::Path::new(&file))
            };
            Some(loaded.map_err(err)?)
        }
        "random" | "heuristic" => None,
        other => {
            return Err(format!(
                "parameter `method`: `{other}` is not one of policy, random, heuristic"
            ))
        }
    };
    let node = iox::node(name).map_err(err)?;
    let states: Subscriber<StateMsg> =
        Subscriber::new(&node, run, topics::STATE, small_topic()).map_err(err)?;
    let out: Publisher<DirectionReport> =
        Publisher::new(&node, run, topics::DIRECTION, small_topic()).map_err(err)?;
    vantage_runtime::announce_ready();
    let inputs: [&dyn Wakeable; 1] = [&states];
    let policy = RefCell::new(policy);
    run_loop(&inputs, |_| {
        while let Some(s) = states.receive().map_err(err)? {
            if let Err(e) = s.validate() {
                eprintln!(
                    "[{name}] rejected state {}/{}: {e}",
                    s.tag.episode, s.tag.cycle
                );
                continue;
            }
            let step = s.tag.cycle as usize;
            let d = match policy.borrow().as_ref() {
                Some(p) => p.predict(&s.values),
                None if method == "random" => random_direction(s.tag.seed, step),
                None => heuristic_direction(step),
            };
            let mut tag = s.tag;
            tag.stamp(Stage::Policy);
            out.send(DirectionReport {
                tag,
                direction: d.index() as u32,
                _pad: 0,
            })
            .map_err(err)?;
        }
        Ok(Flow::Continue)
    })
}
