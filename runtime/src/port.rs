//! Typed publish-subscribe ports over iceoryx2.
//!
//! Each topic is two iceoryx2 services of one name: a publish-subscribe service
//! that carries the data in shared memory, and an event service whose
//! notification wakes the subscribers (iceoryx2's publish-subscribe has no
//! wake-up of its own). Slices of points are loaned from shared memory, written
//! in place and read in place by the receivers: no serialisation, no copy.

use crate::iox::{self, IoxError, RunId};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use std::fmt;
use std::fmt::Debug;

type IpcPublisher<P, H> = iceoryx2::port::publisher::Publisher<ipc::Service, P, H>;
type IpcSubscriber<P, H> = iceoryx2::port::subscriber::Subscriber<ipc::Service, P, H>;

/// Queue sizes of a topic. Every process that opens the topic must agree on
/// them (iceoryx2 refuses an incompatible open), so they come from the topic's
/// definition, not from each process.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopicOptions {
    /// Samples a subscriber can hold unread; on overflow the oldest is dropped
    /// (a newer point cloud supersedes an older one).
    pub subscriber_buffer: usize,
    /// Samples a late subscriber receives on connecting.
    pub history: usize,
    /// Most subscribers the topic admits.
    pub max_subscribers: usize,
    /// Most publishers the topic admits.
    pub max_publishers: usize,
}

impl Default for TopicOptions {
    fn default() -> Self {
        Self {
            subscriber_buffer: 4,
            history: 0,
            max_subscribers: 4,
            max_publishers: 2,
        }
    }
}

/// A port error, always naming the topic.
#[derive(Debug)]
pub enum PortError {
    /// Opening the topic's services or creating the port failed.
    Setup(IoxError),
    /// The payload does not fit the capacity the publisher was configured with.
    ExceedsCapacity {
        /// Full service name of the topic.
        topic: String,
        /// Elements the send asked for.
        requested: usize,
        /// Elements each sample of the publisher can hold.
        capacity: usize,
    },
    /// Loaning, sending or notifying failed.
    Send {
        /// Full service name of the topic.
        topic: String,
        /// iceoryx2's error.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// Receiving or waiting for a notification failed.
    Receive {
        /// Full service name of the topic.
        topic: String,
        /// iceoryx2's error.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

impl fmt::Display for PortError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PortError::Setup(e) => write!(f, "{e}"),
            PortError::ExceedsCapacity {
                topic,
                requested,
                capacity,
            } => write!(
                f,
                "topic `{topic}`: payload of {requested} elements exceeds the configured capacity of {capacity}; raise the capacity in the descriptor"
            ),
            PortError::Send { topic, source } => write!(f, "topic `{topic}`: send failed: {source}"),
            PortError::Receive { topic, source } => {
                write!(f, "topic `{topic}`: receive failed: {source}")
            }
        }
    }
}

impl std::error::Error for PortError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            PortError::Setup(e) => Some(e),
            PortError::ExceedsCapacity { .. } => None,
            PortError::Send { source, .. } | PortError::Receive { source, .. } => {
                Some(source.as_ref())
            }
        }
    }
}

impl From<IoxError> for PortError {
    fn from(e: IoxError) -> Self {
        PortError::Setup(e)
    }
}

/// The notifier/listener half of a topic.
fn event_service(
    node: &Node<ipc::Service>,
    full_name: &str,
) -> Result<iceoryx2::service::port_factory::event::PortFactory<ipc::Service>, IoxError> {
    node.service_builder(&iox::service_name(full_name)?)
        .event()
        .open_or_create()
        .map_err(|e| IoxError::new(format!("opening event service `{full_name}`"), e))
}

fn notify(notifier: &Notifier<ipc::Service>, topic: &str) -> Result<(), PortError> {
    notifier.notify().map(|_| ()).map_err(|e| PortError::Send {
        topic: topic.to_string(),
        source: Box::new(e),
    })
}

/// Something an event loop can wait on.
pub trait Wakeable {
    /// The listener that the topic's publishers notify after each send.
    fn listener(&self) -> &Listener<ipc::Service>;
    /// The topic's full service name, for messages.
    fn topic(&self) -> &str;
}

