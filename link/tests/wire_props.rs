//! Property tests of the wire codec (proptest): decode never panics and
//! accepts only what re-encodes to the same bytes; encode→decode is the
//! identity bit for bit; every single-bit flip and every truncation of a
//! valid packet is rejected.

use proptest::prelude::*;
use teleop_link::{Direction, Packet, Reason, SampleKind, WIRE_LEN, WireError, encode, flags};

/// Any finite f64: normal, subnormal, zeros of both signs, extremes.
fn finite() -> impl Strategy<Value = f64> {
    prop_oneof![
        // Arbitrary bit patterns, the non-finite ones mapped to finite.
        any::<u64>().prop_map(|bits| {
            let x = f64::from_bits(bits);
            if x.is_finite() {
                x
            } else {
                f64::from_bits(bits & !(1 << 62))
            }
        }),
        Just(0.0),
        Just(-0.0),
        Just(f64::MIN_POSITIVE),
        Just(f64::MIN_POSITIVE / 2.0),
        Just(-f64::from_bits(1)),
        Just(f64::from_bits(1)),
        Just(f64::MAX),
        Just(f64::MIN),
        Just(f64::EPSILON),
    ]
}

/// Any finite energy `>= 0` (including `-0.0`).
fn energy() -> impl Strategy<Value = f64> {
    finite().prop_map(|x| if x < 0.0 { -x } else { x })
}

fn direction() -> impl Strategy<Value = Direction> {
    prop_oneof![Just(Direction::Up), Just(Direction::Down)]
}

fn kind() -> impl Strategy<Value = SampleKind> {
    prop_oneof![
        Just(SampleKind::Position),
        Just(SampleKind::Feedback),
        Just(SampleKind::WmrSetPoint),
    ]
}

/// Every packet `encode` must accept.
fn valid_packet() -> impl Strategy<Value = Packet> {
    (
        direction(),
        kind(),
        any::<u64>(),
        any::<u64>(),
        any::<u64>(),
        [finite(), finite(), finite()],
        energy(),
        0..=flags::KNOWN,
    )
        .prop_map(
            |(direction, kind, seq, t_ns, origin_t_ns, sample, energy, flags)| Packet {
                direction,
                kind,
                seq,
                t_ns,
                origin_t_ns,
                sample,
                energy,
                flags,
            },
        )
}

/// Field-by-field equality with floats compared by bits (so `-0.0 != 0.0`).
fn same_bits(a: &Packet, b: &Packet) -> bool {
    a.direction == b.direction
        && a.kind == b.kind
        && a.seq == b.seq
        && a.t_ns == b.t_ns
        && a.origin_t_ns == b.origin_t_ns
        && a.sample
            .iter()
            .zip(&b.sample)
            .all(|(x, y)| x.to_bits() == y.to_bits())
        && a.energy.to_bits() == b.energy.to_bits()
        && a.flags == b.flags
}

/// Raw inputs: mostly arbitrary bytes of any length, plus 72-byte buffers
/// that start with a valid header so the deeper checks are reached too.
fn raw_bytes() -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        proptest::collection::vec(any::<u8>(), 0..160),
        proptest::collection::vec(any::<u8>(), WIRE_LEN..=WIRE_LEN).prop_map(|mut v| {
            v[..4].copy_from_slice(b"TLOP");
            v[4] = 1;
            v
        }),
        // A valid packet with a few bytes overwritten and the CRC fixed.
        (
            valid_packet(),
            proptest::collection::vec((0usize..68, any::<u8>()), 1..4)
        )
            .prop_map(|(p, edits)| {
                let mut v = encode(&p).expect("valid").to_vec();
                for (at, val) in edits {
                    v[at] = val;
                }
                let crc = teleop_link::wire::crc::crc32(&v[..68]);
                v[68..].copy_from_slice(&crc.to_le_bytes());
                v
            }),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(4096))]

    /// (1) Decode never panics; what it accepts re-encodes to the same bytes.
    #[test]
    fn decode_never_panics_and_accepts_only_canonical(bytes in raw_bytes()) {
        match Packet::decode(&bytes) {
            Ok(p) => {
                let again = encode(&p).expect("a decoded packet must encode");
                prop_assert_eq!(&again[..], &bytes[..]);
            }
            Err(e) => {
                // Length is always judged first.
                if bytes.len() < WIRE_LEN {
                    prop_assert_eq!(e, WireError::Truncated { len: bytes.len() });
                } else if bytes.len() > WIRE_LEN {
                    prop_assert_eq!(e, WireError::TooLong { len: bytes.len() });
                }
                prop_assert!(!e.to_string().is_empty());
            }
        }
    }

    /// (2) encode→decode is the identity, bit for bit, for every valid packet.
    #[test]
    fn encode_decode_identity(p in valid_packet()) {
        let bytes = encode(&p).expect("valid packet must encode");
        let q = Packet::decode(&bytes).expect("encoded packet must decode");
        prop_assert!(same_bits(&p, &q), "{:?} != {:?}", p, q);
        prop_assert_eq!(q.expect(p.direction, p.kind), Ok(q));
    }

    /// (3) Any single-bit flip of a valid packet is rejected.
    #[test]
    fn single_bit_flip_rejected(p in valid_packet(), bit in 0usize..WIRE_LEN * 8) {
        let mut bytes = encode(&p).expect("valid");
        bytes[bit / 8] ^= 1 << (bit % 8);
        let e = Packet::decode(&bytes).expect_err("a flipped packet must be rejected");
        // Magic and version are judged before the CRC; everything else is
        // caught by the CRC.
        let expected = match bit / 8 {
            0..=3 => Reason::BadMagic,
            4 => Reason::WrongVersion,
            _ => Reason::BadChecksum,
        };
        prop_assert_eq!(e.reason(), expected);
    }

    /// (4) Every truncation of a valid packet is `Truncated`.
    #[test]
    fn every_truncation_is_truncated(p in valid_packet()) {
        let bytes = encode(&p).expect("valid");
        for len in 0..WIRE_LEN {
            prop_assert_eq!(
                Packet::decode(&bytes[..len]),
                Err(WireError::Truncated { len })
            );
        }
    }
}

/// Every single-bit flip of one fixed packet, exhaustively (576 cases).
#[test]
fn every_single_bit_flip_of_one_packet() {
    let p = Packet {
        direction: Direction::Down,
        kind: SampleKind::Feedback,
        seq: 42,
        t_ns: 1_700_000_000_000_000_000,
        origin_t_ns: 1_699_999_999_800_000_000,
        sample: [0.5, -0.25, 1.0],
        energy: 0.003,
        flags: flags::ESTOP,
    };
    let bytes = encode(&p).expect("valid");
    for bit in 0..WIRE_LEN * 8 {
        let mut b = bytes;
        b[bit / 8] ^= 1 << (bit % 8);
        assert!(Packet::decode(&b).is_err(), "bit {bit} flip accepted");
    }
}
