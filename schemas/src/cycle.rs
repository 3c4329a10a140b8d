//! The messages of the closed loop (`vantage run`): one exploration cycle
//! travels supervisor -> motion -> sensor -> fusion -> grasp and encoder ->
//! policy -> supervisor. Every message starts with a [`Tag`] that names the
//! cycle (run, episode, cycle, attempt, trial seed) and carries the latency
//! stamps of the stages it has passed, so the supervisor can time each stage
//! and the whole cycle, and can drop answers to superseded attempts.

use crate::geometry::{Pose, STATE_LEN};
use crate::trace::{Stage, MAX_STAGES};
use crate::validate::{finite, in_range, Validate, ValidationError};
use iceoryx2::prelude::ZeroCopySend;

/// Which cycle a message belongs to, and its stage stamps.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("vantage.Tag.v1")]
#[repr(C)]
pub struct Tag {
    pub run: u64,
    /// Episode index within the run.
    pub episode: u32,
    /// 0 for the initial view, k after the k-th move.
    pub cycle: u32,
    /// Increases each time the supervisor re-issues a request (after a
    /// timeout or an actor's death); answers to older attempts are ignored.
    pub attempt: u32,
    pub _pad: u32,
    /// The trial's seed: every random draw of the episode derives from it.
    pub seed: u64,
    /// CLOCK_MONOTONIC ns at which each `Stage` finished (0: not yet).
    pub stamps_ns: [u64; MAX_STAGES],
}

impl Tag {
    pub fn stamp(&mut self, stage: Stage) {
        self.stamps_ns[stage as usize] = crate::monotonic_ns();
    }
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
}

/// Supervisor to motion: one cycle's request.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("vantage.CycleRequest.v1")]
#[repr(C)]
pub struct CycleRequest {
    pub tag: Tag,
    /// `RequestKind` as its integer.
    pub kind: u32,
    /// Built-in object index (`vantage objects`).
    pub object_id: u32,
    /// Viewsphere position of the initial view, radians (Start).
    pub initial_theta_rad: f64,
    pub initial_phi_rad: f64,
    /// The direction to move in (Step), `Direction` index.
    pub direction: u32,
    /// Move the arm with its motors, paced by the wall clock (realtime), or
    /// place the camera kinematically (lockstep).
    pub driven: u32,
    /// The viewsphere's centre (Step): the first view's object centroid, m.
    pub centre_m: [f64; 3],
}

impl CycleRequest {
    pub fn kind(&self) -> Result<RequestKind, ValidationError> {
        match self.kind {
            1 => Ok(RequestKind::Start),
            2 => Ok(RequestKind::Step),
            other => Err(ValidationError::OutOfRange {
                field: "kind",
                value: other as f64,
                min: 1.0,
                max: 2.0,
            }),
        }
    }
}