macro_rules! pubsub_builder {
    ($node:expr, $full:expr, $opts:expr, $payload:ty, $header:ty) => {
        $node
            .service_builder(&iox::service_name(&$full)?)
            .publish_subscribe::<$payload>()
            .user_header::<$header>()
            .subscriber_max_buffer_size($opts.subscriber_buffer)
            .history_size($opts.history)
            .max_subscribers($opts.max_subscribers)
            .max_publishers($opts.max_publishers)
            .open_or_create()
            .map_err(|e| {
                // Name the types: an incompatible-types refusal means another
                // process (an external actor, an older build) opened the topic
                // with another message or layout.
                let types = format!(
                    "{} with header {}",
                    std::any::type_name::<$payload>(),
                    std::any::type_name::<$header>()
                );
                IoxError::new(format!("opening topic `{}` for {types}", $full), e)
            })?
    };
}

/// Publisher of a fixed-size message.
pub struct Publisher<T: Debug + ZeroCopySend + 'static> {
    topic: String,
    inner: IpcPublisher<T, ()>,
    notifier: Notifier<ipc::Service>,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Publisher<T> {
    /// Opens (or creates) `topic` of `run` and a publisher on it, with its notifier.
    pub fn new(
        node: &Node<ipc::Service>,
        run: &RunId,
        topic: &str,
        opts: TopicOptions,
    ) -> Result<Self, PortError> {
        let full = run.service(topic);
        let service = pubsub_builder!(node, full, opts, T, ());
        let inner = service
            .publisher_builder()
            .create()
            .map_err(|e| IoxError::new(format!("creating publisher on `{full}`"), e))?;
        let notifier = event_service(node, &full)?
            .notifier_builder()
            .create()
            .map_err(|e| IoxError::new(format!("creating notifier on `{full}`"), e))?;
        Ok(Self {
            topic: full,
            inner,
            notifier,
        })
    }

    /// Copies `value` into shared memory, sends it and wakes the subscribers.
    pub fn send(&self, value: T) -> Result<(), PortError> {
        self.inner.send_copy(value).map_err(|e| PortError::Send {
            topic: self.topic.clone(),
            source: Box::new(e),
        })?;
        notify(&self.notifier, &self.topic)
    }

    /// The full service name (`vantage/<run>/<topic>`).
    pub fn topic(&self) -> &str {
        &self.topic
    }
}

/// Subscriber of a fixed-size message.
pub struct Subscriber<T: Debug + ZeroCopySend + 'static> {
    topic: String,
    inner: IpcSubscriber<T, ()>,
    listener: Listener<ipc::Service>,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Subscriber<T> {
    /// Opens (or creates) `topic` of `run` and a subscriber on it, with its listener.
    pub fn new(
        node: &Node<ipc::Service>,
        run: &RunId,
        topic: &str,
        opts: TopicOptions,
    ) -> Result<Self, PortError> {
        let full = run.service(topic);
        let service = pubsub_builder!(node, full, opts, T, ());
        let inner = service
            .subscriber_builder()
            .create()
            .map_err(|e| IoxError::new(format!("creating subscriber on `{full}`"), e))?;
        let listener = event_service(node, &full)?
            .listener_builder()
            .create()
            .map_err(|e| IoxError::new(format!("creating listener on `{full}`"), e))?;
        Ok(Self {
            topic: full,
            inner,
            listener,
        })
    }

    /// The next message, copied out (fixed-size messages are small).
    pub fn receive(&self) -> Result<Option<T>, PortError> {
        match self.inner.receive() {
            Ok(Some(sample)) => Ok(Some(*sample.payload())),
            Ok(None) => Ok(None),
            Err(e) => Err(PortError::Receive {
                topic: self.topic.clone(),
                source: Box::new(e),
            }),
        }
    }

    /// Blocks up to `timeout` for the next message, without spinning: it sleeps
    /// on the topic's event between checks.
    pub fn receive_timeout(&self, timeout: std::time::Duration) -> Result<Option<T>, PortError> {
        let deadline = std::time::Instant::now() + timeout;
        loop {
            if let Some(v) = self.receive()? {
                return Ok(Some(v));
            }
            let now = std::time::Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            wait_listener(&self.listener, &self.topic, deadline - now)?;
        }
    }
}

