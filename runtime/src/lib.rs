//! The vantage runtime: typed zero-copy ports over iceoryx2, an event-driven
//! actor loop, a launcher that spawns and supervises actor processes from a
//! TOML descriptor, and latency stamping with HDR histograms and Chrome traces.
//!
//! It knows nothing of grasping: actors reach it only through [`port`],
//! [`event_loop`] and the [`announce_ready`] readiness handshake.
#![warn(missing_docs)]

pub mod descriptor;
pub mod descriptor_text;
pub mod event_loop;
pub mod hosts;
pub mod iox;
pub mod latency;
pub mod launcher;
pub mod port;
pub mod private;
pub mod remote;
pub mod signal;
pub mod unfinished;

pub use iox::{RunId, RunIdError};

/// What an actor process prints on stdout, on a line of its own, once its ports
/// exist: the launcher waits for it before it calls a dataflow started.
pub const READY_LINE: &str = "vantage-actor-ready";

/// The line an actor prints on stdout every [`HEARTBEAT_PERIOD`] once ready.
pub const ALIVE_LINE: &str = "vantage-actor-alive";

/// How often a ready actor tells the launcher it is alive.
pub const HEARTBEAT_PERIOD: std::time::Duration = std::time::Duration::from_millis(100);

/// Tells the launcher that this actor is ready (see [`READY_LINE`]), then
/// keeps telling it that the process lives (see [`ALIVE_LINE`]). The
/// heartbeat runs on its own thread: a stopped process (SIGSTOP, a
/// debugger, a frozen VM) goes silent, while an actor busy in a long
/// handler (a driven arm move takes seconds) does not.
pub fn announce_ready() {
    use std::io::Write;
    let line = |text: &str| {
        let mut out = std::io::stdout().lock();
        writeln!(out, "{text}").and_then(|()| out.flush())
    };
    // If stdout is gone the launcher is gone too; nothing useful to do then.
    let _ = line(READY_LINE);
    static HEARTBEAT: std::sync::Once = std::sync::Once::new();
    HEARTBEAT.call_once(|| {
        std::thread::spawn(move || {
            // Stops when nobody reads any more (the launcher ended).
            while line(ALIVE_LINE).is_ok() {
                std::thread::sleep(HEARTBEAT_PERIOD);
            }
        });
    });
}
