//! Why a packet was refused: [`WireError`] on decode, [`EncodeError`] on
//! encode, and the [`Field`] a float check names.

use core::fmt;

use super::counts::Reason;
use super::echo::Echo;
use super::packet::{Direction, SampleKind};

/// A floating-point field of the packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Field {
    /// `sample[i]`, `i` in `0..3`.
    Sample(usize),
    /// The PSPM energy `ΔE`.
    Energy,
}

impl fmt::Display for Field {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Field::Sample(i) => write!(f, "sample[{i}]"),
            Field::Energy => f.write_str("energy"),
        }
    }
}

/// Why received bytes are not a packet this receiver may use.
///
/// [`Packet::decode`](super::Packet::decode) checks in this order and reports
/// the first failure: magic, version, length ([`Truncated`](Self::Truncated),
/// [`TooLong`](Self::TooLong); also `Truncated` for fewer bytes than the
/// magic and version hold), checksum, then the fields in wire order
/// (direction, sample kind, reserved byte, session, the three samples, the
/// energy's finiteness then its sign, the echo, the flags).
/// [`WrongDirection`](Self::WrongDirection) and
/// [`WrongSampleKind`](Self::WrongSampleKind) come only from
/// [`Packet::expect`](super::Packet::expect), after all of those.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WireError {
    /// Fewer bytes than [`WIRE_LEN`](super::WIRE_LEN).
    Truncated {
        /// Bytes received.
        len: usize,
    },
    /// More bytes than [`WIRE_LEN`](super::WIRE_LEN).
    TooLong {
        /// Bytes received.
        len: usize,
    },
    /// The first four bytes are not [`MAGIC`](super::MAGIC).
    BadMagic {
        /// The four bytes found.
        found: [u8; 4],
    },
    /// A version this codec does not read (`1`: wire format v1, 72 bytes,
    /// without a session id).
    WrongVersion {
        /// The version byte found.
        found: u8,
    },
    /// The CRC-32 of bytes `0..108` does not match the one carried.
    BadChecksum {
        /// CRC-32 computed over the received bytes `0..108`.
        expected: u32,
        /// CRC-32 carried in bytes `108..112`.
        found: u32,
    },
    /// Direction byte is neither 1 (up) nor 2 (down).
    UnknownDirection {
        /// The direction byte found.
        found: u8,
    },
    /// Sample-kind byte is not 1, 2 or 3.
    UnknownSampleKind {
        /// The sample-kind byte found.
        found: u8,
    },
    /// The reserved byte 7 is not 0.
    ReservedNonZero {
        /// The reserved byte found.
        found: u8,
    },
    /// The session id is 0 (a sender draws a non-zero one at its start).
    ZeroSession,
    /// A sample or the energy is NaN or infinite.
    NonFinite {
        /// Which field.
        field: Field,
    },
    /// The energy is below zero (`-0.0` is accepted: it equals zero).
    NegativeEnergy {
        /// The energy found, in J.
        value: f64,
    },
    /// The echo is neither all zero nor a non-zero session and sequence
    /// number (see [`Echo::is_valid`]).
    InvalidEcho {
        /// The echo found.
        echo: Echo,
    },
    /// Flag bits outside [`flags::KNOWN`](super::flags::KNOWN) are set.
    UnknownFlags {
        /// The unknown bits only (`flags & !KNOWN`).
        bits: u32,
    },
    /// A well-formed packet travelling the other way (looped back or
    /// misrouted).
    WrongDirection {
        /// The direction this receiver takes.
        expected: Direction,
        /// The direction the packet carries.
        found: Direction,
    },
    /// A well-formed packet of another sample kind than this stream carries.
    WrongSampleKind {
        /// The kind this receiver takes.
        expected: SampleKind,
        /// The kind the packet carries.
        found: SampleKind,
    },
}

impl WireError {
    /// The fieldless reason, for counting.
    pub const fn reason(&self) -> Reason {
        match self {
            WireError::Truncated { .. } => Reason::Truncated,
            WireError::TooLong { .. } => Reason::TooLong,
            WireError::BadMagic { .. } => Reason::BadMagic,
            WireError::WrongVersion { .. } => Reason::WrongVersion,
            WireError::BadChecksum { .. } => Reason::BadChecksum,
            WireError::UnknownDirection { .. } => Reason::UnknownDirection,
            WireError::UnknownSampleKind { .. } => Reason::UnknownSampleKind,
            WireError::ReservedNonZero { .. } => Reason::ReservedNonZero,
            WireError::ZeroSession => Reason::ZeroSession,
            WireError::NonFinite { .. } => Reason::NonFinite,
            WireError::NegativeEnergy { .. } => Reason::NegativeEnergy,
            WireError::InvalidEcho { .. } => Reason::InvalidEcho,
            WireError::UnknownFlags { .. } => Reason::UnknownFlags,
            WireError::WrongDirection { .. } => Reason::WrongDirection,
            WireError::WrongSampleKind { .. } => Reason::WrongSampleKind,
        }
    }
}

