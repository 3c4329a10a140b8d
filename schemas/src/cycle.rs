//! The messages of the closed loop (`vantage run`): one exploration cycle
//! travels supervisor -> motion -> sensor -> fusion -> grasp and encoder ->
//! policy -> supervisor. Every message starts with a [`Tag`] that names the
//! cycle (run, episode, cycle, attempt, trial seed) and carries the latency
//! stamps of the stages it has passed, so the supervisor can time each stage
//! and the whole cycle, and can drop answers to superseded attempts.

use crate::execution::{GraspPlan, MAX_PLANS};
use crate::geometry::{Pose, STATE_CAPACITY, STATE_LEN};
use crate::trace::{Stage, MAX_STAGES};
use crate::validate::{finite, in_range, Validate, ValidationError};
use iceoryx2::prelude::ZeroCopySend;

/// Which cycle a message belongs to, and its stage stamps.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("vantage.Tag.v1")]
#[repr(C)]
pub struct Tag {
    /// The run's numeric id (FNV-1a of its name, `vantage_runtime::RunId::as_u64`).
    pub run: u64,
    /// Episode index within the run.
    pub episode: u32,
    /// 0 for the initial view, k after the k-th move.
    pub cycle: u32,
    /// Increases each time the supervisor re-issues a request (after a
    /// timeout or an actor's death); answers to older attempts are ignored.
    pub attempt: u32,
    /// Explicit padding before the 8-byte `seed`; senders write 0.
    pub _pad: u32,
    /// The trial's seed: every random draw of the episode derives from it.
    pub seed: u64,
    /// CLOCK_MONOTONIC ns at which each `Stage` finished (0: not yet).
    pub stamps_ns: [u64; MAX_STAGES],
}

impl Tag {
    /// Stamps `stage` as finished now (CLOCK_MONOTONIC ns), replacing any earlier stamp of it.
    pub fn stamp(&mut self, stage: Stage) {
        self.stamps_ns[stage as usize] = crate::monotonic_ns();
    }
    /// Whether `other` names the same run, episode, cycle and attempt (seed and stamps aside).
    pub fn same_cycle(&self, other: &Tag) -> bool {
        (self.run, self.episode, self.cycle, self.attempt)
            == (other.run, other.episode, other.cycle, other.attempt)
    }
}

/// What the supervisor asks motion to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum RequestKind {
    /// Spawn the object (pose from the tag's seed) and take the initial view.
    Start = 1,
    /// Move one viewsphere step in `direction` around `centre_m`.
    Step = 2,
    /// Execute the grasp `gripper_pose`, `width_m` with the arm (attempt
    /// `execution`); when it fails, let go, go back to the view and let the
    /// object settle. Answered with an `ExecutionReport`.
    Execute = 3,
    /// Look again from the current view with fusion started afresh (a
    /// failed grasp moved the object): answered like a step, with
    /// `CameraState::fresh` set.
    Look = 4,
}

/// Supervisor to motion: one cycle's request.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("vantage.CycleRequest.v2")]
#[repr(C)]
pub struct CycleRequest {
    /// The cycle asked for: run, episode, cycle (0 for Start), attempt and trial seed.
    pub tag: Tag,
    /// `RequestKind` as its integer.
    pub kind: u32,
    /// Built-in object index (`vantage objects`).
    pub object_id: u32,
    /// Azimuth theta of the initial view, radians (Start only).
    pub initial_theta_rad: f64,
    /// Polar angle phi of the initial view, radians (Start only).
    pub initial_phi_rad: f64,
    /// The direction to move in (Step), `Direction` index.
    pub direction: u32,
    /// Move the arm with its motors, paced by the wall clock (realtime), or
    /// place the camera kinematically (lockstep, and a replayed move). For
    /// Start: 1 in a realtime run, whose physics is paced by the wall clock
    /// from then on (the first view is placed either way).
    pub driven: u32,
    /// The viewsphere's centre (Step): the first view's object centroid, m.
    pub centre_m: [f64; 3],
    /// The grasp execution this request belongs to, 1 for the first grasp
    /// tried (Execute, Look); 0 while exploring.
    pub execution: u32,
    /// 1 when a driven step resumes a move a restarted motion lost: the
    /// arm is where `resume_q` says, and moves on from there.
    pub resume: u32,
    /// The grasp to execute (Execute): gripper frame into world, x the
    /// closing axis, z the approach; the identity otherwise.
    pub gripper_pose: Pose,
    /// Distance between the grasp's contacts, metres (Execute); 0 otherwise.
    pub width_m: f64,
    /// The arm's last reported joint angles, radians (when `resume` is 1).
    pub resume_q: [f64; 6],
}

