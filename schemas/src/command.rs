//! Supervisor commands, directions and grasp results.
//!
//! Enumerations travel as raw integers and are decoded with a checked
//! conversion: a corrupted or foreign byte in shared memory must become an
//! error, never an invalid Rust enum value.

use crate::geometry::Pose;
use crate::validate::ValidationError;
use iceoryx2::prelude::ZeroCopySend;

/// One of the eight viewsphere moves (docs/method.md section 3), N = 0 clockwise to NW = 7.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
pub enum Direction {
    N = 0,
    NE = 1,
    E = 2,
    SE = 3,
    S = 4,
    SW = 5,
    W = 6,
    NW = 7,
}

impl Direction {
    pub const ALL: [Direction; 8] = [
        Direction::N,
        Direction::NE,
        Direction::E,
        Direction::SE,
        Direction::S,
        Direction::SW,
        Direction::W,
        Direction::NW,
    ];

    pub fn index(self) -> usize {
        self as usize
    }

    pub fn from_index(index: u32) -> Result<Self, ValidationError> {
        Self::ALL
            .get(index as usize)
            .copied()
            .ok_or(ValidationError::OutOfRange {
                field: "direction",
                value: index as f64,
                min: 0.0,
                max: 7.0,
            })
    }

    pub fn name(self) -> &'static str {
        ["N", "NE", "E", "SE", "S", "SW", "W", "NW"][self.index()]
    }
}

impl std::fmt::Display for Direction {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Direction {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .iter()
            .copied()
            .find(|d| d.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| format!("unknown direction `{s}`, expected one of N NE E SE S SW W NW"))
    }
}

/// A direction chosen by the policy for one cycle.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("vantage.DirectionMsg.v1")]
#[repr(C)]
pub struct DirectionMsg {
    pub run: u64,
    pub episode: u32,
    pub cycle: u32,
    pub sequence: u64,
    /// `Direction` as its index; decode with [`DirectionMsg::direction`].
    pub direction: u32,
    pub _pad: u32,
}

impl DirectionMsg {
    pub fn direction(&self) -> Result<Direction, ValidationError> {
        Direction::from_index(self.direction)
    }
}

/// What the supervisor asks of the dataflow.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum CommandKind {
    /// Spawn `object_id` at `scale`, sample its pose from `pose_seed`, move the
    /// camera to the initial view (`initial_theta_rad`, `initial_phi_rad`).
    StartEpisode = 1,
    /// Move one viewsphere step in `direction`.
    Step = 2,
    /// Execute the last reported grasp in physics.
    ExecuteGrasp = 3,
    /// End the run; actors shut down.
    Stop = 4,
}

/// A supervisor command. Fields that a kind does not use are zero.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("vantage.Command.v1")]
#[repr(C)]
pub struct Command {
    pub run: u64,
    pub episode: u32,
    pub cycle: u32,
    /// Increases with every new request; a re-issued request keeps its number,
    /// so an actor that already served it can ignore the repeat.
    pub sequence: u64,
    /// `CommandKind` as its integer; decode with [`Command::kind`].
    pub kind: u32,
    /// Built-in object index (see `vantage objects`), or a mesh-table index.
    pub object_id: u32,
    /// Uniform scale of the object (1.0 = as listed).
    pub scale: f64,
    pub pose_seed: u64,
    pub initial_theta_rad: f64,
    pub initial_phi_rad: f64,
    /// `Direction` index for `Step`.
    pub direction: u32,
    pub _pad: u32,
}

impl Command {
    pub fn kind(&self) -> Result<CommandKind, ValidationError> {
        match self.kind {
            1 => Ok(CommandKind::StartEpisode),
            2 => Ok(CommandKind::Step),
            3 => Ok(CommandKind::ExecuteGrasp),
            4 => Ok(CommandKind::Stop),
            other => Err(ValidationError::OutOfRange {
                field: "kind",
                value: other as f64,
                min: 1.0,
                max: 4.0,
            }),
        }
    }

    pub fn new(kind: CommandKind) -> Self {
        Self {
            kind: kind as u32,
            scale: 1.0,
            ..Default::default()
        }
    }
}

/// Why grasp synthesis found no good grasp.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum GraspFailure {
    None = 0,
    TooFewPoints = 1,
    NoPairAboveThreshold = 2,
    AllCollided = 3,
}

impl GraspFailure {
    pub fn from_code(code: u32) -> Result<Self, ValidationError> {
        match code {
            0 => Ok(Self::None),
            1 => Ok(Self::TooFewPoints),
            2 => Ok(Self::NoPairAboveThreshold),
            3 => Ok(Self::AllCollided),
            other => Err(ValidationError::OutOfRange {
                field: "failure",
                value: other as f64,
                min: 0.0,
                max: 3.0,
            }),
        }
    }
}

/// The grasp planner's answer for one fused cloud (docs/method.md section 6).
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("vantage.GraspResult.v1")]
#[repr(C)]
pub struct GraspResult {
    pub run: u64,
    pub episode: u32,
    pub cycle: u32,
    pub sequence: u64,
    /// 1 when `quality_deg >= threshold` and the gripper fits without collision.
    pub success: u32,
    /// `GraspFailure` code; decode with [`GraspResult::failure`].
    pub failure: u32,
    /// Best antipodal quality found, degrees in [0, 180].
    pub quality_deg: f64,
    /// The two contact points, world frame, metres.
    pub contacts_m: [[f64; 3]; 2],
    /// Gripper frame into world frame (x: closing axis, z: approach).
    pub gripper_pose: Pose,
    /// Finger opening at the contacts, metres.
    pub width_m: f64,
}

impl GraspResult {
    pub fn failure(&self) -> Result<GraspFailure, ValidationError> {
        GraspFailure::from_code(self.failure)
    }
}
