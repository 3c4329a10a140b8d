//! A dataflow across hosts: iceoryx2's own link (`iceoryx2-link`'s tunnel
//! over its Zenoh carrier), run on a thread of the launcher process.
//!
//! Each host keeps its own iceoryx2 system. The bridge exports the host's
//! end of every allow-listed topic to the other hosts and mirrors theirs,
//! so an actor's ports never know which host the other end is on. Only the
//! allow-listed services cross; Zenoh reaches only the endpoints the
//! descriptor names (multicast and gossip scouting are off).
//!
//! What the link alone does not do, and this crate adds:
//! - the services of a bridged topic are opened here, on this host, with
//!   the topic's own queue sizes, before the link mirrors them with
//!   iceoryx2's defaults ([`vantage_runtime::port::Watch`]);
//! - a sample that crossed is announced to the local subscribers after it
//!   arrived: the link carries a sample and its notification on separate
//!   Zenoh channels, and the notification can come first;
//! - Zenoh's send queues are set for clouds of megabytes: with the
//!   defaults a fragmented sample that waits 50 ms for a queue slot is
//!   dropped.
#![warn(missing_docs)]

pub mod bridge;
mod pacing;
pub mod zenoh_config;

pub use bridge::{Bridge, BridgeError, BridgeStats};
pub use zenoh_config::{EndpointError, Endpoints};
