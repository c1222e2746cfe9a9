//! teleop-topics: the fixed-size samples teleop's loops exchange through
//! iceoryx2 0.10, and the service settings of each stream.
//!
//! Every payload is `#[repr(C)]`, `Copy`, derives iceoryx2's
//! [`ZeroCopySend`](iceoryx2::prelude::ZeroCopySend) and starts with a
//! [`Header`] (sequence number, `CLOCK_MONOTONIC` timestamp). The payloads
//! live in this one crate so that every process of a run (plant, master,
//! slave, recorder) agrees on the layout; a stream's name and its service
//! settings (history, buffer, overflow, port counts) are its [`Topic`]
//! descriptor in [`streams`].
//!
//! [`Publisher`] stamps the header and counts failures; [`Subscriber`]
//! copies samples out without blocking (next or newest) and counts the
//! sequence gaps that reveal samples dropped by safe overflow. [`Wake`] and
//! [`WakeListener`] are the event pair a consumer with no period of its own
//! (recorder, link sender) blocks on instead of spinning.

mod core_frame;
mod diag;
mod error;
mod flight_inputs;
mod frame;
mod haptic;
mod header;
mod link;
mod master;
mod master_inputs;
mod node;
mod port;
pub mod streams;
mod topic;
mod uav;
mod vp;
mod vp_inputs;
mod wake;
mod wmr;

pub use core_frame::{CORE_FRAME_BYTES, CoreFrame};
pub use diag::{LoopDiag, LoopName};
pub use error::{OpenError, ReceiveError, SendError};
pub use flight_inputs::{FLIGHT_MAX_FRAMES, FlightInputs, mocap_end};
pub use frame::{FRAME_CAPACITY, WireFrame};
pub use haptic::{HapticForce, HapticState};
pub use header::{Header, Stamped};
pub use link::{DownSample, LinkEcho, UpSample};
pub use master::MasterState;
pub use master_inputs::{MASTER_MAX_PACKETS, MasterInputs};
pub use node::{Node, NodeError, dead_nodes, dead_nodes_of, open_node};
pub use port::{Publisher, Subscriber, SubscriberStats};
pub use topic::{Settings, Topic};
pub use uav::{MocapSample, UavCommandSample, UavEstimateSample, UavTruth};
pub use vp::VpState;
pub use vp_inputs::{VP_MAX_PACKETS, VpInputs};
pub use wake::{Wake, WakeListener};
pub use wmr::{
    WmrCommandSample, WmrDownSample, WmrMasterBooks, WmrOdometry, WmrSlaveBooks, WmrSonarSample,
    WmrTruth, WmrUpSample,
};

/// True when every entry of a payload field is finite: the first check on
/// any value read from a topic (a bad one sends the reader to its safe
/// state).
pub fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}
