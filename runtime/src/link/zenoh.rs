//! The link between hosts on Zenoh 1.x: one session per side, a
//! best-effort, drop-on-congestion, express publisher for the packets
//! this side sends, and a subscriber whose newest 64 frames wait in a ring
//! (oldest dropped) for the relay. Mutual TLS authenticates and encrypts
//! the session: a peer whose certificate the CA did not sign is refused
//! during the TLS handshake, before any frame flows.

use teleop_topics::WireFrame;
use zenoh::Wait as _;
use zenoh::handlers::{RingChannel, RingChannelHandler};
use zenoh::qos::{CongestionControl, Priority, Reliability};
use zenoh::sample::Sample;

use super::{SendError, Transport, TransportStats};
use crate::config::ZenohSection;

/// Frames waiting for the relay, newest kept.
pub const INBOX: usize = 64;

/// Why the Zenoh session could not be set up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ZenohOp {
    /// Building the session's configuration.
    Config,
    /// Opening the session (binding `listen`, reaching `connect`).
    Open,
    /// Declaring the publisher.
    Publisher,
    /// Declaring the subscriber.
    Subscriber,
}

/// A Zenoh set-up error: what failed, and Zenoh's reason.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ZenohError {
    /// The operation.
    pub op: ZenohOp,
    /// Zenoh's message.
    pub cause: String,
}

impl core::fmt::Display for ZenohError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let what = match self.op {
            ZenohOp::Config => "configuring the Zenoh session",
            ZenohOp::Open => "opening the Zenoh session",
            ZenohOp::Publisher => "declaring the Zenoh publisher",
            ZenohOp::Subscriber => "declaring the Zenoh subscriber",
        };
        write!(f, "{what}: {}", self.cause)
    }
}

impl std::error::Error for ZenohError {}

fn err<E: core::fmt::Display>(op: ZenohOp) -> impl Fn(E) -> ZenohError {
    move |e| ZenohError {
        op,
        cause: e.to_string(),
    }
}

/// The key expression of one direction: `<prefix>/<robot>/<direction>`.
pub fn key(z: &ZenohSection, direction: &str) -> String {
    format!("{}/{}/{direction}", z.key_prefix, z.robot)
}

/// The session's configuration (JSON5 for `zenoh::Config`): mode,
/// endpoints, no multicast scouting or gossip (the peers are the
/// configured ones), and mutual TLS when an endpoint is `tls/`.
pub fn config_json5(z: &ZenohSection) -> String {
    let list = |v: &[String]| serde_json::to_string(v).unwrap_or_else(|_| "[]".into());
    let tls = if z
        .connect
        .iter()
        .chain(&z.listen)
        .any(|e| e.starts_with("tls/"))
    {
        let s = |v: &str| serde_json::to_string(v).unwrap_or_else(|_| "\"\"".into());
        format!(
            r#", transport: {{ link: {{ tls: {{
                root_ca_certificate: {ca},
                listen_private_key: {key}, listen_certificate: {cert},
                connect_private_key: {key}, connect_certificate: {cert},
                enable_mtls: true, verify_name_on_connect: true,
                close_link_on_expiration: true }} }} }}"#,
            ca = s(&z.ca),
            key = s(&z.key),
            cert = s(&z.cert),
        )
    } else {
        String::new()
    };
    format!(
        r#"{{ mode: {mode}, connect: {{ endpoints: {connect} }}, listen: {{ endpoints: {listen} }},
            scouting: {{ multicast: {{ enabled: false }}, gossip: {{ enabled: false }} }}{tls} }}"#,
        mode = serde_json::to_string(&z.mode).unwrap_or_default(),
        connect = list(&z.connect),
        listen = list(&z.listen),
    )
}

/// One side's Zenoh session: sends on `out_key`, receives on `in_key`.
pub struct ZenohTransport {
    // Dropped last: the publisher and subscriber undeclare first.
    publisher: zenoh::pubsub::Publisher<'static>,
    subscriber: zenoh::pubsub::Subscriber<RingChannelHandler<Sample>>,
    session: zenoh::Session,
    stats: TransportStats,
}

impl core::fmt::Debug for ZenohTransport {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("ZenohTransport")
            .field("zid", &self.session.zid())
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

impl ZenohTransport {
    /// Open the session of `z` and declare both directions' endpoints.
    /// Blocks while Zenoh binds and connects (start-up, before the run).
    pub fn open(z: &ZenohSection, out_key: &str, in_key: &str) -> Result<Self, ZenohError> {
        let config = zenoh::Config::from_json5(&config_json5(z)).map_err(err(ZenohOp::Config))?;
        let session = zenoh::open(config).wait().map_err(err(ZenohOp::Open))?;
        let publisher = session
            .declare_publisher(out_key.to_owned())
            .congestion_control(CongestionControl::Drop)
            .priority(Priority::RealTime)
            .express(true)
            .reliability(Reliability::BestEffort)
            .wait()
            .map_err(err(ZenohOp::Publisher))?;
        let subscriber = session
            .declare_subscriber(in_key.to_owned())
            .with(RingChannel::new(INBOX))
            .wait()
            .map_err(err(ZenohOp::Subscriber))?;
        Ok(Self {
            publisher,
            subscriber,
            session,
            stats: TransportStats::default(),
        })
    }

    /// How many remote sessions (peers, or routers in client mode) this
    /// one is connected to.
    pub fn peers(&self) -> usize {
        let info = self.session.info();
        info.peers_zid().wait().count() + info.routers_zid().wait().count()
    }

    /// Wait up to `timeout` for a remote session, and for a subscriber on
    /// `out_key` to be known, so the first packets are not sent into the
    /// void; `false` on time-out (a peer refused by mutual TLS never
    /// connects).
    pub fn wait_for_peer(&self, timeout: std::time::Duration) -> bool {
        let until = std::time::Instant::now() + timeout;
        loop {
            let matched = self
                .publisher
                .matching_status()
                .wait()
                .is_ok_and(|m| m.matching());
            if self.peers() > 0 && matched {
                return true;
            }
            if std::time::Instant::now() >= until {
                return false;
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
    }
}

impl Transport for ZenohTransport {
    fn send(&mut self, _t_sent: f64, bytes: &[u8]) -> Result<(), SendError> {
        // With CongestionControl::Drop a congested link drops here instead
        // of blocking; the receiver sees the gap in the sequence numbers.
        self.publisher
            .put(bytes.to_vec())
            .wait()
            .map_err(|_| SendError::Refused)
    }

    fn receive(&mut self, _t: f64) -> Option<WireFrame> {
        loop {
            let sample = self.subscriber.try_recv().ok()??;
            let bytes = sample.payload().to_bytes();
            match WireFrame::from_bytes(&bytes) {
                Some(f) => return Some(f),
                None => self.stats.oversize += 1,
            }
        }
    }

    fn stats(&self) -> TransportStats {
        self.stats
    }
}