impl fmt::Display for WireError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            WireError::Truncated { len } => write!(
                f,
                "packet truncated: length {len} bytes, expected {}",
                super::WIRE_LEN
            ),
            WireError::TooLong { len } => write!(
                f,
                "packet too long: length {len} bytes, expected {}",
                super::WIRE_LEN
            ),
            WireError::BadMagic { found } => write!(
                f,
                "bad magic: found {found:02x?}, expected {:02x?} (\"TLOP\")",
                super::MAGIC
            ),
            WireError::WrongVersion { found: 1 } => write!(
                f,
                "wrong version: found 1, wire format v1 ({} bytes, without a session id: a teleop from before sessions); this codec reads v{} ({} bytes, with a session id), so update the peer",
                super::V1_WIRE_LEN,
                super::VERSION,
                super::WIRE_LEN
            ),
            WireError::WrongVersion { found } => write!(
                f,
                "wrong version: found {found}, this codec reads {}",
                super::VERSION
            ),
            WireError::BadChecksum { expected, found } => write!(
                f,
                "bad checksum: CRC-32 of bytes 0..{} is {expected:#010x}, packet carries {found:#010x}",
                super::CRC_COVERS
            ),
            WireError::UnknownDirection { found } => write!(
                f,
                "unknown direction: found {found}, expected 1 (up) or 2 (down)"
            ),
            WireError::UnknownSampleKind { found } => write!(
                f,
                "unknown sample kind: found {found}, expected 1 (position), 2 (feedback) or 3 (WMR set-point)"
            ),
            WireError::ReservedNonZero { found } => {
                write!(f, "reserved byte 7 is {found}, must be 0")
            }
            WireError::ZeroSession => f.write_str(
                "session id is 0: a sender draws a random non-zero session id at its start",
            ),
            WireError::NonFinite { field } => write!(f, "{field} is not finite (NaN or infinite)"),
            WireError::NegativeEnergy { value } => {
                write!(f, "energy is negative: {value} J, must be >= 0")
            }
            WireError::InvalidEcho { echo } => write!(f, "invalid echo: {}", EchoFields(echo)),
            WireError::UnknownFlags { bits } => {
                write!(f, "unknown flag bits set: {bits:#010x}")
            }
            WireError::WrongDirection { expected, found } => write!(
                f,
                "wrong direction: packet travels {found}, this receiver takes {expected}"
            ),
            WireError::WrongSampleKind { expected, found } => write!(
                f,
                "wrong sample kind: packet carries {found}, this receiver takes {expected}"
            ),
        }
    }
}

impl std::error::Error for WireError {}

/// Why [`encode`](super::encode) refused to put a packet on the wire.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EncodeError {
    /// The session id is 0.
    ZeroSession,
    /// A sample or the energy is NaN or infinite.
    NonFinite {
        /// Which field.
        field: Field,
    },
    /// The energy is below zero.
    NegativeEnergy {
        /// The energy given, in J.
        value: f64,
    },
    /// The echo is neither all zero nor a non-zero session and sequence
    /// number.
    InvalidEcho {
        /// The echo given.
        echo: Echo,
    },
    /// Flag bits outside [`flags::KNOWN`](super::flags::KNOWN) are set.
    UnknownFlags {
        /// The unknown bits only (`flags & !KNOWN`).
        bits: u32,
    },
}

impl From<EncodeError> for WireError {
    /// The decoder's error for the same value check.
    fn from(e: EncodeError) -> Self {
        match e {
            EncodeError::ZeroSession => WireError::ZeroSession,
            EncodeError::NonFinite { field } => WireError::NonFinite { field },
            EncodeError::NegativeEnergy { value } => WireError::NegativeEnergy { value },
            EncodeError::InvalidEcho { echo } => WireError::InvalidEcho { echo },
            EncodeError::UnknownFlags { bits } => WireError::UnknownFlags { bits },
        }
    }
}

/// An echo's four fields, for the error messages.
struct EchoFields<'a>(&'a Echo);

impl fmt::Display for EchoFields<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let e = self.0;
        write!(
            f,
            "echo_session {:#018x}, echo_seq {}, echo_t_ns {}, echo_age_ns {}: an echo is all zero (nothing accepted yet) or names a non-zero session and sequence number",
            e.session, e.seq, e.t_ns, e.age_ns
        )
    }
}

impl fmt::Display for EncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EncodeError::ZeroSession => f.write_str("cannot encode: session id is 0"),
            EncodeError::InvalidEcho { echo } => {
                write!(f, "cannot encode: invalid echo: {}", EchoFields(echo))
            }
            EncodeError::NonFinite { field } => {
                write!(f, "cannot encode: {field} is not finite (NaN or infinite)")
            }
            EncodeError::NegativeEnergy { value } => {
                write!(f, "cannot encode: energy is negative: {value} J")
            }
            EncodeError::UnknownFlags { bits } => {
                write!(f, "cannot encode: unknown flag bits set: {bits:#010x}")
            }
        }
    }
}

