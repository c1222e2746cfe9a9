//! The decoded packet, [`encode`] and [`Packet::decode`].
//!
//! Layout and check order are documented in [the module above](super).

use core::fmt;

use super::crc::crc32;
use super::echo::Echo;
use super::error::{EncodeError, Field, WireError};
use super::{MAGIC, VERSION, WIRE_LEN};

/// Byte offsets of the fields (see the table in [`super`]).
mod off {
    pub const MAGIC: usize = 0;
    pub const VERSION: usize = 4;
    pub const DIRECTION: usize = 5;
    pub const KIND: usize = 6;
    pub const RESERVED: usize = 7;
    pub const SESSION: usize = 8;
    pub const SEQ: usize = 16;
    pub const T_NS: usize = 24;
    pub const ORIGIN_T_NS: usize = 32;
    pub const SAMPLE: usize = 40;
    pub const ENERGY: usize = 64;
    pub const ECHO_SESSION: usize = 72;
    pub const ECHO_SEQ: usize = 80;
    pub const ECHO_T_NS: usize = 88;
    pub const ECHO_AGE_NS: usize = 96;
    pub const FLAGS: usize = 104;
    pub const CRC: usize = 108;
}

/// Flag bits of [`Packet::flags`].
pub mod flags {
    /// The operator deliberately re-engages after a link loss (the slave's
    /// watchdog leaves hold/land only on this).
    pub const REENGAGE: u32 = 1 << 0;
    /// Emergency stop.
    pub const ESTOP: u32 = 1 << 1;
    /// Every bit this version knows; any other bit is refused.
    pub const KNOWN: u32 = REENGAGE | ESTOP;
}

/// Which way a packet travels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Direction {
    /// Master → slave (wire value 1).
    Up,
    /// Slave → master (wire value 2).
    Down,
}

impl Direction {
    /// The wire byte.
    pub const fn to_byte(self) -> u8 {
        match self {
            Direction::Up => 1,
            Direction::Down => 2,
        }
    }

    /// The direction of a wire byte, if it names one.
    pub const fn from_byte(b: u8) -> Option<Self> {
        match b {
            1 => Some(Direction::Up),
            2 => Some(Direction::Down),
            _ => None,
        }
    }
}

impl fmt::Display for Direction {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Direction::Up => "up (master to slave)",
            Direction::Down => "down (slave to master)",
        })
    }
}

/// What [`Packet::sample`] holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SampleKind {
    /// UAV master position `q(k)` in m, thesis (4.25) (wire value 1).
    Position,
    /// UAV virtual-point feedback `y(k)` in m, thesis (4.35) (wire value 2).
    Feedback,
    /// WMR set-point (`p_ν`, `φ` or `y` depending on the driving mode,
    /// thesis ch. 3) (wire value 3).
    WmrSetPoint,
}

impl SampleKind {
    /// The wire byte.
    pub const fn to_byte(self) -> u8 {
        match self {
            SampleKind::Position => 1,
            SampleKind::Feedback => 2,
            SampleKind::WmrSetPoint => 3,
        }
    }

    /// The kind of a wire byte, if it names one.
    pub const fn from_byte(b: u8) -> Option<Self> {
        match b {
            1 => Some(SampleKind::Position),
            2 => Some(SampleKind::Feedback),
            3 => Some(SampleKind::WmrSetPoint),
            _ => None,
        }
    }
}

impl fmt::Display for SampleKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            SampleKind::Position => "position q(k)",
            SampleKind::Feedback => "feedback y(k)",
            SampleKind::WmrSetPoint => "WMR set-point",
        })
    }
}

/// One link packet, decoded. Every value of this type that [`encode`]
/// accepts decodes back to itself, bit for bit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Packet {
    /// Which way it travels.
    pub direction: Direction,
    /// What `sample` holds.
    pub kind: SampleKind,
    /// The sender's session: random, non-zero, drawn once per process
    /// start, so a receiver tells a restarted sender from its predecessor.
    pub session: u64,
    /// Sequence number, strictly increasing within the session.
    pub seq: u64,
    /// Send time in ns (the sender's CLOCK_MONOTONIC).
    pub t_ns: u64,
    /// Time in ns of the device reading the sample came from; 0 if none.
    pub origin_t_ns: u64,
    /// The sample (m, or per [`SampleKind`]); finite.
    pub sample: [f64; 3],
    /// PSPM energy `ΔE` in J shuffled to the peer, thesis (3.10)-(3.11);
    /// finite and `>= 0` (`-0.0` passes, it equals zero).
    pub energy: f64,
    /// The newest packet this sender accepted from its peer, echoed back
    /// for the peer's round-trip measurement; [`Echo::NONE`] before any.
    pub echo: Echo,
    /// [`flags`] bits; only [`flags::KNOWN`] may be set.
    pub flags: u32,
}

