//! The network link between master and slave.
//!
//! A loop never touches the network. It publishes its packets on
//! iceoryx2 (`master/to_slave`, `slave/to_master`: a lock-free hand-off)
//! and reads what the network delivered from `master/from_slave` /
//! `slave/from_master` ([`LinkReceiver`], which decodes each frame with
//! [`teleop_link::wire`], counts every refusal by reason and measures the
//! round trips from the peer's echoes). Between the two sits a
//! non-real-time **relay** thread ([`relay`]) that encodes the sent
//! packets into the versioned wire format (v2), hands them to a
//! [`Transport`], and publishes the frames the transport delivers.
//!
//! Sessions ([`session`]): each process start draws a random session id
//! that every packet it sends carries. The receiving loop's core keeps a
//! `teleop_roles::session::SessionLedger`: a packet of a new session (the peer restarted)
//! resets its sequence gate and is treated like a link loss, a packet of a
//! retired session is refused. Each loop echoes the newest packet it
//! accepted ([`EchoSource`]); the peer computes the round trip on its own
//! clock ([`RoundTrips`]).
//!
//! One interface, three transports:
//! - [`ChannelTransport`] on the simulator's clock: the lockstep channel
//!   model (`teleop_sim::channel::Channel`), packet by packet;
//! - the same [`ChannelTransport`] on `CLOCK_MONOTONIC` in the relay: the
//!   **emulator**, which reproduces the thesis's delays and losses on one
//!   host, with the same packet fates as the simulator for one seed;
//! - `ZenohTransport` (cargo feature `zenoh`): a real network between
//!   hosts, best-effort, drop on congestion, express, mutual TLS.

pub mod channel;
pub mod echo;
pub mod packets;
pub mod receive;
pub mod relay;
pub mod round_trip;
pub mod session;
#[cfg(feature = "zenoh")]
pub mod zenoh;

pub use channel::ChannelTransport;
pub use echo::EchoSource;
pub use packets::Outbound;
pub use receive::{DelayStats, LinkReceiver, Received, ReceiverCounts};
pub use relay::{Relay, RelayStats};
pub use round_trip::RoundTrips;
use teleop_topics::WireFrame;

// A relay must carry every v2 frame (and, for its counted refusal, a v1
// one) in a `WireFrame`.
const _: () = assert!(teleop_topics::FRAME_CAPACITY > teleop_link::WIRE_LEN);

/// Why a transport did not take a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SendError {
    /// The frame is longer than a [`WireFrame`] holds.
    TooLong,
    /// The transport refused it (closed session, no route).
    Refused,
}

impl core::fmt::Display for SendError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::TooLong => write!(f, "frame too long for the link"),
            Self::Refused => write!(f, "the transport refused the frame"),
        }
    }
}

impl std::error::Error for SendError {}

/// What a transport counted (beyond what the relay counts).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TransportStats {
    /// Dropped by the network: the channel model's losses, or frames a
    /// congested Zenoh session dropped before delivery.
    pub lost: u64,
    /// Extra copies the network made (the channel model's duplication).
    pub duplicated: u64,
    /// Frames received that were longer than a [`WireFrame`] holds
    /// (refused before the loop sees them).
    pub oversize: u64,
}

/// One end of the link as the relay sees it: frames go out, frames come
/// in. `send` and `receive` never block.
pub trait Transport {
    /// Hand `bytes` (one encoded packet, sent at `t_sent` seconds of the
    /// sender's clock) to the network.
    fn send(&mut self, t_sent: f64, bytes: &[u8]) -> Result<(), SendError>;
    /// The next frame the network has delivered by `t` (seconds of this
    /// side's clock), earliest first.
    fn receive(&mut self, t: f64) -> Option<WireFrame>;
    /// The transport's own counts.
    fn stats(&self) -> TransportStats;
}

impl<T: Transport + ?Sized> Transport for &mut T {
    fn send(&mut self, t_sent: f64, bytes: &[u8]) -> Result<(), SendError> {
        (**self).send(t_sent, bytes)
    }
    fn receive(&mut self, t: f64) -> Option<WireFrame> {
        (**self).receive(t)
    }
    fn stats(&self) -> TransportStats {
        (**self).stats()
    }
}

impl<T: Transport + ?Sized> Transport for Box<T> {
    fn send(&mut self, t_sent: f64, bytes: &[u8]) -> Result<(), SendError> {
        (**self).send(t_sent, bytes)
    }
    fn receive(&mut self, t: f64) -> Option<WireFrame> {
        (**self).receive(t)
    }
    fn stats(&self) -> TransportStats {
        (**self).stats()
    }
}
