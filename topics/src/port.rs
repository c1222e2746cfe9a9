//! Typed publisher and subscriber: stamp the header on the way out, copy
//! the payload out and check the sequence on the way in.
//!
//! Receiving allocates nothing. Publishing allocates once per sample
//! inside iceoryx2 0.10 (a 48-byte `Arc` per loan, `ChunkMutSharedState`);
//! the runtime's real-time threads serve it from a preallocated pool
//! (`teleop_rt::pool`). Either side allocates while iceoryx2
//! connects it to a peer port that appeared since the last call.

use iceoryx2::prelude::*;

use crate::error::{ReceiveError, SendError};
use crate::header::Stamped;

/// Publishes `T` samples, numbering them from 1.
pub struct Publisher<T: Stamped> {
    name: &'static str,
    port: iceoryx2::port::publisher::Publisher<ipc::Service, T, ()>,
    seq: u64,
    failures: u64,
}

impl<T: Stamped> core::fmt::Debug for Publisher<T> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Publisher")
            .field("name", &self.name)
            .field("seq", &self.seq)
            .field("failures", &self.failures)
            .finish()
    }
}

impl<T: Stamped> Publisher<T> {
    pub(crate) fn new(
        name: &'static str,
        port: iceoryx2::port::publisher::Publisher<ipc::Service, T, ()>,
    ) -> Self {
        Self {
            name,
            port,
            seq: 0,
            failures: 0,
        }
    }

    /// Stamp `value` with the next sequence number and `t_ns`, and send it
    /// zero-copy; returns the sequence number. A failure is counted (see
    /// [`failures`](Self::failures)) and the number is not reused.
    pub fn publish(&mut self, t_ns: u64, mut value: T) -> Result<u64, SendError> {
        self.seq += 1;
        *value.header_mut() = crate::Header {
            seq: self.seq,
            t_ns,
        };
        let sample = self.port.loan_uninit().map_err(|_| {
            self.failures += 1;
            SendError::Loan(self.name)
        })?;
        sample.write_payload(value).send().map_err(|_| {
            self.failures += 1;
            SendError::Deliver(self.name)
        })?;
        Ok(self.seq)
    }

    /// The last sequence number used (0 before the first sample).
    pub fn seq(&self) -> u64 {
        self.seq
    }

    /// Sends that failed.
    pub fn failures(&self) -> u64 {
        self.failures
    }

    /// The stream's name.
    pub fn name(&self) -> &'static str {
        self.name
    }
}

/// What a [`Subscriber`] has seen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SubscriberStats {
    /// Samples received.
    pub received: u64,
    /// Samples skipped by the sender's numbering: dropped by safe
    /// overflow (this reader was too slow) or never delivered.
    pub gaps: u64,
    /// Samples whose number repeated the last one seen. Never expected
    /// from iceoryx2.
    pub out_of_order: u64,
    /// Times the numbering went back: the publisher's process was
    /// restarted (iceoryx2 delivers one publisher's samples in order).
    pub restarts: u64,
    /// Receive calls that failed.
    pub failures: u64,
}

/// Receives `T` samples without blocking.
pub struct Subscriber<T: Stamped> {
    name: &'static str,
    port: iceoryx2::port::subscriber::Subscriber<ipc::Service, T, ()>,
    last_seq: u64,
    stats: SubscriberStats,
}

impl<T: Stamped> core::fmt::Debug for Subscriber<T> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Subscriber")
            .field("name", &self.name)
            .field("stats", &self.stats)
            .finish()
    }
}

impl<T: Stamped> Subscriber<T> {
    pub(crate) fn new(
        name: &'static str,
        port: iceoryx2::port::subscriber::Subscriber<ipc::Service, T, ()>,
    ) -> Self {
        Self {
            name,
            port,
            last_seq: 0,
            stats: SubscriberStats::default(),
        }
    }

    /// The oldest unread sample, copied out, or `None` if there is none.
    pub fn receive(&mut self) -> Result<Option<T>, ReceiveError> {
        let sample = match self.port.receive() {
            Ok(Some(s)) => *s.payload(),
            Ok(None) => return Ok(None),
            Err(_) => {
                self.stats.failures += 1;
                return Err(ReceiveError::Receive(self.name));
            }
        };
        self.account(sample.header().seq);
        Ok(Some(sample))
    }

    /// The newest unread sample (all older unread ones are consumed), or
    /// `None` if nothing new arrived: what a periodic loop reads at its
    /// tick.
    pub fn latest(&mut self) -> Result<Option<T>, ReceiveError> {
        let mut newest = None;
        while let Some(s) = self.receive()? {
            newest = Some(s);
        }
        Ok(newest)
    }

    fn account(&mut self, seq: u64) {
        self.stats.received += 1;
        if seq < self.last_seq {
            // Numbered lower: a new publisher process, which numbers from
            // 1 (its first samples may have gone before this subscriber
            // connected to it).
            self.stats.restarts += 1;
        } else if seq == self.last_seq {
            self.stats.out_of_order += 1;
            return;
        } else if self.last_seq > 0 {
            self.stats.gaps += seq - self.last_seq - 1;
        }
        self.last_seq = seq;
    }

    /// What this subscriber has seen.
    pub fn stats(&self) -> SubscriberStats {
        self.stats
    }

    /// The stream's name.
    pub fn name(&self) -> &'static str {
        self.name
    }
}
