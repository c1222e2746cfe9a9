//! Round trips measured from the peer's echoes (wire format v2) on this
//! side's clock alone: `rtt = t_received − echo_t_ns − echo_age_ns`
//! ([`Echo::round_trip_ns`]). No clock synchronisation, so valid across
//! hosts, unlike the one-way delays of [`DelayStats`](super::DelayStats).

use teleop_link::wire::Echo;

use teleop_rt::Histogram;

/// One round trip per packet of ours the peer echoed: the first packet
/// that echoes a sequence number newer than the last measured one (later
/// packets echoing the same one, and duplicates, add nothing).
/// Allocation-free: a loop calls it per received packet.
#[derive(Debug, Clone)]
pub struct RoundTrips {
    own_session: u64,
    last_seq: u64,
    histogram: Histogram,
}

impl RoundTrips {
    /// Round trips of the packets `own_session` (this process's) sent.
    pub fn new(own_session: u64) -> Self {
        Self {
            own_session,
            last_seq: 0,
            histogram: Histogram::new(),
        }
    }

    /// A packet carrying `echo` arrived at `received_ns` (this side's
    /// clock, the one our send stamps are on). Echoes of another session
    /// (a predecessor process's packets) are not ours and are skipped.
    pub fn measure(&mut self, echo: &Echo, received_ns: u64) {
        if echo.seq <= self.last_seq {
            return;
        }
        if let Some(rtt) = echo.round_trip_ns(self.own_session, received_ns) {
            self.last_seq = echo.seq;
            self.histogram.record(rtt);
        }
    }

    /// The round trips so far \[ns\].
    pub fn histogram(&self) -> &Histogram {
        &self.histogram
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn echo(session: u64, seq: u64, t_ns: u64, age_ns: u64) -> Echo {
        Echo {
            session,
            seq,
            t_ns,
            age_ns,
        }
    }

    #[test]
    fn one_round_trip_per_echoed_packet_of_ours() {
        let mut r = RoundTrips::new(7);
        // Our packet 3 sent at 1.0 s, held 20 ms, back at 1.32 s: 300 ms.
        r.measure(&echo(7, 3, 1_000_000_000, 20_000_000), 1_320_000_000);
        // The peer echoes it again in its next packet: not a new sample.
        r.measure(&echo(7, 3, 1_000_000_000, 25_000_000), 1_325_000_000);
        // An older one arriving late, another session's, no echo: skipped.
        r.measure(&echo(7, 2, 995_000_000, 1_000_000), 1_400_000_000);
        r.measure(&echo(8, 9, 1_000_000_000, 0), 1_300_000_000);
        r.measure(&Echo::NONE, 1_300_000_000);
        // Packet 5: 250 ms.
        r.measure(&echo(7, 5, 1_010_000_000, 40_000_000), 1_300_000_000);
        let h = r.histogram();
        assert_eq!(h.count(), 2);
        assert_eq!((h.min(), h.max()), (250_000_000, 300_000_000));
    }
}
