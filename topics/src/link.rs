//! The PSPM link packets as they leave and reach the master and the slave
//! (`master/to_slave`, `slave/to_master`): what crosses the network (wire
//! format v2 of `teleop_link`: the sender's session and the echo of the
//! newest packet it accepted from its peer travel with every sample).

use iceoryx2::prelude::*;

use crate::header::{Header, stamped};

/// The sender's session and its echo of the peer's newest accepted packet
/// (wire format v2; the link relay copies them into the packet).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[repr(C)]
pub struct LinkEcho {
    /// The sending process's session: random, non-zero, drawn at its start.
    pub session: u64,
    /// The peer's session of the echoed packet (0: nothing accepted yet).
    pub echo_session: u64,
    /// The echoed packet's sequence number (0: nothing accepted yet).
    pub echo_seq: u64,
    /// The echoed packet's own send stamp (the peer's clock) \[ns\].
    pub echo_t_ns: u64,
    /// From its reception to this sample's send stamp (the sender's
    /// clock) \[ns\].
    pub echo_age_ns: u64,
}

/// Master → slave: the device position `q(k)` that the slave's virtual
/// point follows (4.25), with the operator's flags.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("teleop::UpSample")]
pub struct UpSample {
    /// Sequence and send time.
    pub header: Header,
    /// Session and echo.
    pub link: LinkEcho,
    /// `q(k)` \[m\].
    pub q: [f64; 3],
    /// `CLOCK_MONOTONIC` ns of the device reading `q(k)` came from (traces
    /// a haptic sample to the UAV command it caused).
    pub origin_t_ns: u64,
    /// The wire's flag bits (`teleop_link::wire::flags`).
    pub flags: u32,
    /// Reserved, zero.
    pub reserved: u32,
}

/// Slave → master: the feedback `y(k)` of (4.35) that the master's PSPM
/// modulates (4.37)-(4.38).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("teleop::DownSample")]
pub struct DownSample {
    /// Sequence and send time.
    pub header: Header,
    /// Session and echo.
    pub link: LinkEcho,
    /// `y(k) = (ẋ − ∂φ_o/∂pᵀ)/η` \[m\].
    pub y: [f64; 3],
    /// The wire's flag bits (`teleop_link::wire::flags`).
    pub flags: u32,
    /// Reserved, zero.
    pub reserved: u32,
}

stamped!(UpSample, DownSample);
