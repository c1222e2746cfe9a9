//! The live server of a `teleop` built without the `live` feature: it
//! never starts (the error says so), so callers need no `cfg`.

use std::net::SocketAddr;

use super::error::{LiveError, LiveFailure};

/// A channel of a [`LiveServer`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LiveChannel(());

/// Never running: [`start`](Self::start) always fails.
#[derive(Debug)]
pub struct LiveServer {
    addr: SocketAddr,
}

impl LiveServer {
    /// Fails: built without the `live` feature.
    pub fn start(addr: SocketAddr) -> Result<Self, LiveError> {
        Err(LiveError {
            addr,
            failure: LiveFailure::NotBuilt,
        })
    }

    /// The address.
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// No clients.
    pub fn clients(&self) -> usize {
        0
    }

    /// A channel that carries nothing.
    pub fn add_json_channel(
        &mut self,
        _topic: &str,
        _schema_name: &str,
        _schema: &serde_json::Value,
    ) -> LiveChannel {
        LiveChannel(())
    }

    /// Nothing.
    pub fn write(&self, _channel: LiveChannel, _t_ns: u64, _json: &[u8]) {}

    /// Nothing.
    pub fn stop(self) {}
}