impl CycleRequest {
    /// The decoded `kind`; an unknown code is an `OutOfRange` error.
    pub fn kind(&self) -> Result<RequestKind, ValidationError> {
        match self.kind {
            1 => Ok(RequestKind::Start),
            2 => Ok(RequestKind::Step),
            3 => Ok(RequestKind::Execute),
            4 => Ok(RequestKind::Look),
            other => Err(ValidationError::OutOfRange {
                field: "kind",
                value: other as f64,
                min: 1.0,
                max: 4.0,
            }),
        }
    }
}

impl Validate for CycleRequest {
    fn validate(&self) -> Result<(), ValidationError> {
        let kind = self.kind()?;
        if matches!(kind, RequestKind::Step | RequestKind::Look) {
            // A step moves from the view of the cycle before it; a look
            // follows a cycle too.
            in_range("tag.cycle", self.tag.cycle as f64, 1.0, u32::MAX as f64)?;
        }
        if matches!(kind, RequestKind::Execute | RequestKind::Look) {
            in_range("execution", self.execution as f64, 1.0, u32::MAX as f64)?;
        }
        if kind == RequestKind::Execute {
            self.gripper_pose.validate()?;
            // The widest grasp an 80 mm gripper can close on.
            in_range("width_m", self.width_m, 0.0, 0.2)?;
        }
        in_range("driven", self.driven as f64, 0.0, 1.0)?;
        in_range("resume", self.resume as f64, 0.0, 1.0)?;
        finite("resume_q", &self.resume_q)?;
        finite(
            "initial_view",
            &[self.initial_theta_rad, self.initial_phi_rad],
        )?;
        finite("centre_m", &self.centre_m)?;
        in_range("direction", self.direction as f64, 0.0, 7.0)
    }
}

/// Motion to sensor: where the camera and the object are for this cycle.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("vantage.CameraState.v2")]
#[repr(C)]
pub struct CameraState {
    /// The request's tag, with the Motion stamp added.
    pub tag: Tag,
    /// Built-in object index of the spawned object (`vantage objects`).
    pub object_id: u32,
    /// 1 when the asked direction was refused and replaced.
    pub replaced: u32,
    /// Object frame into world, settled on the table.
    pub object_pose: Pose,
    /// Camera (optical) frame into world at capture.
    pub camera_pose: Pose,
    /// Viewsphere position (theta, phi) of this cycle's view, radians.
    pub view_rad: [f64; 2],
    /// Viewsphere position (theta, phi) of the episode's initial view, radians.
    pub start_rad: [f64; 2],
    /// The direction the request asked for (`Direction` index; 0 for the initial view).
    pub asked: u32,
    /// The direction made, 0 to 7: `asked`, or its random replacement when `replaced` is 1.
    pub made: u32,
    /// Seconds the move took (simulated time when driven, 0 when placed).
    pub move_s: f64,
    /// 1 for a look after a failed grasp: fusion starts afresh from this
    /// frame and the grasp actor plans on it whether or not it finds a good
    /// grasp; else 0.
    pub fresh: u32,
    /// Explicit padding to a multiple of 8 bytes; senders write 0.
    pub _pad: u32,
}

impl Validate for CameraState {
    fn validate(&self) -> Result<(), ValidationError> {
        self.object_pose.validate()?;
        self.camera_pose.validate()?;
        finite("view_rad", &self.view_rad)?;
        finite("start_rad", &self.start_rad)?;
        in_range("made", self.made as f64, 0.0, 7.0)?;
        in_range("fresh", self.fresh as f64, 0.0, 1.0)
    }
}

