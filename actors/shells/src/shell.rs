//! The scaffold every actor shell shares, written once: one node per
//! process, ports opened through [`Ports`], an event loop that sleeps until
//! the actor's input is notified, every received message checked before the
//! actor sees it, and one rule for errors (fatal ones end the process, the
//! rest are logged with the message they concern).
//!
//! An actor is a type implementing [`Actor`]: its spec, its construction
//! from parameters, and its handling of one checked message.

use crate::{topics, ActorKind, ShellError};
use std::convert::Infallible;
use std::fmt;
use std::sync::OnceLock;
use std::time::Duration;
use vantage_runtime::descriptor::{ActorSpec, ParamSpec, Params};
use vantage_runtime::event_loop::{self, Flow, LoopError, Wake};
use vantage_runtime::iox::{self, IoxNode};
use vantage_runtime::port::{
    Publisher, SlicePublisher, SliceSample, SliceSubscriber, Subscriber, TopicOptions, Wakeable,
};
use vantage_runtime::RunId;
use vantage_schemas::{
    ArmState, CameraState, Cloud, CloudHeader, CloudMessage, CycleRequest, DirectionReport,
    Element, ExecutionReport, FrameHeader, FusedHeader, GraspReport, Probe, Stage, StateMsg, Tag,
    Validate, ValidationError, ZeroCopySend,
};

/// One actor kind: what it is, how it is built, what it does with a message.
pub trait Actor: Sized {
    /// The kind this type implements.
    const KIND: ActorKind;
    /// Only the newest waiting message matters: older ones are dropped
    /// unread (a newer camera pose supersedes an older one).
    const NEWEST_ONLY: bool = false;
    /// What the actor reads.
    type Inbox: Inbox;