/// Sleeps on a listener until it is notified or `timeout` passes, consuming
/// every pending notification (a notification only means "look again").
pub(crate) fn wait_listener(
    listener: &Listener<ipc::Service>,
    topic: &str,
    timeout: std::time::Duration,
) -> Result<(), PortError> {
    listener
        .timed_wait(|_| {}, timeout)
        .map(|_| ())
        .map_err(|e| PortError::Receive {
            topic: topic.to_string(),
            source: Box::new(e),
        })?;
    drain(listener, topic)
}

pub(crate) fn drain(listener: &Listener<ipc::Service>, topic: &str) -> Result<(), PortError> {
    listener
        .try_wait(|_| {})
        .map(|_| ())
        .map_err(|e| PortError::Receive {
            topic: topic.to_string(),
            source: Box::new(e),
        })
}

impl<T: Debug + ZeroCopySend + 'static> Wakeable for Subscriber<T> {
    fn listener(&self) -> &Listener<ipc::Service> {
        &self.listener
    }
    fn topic(&self) -> &str {
        &self.topic
    }
}

/// Publisher of a header plus a slice of `P` (a point cloud), loaned from
/// shared memory and written in place.
pub struct SlicePublisher<H: Debug + ZeroCopySend + 'static, P: Debug + ZeroCopySend + 'static> {
    topic: String,
    inner: IpcPublisher<[P], H>,
    notifier: Notifier<ipc::Service>,
    capacity: usize,
}

impl<H, P> SlicePublisher<H, P>
where
    H: Debug + ZeroCopySend + Copy + Default + 'static,
    P: Debug + ZeroCopySend + Copy + 'static,
{
    /// `capacity` is the worst-case slice length, in elements. Memory for it is
    /// reserved up front: iceoryx2 can reallocate larger samples, but a
    /// reallocation can lose a sample when the sender exits right after it.
    pub fn new(
        node: &Node<ipc::Service>,
        run: &RunId,
        topic: &str,
        capacity: usize,
        opts: TopicOptions,
    ) -> Result<Self, PortError> {
        let full = run.service(topic);
        let service = pubsub_builder!(node, full, opts, [P], H);
        let inner = service
            .publisher_builder()
            .initial_max_slice_len(capacity.max(1))
            .allocation_strategy(AllocationStrategy::Static)
            .create()
            .map_err(|e| IoxError::new(format!("creating publisher on `{full}`"), e))?;
        let notifier = event_service(node, &full)?
            .notifier_builder()
            .create()
            .map_err(|e| IoxError::new(format!("creating notifier on `{full}`"), e))?;
        Ok(Self {
            topic: full,
            inner,
            notifier,
            capacity: capacity.max(1),
        })
    }

    /// The longest slice a sample can hold, in elements (at least 1).
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// The full service name (`vantage/<run>/<topic>`).
    pub fn topic(&self) -> &str {
        &self.topic
    }

    fn check(&self, len: usize) -> Result<(), PortError> {
        if len > self.capacity {
            return Err(PortError::ExceedsCapacity {
                topic: self.topic.clone(),
                requested: len,
                capacity: self.capacity,
            });
        }
        Ok(())
    }

    /// Loans `len` elements, writes element `i` as `fill(i)` straight into shared
    /// memory, lets `finish` set the header last (so it can stamp the time the
    /// payload was complete), sends and wakes the subscribers.
    pub fn send_from_fn(
        &self,
        len: usize,
        fill: impl FnMut(usize) -> P,
        finish: impl FnOnce(&mut H),
    ) -> Result<(), PortError> {
        self.check(len)?;
        let sample = self
            .inner
            .loan_slice_uninit(len)
            .map_err(|e| PortError::Send {
                topic: self.topic.clone(),
                source: Box::new(e),
            })?;
        let mut sample = sample.write_from_fn(fill);
        finish(sample.user_header_mut());
        sample.send().map_err(|e| PortError::Send {
            topic: self.topic.clone(),
            source: Box::new(e),
        })?;
        notify(&self.notifier, &self.topic)
    }

    /// Copies `points` into a loaned sample and sends it; for producers that
    /// already hold their output in a Vec (the data still crosses processes
    /// without a further copy).
    pub fn send_from_slice(
        &self,
        points: &[P],
        finish: impl FnOnce(&mut H),
    ) -> Result<(), PortError> {
        self.send_from_fn(points.len(), |i| points[i], finish)
    }
}

