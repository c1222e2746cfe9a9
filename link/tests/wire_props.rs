//! Property tests of the wire codec (proptest): decode never panics and
//! accepts only what re-encodes to the same bytes; encode→decode is the
//! identity bit for bit; every single-bit flip and every truncation of a
//! valid packet is rejected; no v1 frame and no session 0 is accepted.

use proptest::prelude::*;
use teleop_link::wire::CRC_COVERS;
use teleop_link::{
    Direction, Echo, MAGIC, Packet, Reason, SampleKind, V1_WIRE_LEN, WIRE_LEN, WireError, encode,
    flags,
};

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

/// Any echo `encode` accepts: none, or a non-zero session and seq.
fn echo() -> impl Strategy<Value = Echo> {
    prop_oneof![
        Just(Echo::NONE),
        (1..=u64::MAX, 1..=u64::MAX, any::<u64>(), any::<u64>()).prop_map(
            |(session, seq, t_ns, age_ns)| Echo {
                session,
                seq,
                t_ns,
                age_ns
            }
        ),
    ]
}

/// Every packet `encode` must accept.
fn valid_packet() -> impl Strategy<Value = Packet> {
    (
        (direction(), kind(), 1..=u64::MAX, any::<u64>()),
        (any::<u64>(), any::<u64>()),
        [finite(), finite(), finite()],
        energy(),
        echo(),
        0..=flags::KNOWN,
    )
        .prop_map(
            |(
                (direction, kind, session, seq),
                (t_ns, origin_t_ns),
                sample,
                energy,
                echo,
                flags,
            )| {
                Packet {
                    direction,
                    kind,
                    session,
                    seq,
                    t_ns,
                    origin_t_ns,
                    sample,
                    energy,
                    echo,
                    flags,
                }
            },
        )
}

/// Field-by-field equality with floats compared by bits (so `-0.0 != 0.0`).
fn same_bits(a: &Packet, b: &Packet) -> bool {
    a.direction == b.direction
        && a.kind == b.kind
        && a.session == b.session
        && a.seq == b.seq
        && a.t_ns == b.t_ns
        && a.origin_t_ns == b.origin_t_ns
        && a.sample
            .iter()
            .zip(&b.sample)
            .all(|(x, y)| x.to_bits() == y.to_bits())
        && a.energy.to_bits() == b.energy.to_bits()
        && a.echo == b.echo
        && a.flags == b.flags
}

/// Raw inputs: mostly arbitrary bytes of any length, plus buffers of any
/// length that start with a valid magic and version, and v2-length buffers
/// that do, so the deeper checks are reached too.
fn raw_bytes() -> impl Strategy<Value = Vec<u8>> {
    let with_header = |mut v: Vec<u8>| {
        let n = v.len().min(4);
        v[..n].copy_from_slice(&MAGIC[..n]);
        if let Some(b) = v.get_mut(4) {
            *b = 2;
        }
        v
    };
    prop_oneof![
        proptest::collection::vec(any::<u8>(), 0..200),
        proptest::collection::vec(any::<u8>(), 0..200).prop_map(with_header),
        proptest::collection::vec(any::<u8>(), WIRE_LEN..=WIRE_LEN).prop_map(with_header),
        // A valid packet with a few bytes overwritten and the CRC fixed.
        (
            valid_packet(),
            proptest::collection::vec((0usize..CRC_COVERS, any::<u8>()), 1..4)
        )
            .prop_map(|(p, edits)| {
                let mut v = encode(&p).expect("valid").to_vec();
                for (at, val) in edits {
                    v[at] = val;
                }
                let crc = teleop_link::wire::crc::crc32(&v[..CRC_COVERS]);
                v[CRC_COVERS..].copy_from_slice(&crc.to_le_bytes());
                v
            }),
    ]
}

/// The judgement of magic, version and length that decode makes first.
fn header_error(bytes: &[u8]) -> Option<WireError> {
    let len = bytes.len();
    if len < 4 {
        return Some(WireError::Truncated { len });
    }
    let magic = [bytes[0], bytes[1], bytes[2], bytes[3]];
    if magic != MAGIC {
        return Some(WireError::BadMagic { found: magic });
    }
    match bytes.get(4) {
        None => Some(WireError::Truncated { len }),
        Some(&v) if v != 2 => Some(WireError::WrongVersion { found: v }),
        Some(_) if len < WIRE_LEN => Some(WireError::Truncated { len }),
        Some(_) if len > WIRE_LEN => Some(WireError::TooLong { len }),
        Some(_) => None,
    }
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
                // Magic, version and length are judged first, in that order.
                if let Some(first) = header_error(&bytes) {
                    prop_assert_eq!(e, first);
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
        // Magic and version are judged before the length and the CRC;
        // everything else is caught by the CRC.
        let expected = match bit / 8 {
            0..=3 => Reason::BadMagic,
            4 => Reason::WrongVersion,
            _ => Reason::BadChecksum,
        };
        prop_assert_eq!(e.reason(), expected);
    }

    /// (5) No session-0 packet and no v1 frame is ever accepted: session 0
    /// behind a valid CRC is `ZeroSession`; any buffer with the v1 version
    /// byte, of any length, is `WrongVersion { found: 1 }`.
    #[test]
    fn no_session_zero_and_no_v1_frame_is_accepted(
        p in valid_packet(),
        tail in proptest::collection::vec(any::<u8>(), 0..200),
    ) {
        let mut b = encode(&p).expect("valid");
        b[8..16].fill(0);
        let crc = teleop_link::wire::crc::crc32(&b[..CRC_COVERS]);
        b[CRC_COVERS..].copy_from_slice(&crc.to_le_bytes());
        prop_assert_eq!(Packet::decode(&b), Err(WireError::ZeroSession));
        let mut v1 = b"TLOP\x01".to_vec();
        v1.extend_from_slice(&tail);
        prop_assert_eq!(Packet::decode(&v1), Err(WireError::WrongVersion { found: 1 }));
        v1.resize(V1_WIRE_LEN, 0);
        prop_assert_eq!(Packet::decode(&v1), Err(WireError::WrongVersion { found: 1 }));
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

/// Every single-bit flip of one fixed packet, exhaustively (896 cases).
#[test]
fn every_single_bit_flip_of_one_packet() {
    let p = Packet {
        direction: Direction::Down,
        kind: SampleKind::Feedback,
        session: 0x9e37_79b9_7f4a_7c15,
        seq: 42,
        t_ns: 1_700_000_000_000_000_000,
        origin_t_ns: 1_699_999_999_800_000_000,
        sample: [0.5, -0.25, 1.0],
        energy: 0.003,
        echo: Echo {
            session: 0x1234,
            seq: 41,
            t_ns: 1_699_999_999_900_000_000,
            age_ns: 2_000_000,
        },
        flags: flags::ESTOP,
    };
    let bytes = encode(&p).expect("valid");
    for bit in 0..WIRE_LEN * 8 {
        let mut b = bytes;
        b[bit / 8] ^= 1 << (bit % 8);
        assert!(Packet::decode(&b).is_err(), "bit {bit} flip accepted");
    }
}
