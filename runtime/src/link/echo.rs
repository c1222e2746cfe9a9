//! What a loop echoes back to its peer in every packet it sends: the
//! newest packet it accepted, for the peer's round-trip measurement
//! ([`RoundTrips`](super::RoundTrips)).

use teleop_link::wire::Packet;
use teleop_topics::LinkEcho;

/// The newest packet this loop accepted from its peer and when it arrived
/// (this side's clock), turned into the [`LinkEcho`] of each packet sent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct EchoSource {
    session: u64,
    seq: u64,
    t_ns: u64,
    received_ns: u64,
}

impl EchoSource {
    /// Nothing accepted yet: the packets sent carry no echo.
    pub const fn new() -> Self {
        Self {
            session: 0,
            seq: 0,
            t_ns: 0,
            received_ns: 0,
        }
    }

    /// The loop's sequence gate accepted `p`, which arrived at
    /// `received_ns` (the relay's delivery stamp).
    pub fn accepted(&mut self, p: &Packet, received_ns: u64) {
        *self = Self {
            session: p.session,
            seq: p.seq,
            t_ns: p.t_ns,
            received_ns,
        };
    }

    /// The session and echo of a packet of `own_session` stamped
    /// `send_ns`: the age is the time since the echoed packet arrived (0 if
    /// the stamps are out of order).
    pub fn link(&self, own_session: u64, send_ns: u64) -> LinkEcho {
        if self.seq == 0 {
            return LinkEcho {
                session: own_session,
                ..LinkEcho::default()
            };
        }
        LinkEcho {
            session: own_session,
            echo_session: self.session,
            echo_seq: self.seq,
            echo_t_ns: self.t_ns,
            echo_age_ns: send_ns.saturating_sub(self.received_ns),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use teleop_link::wire::{Direction, Echo, SampleKind};

    #[test]
    fn echoes_the_newest_accepted_packet_and_its_age() {
        let mut e = EchoSource::new();
        let none = e.link(5, 100);
        assert_eq!((none.session, none.echo_seq, none.echo_age_ns), (5, 0, 0));
        let p = Packet {
            direction: Direction::Up,
            kind: SampleKind::Position,
            session: 9,
            seq: 42,
            t_ns: 1_000,
            origin_t_ns: 0,
            sample: [0.0; 3],
            energy: 0.0,
            echo: Echo::NONE,
            flags: 0,
        };
        e.accepted(&p, 1_150);
        let l = e.link(5, 1_400);
        assert_eq!(
            (
                l.session,
                l.echo_session,
                l.echo_seq,
                l.echo_t_ns,
                l.echo_age_ns
            ),
            (5, 9, 42, 1_000, 250)
        );
        assert_eq!(e.link(5, 1_000).echo_age_ns, 0, "never negative");
    }
}