impl Validate for CycleRequest {
    fn validate(&self) -> Result<(), ValidationError> {
        if self.kind()? == RequestKind::Step {
            // A step moves from the view of the cycle before it.
            in_range("tag.cycle", self.tag.cycle as f64, 1.0, u32::MAX as f64)?;
        }
        in_range("driven", self.driven as f64, 0.0, 1.0)?;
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
#[type_name("vantage.CameraState.v1")]
#[repr(C)]
pub struct CameraState {
    pub tag: Tag,
    pub object_id: u32,
    /// 1 when the asked direction was refused and replaced.
    pub replaced: u32,
    /// Object frame into world, settled on the table.
    pub object_pose: Pose,
    /// Camera (optical) frame into world at capture.
    pub camera_pose: Pose,
    /// Viewsphere positions (theta, phi), radians: now and at the episode's start.
    pub view_rad: [f64; 2],
    pub start_rad: [f64; 2],
    /// The direction asked for and the one made (`Direction` indices; the
    /// initial view has both 0).
    pub asked: u32,
    pub made: u32,
    /// Seconds the move took (simulated time when driven, 0 when placed).
    pub move_s: f64,
}

impl Validate for CameraState {
    fn validate(&self) -> Result<(), ValidationError> {
        self.object_pose.validate()?;
        self.camera_pose.validate()?;
        finite("view_rad", &self.view_rad)?;
        finite("start_rad", &self.start_rad)?;
        in_range("made", self.made as f64, 0.0, 7.0)
    }
}

/// Sensor to fusion: the header of an organised depth cloud (camera frame;
/// a pixel without a return holds (0, 0, 0)). The points follow as the
/// sample's slice payload, written in place.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("vantage.FrameHeader.v1")]
#[repr(C)]
pub struct FrameHeader {
    pub tag: Tag,
    pub camera: CameraState,
    pub width: u32,
    pub height: u32,
    /// Points in the payload (`width * height`), so a reader can check for truncation.
    pub point_count: u32,
    pub _pad: u32,
    /// Pinhole intrinsics, pixels.
    pub fx: f32,
    pub fy: f32,
    pub cx: f32,
    pub cy: f32,
    pub min_range_m: f32,
    pub max_range_m: f32,
}

/// Fusion to grasp and encoder: the fused episode so far. The payload holds
/// `object` object points, then `object` viewpoints (the camera position
/// that last saw each object point), then `table` table points, then
/// `unexplored` unexplored points, all world frame.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("vantage.FusedHeader.v1")]
#[repr(C)]
pub struct FusedHeader {
    pub tag: Tag,
    pub camera: CameraState,
    /// Table plane n . p + d = 0, n up.
    pub plane: [f32; 4],
    /// The first view's object centroid: the viewsphere's centre.
    pub first_centroid: [f32; 3],
    pub frames: u32,
    pub object: u32,
    pub table: u32,
    pub unexplored: u32,
    pub _pad: u32,
}

/// Grasp to supervisor: the planner's answer for one fused cloud.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("vantage.GraspReport.v1")]
#[repr(C)]
pub struct GraspReport {
    pub tag: Tag,
    pub success: u32,
    /// `GraspFailure` code.
    pub failure: u32,
    pub quality_deg: f64,
    pub gripper_pose: Pose,
    pub width_m: f64,
    pub object_points: u32,
    pub made: u32,
    pub first_centroid: [f64; 3],
    pub view_rad: [f64; 2],
}

impl Validate for GraspReport {
    fn validate(&self) -> Result<(), ValidationError> {
        in_range("success", self.success as f64, 0.0, 1.0)?;
        in_range("made", self.made as f64, 0.0, 7.0)?;
        in_range("quality_deg", self.quality_deg, 0.0, 180.0)?;
        crate::GraspFailure::from_code(self.failure)?;
        self.gripper_pose.validate()?;
        finite("first_centroid", &self.first_centroid)?;
        finite("view_rad", &self.view_rad)
    }
}

/// Encoder to policy: the 52-number HAF state.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("vantage.StateMsg.v1")]
#[repr(C)]
pub struct StateMsg {
    pub tag: Tag,
    pub values: [f32; STATE_LEN],
}

impl Default for StateMsg {
    fn default() -> Self {
        Self {
            tag: Tag::default(),
            values: [0.0; STATE_LEN],
        }
    }
}

impl Validate for StateMsg {
    fn validate(&self) -> Result<(), ValidationError> {
        finite("values", &self.values.map(f64::from))
    }
}

/// Policy to supervisor: the chosen direction.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("vantage.DirectionReport.v1")]
#[repr(C)]
pub struct DirectionReport {
    pub tag: Tag,
    pub direction: u32,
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
}

impl NoticeReason {
    /// Decodes a received code.
    pub fn from_code(code: u32) -> Result<Self, ValidationError> {
        match code {
            1 => Ok(NoticeReason::CorruptCloud),
            2 => Ok(NoticeReason::NoTablePlane),
            3 => Ok(NoticeReason::NoObject),
            other => Err(ValidationError::OutOfRange {
                field: "reason",
                value: other as f64,
                min: 1.0,
                max: 3.0,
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
        }
    }
}

/// Fusion to supervisor: a cycle that could not be served, and why.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("vantage.Notice.v1")]
#[repr(C)]
pub struct Notice {
    pub tag: Tag,
    /// `NoticeReason` as its integer.
    pub reason: u32,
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
