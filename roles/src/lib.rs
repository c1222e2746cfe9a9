//! # teleop-roles
//!
//! One pure core per role of a teleoperation, each written once and run by
//! both the lockstep simulator (`teleop-sim`, around plants, sensors,
//! operator models and channel models) and the real-time runtime
//! (`teleop-runtime`, around iceoryx2 topics and device drivers). A core is
//! a function of its state and its inputs (Drake style):
//!
//! ```text
//! core.tick(now: Nanos, &Inputs) -> Outputs
//! ```
//!
//! `Inputs` and `Outputs` are small `Copy` structs; the packets that arrived
//! in one tick come as a bounded [`Received`] list. A core knows PSPM and
//! the laws (`teleop-control`), the sequence and session gates, the link
//! watchdog and the send timers; it knows no plant, no thread, no topic.
//! What a loop records for replay is its core's inputs and outputs per
//! tick, so any recording replays through a fresh core.
//!
//! | module | what |
//! | --- | --- |
//! | [`role`] | [`Core`], the trait every role's core implements |
//! | [`record`] | the byte form of inputs and outputs |
//! | [`tape`] | a core's recording and its byte-for-byte [`replay`](tape::replay) |
//! | [`time`] | [`Nanos`], the one time type (integer nanoseconds) |
//! | [`received`] | [`Received`], the packets of one tick |
//! | [`peer`] | [`PeerLink`](peer::PeerLink): the peer's sessions and the link watchdog |
//! | [`send_timer`] | [`SendTimer`], when a sender offers its next packet |
//! | [`session`] | the peer's sessions a receiving role keeps, and the master's PSPM books per session |
//! | [`uav`] | the UAV's haptic master, virtual environment and flight of ch. 4 |
//! | [`wmr`] | the WMR master and slave of ch. 3 |

pub mod peer;
pub mod received;
pub mod record;
pub mod role;
pub mod send_timer;
pub mod session;
pub mod tape;
pub mod time;
pub mod uav;
pub mod wmr;

pub use received::Received;
pub use role::Core;
pub use send_timer::SendTimer;
pub use time::Nanos;
