//! The loops' packets (`UpSample`, `DownSample`) as wire-format packets
//! ([`teleop_link::wire::Packet`], wire format v2).

use teleop_link::wire::{Direction, Echo, Packet, SampleKind};
use teleop_topics::{DownSample, LinkEcho, Stamped, UpSample, WmrDownSample, WmrUpSample};

/// A packet a loop publishes for the network: how it goes on the wire.
pub trait Outbound: Stamped {
    /// The direction it travels.
    const DIRECTION: Direction;
    /// What its sample is.
    const KIND: SampleKind;
    /// The wire packet: the sender's session, sequence number and send
    /// time (its iceoryx2 header, stamped by the loop's publisher), sample,
    /// echo, flags.
    fn to_packet(&self) -> Packet;
}

/// The echo a sample carries, as the wire has it.
pub fn wire_echo(l: &LinkEcho) -> Echo {
    Echo {
        session: l.echo_session,
        seq: l.echo_seq,
        t_ns: l.echo_t_ns,
        age_ns: l.echo_age_ns,
    }
}

impl Outbound for UpSample {
    const DIRECTION: Direction = Direction::Up;
    const KIND: SampleKind = SampleKind::Position;
    fn to_packet(&self) -> Packet {
        Packet {
            direction: Self::DIRECTION,
            kind: Self::KIND,
            session: self.link.session,
            seq: self.header.seq,
            t_ns: self.header.t_ns,
            origin_t_ns: self.origin_t_ns,
            sample: self.q,
            // The UAV master shuffles no energy (§4.3: the virtual point's
            // own PSPM-free passivity); the field is there for the WMR.
            energy: 0.0,
            echo: wire_echo(&self.link),
            flags: self.flags,
        }
    }
}

impl Outbound for DownSample {
    const DIRECTION: Direction = Direction::Down;
    const KIND: SampleKind = SampleKind::Feedback;
    fn to_packet(&self) -> Packet {
        Packet {
            direction: Self::DIRECTION,
            kind: Self::KIND,
            session: self.link.session,
            seq: self.header.seq,
            t_ns: self.header.t_ns,
            origin_t_ns: 0,
            sample: self.y,
            energy: 0.0,
            echo: wire_echo(&self.link),
            flags: self.flags,
        }
    }
}

/// A WMR packet's third wire sample: its `PacketFlags` (fault, mode) as
/// an `f64`, exact for every `u32`.
pub fn wmr_law_flags_sample(flags: u32) -> f64 {
    f64::from(flags)
}

/// The `PacketFlags` a WMR packet's third wire sample carries, if it is a
/// `u32` (else the packet is malformed and its receiver refuses it).
pub fn wmr_law_flags(sample: f64) -> Option<u32> {
    (sample >= 0.0 && sample <= f64::from(u32::MAX) && sample.fract() == 0.0)
        .then_some(sample as u32)
}

/// The WMR packets on the wire: sample kind 3, the two samples, the law's
/// flags as the third sample, the shuffled PSPM energy (3.10)-(3.11) in
/// the energy field.
macro_rules! wmr_outbound {
    ($($t:ty, $dir:expr;)*) => {$(
        impl Outbound for $t {
            const DIRECTION: Direction = $dir;
            const KIND: SampleKind = SampleKind::WmrSetPoint;
            fn to_packet(&self) -> Packet {
                Packet {
                    direction: Self::DIRECTION,
                    kind: Self::KIND,
                    session: self.link.session,
                    seq: self.header.seq,
                    t_ns: self.header.t_ns,
                    origin_t_ns: self.origin_t_ns,
                    sample: [
                        self.sample[0],
                        self.sample[1],
                        wmr_law_flags_sample(self.law_flags),
                    ],
                    energy: self.energy,
                    echo: wire_echo(&self.link),
                    flags: self.flags,
                }
            }
        }
    )*};
}

wmr_outbound! {
    WmrUpSample, Direction::Up;
    WmrDownSample, Direction::Down;
}

#[cfg(test)]
mod tests {
    use super::*;
    use teleop_link::wire::flags;
    use teleop_topics::Header;

    #[test]
    fn an_up_sample_round_trips_through_the_wire() {
        let u = UpSample {
            header: Header { seq: 9, t_ns: 123 },
            link: LinkEcho {
                session: 0xabc,
                echo_session: 0xdef,
                echo_seq: 4,
                echo_t_ns: 77,
                echo_age_ns: 5,
            },
            q: [0.01, -0.02, 0.03],
            origin_t_ns: 100,
            flags: flags::REENGAGE,
            reserved: 0,
        };
        let bytes = teleop_link::wire::encode(&u.to_packet()).unwrap();
        let p = Packet::decode_expecting(&bytes, Direction::Up, SampleKind::Position).unwrap();
        assert_eq!((p.seq, p.t_ns, p.origin_t_ns, p.sample), (9, 123, 100, u.q));
        assert_eq!(p.session, 0xabc);
        assert_eq!(p.echo, wire_echo(&u.link));
        assert_eq!((p.echo.seq, p.echo.age_ns), (4, 5));
        assert!(p.reengage());
    }

    #[test]
    fn a_wmr_packet_round_trips_with_its_energy_and_flags() {
        let u = WmrUpSample {
            header: Header { seq: 3, t_ns: 50 },
            link: LinkEcho {
                session: 7,
                ..Default::default()
            },
            sample: [0.01, -0.02],
            energy: 0.004,
            origin_t_ns: 40,
            law_flags: 0x0301,
            flags: flags::REENGAGE,
        };
        let bytes = teleop_link::wire::encode(&u.to_packet()).unwrap();
        let p = Packet::decode_expecting(&bytes, Direction::Up, SampleKind::WmrSetPoint).unwrap();
        assert_eq!(
            (p.seq, p.energy, p.sample[0], p.sample[1]),
            (3, 0.004, 0.01, -0.02)
        );
        assert_eq!(wmr_law_flags(p.sample[2]), Some(0x0301));
        assert!(p.reengage());
        assert_eq!(wmr_law_flags(0.5), None);
        assert_eq!(wmr_law_flags(-1.0), None);
    }

    #[test]
    fn a_sample_without_a_session_is_refused_by_the_encoder() {
        let d = DownSample::default();
        assert_eq!(
            teleop_link::wire::encode(&d.to_packet()),
            Err(teleop_link::wire::EncodeError::ZeroSession)
        );
    }
}