/// Reads `N` bytes at `at`. Only called with `at + N <= WIRE_LEN` on a
/// `WIRE_LEN`-byte array, so the slice conversion cannot fail.
fn take<const N: usize>(b: &[u8; WIRE_LEN], at: usize) -> [u8; N] {
    let mut out = [0u8; N];
    out.copy_from_slice(&b[at..at + N]);
    out
}

/// Reads the little-endian `u64` at `at`.
fn u64_at(b: &[u8; WIRE_LEN], at: usize) -> u64 {
    u64::from_le_bytes(take(b, at))
}

/// Writes `v` little-endian at `at`.
fn put(b: &mut [u8; WIRE_LEN], at: usize, v: &[u8]) {
    b[at..at + v.len()].copy_from_slice(v);
}

/// Checks the session, floats, echo and flags a sender must never put on
/// the wire, in wire order.
fn check_values(p: &Packet) -> Result<(), EncodeError> {
    if p.session == 0 {
        return Err(EncodeError::ZeroSession);
    }
    for (i, s) in p.sample.iter().enumerate() {
        if !s.is_finite() {
            return Err(EncodeError::NonFinite {
                field: Field::Sample(i),
            });
        }
    }
    if !p.energy.is_finite() {
        return Err(EncodeError::NonFinite {
            field: Field::Energy,
        });
    }
    if p.energy < 0.0 {
        return Err(EncodeError::NegativeEnergy { value: p.energy });
    }
    if !p.echo.is_valid() {
        return Err(EncodeError::InvalidEcho { echo: p.echo });
    }
    let unknown = p.flags & !flags::KNOWN;
    if unknown != 0 {
        return Err(EncodeError::UnknownFlags { bits: unknown });
    }
    Ok(())
}

/// Encodes `p` as the [`WIRE_LEN`] bytes of wire format v2, or refuses a
/// packet no receiver would accept (session 0, non-finite sample or
/// energy, negative energy, an invalid echo, unknown flag bits).
pub fn encode(p: &Packet) -> Result<[u8; WIRE_LEN], EncodeError> {
    check_values(p)?;
    let mut b = [0u8; WIRE_LEN];
    put(&mut b, off::MAGIC, &MAGIC);
    b[off::VERSION] = VERSION;
    b[off::DIRECTION] = p.direction.to_byte();
    b[off::KIND] = p.kind.to_byte();
    b[off::RESERVED] = 0;
    put(&mut b, off::SESSION, &p.session.to_le_bytes());
    put(&mut b, off::SEQ, &p.seq.to_le_bytes());
    put(&mut b, off::T_NS, &p.t_ns.to_le_bytes());
    put(&mut b, off::ORIGIN_T_NS, &p.origin_t_ns.to_le_bytes());
    for (i, s) in p.sample.iter().enumerate() {
        put(&mut b, off::SAMPLE + 8 * i, &s.to_le_bytes());
    }
    put(&mut b, off::ENERGY, &p.energy.to_le_bytes());
    put(&mut b, off::ECHO_SESSION, &p.echo.session.to_le_bytes());
    put(&mut b, off::ECHO_SEQ, &p.echo.seq.to_le_bytes());
    put(&mut b, off::ECHO_T_NS, &p.echo.t_ns.to_le_bytes());
    put(&mut b, off::ECHO_AGE_NS, &p.echo.age_ns.to_le_bytes());
    put(&mut b, off::FLAGS, &p.flags.to_le_bytes());
    let crc = crc32(&b[..off::CRC]);
    put(&mut b, off::CRC, &crc.to_le_bytes());
    Ok(b)
}

