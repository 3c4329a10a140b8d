//! Message types shared by every vantage process.
//!
//! Every type here is `#[repr(C)]`, self-contained (no heap, no pointers) and
//! `ZeroCopySend`, so it can live in iceoryx2 shared memory and be read in place
//! by another process. Each carries a versioned type name (`vantage.<Type>.v<N>`):
//! when a layout changes, its version changes, and a process built from older
//! schemas is refused at connection time with an incompatible-types error instead
//! of misreading bytes.
//!
//! Units: metres, radians, seconds; timestamps are nanoseconds of
//! `CLOCK_MONOTONIC`, which every process on one Linux machine shares.
//!
//! This crate knows nothing of ports, processes or physics engines.
#![warn(missing_docs)]

mod cloud;
mod command;
mod cycle;
mod execution;
mod geometry;
pub mod layout;
pub mod python_mirror;
mod trace;
mod validate;

pub use cloud::{Cloud, CloudMessage, Element, MAX_FOCAL_PX, MIN_FOCAL_PX};
pub use command::{Direction, GraspFailure};
pub use cycle::{
    ArmState, CameraState, CycleRequest, DirectionReport, FrameHeader, FusedHeader, GraspReport,
    Notice, NoticeReason, Probe, RequestKind, StateMsg, Tag, NOT_RECORDED,
};
pub use execution::{ExecutionFailure, ExecutionReport, GraspPlan, Text, MAX_PLANS, TEXT_BYTES};
pub use geometry::{CloudHeader, Point, Pose, STATE_CAPACITY, STATE_LEN};
pub use trace::{CloudReceipt, Stage, MAX_STAGES};
pub use validate::{Validate, ValidationError};

/// Re-exported so that users of the schemas derive the same trait version.
pub use iceoryx2::prelude::ZeroCopySend;

/// Nanoseconds on `CLOCK_MONOTONIC`: comparable across processes on one machine.
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime only writes into the timespec we pass, and
    // CLOCK_MONOTONIC is always available on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Order-sensitive checksum of a cloud that reads every coordinate, so that a
/// receiver proves it saw every point (and a truncated or reordered cloud fails).
pub fn checksum(points: &[Point]) -> u64 {
    // Four independent lanes keep the loop memory-bound rather than bound by
    // one long multiply chain.
    let mut lanes = [0u64; 4];
    for (i, p) in points.iter().enumerate() {
        let word = (p.x.to_bits() as u64)
            ^ ((p.y.to_bits() as u64) << 21)
            ^ ((p.z.to_bits() as u64) << 42);
        let lane = &mut lanes[i & 3];
        *lane = lane
            .rotate_left(5)
            .wrapping_add(word ^ (i as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15));
    }
    lanes.iter().fold(points.len() as u64, |acc, l| {
        acc.wrapping_mul(0x1000_0000_01b3).wrapping_add(*l)
    })
}

/// The deterministic test pattern the probes and the IPC benchmark send:
/// point `i` of cloud `sequence`.
pub fn pattern_point(sequence: u64, i: usize) -> Point {
    Point::new(
        i as f32 * 1e-4,
        (sequence % 1000) as f32 * 1e-3,
        -(i as f32) * 2e-4,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checksum_sees_every_point_and_order() {
        let a: Vec<Point> = (0..1001).map(|i| pattern_point(3, i)).collect();
        let mut b = a.clone();
        assert_eq!(checksum(&a), checksum(&b));
        b[777].z += 1e-3;
        assert_ne!(checksum(&a), checksum(&b));
        let mut c = a.clone();
        c.swap(10, 11);
        assert_ne!(checksum(&a), checksum(&c));
        assert_ne!(checksum(&a), checksum(&a[..1000]));
    }

    #[test]
    fn a_state_is_52_or_60_numbers_and_says_which() {
        let mut s = StateMsg::default();
        assert!(s.validate().is_ok());
        assert_eq!(s.state().len(), STATE_LEN);
        s.len = STATE_CAPACITY as u32;
        assert!(s.validate().is_ok());
        assert_eq!(s.state().len(), 60);
        s.len = 53;
        let e = s.validate().unwrap_err().to_string();
        assert!(e.contains("field `len` = 53"), "{e}");
        s.len = u32::MAX;
        assert!(s.validate().is_err());
    }
}
