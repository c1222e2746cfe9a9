//! The live server: the Foxglove SDK's WebSocket server on a
//! [`foxglove::Context`] of its own (so it carries only what the recorder
//! gives it), with raw JSON channels, on one I/O thread (`tp-live`) of
//! its own, normal priority, never a loop's.
//!
//! Each connected client has its own bounded queue in the SDK: a write
//! puts the message there without waiting (a full queue drops its oldest
//! message), so a slow or vanished client never blocks the writer.

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use foxglove::{Context, PartialMetadata, RawChannel, Schema, WebSocketServerHandle};

use super::error::{LiveError, LiveFailure};

/// Messages queued per client before the oldest are dropped (the SDK's
/// default is 1024; 4096 is about 4 s of every recorded topic).
const BACKLOG: usize = 4096;

/// How long [`LiveServer::stop`] waits for the clients to be closed.
const STOP_WAIT: Duration = Duration::from_secs(1);

/// A channel of a [`LiveServer`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LiveChannel(usize);

/// A running Foxglove WebSocket server.
pub struct LiveServer {
    context: Arc<Context>,
    handle: Option<WebSocketServerHandle>,
    channels: Vec<Arc<RawChannel>>,
    addr: SocketAddr,
    runtime: Option<tokio::runtime::Runtime>,
}

impl core::fmt::Debug for LiveServer {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("LiveServer")
            .field("addr", &self.addr)
            .field("channels", &self.channels.len())
            .finish_non_exhaustive()
    }
}

impl LiveServer {
    /// Listen on `addr` (port 0: any free port, see
    /// [`local_addr`](Self::local_addr)). Fails, naming `addr`, if the
    /// port is in use or the address cannot be bound.
    pub fn start(addr: SocketAddr) -> Result<Self, LiveError> {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .thread_name("tp-live")
            .enable_all()
            .build()
            .map_err(|e| LiveError {
                addr,
                failure: LiveFailure::Runtime(e.kind()),
            })?;
        let context = Context::new();
        let host = match addr {
            SocketAddr::V4(a) => a.ip().to_string(),
            SocketAddr::V6(a) => format!("[{}]", a.ip()),
        };
        let server = context
            .websocket_server()
            .name("teleop")
            .bind(host, addr.port())
            .message_backlog_size(BACKLOG)
            .tokio_runtime(runtime.handle());
        let handle = runtime.block_on(server.start()).map_err(|e| match e {
            foxglove::FoxgloveError::Bind(io) => LiveError::bind(addr, io.kind()),
            _ => LiveError::bind(addr, std::io::ErrorKind::Other),
        })?;
        let addr = SocketAddr::new(addr.ip(), handle.port());
        Ok(Self {
            context,
            handle: Some(handle),
            channels: Vec::new(),
            addr,
            runtime: Some(runtime),
        })
    }

    /// The address listened on (the actual port if 0 was asked for).
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// Clients connected now.
    pub fn clients(&self) -> usize {
        self.handle.as_ref().map_or(0, |h| h.client_count())
    }

    /// A channel `topic` of JSON messages (message encoding `json`)
    /// described by the JSON Schema `schema` named `schema_name` (schema
    /// encoding `jsonschema`): what an MCAP recording's channel carries.
    /// Connected and later clients are told of it.
    pub fn add_json_channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema: &serde_json::Value,
    ) -> LiveChannel {
        let schema = Schema::new(schema_name, "jsonschema", schema.to_string().into_bytes());
        let built = self
            .context
            .channel_builder(topic)
            .message_encoding("json")
            .schema(schema)
            .build_raw();
        match built {
            Ok(ch) => {
                self.channels.push(ch);
                LiveChannel(self.channels.len() - 1)
            }
            // Only a missing message encoding fails, and there is one.
            Err(_) => LiveChannel(usize::MAX),
        }
    }

    /// One message on `channel`: `json` (a JSON object's text) logged at
    /// `t_ns`. Without a subscriber it costs a check; with one it is
    /// queued for that client without waiting.
    pub fn write(&self, channel: LiveChannel, t_ns: u64, json: &[u8]) {
        if let Some(ch) = self.channels.get(channel.0) {
            ch.log_with_meta(json, PartialMetadata::with_log_time(t_ns));
        }
    }

    /// Close the clients (waiting at most a second) and stop listening.
    pub fn stop(mut self) {
        self.shutdown();
    }

    fn shutdown(&mut self) {
        let Some(rt) = self.runtime.take() else {
            return;
        };
        if let Some(h) = self.handle.take() {
            let done = h.stop();
            let _ = rt.block_on(async { tokio::time::timeout(STOP_WAIT, done.wait()).await });
        }
        for ch in self.channels.drain(..) {
            ch.close();
        }
        rt.shutdown_timeout(STOP_WAIT);
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        self.shutdown();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn loopback() -> SocketAddr {
        "127.0.0.1:0".parse().unwrap()
    }

    #[test]
    fn a_bound_port_is_in_use_naming_the_address() {
        let taken = std::net::TcpListener::bind(loopback()).unwrap();
        let addr = taken.local_addr().unwrap();
        let e = LiveServer::start(addr).unwrap_err();
        assert_eq!(e.failure, LiveFailure::InUse);
        assert!(e.to_string().contains(&addr.to_string()), "{e}");
    }

    #[test]
    fn an_address_not_of_this_host_is_refused() {
        // TEST-NET-1 (RFC 5737): never an address of this host.
        let addr: SocketAddr = "192.0.2.1:8765".parse().unwrap();
        let e = LiveServer::start(addr).unwrap_err();
        assert!(matches!(e.failure, LiveFailure::Refused(_)), "{e:?}");
        assert!(e.to_string().contains("192.0.2.1:8765"), "{e}");
    }

    #[test]
    fn writes_without_clients_and_stop_return() {
        let mut s = LiveServer::start(loopback()).unwrap();
        assert_ne!(s.local_addr().port(), 0);
        let schema = serde_json::json!({"type": "object"});
        let a = s.add_json_channel("a", "A", &schema);
        let b = s.add_json_channel("b", "B", &schema);
        assert_ne!(a, b);
        for i in 0..1000u64 {
            s.write(a, i, b"{\"x\":1}");
        }
        assert_eq!(s.clients(), 0);
        let addr = s.local_addr();
        s.stop();
        // The port is free again.
        drop(std::net::TcpListener::bind(addr).unwrap());
    }
}
