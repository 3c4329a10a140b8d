//! The vantage runtime: typed zero-copy ports over iceoryx2, an event-driven
//! actor loop, a launcher that spawns and supervises actor processes from a
//! TOML descriptor, and latency stamping with HDR histograms and Chrome traces.
//!
//! It knows nothing of grasping: actors reach it only through [`port`],
//! [`event_loop`] and the [`announce_ready`] readiness handshake.
#![warn(missing_docs)]

pub mod descriptor;
pub mod event_loop;
pub mod iox;
pub mod latency;
pub mod launcher;
pub mod port;
pub mod signal;

pub use iox::{RunId, RunIdError};

/// What an actor process prints on stdout, on a line of its own, once its ports
/// exist: the launcher waits for it before it calls a dataflow started.
pub const READY_LINE: &str = "vantage-actor-ready";

/// Tells the launcher that this actor is ready (see [`READY_LINE`]).
pub fn announce_ready() {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    // If stdout is gone the launcher is gone too; nothing useful to do then.
    let _ = writeln!(out, "{READY_LINE}");
    let _ = out.flush();
}