/// Steps 1-3 of the decode checks: magic, version, then the length.
fn header(bytes: &[u8]) -> Result<&[u8; WIRE_LEN], WireError> {
    let len = bytes.len();
    let Some(magic) = bytes.first_chunk::<4>() else {
        return Err(WireError::Truncated { len });
    };
    if *magic != MAGIC {
        return Err(WireError::BadMagic { found: *magic });
    }
    match bytes.get(off::VERSION) {
        None => return Err(WireError::Truncated { len }),
        Some(&v) if v != VERSION => return Err(WireError::WrongVersion { found: v }),
        Some(_) => {}
    }
    <&[u8; WIRE_LEN]>::try_from(bytes).map_err(|_| {
        if len < WIRE_LEN {
            WireError::Truncated { len }
        } else {
            WireError::TooLong { len }
        }
    })
}

impl Packet {
    /// Same as [`encode`].
    pub fn encode(&self) -> Result<[u8; WIRE_LEN], EncodeError> {
        encode(self)
    }

    /// Decodes exactly [`WIRE_LEN`] bytes of wire format v2.
    ///
    /// Checks, first failure reported: magic, version (a v1 frame is
    /// `WrongVersion { found: 1 }`), length, CRC-32, then direction, sample
    /// kind, reserved byte, session (non-zero), samples, energy (finite,
    /// then `>= 0`), echo, flags. Never panics, never allocates, whatever
    /// the input.
    pub fn decode(bytes: &[u8]) -> Result<Packet, WireError> {
        let b = header(bytes)?;
        let found = u32::from_le_bytes(take(b, off::CRC));
        let expected = crc32(&b[..off::CRC]);
        if found != expected {
            return Err(WireError::BadChecksum { expected, found });
        }
        let direction =
            Direction::from_byte(b[off::DIRECTION]).ok_or(WireError::UnknownDirection {
                found: b[off::DIRECTION],
            })?;
        let kind = SampleKind::from_byte(b[off::KIND]).ok_or(WireError::UnknownSampleKind {
            found: b[off::KIND],
        })?;
        if b[off::RESERVED] != 0 {
            return Err(WireError::ReservedNonZero {
                found: b[off::RESERVED],
            });
        }
        let mut sample = [0.0f64; 3];
        for (i, s) in sample.iter_mut().enumerate() {
            *s = f64::from_le_bytes(take(b, off::SAMPLE + 8 * i));
        }
        let p = Packet {
            direction,
            kind,
            session: u64_at(b, off::SESSION),
            seq: u64_at(b, off::SEQ),
            t_ns: u64_at(b, off::T_NS),
            origin_t_ns: u64_at(b, off::ORIGIN_T_NS),
            sample,
            energy: f64::from_le_bytes(take(b, off::ENERGY)),
            echo: Echo {
                session: u64_at(b, off::ECHO_SESSION),
                seq: u64_at(b, off::ECHO_SEQ),
                t_ns: u64_at(b, off::ECHO_T_NS),
                age_ns: u64_at(b, off::ECHO_AGE_NS),
            },
            flags: u32::from_le_bytes(take(b, off::FLAGS)),
        };
        check_values(&p)?;
        Ok(p)
    }

    /// Accepts this packet only if it travels `direction` and carries
    /// `kind`: a master must not take an "up" packet (its own stream looped
    /// back, or a misrouted one). Direction is checked first.
    pub fn expect(self, direction: Direction, kind: SampleKind) -> Result<Packet, WireError> {
        if self.direction != direction {
            return Err(WireError::WrongDirection {
                expected: direction,
                found: self.direction,
            });
        }
        if self.kind != kind {
            return Err(WireError::WrongSampleKind {
                expected: kind,
                found: self.kind,
            });
        }
        Ok(self)
    }

    /// [`decode`](Self::decode) then [`expect`](Self::expect).
    pub fn decode_expecting(
        bytes: &[u8],
        direction: Direction,
        kind: SampleKind,
    ) -> Result<Packet, WireError> {
        Packet::decode(bytes)?.expect(direction, kind)
    }

    /// True if `flags` has [`flags::REENGAGE`].
    pub const fn reengage(&self) -> bool {
        self.flags & flags::REENGAGE != 0
    }

