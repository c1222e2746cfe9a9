//! The network channel model: one direction of the Internet between master
//! and slave (thesis ch. 5.1; errata item 22 in `docs/errata.md`).
//!
//! The thesis's experiments ran over a WLAN with data buffering that set a
//! randomly varying one-way delay (0.125-0.175 s or 0.5-1.0 s), about 90 %
//! packet loss and received-packet separations of 15-300 ms (about 50 ms
//! on average), with packets swapping order. [`Channel`] reproduces that
//! packet by packet, deterministically for a seed:
//!
//! - [`DelayModel`]: constant, uniform, shifted exponential, or a trace;
//! - [`LossModel`]: none, Bernoulli, Gilbert-Elliott bursts;
//! - duplication with its own per-copy delay;
//! - a fixed-capacity in-flight buffer (no allocation per packet);
//! - [`ChannelStats`]: counters and running delay / separation statistics;
//! - [`SendTimer`](teleop_roles::SendTimer): the sender's own send rate.
//!
//! The channel does not filter by sequence number: reordering and
//! duplicates reach the receiver, whose PSPM sequence gate must enforce the
//! "no data duplication" assumption (ch. 2).

mod delay;
mod direction;
mod loss;
mod model;
mod params;
mod stats;

pub use delay::{DelayModel, DelaySampler};
pub use direction::LinkStream;
pub use loss::{LossModel, LossState};
pub use model::{Channel, Delivery, SendOutcome};
pub use params::{ChannelParams, MAX_CAPACITY};
pub use stats::{ChannelStats, RunningStats};
