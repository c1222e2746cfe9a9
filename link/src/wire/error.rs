//! Why a packet was refused: [`WireError`] on decode, [`EncodeError`] on
//! encode, and the [`Field`] a float check names.

use core::fmt;

use super::counts::Reason;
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
/// the first failure: length ([`Truncated`](Self::Truncated),
/// [`TooLong`](Self::TooLong)), magic, version, checksum, then the fields in
/// wire order (direction, sample kind, reserved byte, the three samples, the
/// energy's finiteness then its sign, the flags).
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
    /// A version this codec does not read.
    WrongVersion {
        /// The version byte found.
        found: u8,
    },
    /// The CRC-32 of bytes `0..68` does not match the one carried.
    BadChecksum {
        /// CRC-32 computed over the received bytes `0..68`.
        expected: u32,
        /// CRC-32 carried in bytes `68..72`.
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
            WireError::NonFinite { .. } => Reason::NonFinite,
            WireError::NegativeEnergy { .. } => Reason::NegativeEnergy,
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
            WireError::WrongVersion { found } => write!(
                f,
                "wrong version: found {found}, this codec reads {}",
                super::VERSION
            ),
            WireError::BadChecksum { expected, found } => write!(
                f,
                "bad checksum: CRC-32 of bytes 0..68 is {expected:#010x}, packet carries {found:#010x}"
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
            WireError::NonFinite { field } => write!(f, "{field} is not finite (NaN or infinite)"),
            WireError::NegativeEnergy { value } => {
                write!(f, "energy is negative: {value} J, must be >= 0")
            }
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
    /// Flag bits outside [`flags::KNOWN`](super::flags::KNOWN) are set.
    UnknownFlags {
        /// The unknown bits only (`flags & !KNOWN`).
        bits: u32,
    },
}

impl fmt::Display for EncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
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
        let cases: [(WireError, &[&str]); 13] = [
            (WireError::Truncated { len: 3 }, &["truncated", "3", "72"]),
            (WireError::TooLong { len: 80 }, &["too long", "80", "72"]),
            (
                WireError::BadMagic { found: *b"TLOQ" },
                &["magic", "51", "50"],
            ),
            (WireError::WrongVersion { found: 7 }, &["version", "7", "1"]),
            (
                WireError::BadChecksum {
                    expected: 0xdead_beef,
                    found: 0x1234_5678,
                },
                &["checksum", "0xdeadbeef", "0x12345678"],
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
            WireError::NonFinite {
                field: Field::Energy,
            },
            WireError::NegativeEnergy { value: -1.0 },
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
    }
}
