//! Points, poses, joint states, cloud headers and the policy's state vector.

use iceoryx2::prelude::ZeroCopySend;

/// A 3D point in metres. The frame is given by the message that carries it
/// (camera frame for raw clouds, world frame after fusion).
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("vantage.Point.v1")]
#[repr(C)]
pub struct Point {
    /// x coordinate, metres.
    pub x: f32,
    /// y coordinate, metres.
    pub y: f32,
    /// z coordinate, metres.
    pub z: f32,
}

impl Point {
    /// The point (x, y, z), metres.
    pub const fn new(x: f32, y: f32, z: f32) -> Self {
        Self { x, y, z }
    }

    /// Whether all three coordinates are finite (no NaN, no infinity).
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.z.is_finite()
    }
}

/// A rigid transform: position in metres and a unit quaternion (x, y, z, w).
/// It maps the child frame into the parent frame named by its user (for a
/// camera pose: camera frame into world frame).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("vantage.Pose.v1")]
#[repr(C)]
pub struct Pose {
    /// Origin of the child frame in the parent frame, metres.
    pub position_m: [f64; 3],
    /// Rotation of the child frame into the parent: a unit quaternion, (x, y, z, w) order
    /// (validation rejects a norm off 1 by more than 1e-6).
    pub orientation_xyzw: [f64; 4],
}

impl Default for Pose {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Pose {
    /// No translation, no rotation: the child frame is the parent frame.
    pub const IDENTITY: Pose = Pose {
        position_m: [0.0; 3],
        orientation_xyzw: [0.0, 0.0, 0.0, 1.0],
    };
}

/// Header of a point cloud sample; the points follow as the sample's slice payload.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("vantage.CloudHeader.v1")]
#[repr(C)]
pub struct CloudHeader {
    /// Run identifier (also in every service name of the run).
    pub run: u64,
    /// Episode index within the run.
    pub episode: u32,
    /// Exploration cycle within the episode: 0 is the initial view.
    pub cycle: u32,
    /// Per-publisher sequence number; a repeat of a request reuses it.
    pub sequence: u64,
    /// When the depth frame was captured, CLOCK_MONOTONIC ns.
    pub capture_time_ns: u64,
    /// Camera frame into world frame at capture time.
    pub camera_pose: Pose,
    /// Organised image size in pixels; `width * height` may exceed the point count
    /// when pixels without a return are dropped (then `organized` is 0).
    pub width: u32,
    /// Organised image height in pixels (see `width`).
    pub height: u32,
    /// Number of points in the payload, so a reader can check for truncation.
    pub point_count: u32,
    /// 1 when point `v * width + u` belongs to pixel (u, v).
    pub organized: u32,
}

/// Length of the Height Accumulated Features state (docs/method.md section 7).
pub const STATE_LEN: usize = 52;

/// Room for the longest state: the HAF numbers, then one information gain
/// per direction (the encoder's `gains`).
pub const STATE_CAPACITY: usize = STATE_LEN + 8;