/// Subscriber of a header plus a slice, read in place from shared memory.
pub struct SliceSubscriber<H: Debug + ZeroCopySend + 'static, P: Debug + ZeroCopySend + 'static> {
    topic: String,
    inner: IpcSubscriber<[P], H>,
    listener: Listener<ipc::Service>,
}

/// A received slice sample: header and payload live in shared memory until it drops.
pub struct SliceSample<H: Debug + ZeroCopySend + 'static, P: Debug + ZeroCopySend + 'static> {
    inner: Sample<ipc::Service, [P], H>,
}

impl<H: Debug + ZeroCopySend + 'static, P: Debug + ZeroCopySend + 'static> SliceSample<H, P> {
    /// The header, read in place.
    pub fn header(&self) -> &H {
        self.inner.user_header()
    }
    /// The slice of elements, read in place.
    pub fn payload(&self) -> &[P] {
        self.inner.payload()
    }
}

impl<H, P> SliceSubscriber<H, P>
where
    H: Debug + ZeroCopySend + Copy + 'static,
    P: Debug + ZeroCopySend + Copy + 'static,
{
    /// Opens (or creates) `topic` of `run` and a subscriber on it, with its listener.
    pub fn new(
        node: &Node<ipc::Service>,
        run: &RunId,
        topic: &str,
        opts: TopicOptions,
    ) -> Result<Self, PortError> {
        let full = run.service(topic);
        let service = pubsub_builder!(node, full, opts, [P], H);
        let inner = service
            .subscriber_builder()
            .create()
            .map_err(|e| IoxError::new(format!("creating subscriber on `{full}`"), e))?;
        let listener = event_service(node, &full)?
            .listener_builder()
            .create()
            .map_err(|e| IoxError::new(format!("creating listener on `{full}`"), e))?;
        Ok(Self {
            topic: full,
            inner,
            listener,
        })
    }

    /// The next sample if one is waiting (no blocking); it holds shared memory until dropped.
    pub fn receive(&self) -> Result<Option<SliceSample<H, P>>, PortError> {
        match self.inner.receive() {
            Ok(Some(inner)) => Ok(Some(SliceSample { inner })),
            Ok(None) => Ok(None),
            Err(e) => Err(PortError::Receive {
                topic: self.topic.clone(),
                source: Box::new(e),
            }),
        }
    }

    /// Blocks up to `timeout` for the next sample, sleeping on the topic's event.
    pub fn receive_timeout(
        &self,
        timeout: std::time::Duration,
    ) -> Result<Option<SliceSample<H, P>>, PortError> {
        let deadline = std::time::Instant::now() + timeout;
        loop {
            if let Some(v) = self.receive()? {
                return Ok(Some(v));
            }
            let now = std::time::Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            wait_listener(&self.listener, &self.topic, deadline - now)?;
        }
    }
}

impl<H: Debug + ZeroCopySend + 'static, P: Debug + ZeroCopySend + 'static> Wakeable
    for SliceSubscriber<H, P>
{
    fn listener(&self) -> &Listener<ipc::Service> {
        &self.listener
    }
    fn topic(&self) -> &str {
        &self.topic
    }
}

