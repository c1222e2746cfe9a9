//! Wire format v1 of the link packets: a fixed [`WIRE_LEN`] = 72 bytes,
//! every integer and float little-endian.
//!
//! | offset | size | field | contents |
//! | ---: | ---: | --- | --- |
//! | 0 | 4 | magic | `b"TLOP"` |
//! | 4 | 1 | version | `1` |
//! | 5 | 1 | direction | `1` = master→slave ("up"), `2` = slave→master ("down") |
//! | 6 | 1 | sample kind | `1` = position `q(k)` \[m\] (UAV, thesis (4.25)), `2` = feedback `y(k)` \[m\] (4.35), `3` = WMR set-point (`p_ν`, `φ` or `y` per mode, ch. 3) |
//! | 7 | 1 | reserved | must be `0` |
//! | 8 | 8 | seq | `u64`, strictly increasing per sender |
//! | 16 | 8 | t_ns | `u64` send time, sender's CLOCK_MONOTONIC or CLOCK_REALTIME ns (fixed per link) |
//! | 24 | 8 | origin_t_ns | `u64` time of the device reading the sample came from; `0` if none |
//! | 32 | 24 | sample | `[f64; 3]`, finite |
//! | 56 | 8 | energy | `f64` PSPM energy `ΔE` \[J\] shuffled to the peer, (3.10)-(3.11); finite, `>= 0`, `0` when none |
//! | 64 | 4 | flags | `u32`: bit 0 `REENGAGE`, bit 1 `ESTOP`; other bits must be `0` |
//! | 68 | 4 | crc | CRC-32 (IEEE) of bytes `0..68` |
//!
//! # Checks on decode, in order
//!
//! [`Packet::decode`] reports the first failure of:
//!
//! 1. length: exactly 72 bytes ([`WireError::Truncated`], [`WireError::TooLong`]);
//! 2. magic ([`WireError::BadMagic`]);
//! 3. version ([`WireError::WrongVersion`]), before the checksum, so that a
//!    later version may lay its bytes out differently and still be told apart;
//! 4. CRC-32 ([`WireError::BadChecksum`]);
//! 5. the fields in wire order: direction, sample kind, reserved byte, the
//!    three samples (finite), the energy (finite, then `>= 0`), the flags
//!    (no unknown bit).
//!
//! [`Packet::expect`] (or [`Packet::decode_expecting`]) then refuses a
//! well-formed packet of the wrong direction or sample kind.
//!
//! [`encode`] refuses what decode would refuse in step 5, so a sender never
//! puts a bad packet on the wire, and every packet it accepts decodes back to
//! itself bit for bit (`-0.0`, subnormals and extremes included).
//!
//! Sequence numbers are not judged here: the receiver's gate keeps the last
//! accepted `seq` and drops older or equal ones.

pub mod counts;
pub mod crc;
pub mod error;
pub mod packet;

pub use counts::{Reason, RejectCounts};
pub use error::{EncodeError, Field, WireError};
pub use packet::{Direction, Packet, SampleKind, encode, flags};

/// Bytes in one packet of wire format v1.
pub const WIRE_LEN: usize = 72;

/// The wire format version this codec writes and reads.
pub const VERSION: u8 = 1;

/// The first four bytes of every packet.
pub const MAGIC: [u8; 4] = *b"TLOP";
