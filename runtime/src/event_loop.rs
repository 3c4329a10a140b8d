//! The actor loop: block on the inputs' events (an iceoryx2 WaitSet), never poll.

use crate::iox::IoxError;
use crate::port::{drain, PortError, Wakeable};
use iceoryx2::prelude::*;
use std::time::Duration;

/// Why the handler was called.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wake {
    /// Input `i` (index into the `inputs` given to [`run`]) was notified; drain it.
    Input(usize),
    /// The periodic tick passed.
    Tick,
}

/// What the handler wants next.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Keep waiting for events.
    Continue,
    /// End the loop: [`run`] returns [`Exit::Stopped`].
    Stop,
}

/// Why the loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exit {
    /// The handler returned [`Flow::Stop`].
    Stopped,
    /// SIGINT or SIGTERM arrived.
    Signalled,
}

/// Why the loop failed: its wait set, a port, or the handler.
#[derive(Debug)]
pub enum LoopError<E> {
    /// Setting up or waiting on the wait set failed.
    Wait(IoxError),
    /// Draining an input's notifications failed.
    Port(PortError),
    /// The handler failed with this error.
    Handler(E),
}

impl<E: std::fmt::Display> std::fmt::Display for LoopError<E> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LoopError::Wait(e) => write!(f, "actor loop: {e}"),
            LoopError::Port(e) => write!(f, "actor loop: {e}"),
            LoopError::Handler(e) => write!(f, "{e}"),
        }
    }
}

impl<E: std::fmt::Debug + std::fmt::Display> std::error::Error for LoopError<E> {}

/// Runs until the handler stops or a termination signal arrives. The process
/// sleeps in the kernel between events: an idle actor costs no CPU beyond the
/// optional `tick`.
pub fn run<E>(
    inputs: &[&dyn Wakeable],
    tick: Option<Duration>,
    mut handler: impl FnMut(Wake) -> Result<Flow, E>,
) -> Result<Exit, LoopError<E>> {
    crate::signal::install_termination_handler();
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| LoopError::Wait(IoxError::new("creating the wait set", e)))?;
    let mut guards = Vec::with_capacity(inputs.len());
    for input in inputs {
        guards.push(waitset.attach_notification(input.listener()).map_err(|e| {
            LoopError::Wait(IoxError::new(format!("attaching `{}`", input.topic()), e))
        })?);
    }
    let tick_guard = match tick {
        Some(period) => Some(
            waitset
                .attach_interval(period)
                .map_err(|e| LoopError::Wait(IoxError::new("attaching the tick", e)))?,
        ),
        None => None,
    };
    // Handlers may have work queued from before the loop started (samples that
    // arrived during set-up): give each input one look first.
    for i in 0..inputs.len() {
        match handler(Wake::Input(i)) {
            Ok(Flow::Continue) => {}
            Ok(Flow::Stop) => return Ok(Exit::Stopped),
            Err(e) => return Err(LoopError::Handler(e)),
        }
    }
    let mut outcome: Result<Exit, LoopError<E>> = Ok(Exit::Signalled);
    let mut stopped = false;
    // The WaitSet's own signal handling is off, so wake at least every 100 ms to
    // notice a termination request even when nothing else happens.
    let slice = Duration::from_millis(100);
    while !stopped && !crate::signal::termination_requested() {
        let result = waitset.wait_and_process_once_with_timeout(
            |id| {
                let wake = if tick_guard.as_ref().is_some_and(|g| id.has_event_from(g)) {
                    Some(Wake::Tick)
                } else {
                    guards.iter().position(|g| id.has_event_from(g)).map(|i| {
                        // Consume the notifications first: the handler drains
                        // the data, and a later send notifies again.
                        if let Err(e) = drain(inputs[i].listener(), inputs[i].topic()) {
                            outcome = Err(LoopError::Port(e));
                            stopped = true;
                        }
                        Wake::Input(i)
                    })
                };
                if let Some(wake) = wake.filter(|_| !stopped) {
                    match handler(wake) {
                        Ok(Flow::Continue) => {}
                        Ok(Flow::Stop) => {
                            outcome = Ok(Exit::Stopped);
                            stopped = true;
                        }
                        Err(e) => {
                            outcome = Err(LoopError::Handler(e));
                            stopped = true;
                        }
                    }
                }
                if stopped {
                    CallbackProgression::Stop
                } else {
                    CallbackProgression::Continue
                }
            },
            slice,
        );
        if let Err(e) = result {
            return Err(LoopError::Wait(IoxError::new("waiting for events", e)));
        }
    }
    outcome
}