    /// True if `flags` has [`flags::ESTOP`].
    pub const fn estop(&self) -> bool {
        self.flags & flags::ESTOP != 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::{CRC_COVERS, Reason, V1_WIRE_LEN};

    const ECHO: Echo = Echo {
        session: 0x4142_4344_4546_4748,
        seq: 0x5152_5354_5556_5758,
        t_ns: 0x6162_6364_6566_6768,
        age_ns: 0x7172_7374_7576_7778,
    };

    fn sample_packet() -> Packet {
        Packet {
            direction: Direction::Up,
            kind: SampleKind::Position,
            session: 0x3132_3334_3536_3738,
            seq: 0x0102_0304_0506_0708,
            t_ns: 0x1112_1314_1516_1718,
            origin_t_ns: 0x2122_2324_2526_2728,
            sample: [1.0, -2.5, 0.125],
            energy: 3.0,
            echo: ECHO,
            flags: flags::REENGAGE,
        }
    }

    /// `sample_packet()` on the wire, written by hand (CRC from zlib.crc32).
    const SAMPLE_BYTES: [u8; WIRE_LEN] = [
        0x54, 0x4c, 0x4f, 0x50, 0x02, 0x01, 0x01, 0x00, // "TLOP", v2, up, position, 0
        0x38, 0x37, 0x36, 0x35, 0x34, 0x33, 0x32, 0x31, // session
        0x08, 0x07, 0x06, 0x05, 0x04, 0x03, 0x02, 0x01, // seq
        0x18, 0x17, 0x16, 0x15, 0x14, 0x13, 0x12, 0x11, // t_ns
        0x28, 0x27, 0x26, 0x25, 0x24, 0x23, 0x22, 0x21, // origin_t_ns
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xf0, 0x3f, // 1.0
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x04, 0xc0, // -2.5
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xc0, 0x3f, // 0.125
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x08, 0x40, // energy 3.0
        0x48, 0x47, 0x46, 0x45, 0x44, 0x43, 0x42, 0x41, // echo_session
        0x58, 0x57, 0x56, 0x55, 0x54, 0x53, 0x52, 0x51, // echo_seq
        0x68, 0x67, 0x66, 0x65, 0x64, 0x63, 0x62, 0x61, // echo_t_ns
        0x78, 0x77, 0x76, 0x75, 0x74, 0x73, 0x72, 0x71, // echo_age_ns
        0x01, 0x00, 0x00, 0x00, 0x81, 0x2c, 0xc7, 0x01, // flags, CRC 0x01c72c81
    ];

    /// A wire format v1 frame as a teleop from before sessions sent it
    /// (the v1 codec's own layout test, CRC 0x272dbbff).
    const V1_BYTES: [u8; V1_WIRE_LEN] = [
        0x54, 0x4c, 0x4f, 0x50, 0x01, 0x01, 0x01, 0x00, // "TLOP", v1, up, position, 0
        0x08, 0x07, 0x06, 0x05, 0x04, 0x03, 0x02, 0x01, // seq
        0x18, 0x17, 0x16, 0x15, 0x14, 0x13, 0x12, 0x11, // t_ns
        0x28, 0x27, 0x26, 0x25, 0x24, 0x23, 0x22, 0x21, // origin_t_ns
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xf0, 0x3f, // 1.0
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x04, 0xc0, // -2.5
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xc0, 0x3f, // 0.125
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x08, 0x40, // energy 3.0
        0x01, 0x00, 0x00, 0x00, 0xff, 0xbb, 0x2d, 0x27, // flags, CRC 0x272dbbff
    ];

    /// Valid bytes with `edit` applied, the CRC recomputed.
    fn crafted(edit: impl FnOnce(&mut [u8; WIRE_LEN])) -> [u8; WIRE_LEN] {
        let mut b = encode(&sample_packet()).expect("valid");
        edit(&mut b);
        let crc = crc32(&b[..off::CRC]);
        b[off::CRC..].copy_from_slice(&crc.to_le_bytes());
        b
    }

    fn reason(bytes: &[u8]) -> Reason {
        Packet::decode(bytes)
            .expect_err("must be rejected")
            .reason()
    }

    #[test]
    fn layout_matches_hand_written_bytes() {
        assert_eq!(encode(&sample_packet()), Ok(SAMPLE_BYTES));
        assert_eq!(Packet::decode(&SAMPLE_BYTES), Ok(sample_packet()));
        assert_eq!(off::CRC, CRC_COVERS);
        assert_eq!(off::FLAGS + 4, off::CRC);
    }

    #[test]
    fn a_v1_frame_is_refused_as_wrong_version_not_truncated() {
        let e = Packet::decode(&V1_BYTES).expect_err("v1 is not read");
        assert_eq!(e, WireError::WrongVersion { found: 1 });
        let msg = e.to_string();
        assert!(
            msg.contains("v1") && msg.contains("without a session id"),
            "{msg}"
        );
        // Even a v1 frame cut short, or padded to the v2 length.
        assert_eq!(reason(&V1_BYTES[..5]), Reason::WrongVersion);
        let mut padded = [0u8; WIRE_LEN];
        padded[..V1_WIRE_LEN].copy_from_slice(&V1_BYTES);
        assert_eq!(reason(&padded), Reason::WrongVersion);
    }

    #[test]
    fn session_zero_is_refused_both_ways() {
        let zero = Packet {
            session: 0,
            ..sample_packet()
        };
        assert_eq!(encode(&zero), Err(EncodeError::ZeroSession));
        let b = crafted(|b| b[off::SESSION..off::SESSION + 8].fill(0));
        let e = Packet::decode(&b).expect_err("session 0");
        assert_eq!(e, WireError::ZeroSession);
        assert!(e.to_string().contains("session id is 0"), "{e}");
        // The session is judged after the reserved byte, before the samples.
        let b = crafted(|b| {
            b[off::SESSION..off::SESSION + 8].fill(0);
            b[off::SAMPLE..off::SAMPLE + 8].copy_from_slice(&f64::NAN.to_le_bytes());
        });
        assert_eq!(reason(&b), Reason::ZeroSession);
        let b = crafted(|b| {
            b[off::SESSION..off::SESSION + 8].fill(0);
            b[off::RESERVED] = 1;
        });
        assert_eq!(reason(&b), Reason::ReservedNonZero);
    }

    #[test]
    fn an_echo_is_all_zero_or_names_a_session_and_seq() {
        let none = Packet {
            echo: Echo::NONE,
            ..sample_packet()
        };
        let b = encode(&none).expect("no echo yet");
        assert!(b[off::ECHO_SESSION..off::FLAGS].iter().all(|&x| x == 0));
        assert_eq!(Packet::decode(&b), Ok(none));
        for bad in [
            Echo { seq: 0, ..ECHO },
            Echo { session: 0, ..ECHO },
            Echo {
                age_ns: 1,
                ..Echo::NONE
            },
        ] {
            let p = Packet {
                echo: bad,
                ..sample_packet()
            };
            assert_eq!(encode(&p), Err(EncodeError::InvalidEcho { echo: bad }));
            let b = crafted(|b| {
                b[off::ECHO_SESSION..off::ECHO_SESSION + 8]
                    .copy_from_slice(&bad.session.to_le_bytes());
                b[off::ECHO_SEQ..off::ECHO_SEQ + 8].copy_from_slice(&bad.seq.to_le_bytes());
                b[off::ECHO_T_NS..off::ECHO_T_NS + 8].copy_from_slice(&bad.t_ns.to_le_bytes());
                b[off::ECHO_AGE_NS..off::ECHO_AGE_NS + 8]
                    .copy_from_slice(&bad.age_ns.to_le_bytes());
            });
            assert_eq!(
                Packet::decode(&b),
                Err(WireError::InvalidEcho { echo: bad })
            );
        }
    }

    #[test]
    fn round_trip_all_directions_kinds_flags() {
        for direction in [Direction::Up, Direction::Down] {
            for kind in [
                SampleKind::Position,
                SampleKind::Feedback,
                SampleKind::WmrSetPoint,
            ] {
                for fl in 0..=flags::KNOWN {
                    let p = Packet {
                        direction,
                        kind,
                        flags: fl,
                        sample: [-0.0, f64::MIN_POSITIVE / 4.0, f64::MAX],
                        energy: 0.0,
                        ..sample_packet()
                    };
                    let b = encode(&p).expect("valid");
                    assert_eq!(b[off::DIRECTION], direction.to_byte());
                    assert_eq!(b[off::KIND], kind.to_byte());
                    let q = Packet::decode(&b).expect("decodes");
                    assert_eq!(q, p);
                    assert_eq!(q.sample[0].to_bits(), (-0.0f64).to_bits());
                    assert_eq!(encode(&q), Ok(b));
                }
            }
        }
    }

    #[test]
    fn byte_codes_round_trip() {
        for b in 0..=255u8 {
            if let Some(d) = Direction::from_byte(b) {
                assert_eq!(d.to_byte(), b);
            }
            if let Some(k) = SampleKind::from_byte(b) {
                assert_eq!(k.to_byte(), b);
            }
        }
        assert_eq!(Direction::from_byte(0), None);
        assert_eq!(SampleKind::from_byte(4), None);
    }

    #[test]
    fn flag_accessors() {
        let mut p = sample_packet();
        assert!(p.reengage() && !p.estop());
        p.flags = flags::ESTOP;
        assert!(!p.reengage() && p.estop());
    }

    #[test]
    fn truncated_and_too_long() {
        assert_eq!(
            Packet::decode(&SAMPLE_BYTES[..WIRE_LEN - 1]),
            Err(WireError::Truncated { len: WIRE_LEN - 1 })
        );
        assert_eq!(Packet::decode(&[]), Err(WireError::Truncated { len: 0 }));
        // Too short to hold the magic, or the version.
        assert_eq!(
            Packet::decode(&SAMPLE_BYTES[..3]),
            Err(WireError::Truncated { len: 3 })
        );
        assert_eq!(
            Packet::decode(&SAMPLE_BYTES[..4]),
            Err(WireError::Truncated { len: 4 })
        );
        let mut long = [0u8; WIRE_LEN + 1];
        long[..WIRE_LEN].copy_from_slice(&SAMPLE_BYTES);
        assert_eq!(
            Packet::decode(&long),
            Err(WireError::TooLong { len: WIRE_LEN + 1 })
        );
    }

    #[test]
    fn bad_magic_before_version_length_and_crc() {
        let mut b = SAMPLE_BYTES;
        b[3] = b'Q';
        b[4] = 9; // a wrong version too: magic is reported first
        assert_eq!(
            Packet::decode(&b),
            Err(WireError::BadMagic { found: *b"TLOQ" })
        );
        // Whatever the length, as soon as four bytes are there.
        assert_eq!(
            Packet::decode(b"GET / HTTP/1.1\r\n"),
            Err(WireError::BadMagic { found: *b"GET " })
        );
    }

    #[test]
    fn wrong_version_before_length_and_crc() {
        let mut b = SAMPLE_BYTES;
        b[off::VERSION] = 3; // CRC left stale: version is reported first
        assert_eq!(
            Packet::decode(&b),
            Err(WireError::WrongVersion { found: 3 })
        );
        assert_eq!(
            Packet::decode(&b[..20]),
            Err(WireError::WrongVersion { found: 3 })
        );
    }

    #[test]
    fn bad_checksum() {
        let mut b = SAMPLE_BYTES;
        b[off::SEQ] ^= 0x01;
        assert_eq!(
            Packet::decode(&b),
            Err(WireError::BadChecksum {
                expected: crc32(&b[..off::CRC]),
                found: 0x01c7_2c81,
            })
        );
        let mut b = SAMPLE_BYTES;
        b[off::CRC + 3] ^= 0x80;
        assert_eq!(reason(&b), Reason::BadChecksum);
    }

    #[test]
    fn each_field_reason_behind_a_valid_crc() {
        let b = crafted(|b| b[off::DIRECTION] = 0);
        assert_eq!(
            Packet::decode(&b),
            Err(WireError::UnknownDirection { found: 0 })
        );
        let b = crafted(|b| b[off::KIND] = 4);
        assert_eq!(
            Packet::decode(&b),
            Err(WireError::UnknownSampleKind { found: 4 })
        );
        let b = crafted(|b| b[off::RESERVED] = 0x80);
        assert_eq!(
            Packet::decode(&b),
            Err(WireError::ReservedNonZero { found: 0x80 })
        );
        for i in 0..3 {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let b = crafted(|b| {
                    let at = off::SAMPLE + 8 * i;
                    b[at..at + 8].copy_from_slice(&bad.to_le_bytes());
                });
                assert_eq!(
                    Packet::decode(&b),
                    Err(WireError::NonFinite {
                        field: Field::Sample(i)
                    })
                );
            }
        }
        let b =
            crafted(|b| b[off::ENERGY..off::ENERGY + 8].copy_from_slice(&f64::NAN.to_le_bytes()));
        assert_eq!(
            Packet::decode(&b),
            Err(WireError::NonFinite {
                field: Field::Energy
            })
        );
        let b = crafted(|b| {
            b[off::ENERGY..off::ENERGY + 8].copy_from_slice(&(-1e-300f64).to_le_bytes())
        });
        assert_eq!(
            Packet::decode(&b),
            Err(WireError::NegativeEnergy { value: -1e-300 })
        );
        let b = crafted(|b| b[off::FLAGS + 3] = 0x80);
        assert_eq!(
            Packet::decode(&b),
            Err(WireError::UnknownFlags { bits: 0x8000_0000 })
        );
        let b = crafted(|b| b[off::FLAGS] = 0x07);
        assert_eq!(
            Packet::decode(&b),
            Err(WireError::UnknownFlags { bits: 0x04 })
        );
    }