    /// What the kind does and the parameters it takes.
    fn describe() -> (&'static str, Vec<ParamSpec>);

    /// Builds the actor from its checked parameters; opens its input and
    /// outputs through `ports`.
    fn open(ports: &Ports<'_>, params: &Params) -> Result<(Self::Inbox, Self), ShellError>;

    /// Serves one received message that passed its checks.
    fn handle(&mut self, msg: <Self::Inbox as Inbox>::Msg<'_>) -> Result<(), ShellError>;

    /// A received message that failed its checks; logged unless overridden.
    fn reject(
        &mut self,
        rejected: Rejected<<Self::Inbox as Inbox>::Raw>,
    ) -> Result<(), ShellError> {
        say(format_args!(
            "rejected {}: {}",
            rejected.raw.label(),
            rejected.error
        ));
        Ok(())
    }

    /// A period at which [`Actor::tick`] runs, for actors that act on time.
    fn tick_period(&self) -> Option<Duration> {
        None
    }

    /// Runs every [`Actor::tick_period`].
    fn tick(&mut self) -> Result<(), ShellError> {
        Ok(())
    }

    /// Runs once when the process is told to stop, after the messages
    /// still waiting were handled: for actors that must close what they
    /// write (the recorder's file).
    fn stop(&mut self) -> Result<(), ShellError> {
        Ok(())
    }
}

/// The spec the launcher checks descriptors against.
pub fn spec<A: Actor>() -> ActorSpec {
    let (doc, params) = A::describe();
    ActorSpec {
        kind: A::KIND.name(),
        doc,
        params,
    }
}

/// Runs actor `A` as this process, under `name`, until it is signalled or a
/// fatal error stops it.
pub fn serve<A: Actor>(run: &RunId, name: &str, params: &Params) -> Result<(), ShellError> {
    // The first name set is this process's for its lifetime.
    let _ = ACTOR_NAME.set(name.to_string());
    let node = iox::node(name)?;
    let ports = Ports { node: &node, run };
    let (inbox, mut actor) = A::open(&ports, params)?;
    // Open before the ready line: the supervisor probes a restarted actor
    // as soon as it is ready.
    let prober = A::KIND
        .stage()
        .map(|s| Prober::open(&ports, s))
        .transpose()?;
    vantage_runtime::announce_ready();
    let mut inputs = inbox.wakeables();
    let probe_input = inputs.len();
    if let Some(p) = &prober {
        inputs.push(&p.probes);
    }
    let period = actor.tick_period();
    let outcome = event_loop::run(&inputs, period, |wake| {
        match (wake, &prober) {
            (Wake::Tick, _) => survive(Label::None, actor.tick())?,
            (Wake::Input(i), Some(p)) if i == probe_input => p.answer()?,
            (Wake::Input(_), _) => handle_waiting(&inbox, &mut actor)?,
        }
        Ok::<Flow, ShellError>(Flow::Continue)
    });
    match outcome {
        Ok(_) => {
            // Told to stop: what already arrived is handled, then the actor
            // closes up.
            handle_waiting(&inbox, &mut actor)?;
            actor.stop()
        }
        Err(LoopError::Handler(e)) => Err(e),
        Err(LoopError::Port(e)) => Err(e.into()),
        Err(LoopError::Wait(e)) => Err(e.into()),
    }
}

/// The probe ports of an actor with a stage: probes for its stage are
/// answered, stamped, from the event loop that handles its messages.
struct Prober {
    probes: Subscriber<Probe>,
    answers: Publisher<Probe>,
    stage: Stage,
}

impl Prober {
    fn open(ports: &Ports<'_>, stage: Stage) -> Result<Self, ShellError> {
        Ok(Prober {
            probes: ports.subscriber(topics::PROBE, topics::probe_topic())?,
            answers: ports.publisher(topics::PROBED, topics::probe_topic())?,
            stage,
        })
    }

    fn answer(&self) -> Result<(), ShellError> {
        while let Some(mut probe) = self.probes.receive()? {
            if let Err(e) = probe.validate() {
                say(format_args!("probe: {e}"));
                continue;
            }
            if probe.stage == self.stage as u32 {
                probe.tag.stamp(self.stage);
                self.answers.send(probe)?;
            }
        }
        Ok(())
    }
}

/// Hands every waiting message, checked, to the actor.
fn handle_waiting<A: Actor>(inbox: &A::Inbox, actor: &mut A) -> Result<(), ShellError> {
    inbox.drain(A::NEWEST_ONLY, |checked| match checked {
        Ok(msg) => {
            let label = msg.label();
            survive(label, actor.handle(msg))
        }
        Err(rejected) => {
            let label = rejected.raw.label();
            survive(label, actor.reject(rejected))
        }
    })
}

/// Fatal errors pass; an error about one message is logged and dropped.
fn survive(label: Label, result: Result<(), ShellError>) -> Result<(), ShellError> {
    match result {
        Err(e) if !e.is_fatal() => {
            say(format_args!("{label}: {e}"));
            Ok(())
        }
        other => other,
    }
}

static ACTOR_NAME: OnceLock<String> = OnceLock::new();

/// Writes one line to stderr, prefixed with this actor's name; the
/// launcher forwards it prefixed again with the actor and process.
pub fn say(line: fmt::Arguments<'_>) {
    let name = ACTOR_NAME.get().map(String::as_str).unwrap_or("actor");
    // One write of the whole line: stderr is unbuffered, and the actors
    // share it, so a line written in pieces interleaves with another's.
    let text = format!("[{name}] {line}\n");
    let _ = std::io::Write::write_all(&mut std::io::stderr().lock(), text.as_bytes());
}

/// Opens ports on the actor's one node, under its run.
pub struct Ports<'a> {
    node: &'a IoxNode,
    run: &'a RunId,
}

impl Ports<'_> {
    /// The run the ports belong to.
    pub fn run(&self) -> &RunId {
        self.run
    }

    /// A publisher of fixed-size messages.
    pub fn publisher<T>(
        &self,
        topic: &str,
        options: TopicOptions,
    ) -> Result<Publisher<T>, ShellError>
    where
        T: fmt::Debug + ZeroCopySend + Copy + 'static,
    {
        Ok(Publisher::new(self.node, self.run, topic, options)?)
    }

    /// A publisher of clouds (or frames) of at most `capacity` elements.
    pub fn cloud_publisher<H, P>(
        &self,
        topic: &str,
        capacity: usize,
        options: TopicOptions,
    ) -> Result<SlicePublisher<H, P>, ShellError>
    where
        H: fmt::Debug + ZeroCopySend + Copy + Default + 'static,
        P: Element,
    {
        Ok(SlicePublisher::new(
            self.node, self.run, topic, capacity, options,
        )?)
    }

    /// A subscriber of fixed-size messages.
    pub fn subscriber<T>(
        &self,
        topic: &str,
        options: TopicOptions,
    ) -> Result<Subscriber<T>, ShellError>
    where
        T: fmt::Debug + ZeroCopySend + Copy + 'static,
    {
        Ok(Subscriber::new(self.node, self.run, topic, options)?)
    }

    /// A subscriber of clouds.
    pub fn cloud_subscriber<H, P>(
        &self,
        topic: &str,
        options: TopicOptions,
    ) -> Result<SliceSubscriber<H, P>, ShellError>
    where
        H: fmt::Debug + ZeroCopySend + Copy + 'static,
        P: Element,
    {
        Ok(SliceSubscriber::new(self.node, self.run, topic, options)?)
    }
}

/// A received message that failed its checks, as it arrived.
pub struct Rejected<R> {
    /// The message (or the cloud's header) as received.
    pub raw: R,
    /// Elements in its payload as received (1 for a fixed-size message).
    pub received: usize,
    /// Why it was rejected.
    pub error: ValidationError,
}

/// A received message: checked, or rejected with its reason.
pub type Checked<'m, I> = Result<<I as Inbox>::Msg<'m>, Rejected<<I as Inbox>::Raw>>;

/// What an actor reads: topics whose messages are checked on arrival.
pub trait Inbox: Sized {
    /// A message as received, before its checks.
    type Raw: Copy + Labelled;
    /// A message that passed its checks.
    type Msg<'m>: Labelled;

