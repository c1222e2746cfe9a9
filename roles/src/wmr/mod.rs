//! The tele-driving roles of ch. 3 (§5.1): the WMR master (1 kHz, the
//! 2-DOF haptic device) and the WMR slave (500 Hz, the robot), each one
//! core run by the simulator's WMR scenarios and by the runtime's WMR
//! loops.
//!
//! Per tick on each side, the order of `teleop_control::wmr`: receive
//! every packet that arrived (session gate, then the law's sequence gate
//! and PSPM), step the law, send the packets the send timer says are due.
//!
//! | module | what |
//! | --- | --- |
//! | [`master`] | [`WmrMasterCore`]: laws (3.6), (3.8), (3.24), (3.30), (3.32), (3.43) |
//! | [`slave`] | [`WmrSlaveCore`]: laws (3.7), (3.9), (3.25), (3.31), (3.33), (3.44), the obstacle force, the stops |
//! | [`counts`] | [`WmrCounts`], what a core counted |
//! | [`record`] | their inputs' and outputs' byte form; the cores as [`Core`](crate::Core)s |

pub mod counts;
pub mod master;
pub mod record;
pub mod slave;

pub use counts::WmrCounts;
pub use master::{StickReading, WmrMasterCore, WmrMasterInputs, WmrMasterOutputs, WmrMasterState};
pub use slave::{WmrSlaveCore, WmrSlaveInputs, WmrSlaveOutputs, WmrSlaveState};

use teleop_control::watchdog::WatchdogParams;

use crate::{Nanos, Received};

/// The most packets one tick takes from the link (a 1 kHz tick sees one
/// or two at the thesis's 5 ms send period, a few more when a delay burst
/// reorders them; more than 16 means the loop starved,
/// and the rest are counted as refused).
pub const MAX_PACKETS: usize = 16;

/// The most packets one tick sends (a late tick catches up on the send
/// grid, [`SendTimer::due`](crate::SendTimer::due)).
pub const MAX_SENDS: usize = 4;

/// A packet of the peer with the session that sent it (the simulator's
/// peer has one session for the whole run).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Incoming<P> {
    /// The sender's session (non-zero).
    pub session: u64,
    /// The packet.
    pub packet: P,
}

/// The packets of one tick.
pub type Packets<P> = Received<Incoming<P>, MAX_PACKETS>;

/// The packets one tick sends, in order.
pub type Sends<P> = Received<P, MAX_SENDS>;

/// One side's link settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WmrLinkParams {
    /// The send period of this side's packets (the channel's
    /// `send_period`, §5.1: 5 ms).
    pub send_period: Nanos,
    /// The link watchdog (`T_hold`; `T_land` is unused by a WMR).
    pub watchdog: WatchdogParams,
    /// The side was restarted: it awaits the operator's re-engage before
    /// it follows its peer (the slave; the master follows any feedback).
    pub held_at_start: bool,
}
