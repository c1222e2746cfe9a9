//! Wire format v2 of the link packets: a fixed [`WIRE_LEN`] = 112 bytes,
//! every integer and float little-endian.
//!
//! | offset | size | field | contents |
//! | ---: | ---: | --- | --- |
//! | 0 | 4 | magic | `b"TLOP"` |
//! | 4 | 1 | version | `2` |
//! | 5 | 1 | direction | `1` = master→slave ("up"), `2` = slave→master ("down") |
//! | 6 | 1 | sample kind | `1` = position `q(k)` \[m\] (UAV, thesis (4.25)), `2` = feedback `y(k)` \[m\] (4.35), `3` = WMR set-point (`p_ν`, `φ` or `y` per mode, ch. 3) |
//! | 7 | 1 | reserved | must be `0` |
//! | 8 | 8 | session | `u64`, random and non-zero, drawn once per sender process start |
//! | 16 | 8 | seq | `u64`, strictly increasing per session |
//! | 24 | 8 | t_ns | `u64` send time, sender's clock (CLOCK_MONOTONIC) ns |
//! | 32 | 8 | origin_t_ns | `u64` time of the device reading the sample came from; `0` if none |
//! | 40 | 24 | sample | `[f64; 3]`, finite |
//! | 64 | 8 | energy | `f64` PSPM energy `ΔE` \[J\] shuffled to the peer, (3.10)-(3.11); finite, `>= 0`, `0` when none |
//! | 72 | 8 | echo_session | `u64` the peer's session of the echoed packet; `0` = no echo yet |
//! | 80 | 8 | echo_seq | `u64` the newest `seq` this sender accepted from its peer; `0` = none yet |
//! | 88 | 8 | echo_t_ns | `u64` that packet's own `t_ns`, copied back (the peer's clock) |
//! | 96 | 8 | echo_age_ns | `u64` how long before this packet's `t_ns` the echoed one was received (this sender's clock) |
//! | 104 | 4 | flags | `u32`: bit 0 `REENGAGE`, bit 1 `ESTOP`; other bits must be `0` |
//! | 108 | 4 | crc | CRC-32 (IEEE) of bytes `0..108` |
//!
//! The echo lets the peer measure the round trip on its own clock alone,
//! `rtt = t_received − echo_t_ns − echo_age_ns` ([`Echo::round_trip_ns`]):
//! no clock synchronisation, as PSPM needs none. An echo is either all
//! zero (nothing accepted yet) or names a non-zero session and sequence
//! number.
//!
//! # Checks on decode, in order
//!
//! [`Packet::decode`] reports the first failure of:
//!
//! 1. magic ([`WireError::BadMagic`]; fewer than 4 bytes is
//!    [`WireError::Truncated`]);
//! 2. version ([`WireError::WrongVersion`]), before the length and the
//!    checksum, so that another version, whose length differs, is told
//!    apart: a 72-byte v1 frame (no session id) is `WrongVersion { found: 1 }`,
//!    not "truncated";
//! 3. length: exactly 112 bytes ([`WireError::Truncated`], [`WireError::TooLong`]);
//! 4. CRC-32 ([`WireError::BadChecksum`]);
//! 5. the fields in wire order: direction, sample kind, reserved byte, the
//!    session (non-zero, [`WireError::ZeroSession`]), the three samples
//!    (finite), the energy (finite, then `>= 0`), the echo
//!    ([`WireError::InvalidEcho`]), the flags (no unknown bit).
//!
//! [`Packet::expect`] (or [`Packet::decode_expecting`]) then refuses a
//! well-formed packet of the wrong direction or sample kind.
//!
//! [`encode`] refuses what decode would refuse in step 5, so a sender never
//! puts a bad packet on the wire, and every packet it accepts decodes back to
//! itself bit for bit (`-0.0`, subnormals and extremes included).
//!
//! Sequence numbers and sessions are not judged here: the receiver's
//! [`SessionGate`](crate::SessionGate) keeps the session in force (and
//! refuses retired ones), its sequence gate the last accepted `seq` of that
//! session.

pub mod counts;
pub mod crc;
pub mod echo;
pub mod error;
pub mod packet;

pub use counts::{Reason, RejectCounts};
pub use echo::Echo;
pub use error::{EncodeError, Field, WireError};
pub use packet::{Direction, Packet, SampleKind, encode, flags};

/// Bytes in one packet of wire format v2.
pub const WIRE_LEN: usize = 112;

/// The wire format version this codec writes and reads.
pub const VERSION: u8 = 2;

/// Bytes in one packet of wire format v1 (72: v2 without the session and
/// the echo), named in the refusal of a v1 frame.
pub const V1_WIRE_LEN: usize = 72;

/// The first four bytes of every packet.
pub const MAGIC: [u8; 4] = *b"TLOP";

/// Bytes covered by the CRC-32: everything before it.
pub const CRC_COVERS: usize = WIRE_LEN - 4;