/// Sensor to fusion: the header of a depth image, camera frame. The payload
/// follows as the sample's slice of `f32`, written in place: row by row,
/// each pixel's depth along the optical axis in metres, 0 where there is no
/// return. Pixel (u, v) at depth d is the point ((u + 0.5 - cx) / fx * d,
/// (v + 0.5 - cy) / fy * d, d). (v2 carried each pixel's x, y, z point: three
/// times the bytes for what the intrinsics already say, which told across
/// hosts.)
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("vantage.FrameHeader.v3")]
#[repr(C)]
pub struct FrameHeader {
    /// The cycle's tag, with the Capture and SensorSend stamps added.
    pub tag: Tag,
    /// The camera state the frame was rendered for.
    pub camera: CameraState,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Depths in the payload (`width * height`), so a reader can check for truncation.
    pub pixel_count: u32,
    /// Explicit padding, so the layout has no hidden bytes; senders write 0.
    pub _pad: u32,
    /// Horizontal focal length, pixels.
    pub fx: f32,
    /// Vertical focal length, pixels.
    pub fy: f32,
    /// Principal point column, pixels (pixel u's centre is at u + 0.5).
    pub cx: f32,
    /// Principal point row, pixels (pixel v's centre is at v + 0.5).
    pub cy: f32,
    /// Nearest depth the camera returns, metres; nearer surfaces read as no return.
    pub min_range_m: f32,
    /// Farthest depth the camera returns, metres; farther surfaces read as no return.
    pub max_range_m: f32,
}

/// Fusion to grasp and encoder: the fused episode so far. The payload holds
/// `object` object points, then `object` unit normals (one per object point,
/// its surface's, facing the cameras that saw it), then `table` table
/// points, then `unexplored` unexplored points, all world frame. (v2 carried
/// the camera position that last saw each point where v3 has its normal;
/// v4 has fusion's voxel size where v3 had padding.)
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("vantage.FusedHeader.v4")]
#[repr(C)]
pub struct FusedHeader {
    /// The frame's tag, with the Fusion stamp added.
    pub tag: Tag,
    /// The camera state of the frame just fused.
    pub camera: CameraState,
    /// Table plane n . p + d = 0, n up.
    pub plane: [f32; 4],
    /// The first view's object centroid: the viewsphere's centre.
    pub first_centroid: [f32; 3],
    /// Frames fused in this episode so far, this one included (1 after the initial view).
    pub frames: u32,
    /// Number of object points, which open the payload (and of their normals, which follow them).
    pub object: u32,
    /// Number of table points (the plane's inliers), after the normals.
    pub table: u32,
    /// Number of unexplored points, which close the payload.
    pub unexplored: u32,
    /// Side of fusion's voxels, metres: grasp synthesis judges pairs
    /// thinner than two of them at the contact across.
    pub voxel_size_m: f32,
}

/// Grasp to supervisor: the planner's answer for one fused cloud.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("vantage.GraspReport.v2")]
#[repr(C)]
pub struct GraspReport {
    /// The fused cloud's tag, with the Grasp stamp added.
    pub tag: Tag,
    /// 1 when a good grasp was found (then `failure` is 0), else 0.
    pub success: u32,
    /// `GraspFailure` code.
    pub failure: u32,
    /// Grasp quality, degrees in [0, 180]; on failure the best pair seen (0 for too few points).
    pub quality_deg: f64,
    /// Gripper frame into world (x closing axis, z approach, origin between the contacts);
    /// the identity when there is no grasp.
    pub gripper_pose: Pose,
    /// Distance between the two contacts, metres; 0 without a grasp.
    pub width_m: f64,
    /// Object points in the fused cloud the planner worked on.
    pub object_points: u32,
    /// The direction made to reach this view (`CameraState::made`; 0 for the initial view).
    pub made: u32,
    /// The first view's object centroid (the viewsphere's centre), world frame, metres.
    pub first_centroid: [f64; 3],
    /// Viewsphere position (theta, phi) of this view, radians.
    pub view_rad: [f64; 2],
    /// Grasps planned for execution in `plans`, best first (0 to `MAX_PLANS`).
    /// Planned when a good grasp was found or the view is a fresh look.
    pub plan_count: u32,
    /// Explicit padding before the plans; senders write 0.
    pub _pad: u32,
    /// The first `plan_count` are the planned grasps.
    pub plans: [GraspPlan; MAX_PLANS],
}

