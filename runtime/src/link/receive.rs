//! The receiving loop's end of the link: the frames the relay delivered,
//! decoded and checked, every refusal counted by reason, the round trips
//! measured from the peer's echoes.

use teleop_link::wire::{Direction, Packet, RejectCounts, SampleKind};
use teleop_topics::{ReceiveError, Subscriber, WireFrame};

use super::RoundTrips;
use teleop_rt::Histogram;

/// One-way delays of the packets a [`LinkReceiver`] decoded: delivery
/// time (the relay's stamp) minus send time (the packet's). The two stamps
/// come from two clocks, the sender's and the receiver's
/// `CLOCK_MONOTONIC`: a one-way delay only where both sides run on one
/// host (the emulator, Zenoh on one machine). Across hosts it is
/// meaningless; the round trip ([`RoundTrips`]) is not.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DelayStats {
    /// Packets measured.
    pub n: u64,
    /// Shortest \[s\].
    pub min: f64,
    /// Longest \[s\].
    pub max: f64,
    /// Sum, for the mean \[s\].
    pub sum: f64,
}

impl DelayStats {
    fn push(&mut self, d: f64) {
        if self.n == 0 {
            self.min = d;
            self.max = d;
        }
        self.n += 1;
        self.min = self.min.min(d);
        self.max = self.max.max(d);
        self.sum += d;
    }

    /// The mean delay \[s\] (0 when none was measured).
    pub fn mean(&self) -> f64 {
        if self.n == 0 {
            0.0
        } else {
            self.sum / self.n as f64
        }
    }
}

/// What a [`LinkReceiver`] counted.
#[derive(Debug, Clone)]
pub struct ReceiverCounts {
    /// Frames taken from the relay's topic.
    pub frames: u64,
    /// Decoded, of the expected direction and kind.
    pub decoded: u64,
    /// Refused by the decoder, by reason (malformed, truncated, wrong
    /// version, bad checksum, session 0, non-finite, wrong direction...).
    pub rejected: RejectCounts,
    /// Frames the relay published that this loop never saw (its buffer
    /// overflowed: an overloaded host).
    pub overrun: u64,
    /// iceoryx2 receive errors.
    pub errors: u64,
    /// One-way delays of the decoded packets (one host only: see
    /// [`DelayStats`]).
    pub delay: DelayStats,
    /// Round trips of this side's packets, from the peer's echoes \[ns\].
    pub round_trip: Histogram,
}

/// A decoded packet and when the relay delivered it (this side's clock).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Received {
    /// The packet.
    pub packet: Packet,
    /// The relay's delivery stamp \[ns of `CLOCK_MONOTONIC`\].
    pub received_ns: u64,
}

/// Decodes the frames of one direction (`master/from_slave` or
/// `slave/from_master`). Allocation-free: a loop calls it every tick.
pub struct LinkReceiver {
    frames: Subscriber<WireFrame>,
    direction: Direction,
    kind: SampleKind,
    round_trips: RoundTrips,
    frames_n: u64,
    decoded: u64,
    rejected: RejectCounts,
    errors: u64,
    delay: DelayStats,
}

impl core::fmt::Debug for LinkReceiver {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("LinkReceiver")
            .field("direction", &self.direction)
            .field("frames", &self.frames_n)
            .field("decoded", &self.decoded)
            .finish_non_exhaustive()
    }
}

impl LinkReceiver {
    /// Reads `frames`, accepting only packets travelling `direction` and
    /// carrying `kind` (a looped-back or misrouted stream is refused); the
    /// echoes of `own_session`'s packets (this process's) give the round
    /// trips.
    pub fn new(
        frames: Subscriber<WireFrame>,
        direction: Direction,
        kind: SampleKind,
        own_session: u64,
    ) -> Self {
        Self {
            frames,
            direction,
            kind,
            round_trips: RoundTrips::new(own_session),
            frames_n: 0,
            decoded: 0,
            rejected: RejectCounts::new(),
            errors: 0,
            delay: DelayStats::default(),
        }
    }

    /// The next valid packet delivered since the last call, in arrival
    /// order; invalid frames are counted and skipped. Freshness (the
    /// session in force, newer than the last accepted) is the caller's
    /// session and sequence gates.
    pub fn receive(&mut self) -> Option<Received> {
        loop {
            match self.frames.receive() {
                Ok(Some(f)) => {
                    self.frames_n += 1;
                    match Packet::decode_expecting(f.as_bytes(), self.direction, self.kind) {
                        Ok(packet) => {
                            self.decoded += 1;
                            let received_ns = f.header.t_ns;
                            self.delay
                                .push(received_ns as f64 * 1e-9 - packet.t_ns as f64 * 1e-9);
                            self.round_trips.measure(&packet.echo, received_ns);
                            return Some(Received {
                                packet,
                                received_ns,
                            });
                        }
                        Err(e) => self.rejected.count(&e),
                    }
                }
                Ok(None) => break,
                Err(ReceiveError::Receive(_)) => {
                    self.errors += 1;
                    break;
                }
            }
        }
        None
    }

    /// The counts so far.
    pub fn counts(&self) -> ReceiverCounts {
        ReceiverCounts {
            frames: self.frames_n,
            decoded: self.decoded,
            rejected: self.rejected,
            overrun: self.frames.stats().gaps,
            errors: self.errors,
            delay: self.delay,
            round_trip: self.round_trips.histogram().clone(),
        }
    }
}
