//! The receiving loop's end of the link: the frames the relay delivered,
//! decoded and checked, every refusal counted by reason.

use teleop_link::wire::{Direction, Packet, RejectCounts, SampleKind};
use teleop_topics::{ReceiveError, Subscriber, WireFrame};

/// One-way delays of the packets a [`LinkReceiver`] decoded: delivery
/// time (the relay's stamp) minus send time (the packet's), both
/// `CLOCK_MONOTONIC`, so meaningful on one host (the emulator, Zenoh on
/// loopback); across hosts the two clocks differ.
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
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReceiverCounts {
    /// Frames taken from the relay's topic.
    pub frames: u64,
    /// Decoded, of the expected direction and kind.
    pub decoded: u64,
    /// Refused by the decoder, by reason (malformed, truncated, wrong
    /// version, bad checksum, non-finite, wrong direction...).
    pub rejected: RejectCounts,
    /// Frames the relay published that this loop never saw (its buffer
    /// overflowed: an overloaded host).
    pub overrun: u64,
    /// iceoryx2 receive errors.
    pub errors: u64,
    /// One-way delays of the decoded packets.
    pub delay: DelayStats,
}

/// Decodes the frames of one direction (`master/from_slave` or
/// `slave/from_master`). Allocation-free: a loop calls it every tick.
pub struct LinkReceiver {
    frames: Subscriber<WireFrame>,
    direction: Direction,
    kind: SampleKind,
    counts: ReceiverCounts,
}

impl core::fmt::Debug for LinkReceiver {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("LinkReceiver")
            .field("direction", &self.direction)
            .field("counts", &self.counts)
            .finish_non_exhaustive()
    }
}

impl LinkReceiver {
    /// Reads `frames`, accepting only packets travelling `direction` and
    /// carrying `kind` (a looped-back or misrouted stream is refused).
    pub fn new(frames: Subscriber<WireFrame>, direction: Direction, kind: SampleKind) -> Self {
        Self {
            frames,
            direction,
            kind,
            counts: ReceiverCounts::default(),
        }
    }

    /// The next valid packet delivered since the last call, in arrival
    /// order; invalid frames are counted and skipped. Freshness (newer
    /// than the last accepted) is the caller's sequence gate.
    pub fn receive(&mut self) -> Option<Packet> {
        loop {
            match self.frames.receive() {
                Ok(Some(f)) => {
                    self.counts.frames += 1;
                    match Packet::decode_expecting(f.as_bytes(), self.direction, self.kind) {
                        Ok(p) => {
                            self.counts.decoded += 1;
                            let d = f.header.t_ns as f64 * 1e-9 - p.t_ns as f64 * 1e-9;
                            self.counts.delay.push(d);
                            self.counts.overrun = self.frames.stats().gaps;
                            return Some(p);
                        }
                        Err(e) => self.counts.rejected.count(&e),
                    }
                }
                Ok(None) => break,
                Err(ReceiveError::Receive(_)) => {
                    self.counts.errors += 1;
                    break;
                }
            }
        }
        self.counts.overrun = self.frames.stats().gaps;
        None
    }

    /// The counts so far.
    pub fn counts(&self) -> ReceiverCounts {
        self.counts
    }
}
