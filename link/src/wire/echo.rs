//! The echo a packet carries back to its peer, and the round trip the peer
//! computes from it on its own clock.

/// The newest packet a sender accepted from its peer, echoed back: the
/// peer's session and sequence number, the peer's own send stamp `t_ns`
/// copied back, and how long this sender held it before sending the
/// packet that carries the echo (this sender's clock).
///
/// The peer then needs no synchronised clock (PSPM needs none either,
/// thesis ch. 2): `rtt = t_received − t_ns − age_ns`, both terms on its own
/// clock but `age_ns`, which is a duration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub struct Echo {
    /// The peer's session of the echoed packet; 0 with no echo.
    pub session: u64,
    /// The echoed packet's sequence number; 0 = nothing accepted yet.
    pub seq: u64,
    /// The echoed packet's own `t_ns` (the peer's clock).
    pub t_ns: u64,
    /// Time from receiving the echoed packet to sending this one \[ns\] (this
    /// sender's clock).
    pub age_ns: u64,
}

impl Echo {
    /// No echo: nothing accepted from the peer yet.
    pub const NONE: Echo = Echo {
        session: 0,
        seq: 0,
        t_ns: 0,
        age_ns: 0,
    };

    /// True for [`Echo::NONE`].
    pub const fn is_none(&self) -> bool {
        self.seq == 0
    }

    /// True if this echo may go on the wire: all zero, or a non-zero
    /// session and sequence number.
    pub const fn is_valid(&self) -> bool {
        if self.seq == 0 {
            self.session == 0 && self.t_ns == 0 && self.age_ns == 0
        } else {
            self.session != 0
        }
    }

    /// The round trip \[ns\] of the echoed packet, if it is one of
    /// `own_session`'s, as the receiver of this echo measures it:
    /// `received_ns − t_ns − age_ns`, where `received_ns` is when the
    /// packet carrying the echo arrived (the receiver's clock, the one
    /// `t_ns` was stamped on). `None` for no echo, another session's echo
    /// (a predecessor process's packet), or a negative result (a stamp from
    /// another clock).
    pub const fn round_trip_ns(&self, own_session: u64, received_ns: u64) -> Option<u64> {
        if self.is_none() || self.session != own_session {
            return None;
        }
        match received_ns.checked_sub(self.t_ns) {
            Some(since_sent) => since_sent.checked_sub(self.age_ns),
            None => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_subtracts_the_peers_holding_time() {
        // Sent at 1.000 s, held 40 ms by the peer, echo back at 1.300 s.
        let e = Echo {
            session: 7,
            seq: 3,
            t_ns: 1_000_000_000,
            age_ns: 40_000_000,
        };
        assert_eq!(e.round_trip_ns(7, 1_300_000_000), Some(260_000_000));
        assert_eq!(e.round_trip_ns(8, 1_300_000_000), None, "not ours");
        assert_eq!(e.round_trip_ns(7, 999_999_999), None, "before the send");
        assert_eq!(e.round_trip_ns(7, 1_030_000_000), None, "negative");
        assert_eq!(Echo::NONE.round_trip_ns(0, 5), None);
    }

    #[test]
    fn valid_is_all_zero_or_a_session_and_seq() {
        assert!(Echo::NONE.is_valid() && Echo::NONE.is_none());
        let e = Echo {
            session: 1,
            seq: 1,
            t_ns: 0,
            age_ns: 0,
        };
        assert!(e.is_valid());
        assert!(!Echo { session: 0, ..e }.is_valid());
        assert!(!Echo { seq: 0, ..e }.is_valid());
        assert!(
            !Echo {
                t_ns: 5,
                ..Echo::NONE
            }
            .is_valid()
        );
    }
}
