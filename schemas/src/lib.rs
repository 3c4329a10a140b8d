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

mod command;
mod geometry;
mod trace;
mod validate;

pub use command::{Command, CommandKind, Direction, DirectionMsg, GraspFailure, GraspResult};
pub use geometry::{CloudHeader, JointState, Point, Pose, StateVector, MAX_JOINTS, STATE_LEN};
pub use trace::{Stage, TraceHeader, MAX_STAGES};
pub use validate::{validate_cloud, Validate, ValidationError};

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
