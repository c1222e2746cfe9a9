//! The live view of `teleop run --live`: Foxglove's WebSocket protocol
//! (the Foxglove SDK's server) with the channels of an MCAP recording
//! (same topics, schema names, JSON Schemas, `json` messages logged at
//! the samples' own `t_ns`), fed by the recorder thread, never by a loop.
//! Open it in Foxglove: Open connection → Foxglove WebSocket →
//! `ws://127.0.0.1:8765`.
//!
//! - [`server`]: the server ([`LiveServer`]); without the `live` cargo
//!   feature a stand-in whose `start` fails saying so.
//! - [`error`]: why it could not start ([`LiveError`], naming the
//!   address).
//! - [`addr`]: the default address and the loopback rule.

pub mod addr;
pub mod error;
#[cfg(not(feature = "live"))]
#[path = "disabled.rs"]
pub mod server;
#[cfg(feature = "live")]
pub mod server;

pub use addr::{DEFAULT_ADDR, is_local};
pub use error::{LiveError, LiveFailure};
pub use server::{LiveChannel, LiveServer};