    #[test]
    fn fields_checked_in_wire_order() {
        // Unknown direction and bad flags at once: direction is reported.
        let b = crafted(|b| {
            b[off::DIRECTION] = 3;
            b[off::FLAGS] = 0xff;
        });
        assert_eq!(reason(&b), Reason::UnknownDirection);
        // NaN energy and unknown flags: energy first.
        let b = crafted(|b| {
            b[off::ENERGY..off::ENERGY + 8].copy_from_slice(&f64::NAN.to_le_bytes());
            b[off::FLAGS] = 0xff;
        });
        assert_eq!(reason(&b), Reason::NonFinite);
        // An invalid echo and unknown flags: the echo first; a negative
        // energy and an invalid echo: the energy first.
        let b = crafted(|b| {
            b[off::ECHO_SEQ..off::ECHO_SEQ + 8].fill(0);
            b[off::FLAGS] = 0xff;
        });
        assert_eq!(reason(&b), Reason::InvalidEcho);
        let b = crafted(|b| {
            b[off::ENERGY..off::ENERGY + 8].copy_from_slice(&(-1.0f64).to_le_bytes());
            b[off::ECHO_SEQ..off::ECHO_SEQ + 8].fill(0);
        });
        assert_eq!(reason(&b), Reason::NegativeEnergy);
    }