/// One end of a topic that a bridge to another host keeps open on its own
/// host: it holds the topic's services with the topic's own options (so the
/// bridge's mirror never creates them with iceoryx2's defaults), wakes the
/// bridge when a local publisher sends, and re-notifies the local
/// subscribers once the bridge has delivered a sample from the other host.
///
/// The last is needed because a bridge carries a topic's sample and its
/// notification on separate channels: the notification can arrive first,
/// wake a subscriber that then finds nothing, and leave the sample unread.
pub trait Watch: Wakeable {
    /// Takes every waiting sample and counts those published by `bridge`
    /// (the bridge's node): they came from the other host and may not
    /// have been announced after they arrived.
    fn delivered_by(
        &self,
        bridge: &iceoryx2::identifiers::UniqueNodeId,
    ) -> Result<usize, PortError>;
    /// Wakes the topic's local subscribers.
    fn notify(&self) -> Result<(), PortError>;
}

/// A subscriber and a notifier of one topic: a [`Watch`].
pub struct Watcher<S> {
    subscriber: S,
    notifier: Notifier<ipc::Service>,
}

fn watch_notifier(
    node: &Node<ipc::Service>,
    full: &str,
) -> Result<Notifier<ipc::Service>, PortError> {
    Ok(event_service(node, full)?
        .notifier_builder()
        .create()
        .map_err(|e| IoxError::new(format!("creating notifier on `{full}`"), e))?)
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Watcher<Subscriber<T>> {
    /// Watches a topic of fixed-size messages.
    pub fn fixed(
        node: &Node<ipc::Service>,
        run: &RunId,
        topic: &str,
        opts: TopicOptions,
    ) -> Result<Self, PortError> {
        let subscriber = Subscriber::<T>::new(node, run, topic, opts)?;
        let notifier = watch_notifier(node, &subscriber.topic)?;
        Ok(Self {
            subscriber,
            notifier,
        })
    }
}

impl<H, P> Watcher<SliceSubscriber<H, P>>
where
    H: Debug + ZeroCopySend + Copy + 'static,
    P: Debug + ZeroCopySend + Copy + 'static,
{
    /// Watches a topic of slices (clouds).
    pub fn slices(
        node: &Node<ipc::Service>,
        run: &RunId,
        topic: &str,
        opts: TopicOptions,
    ) -> Result<Self, PortError> {
        let subscriber = SliceSubscriber::<H, P>::new(node, run, topic, opts)?;
        let notifier = watch_notifier(node, &subscriber.topic)?;
        Ok(Self {
            subscriber,
            notifier,
        })
    }
}

macro_rules! delivered_by {
    ($self:ident, $bridge:ident) => {{
        let mut delivered = 0;
        loop {
            match $self.subscriber.inner.receive() {
                Ok(Some(sample)) => delivered += (sample.header().node_id() == *$bridge) as usize,
                Ok(None) => return Ok(delivered),
                Err(e) => {
                    return Err(PortError::Receive {
                        topic: $self.subscriber.topic.clone(),
                        source: Box::new(e),
                    })
                }
            }
        }
    }};
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Watch for Watcher<Subscriber<T>> {
    fn delivered_by(
        &self,
        bridge: &iceoryx2::identifiers::UniqueNodeId,
    ) -> Result<usize, PortError> {
        delivered_by!(self, bridge)
    }
    fn notify(&self) -> Result<(), PortError> {
        notify(&self.notifier, &self.subscriber.topic)
    }
}

impl<H, P> Watch for Watcher<SliceSubscriber<H, P>>
where
    H: Debug + ZeroCopySend + Copy + 'static,
    P: Debug + ZeroCopySend + Copy + 'static,
{
    fn delivered_by(
        &self,
        bridge: &iceoryx2::identifiers::UniqueNodeId,
    ) -> Result<usize, PortError> {
        delivered_by!(self, bridge)
    }
    fn notify(&self) -> Result<(), PortError> {
        notify(&self.notifier, &self.subscriber.topic)
    }
}

impl<S: Wakeable> Wakeable for Watcher<S> {
    fn listener(&self) -> &Listener<ipc::Service> {
        self.subscriber.listener()
    }
    fn topic(&self) -> &str {
        self.subscriber.topic()
    }
}