impl GraspReport {
    /// The planned grasps, best first.
    pub fn plans(&self) -> &[GraspPlan] {
        &self.plans[..(self.plan_count as usize).min(MAX_PLANS)]
    }
}

impl Validate for GraspReport {
    fn validate(&self) -> Result<(), ValidationError> {
        in_range("success", self.success as f64, 0.0, 1.0)?;
        in_range("made", self.made as f64, 0.0, 7.0)?;
        in_range("quality_deg", self.quality_deg, 0.0, 180.0)?;
        crate::GraspFailure::from_code(self.failure)?;
        self.gripper_pose.validate()?;
        finite("first_centroid", &self.first_centroid)?;
        finite("view_rad", &self.view_rad)?;
        in_range("plan_count", self.plan_count as f64, 0.0, MAX_PLANS as f64)?;
        self.plans().iter().try_for_each(GraspPlan::validate)
    }
}

/// Encoder to policy: the 52-number HAF state, or 60 numbers with the
/// encoder's information gains.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("vantage.StateMsg.v2")]
#[repr(C)]
pub struct StateMsg {
    /// The fused cloud's tag, with the Encoder stamp added.
    pub tag: Tag,
    /// How many of `values` are the state: [`STATE_LEN`], or
    /// [`STATE_CAPACITY`] with the encoder's `gains`.
    pub len: u32,
    /// Explicit padding; senders write 0.
    pub _pad: u32,
    /// The HAF values (docs/method.md section 7), all finite: 25 object then 25 unexplored cell
    /// heights (5 x 5 grids, index row * 5 + column; along a row world x, or the camera's
    /// right with the encoder's `frame = camera`), then delta theta in (-pi, pi] and delta
    /// phi, radians; with gains, then each direction's information gain (0 to 1); 0 after `len`.
    pub values: [f32; STATE_CAPACITY],
}

impl StateMsg {
    /// The state: the first `len` values (`len` checked by validation).
    pub fn state(&self) -> &[f32] {
        &self.values[..(self.len as usize).min(STATE_CAPACITY)]
    }
}

impl Default for StateMsg {
    fn default() -> Self {
        Self {
            tag: Tag::default(),
            len: STATE_LEN as u32,
            _pad: 0,
            values: [0.0; STATE_CAPACITY],
        }
    }
}

impl Validate for StateMsg {
    fn validate(&self) -> Result<(), ValidationError> {
        let len = self.len as usize;
        if len != STATE_LEN && len != STATE_CAPACITY {
            return Err(ValidationError::NotOneOf {
                field: "len",
                value: len as u64,
                allowed: "52 (HAF) or 60 (HAF and gains)",
            });
        }
        finite("values", &self.values.map(f64::from))
    }
}

/// Policy to supervisor: the chosen direction.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("vantage.DirectionReport.v1")]
#[repr(C)]
pub struct DirectionReport {
    /// The state's tag, with the Policy stamp added.
    pub tag: Tag,
    /// The chosen `Direction` index, 0 to 7 (validated).
    pub direction: u32,
    /// Explicit padding to a multiple of 8 bytes; senders write 0.
    pub _pad: u32,
}

impl Validate for DirectionReport {
    fn validate(&self) -> Result<(), ValidationError> {
        in_range("direction", self.direction as f64, 0.0, 7.0)
    }
}

