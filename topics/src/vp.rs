//! `vp/state`: the virtual point the UAV flies after, written by the
//! virtual-environment loop and read by the backstepping loop.

use iceoryx2::prelude::*;

use crate::header::{Header, stamped};

/// The virtual point's output (4.25)-(4.28) and the desired trajectory it
/// makes for the backstepping law, with the slave's link state.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("teleop::VpState")]
pub struct VpState {
    /// Sequence and time.
    pub header: Header,
    /// Desired position `x_d` \[m\] (the virtual point, or the landing target).
    pub x: [f64; 3],
    /// Desired velocity \[m/s\].
    pub v: [f64; 3],
    /// Desired acceleration \[m/s²\].
    pub a: [f64; 3],
    /// Desired jerk \[m/s³\].
    pub j: [f64; 3],
    /// Virtual point position `p` \[m\].
    pub p: [f64; 3],
    /// Virtual point velocity `ṗ` \[m/s\].
    pub p_dot: [f64; 3],
    /// Obstacle gradient term `∂φ_o/∂pᵀ` \[m/s\].
    pub gradient: [f64; 3],
    /// The feedback `y` of (4.35) \[m\].
    pub feedback: [f64; 3],
    /// Link watchdog state code (0 engaged, 1 holding, 2 landing, 3 awaiting re-engage).
    pub link_state: u32,
    /// 1 once the landing target is on the ground: motors to idle.
    pub landed: u32,
    /// 1 while the virtual point stands where the vehicle's fresh
    /// estimate put it; 0 before the first estimate and whenever the
    /// estimate is lost (a slave just started, a silent motion capture):
    /// `x`, `v`, `a`, `j` are then no trajectory and the flight loop holds
    /// the vehicle where it is.
    pub placed: u32,
    /// Reserved, zero.
    pub reserved: u32,
    /// Master → slave packets delivered by the link / accepted.
    pub up_received: u64,
    /// Accepted (newer than the last, finite).
    pub up_accepted: u64,
    /// Refused (stale, duplicate, non-finite).
    pub up_rejected: u64,
    /// Estimates refused or missing at this tick (safe state held).
    pub bad_inputs: u64,
    /// Device-reading time of the `q(k)` the virtual point followed at
    /// this tick (0 before the first) \[ns\].
    pub origin_t_ns: u64,
}

stamped!(VpState);