    #[test]
    fn negative_zero_energy_is_zero() {
        let p = Packet {
            energy: -0.0,
            ..sample_packet()
        };
        let b = encode(&p).expect("-0.0 >= 0");
        let q = Packet::decode(&b).expect("decodes");
        assert_eq!(q.energy.to_bits(), (-0.0f64).to_bits());
    }

    #[test]
    fn encode_refuses_bad_values() {
        let p = sample_packet();
        for i in 0..3 {
            let mut q = p;
            q.sample[i] = f64::NAN;
            assert_eq!(
                encode(&q),
                Err(EncodeError::NonFinite {
                    field: Field::Sample(i)
                })
            );
        }
        let q = Packet {
            energy: f64::INFINITY,
            ..p
        };
        assert_eq!(
            encode(&q),
            Err(EncodeError::NonFinite {
                field: Field::Energy
            })
        );
        let q = Packet { energy: -2.0, ..p };
        assert_eq!(encode(&q), Err(EncodeError::NegativeEnergy { value: -2.0 }));
        let q = Packet {
            flags: flags::ESTOP | 0x10,
            ..p
        };
        assert_eq!(encode(&q), Err(EncodeError::UnknownFlags { bits: 0x10 }));
    }

    #[test]
    fn expect_direction_then_kind() {
        let up = sample_packet();
        assert_eq!(up.expect(Direction::Up, SampleKind::Position), Ok(up));
        assert_eq!(
            up.expect(Direction::Down, SampleKind::Feedback),
            Err(WireError::WrongDirection {
                expected: Direction::Down,
                found: Direction::Up
            })
        );
        assert_eq!(
            up.expect(Direction::Up, SampleKind::WmrSetPoint),
            Err(WireError::WrongSampleKind {
                expected: SampleKind::WmrSetPoint,
                found: SampleKind::Position
            })
        );
        // A master reading its own looped-back stream.
        assert_eq!(
            Packet::decode_expecting(&SAMPLE_BYTES, Direction::Down, SampleKind::Feedback)
                .map_err(|e| e.reason()),
            Err(Reason::WrongDirection)
        );
        // A malformed packet reports the wire reason, not the direction.
        assert_eq!(
            Packet::decode_expecting(&SAMPLE_BYTES[..10], Direction::Down, SampleKind::Feedback)
                .map_err(|e| e.reason()),
            Err(Reason::Truncated)
        );
    }
}
