//! The relay: the non-real-time thread's part of one link direction.
//! It takes the packets a loop published, encodes them (wire format v2)
//! and hands them to a [`Transport`]; it publishes the frames the
//! transport delivers, undecoded, for the receiving loop.
//!
//! A loop never waits on the relay: it publishes on iceoryx2 (a
//! lock-free shared-memory queue, safe overflow) and goes on.

use teleop_link::wire::encode;
use teleop_topics::{Publisher, Subscriber, WireFrame};

use super::{Outbound, Transport, TransportStats};

/// What one relay counted.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RelayStats {
    /// Packets taken from the sending loop's topic.
    pub taken: u64,
    /// Of those, refused by the encoder (non-finite, negative energy,
    /// unknown flags): never put on the wire.
    pub encode_refused: u64,
    /// Handed to the transport.
    pub sent: u64,
    /// The transport refused them.
    pub send_failed: u64,
    /// Packets the loop published that the relay never saw (its topic
    /// buffer overflowed).
    pub source_overrun: u64,
    /// Frames the transport delivered.
    pub received: u64,
    /// Sent packets dropped because the link was cut
    /// ([`Relay::set_cut`]).
    pub cut: u64,
    /// Published for the receiving loop.
    pub delivered: u64,
    /// Publishing them failed.
    pub publish_failed: u64,
    /// The transport's own counts.
    pub transport: TransportStats,
    /// Longest silence between delivered frames \[s\].
    pub longest_gap: f64,
}

/// One link direction's relay (or both, for a transport that carries
/// both: the Zenoh session sends one direction and receives the other).
pub struct Relay<P: Outbound, T: Transport> {
    name: &'static str,
    source: Option<Subscriber<P>>,
    transport: T,
    sink: Option<Publisher<WireFrame>>,
    cut: Option<(f64, f64)>,
    last_delivery: Option<f64>,
    stats: RelayStats,
}

impl<P: Outbound, T: Transport> core::fmt::Debug for Relay<P, T> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Relay")
            .field("name", &self.name)
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

impl<P: Outbound, T: Transport> Relay<P, T> {
    /// A relay named `name` (for reports) from `source` (a loop's sent
    /// packets; `None`: this side sends nothing over `transport`) to
    /// `sink` (the receiving loop's frames; `None`: this side receives
    /// nothing).
    pub fn new(
        name: &'static str,
        source: Option<Subscriber<P>>,
        transport: T,
        sink: Option<Publisher<WireFrame>>,
    ) -> Self {
        Self {
            name,
            source,
            transport,
            sink,
            cut: None,
            last_delivery: None,
            stats: RelayStats::default(),
        }
    }

    /// Cut the link from `from` to `until` (seconds of the sender's
    /// clock): every packet sent in that window is dropped and counted, as
    /// the simulator's `[link_cut]` does. A fault injection for tests and
    /// drills, whatever the transport.
    pub fn set_cut(&mut self, from: f64, until: f64) {
        self.cut = (until > from).then_some((from, until));
    }

    /// The relay's name.
    pub fn name(&self) -> &'static str {
        self.name
    }

    /// Move everything due at `now` (seconds of this side's clock): sent
    /// packets to the transport, delivered frames to the sink.
    pub fn pump(&mut self, now: f64) {
        if let Some(src) = &mut self.source {
            // A receive error ends this pass like an empty queue: the next
            // pass tries again.
            while let Ok(Some(p)) = src.receive() {
                self.stats.taken += 1;
                let sent = p.header().t_ns as f64 * 1e-9;
                match encode(&p.to_packet()) {
                    Ok(_) if self.cut.is_some_and(|(a, b)| (a..b).contains(&sent)) => {
                        self.stats.cut += 1;
                    }
                    Ok(bytes) => match self.transport.send(sent, &bytes) {
                        Ok(()) => self.stats.sent += 1,
                        Err(_) => self.stats.send_failed += 1,
                    },
                    Err(_) => self.stats.encode_refused += 1,
                }
            }
            self.stats.source_overrun = src.stats().gaps;
        }
        while let Some(frame) = self.transport.receive(now) {
            self.stats.received += 1;
            let Some(sink) = &mut self.sink else { continue };
            match sink.publish((now * 1e9) as u64, frame) {
                Ok(_) => {
                    self.stats.delivered += 1;
                    if let Some(last) = self.last_delivery {
                        self.stats.longest_gap = self.stats.longest_gap.max(now - last);
                    }
                    self.last_delivery = Some(now);
                }
                Err(_) => self.stats.publish_failed += 1,
            }
        }
        self.stats.transport = self.transport.stats();
    }

    /// Seconds since the last delivered frame at `now` (since `start` if
    /// none yet).
    pub fn silence(&self, now: f64, start: f64) -> f64 {
        now - self.last_delivery.unwrap_or(start)
    }

    /// Whether this relay delivers frames to a loop.
    pub fn receives(&self) -> bool {
        self.sink.is_some()
    }

    /// The counts so far.
    pub fn stats(&self) -> RelayStats {
        self.stats
    }

    /// The transport.
    pub fn transport(&self) -> &T {
        &self.transport
    }
}
