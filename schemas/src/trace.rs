//! Per-message latency stamps.

use iceoryx2::prelude::ZeroCopySend;

/// Most stages one trace header can stamp.
pub const MAX_STAGES: usize = 12;

/// The stages of one exploration cycle, in pipeline order. A stamp is the
/// CLOCK_MONOTONIC time at which that stage finished its work on the message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
pub enum Stage {
    /// Supervisor issued the request for this cycle.
    Request = 0,
    /// Motion reached the commanded pose.
    Motion = 1,
    /// Sensor captured the depth frame.
    Capture = 2,
    /// Sensor sent the cloud (after loan and in-place write).
    SensorSend = 3,
    /// Fusion fused the frame and sent the fused cloud.
    Fusion = 4,
    /// Grasp synthesis answered for the fused cloud.
    Grasp = 5,
    /// The encoder computed the HAF state.
    Encoder = 6,
    /// The policy chose the next direction.
    Policy = 7,
}

impl Stage {
    /// Every stage in pipeline order; a stage's index into `Tag::stamps_ns` is its discriminant.
    pub const ALL: [Stage; 8] = [
        Stage::Request,
        Stage::Motion,
        Stage::Capture,
        Stage::SensorSend,
        Stage::Fusion,
        Stage::Grasp,
        Stage::Encoder,
        Stage::Policy,
    ];

    /// Lower-case name for latency reports and traces (`SensorSend` is `sensor`).
    pub fn name(self) -> &'static str {
        match self {
            Stage::Request => "request",
            Stage::Motion => "motion",
            Stage::Capture => "capture",
            Stage::SensorSend => "sensor",
            Stage::Fusion => "fusion",
            Stage::Grasp => "grasp",
            Stage::Encoder => "encoder",
            Stage::Policy => "policy",
        }
    }
}

/// What a cloud receiver reports back for every cloud it read: used by the
/// dataflow probes, the IPC benchmark and the end-to-end tests to prove that
/// every point arrived.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("vantage.CloudReceipt.v1")]
#[repr(C)]
pub struct CloudReceipt {
    /// The cloud header's `run`, echoed.
    pub run: u64,
    /// The cloud header's `sequence`, echoed, so the sender can pair receipt and cloud.
    pub sequence: u64,
    /// Points in the payload as received.
    pub points: u64,
    /// [`crate::checksum`] of the points as read in place by the receiver.
    pub checksum: u64,
    /// Header stamp (send time) to receipt, ns.
    pub latency_ns: u64,
    /// Receipt to end of the checksum pass over every point, ns.
    pub read_ns: u64,
    /// Receiver's pid, so a test can tell a restarted receiver from the old one.
    pub receiver_pid: u32,
    /// 1 when the cloud passed validation, 0 when it was rejected.
    pub valid: u32,
}
