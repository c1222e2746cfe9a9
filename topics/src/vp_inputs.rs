//! `vp/inputs`: everything the virtual-environment loop's tick read, so a
//! recording can replay the tick exactly (`teleop replay`).

use iceoryx2::prelude::*;

use crate::header::{Header, stamped};

/// The most `q(k)` packets one virtual-environment tick takes from the
/// link (more wait for the next tick; at the default 5 ms send period and
/// 10 ms tick about two arrive per tick).
pub const VP_MAX_PACKETS: usize = 8;

/// The inputs of one virtual-environment tick: its clock, the flight
/// loop's estimate as the loop read it, and the `q(k)` packets the link
/// delivered, plus the loop's start time and how it started (not in the
/// run's config).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("teleop::VpInputs")]
pub struct VpInputs {
    /// Sequence and time (the tick's).
    pub header: Header,
    /// The tick's time \[s of `CLOCK_MONOTONIC`\].
    pub t: f64,
    /// The loop's start time `t0` \[s\].
    pub t0: f64,
    /// The estimate's own time stamp \[ns\] (if `estimate_read`).
    pub estimate_t_ns: u64,
    /// Estimated UAV position \[m\].
    pub estimate_position: [f64; 3],
    /// Estimated UAV velocity \[m/s\].
    pub estimate_velocity: [f64; 3],
    /// Sessions of the `q(k)` packets taken this tick (the master's).
    pub packet_session: [u64; VP_MAX_PACKETS],
    /// Their sequence numbers.
    pub packet_seq: [u64; VP_MAX_PACKETS],
    /// Their device-reading times \[ns\].
    pub packet_origin_t_ns: [u64; VP_MAX_PACKETS],
    /// Their samples (the master's position) \[m\].
    pub packet_sample: [[f64; 3]; VP_MAX_PACKETS],
    /// Their flags (`teleop_link::wire::flags`).
    pub packet_flags: [u32; VP_MAX_PACKETS],
    /// 1 if an estimate sample was read this tick (0: none new, or a
    /// read error; the loop keeps the last).
    pub estimate_read: u32,
    /// The estimate's `valid` field.
    pub estimate_valid: u32,
    /// How many of the packet slots are used.
    pub n_packets: u32,
    /// 1 if the loop started in its hold state, awaiting the operator's
    /// re-engage (any start but the run's scheduled one), 0 if engaged.
    pub start_held: u32,
}

stamped!(VpInputs);