impl std::error::Error for EncodeError {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_names_field_and_value() {
        let echo = Echo {
            session: 0,
            seq: 4,
            t_ns: 9,
            age_ns: 1,
        };
        let cases: [(WireError, &[&str]); 16] = [
            (WireError::Truncated { len: 3 }, &["truncated", "3", "112"]),
            (WireError::TooLong { len: 180 }, &["too long", "180", "112"]),
            (
                WireError::BadMagic { found: *b"TLOQ" },
                &["magic", "51", "50"],
            ),
            (WireError::WrongVersion { found: 7 }, &["version", "7", "2"]),
            (
                WireError::WrongVersion { found: 1 },
                &["version", "v1", "72 bytes", "without a session id"],
            ),
            (
                WireError::BadChecksum {
                    expected: 0xdead_beef,
                    found: 0x1234_5678,
                },
                &["checksum", "0..108", "0xdeadbeef", "0x12345678"],
            ),
            (
                WireError::UnknownDirection { found: 9 },
                &["direction", "9"],
            ),
            (
                WireError::UnknownSampleKind { found: 4 },
                &["sample kind", "4"],
            ),
            (WireError::ReservedNonZero { found: 5 }, &["reserved", "5"]),
            (WireError::ZeroSession, &["session id is 0"]),
            (
                WireError::InvalidEcho { echo },
                &["echo", "echo_seq 4", "echo_t_ns 9", "echo_age_ns 1"],
            ),
            (
                WireError::NonFinite {
                    field: Field::Sample(2),
                },
                &["sample[2]", "finite"],
            ),
            (
                WireError::NegativeEnergy { value: -1.5 },
                &["energy", "-1.5"],
            ),
            (WireError::UnknownFlags { bits: 4 }, &["flag", "0x00000004"]),
            (
                WireError::WrongDirection {
                    expected: Direction::Down,
                    found: Direction::Up,
                },
                &["direction", "up", "down"],
            ),
            (
                WireError::WrongSampleKind {
                    expected: SampleKind::Feedback,
                    found: SampleKind::Position,
                },
                &["kind", "position", "feedback"],
            ),
        ];
        for (e, words) in cases {
            let s = e.to_string();
            for w in words {
                assert!(s.contains(w), "{s:?} lacks {w:?}");
            }
        }
    }

    #[test]
    fn reason_is_one_per_variant() {
        let errors = [
            WireError::Truncated { len: 0 },
            WireError::TooLong { len: 73 },
            WireError::BadMagic { found: [0; 4] },
            WireError::WrongVersion { found: 0 },
            WireError::BadChecksum {
                expected: 0,
                found: 1,
            },
            WireError::UnknownDirection { found: 0 },
            WireError::UnknownSampleKind { found: 0 },
            WireError::ReservedNonZero { found: 1 },
            WireError::ZeroSession,
            WireError::NonFinite {
                field: Field::Energy,
            },
            WireError::NegativeEnergy { value: -1.0 },
            WireError::InvalidEcho { echo: Echo::NONE },
            WireError::UnknownFlags { bits: 8 },
            WireError::WrongDirection {
                expected: Direction::Up,
                found: Direction::Down,
            },
            WireError::WrongSampleKind {
                expected: SampleKind::WmrSetPoint,
                found: SampleKind::Position,
            },
        ];
        let reasons: Vec<Reason> = errors.iter().map(WireError::reason).collect();
        assert_eq!(reasons, Reason::ALL.to_vec());
    }

    #[test]
    fn encode_error_display() {
        let s = EncodeError::NonFinite {
            field: Field::Energy,
        }
        .to_string();
        assert!(s.contains("energy"), "{s}");
        let s = EncodeError::NegativeEnergy { value: -0.25 }.to_string();
        assert!(s.contains("-0.25"), "{s}");
        let s = EncodeError::UnknownFlags { bits: 0x80 }.to_string();
        assert!(s.contains("0x00000080"), "{s}");
        let s = EncodeError::ZeroSession.to_string();
        assert!(s.contains("session"), "{s}");
        let s = EncodeError::InvalidEcho {
            echo: Echo {
                seq: 3,
                ..Echo::NONE
            },
        }
        .to_string();
        assert!(s.contains("echo_seq 3"), "{s}");
    }

    #[test]
    fn every_encode_error_maps_to_its_wire_error() {
        let echo = Echo {
            seq: 1,
            ..Echo::NONE
        };
        let pairs = [
            (EncodeError::ZeroSession, Reason::ZeroSession),
            (
                EncodeError::NonFinite {
                    field: Field::Sample(1),
                },
                Reason::NonFinite,
            ),
            (
                EncodeError::NegativeEnergy { value: -1.0 },
                Reason::NegativeEnergy,
            ),
            (EncodeError::InvalidEcho { echo }, Reason::InvalidEcho),
            (EncodeError::UnknownFlags { bits: 4 }, Reason::UnknownFlags),
        ];
        for (e, r) in pairs {
            assert_eq!(WireError::from(e).reason(), r, "{e:?}");
        }
    }
}