    /// What the event loop waits on (nothing for an actor without input).
    fn wakeables(&self) -> Vec<&dyn Wakeable>;

    /// Hands every waiting message, checked, to `each` (only the newest one
    /// when `newest_only`).
    fn drain<F>(&self, newest_only: bool, each: F) -> Result<(), ShellError>
    where
        F: FnMut(Checked<'_, Self>) -> Result<(), ShellError>;
}

impl<T> Inbox for Subscriber<T>
where
    T: Validate + Labelled + fmt::Debug + ZeroCopySend + Copy + 'static,
{
    type Raw = T;
    type Msg<'m> = T;

    fn wakeables(&self) -> Vec<&dyn Wakeable> {
        vec![self]
    }

    fn drain<F>(&self, newest_only: bool, mut each: F) -> Result<(), ShellError>
    where
        F: FnMut(Checked<'_, Self>) -> Result<(), ShellError>,
    {
        let check = |raw: T| {
            let rejected = |error| Rejected {
                raw,
                received: 1,
                error,
            };
            raw.validate().map(|()| raw).map_err(rejected)
        };
        if newest_only {
            let mut newest = None;
            while let Some(raw) = self.receive()? {
                newest = Some(raw);
            }
            return newest.map_or(Ok(()), |raw| each(check(raw)));
        }
        while let Some(raw) = self.receive()? {
            each(check(raw))?;
        }
        Ok(())
    }
}

impl<H> Inbox for SliceSubscriber<H, H::Element>
where
    H: CloudMessage + Labelled + fmt::Debug + ZeroCopySend + 'static,
{
    type Raw = H;
    type Msg<'m> = Cloud<'m, H>;

    fn wakeables(&self) -> Vec<&dyn Wakeable> {
        vec![self]
    }

    fn drain<F>(&self, newest_only: bool, mut each: F) -> Result<(), ShellError>
    where
        F: FnMut(Checked<'_, Self>) -> Result<(), ShellError>,
    {
        let mut newest = None;
        while let Some(sample) = self.receive()? {
            if newest_only {
                newest = Some(sample);
            } else {
                each(check_cloud(&sample))?;
            }
        }
        newest.map_or(Ok(()), |sample| each(check_cloud(&sample)))
    }
}

/// A received cloud as its checked view, or why it has none.
pub fn check_cloud<H>(sample: &SliceSample<H, H::Element>) -> Result<Cloud<'_, H>, Rejected<H>>
where
    H: CloudMessage + fmt::Debug + ZeroCopySend + 'static,
{
    let (raw, points) = (*sample.header(), sample.payload());
    Cloud::check(raw, points).map_err(|error| Rejected {
        raw,
        received: points.len(),
        error,
    })
}

/// The inbox of an actor that reads nothing and acts on its tick.
pub struct NoInput;

impl Inbox for NoInput {
    type Raw = Infallible;
    type Msg<'m> = Infallible;

    fn wakeables(&self) -> Vec<&dyn Wakeable> {
        Vec::new()
    }

    fn drain<F>(&self, _: bool, _: F) -> Result<(), ShellError>
    where
        F: FnMut(Checked<'_, Self>) -> Result<(), ShellError>,
    {
        Ok(())
    }
}

/// What a log line calls a message.
#[derive(Debug, Clone, Copy)]
pub enum Label {
    /// A message of the closed loop: its kind and tag.
    Cycle(&'static str, Tag),
    /// A probe cloud: its sequence number.
    Sequence(u64),
    /// Not about a message.
    None,
}

impl fmt::Display for Label {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Label::Cycle(what, t) => write!(
                f,
                "{what} {}/{} (attempt {})",
                t.episode, t.cycle, t.attempt
            ),
            Label::Sequence(s) => write!(f, "cloud {s}"),
            Label::None => f.write_str("tick"),
        }
    }
}

/// A message a log line can name.
pub trait Labelled {
    /// The message's name in log lines.
    fn label(&self) -> Label;
}

macro_rules! labelled {
    ($($t:ty => $what:literal),* $(,)?) => {
        $(impl Labelled for $t {
            fn label(&self) -> Label {
                Label::Cycle($what, self.tag)
            }
        })*
    };
}

labelled!(
    CycleRequest => "request",
    CameraState => "camera state",
    FrameHeader => "cloud",
    FusedHeader => "fused cloud",
    StateMsg => "state",
    GraspReport => "grasp report",
    DirectionReport => "direction",
    ExecutionReport => "execution report",
    ArmState => "arm state",
);

impl Labelled for CloudHeader {
    fn label(&self) -> Label {
        Label::Sequence(self.sequence)
    }
}

impl<H: CloudMessage + Labelled> Labelled for Cloud<'_, H> {
    fn label(&self) -> Label {
        self.header().label()
    }
}

impl Labelled for Infallible {
    fn label(&self) -> Label {
        match *self {}
    }
}