/// Why an actor could not serve a cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum NoticeReason {
    /// A received cloud failed validation (corrupt or truncated): sending
    /// the cycle again can fix it.
    CorruptCloud = 1,
    /// Fusion found no table plane in the workspace: the same frames give
    /// the same result, so a replay cannot fix it.
    NoTablePlane = 2,
    /// The first view shows no object above the table: deterministic too.
    NoObject = 3,
    /// A replay asked for a view or a grasp its recording does not hold
    /// (a changed parameter took another path): replaying cannot help.
    NotRecorded = 4,
}

impl NoticeReason {
    /// Decodes a received code.
    pub fn from_code(code: u32) -> Result<Self, ValidationError> {
        match code {
            1 => Ok(NoticeReason::CorruptCloud),
            2 => Ok(NoticeReason::NoTablePlane),
            3 => Ok(NoticeReason::NoObject),
            4 => Ok(NoticeReason::NotRecorded),
            other => Err(ValidationError::OutOfRange {
                field: "reason",
                value: other as f64,
                min: 1.0,
                max: 4.0,
            }),
        }
    }

    /// Whether replaying the episode can give another result.
    pub fn replayable(self) -> bool {
        matches!(self, NoticeReason::CorruptCloud)
    }

    /// A short name, as the journal records it.
    pub fn name(self) -> &'static str {
        match self {
            NoticeReason::CorruptCloud => "corrupt cloud",
            NoticeReason::NoTablePlane => "no table plane",
            NoticeReason::NoObject => "no object in the first view",
            NoticeReason::NotRecorded => NOT_RECORDED,
        }
    }
}

/// How a journal names the end of an episode whose replay left its recording.
pub const NOT_RECORDED: &str = "not in the recording (the replay took another path)";

/// Fusion to supervisor: a cycle that could not be served, and why.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("vantage.Notice.v1")]
#[repr(C)]
pub struct Notice {
    /// The tag of the cycle that could not be served.
    pub tag: Tag,
    /// `NoticeReason` as its integer.
    pub reason: u32,
    /// Explicit padding to a multiple of 8 bytes; senders write 0.
    pub _pad: u32,
}

impl Notice {
    /// The decoded reason.
    pub fn reason(&self) -> Result<NoticeReason, ValidationError> {
        NoticeReason::from_code(self.reason)
    }
}

impl Validate for Notice {
    fn validate(&self) -> Result<(), ValidationError> {
        self.reason().map(|_| ())
    }
}

/// Motion to supervisor: the arm's joint angles, every 20 ms of a driven
/// move and at its end, as a real arm's driver publishes its joint states;
/// a restarted motion resumes from the last.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("vantage.ArmState.v1")]
#[repr(C)]
pub struct ArmState {
    /// The tag of the request being served.
    pub tag: Tag,
    /// Joint angles, radians.
    pub q: [f64; 6],
}

impl Validate for ArmState {
    fn validate(&self) -> Result<(), ValidationError> {
        finite("q", &self.q)
    }
}

/// Supervisor to the actor of one stage, and back: a probe its event loop
/// answers between messages, stamping its stage. The heartbeat comes from a
/// thread of its own, so only a handled message shows that the loop runs.
/// The supervisor probes a restarted stateless actor at once: its answer,
/// not the loop's next need of it, ends the recovery.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("vantage.Probe.v1")]
#[repr(C)]
pub struct Probe {
    /// The run; the answerer adds its stage's stamp.
    pub tag: Tag,
    /// The `Stage` whose actor is to answer.
    pub stage: u32,
    /// Explicit padding to a multiple of 8 bytes; senders write 0.
    pub _pad: u32,
}

impl Probe {
    /// The probe for the actor that stamps `stage`.
    pub fn to(run: u64, stage: crate::Stage) -> Self {
        Probe {
            tag: Tag {
                run,
                ..Tag::default()
            },
            stage: stage as u32,
            _pad: 0,
        }
    }
}

impl Validate for Probe {
    fn validate(&self) -> Result<(), ValidationError> {
        let last = (crate::Stage::ALL.len() - 1) as f64;
        in_range("stage", self.stage as f64, 0.0, last)
    }
}
