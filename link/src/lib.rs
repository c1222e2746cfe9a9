//! # teleop-link
//!
//! The wire format of the PSPM link between the master (the operator's
//! haptic device) and the slave (the WMR or UAV), thesis ch. 3-5, and the
//! receiver's session gate.
//!
//! A *link* is the one-way stream of small fixed-size packets each side
//! sends to the other over the Internet: the master sends its position or
//! set-point "up", the slave sends its feedback "down". Each packet carries
//! the sender's *session* (a random non-zero id drawn at each process
//! start), a sequence number (the receiver uses only a packet newer than
//! the last one it used in that session, so no sample and no energy is
//! used twice), the send time, the time of the device reading it came from,
//! a 3-vector sample, the PSPM energy `ΔE` shuffled with it (lost energy is
//! dissipated, never re-sent), and an *echo* of the newest packet the
//! sender accepted from its peer, from which the peer measures the round
//! trip on its own clock.
//!
//! This crate is the codec ([`wire`]) and the [`session`] gate only: bytes
//! in, [`Packet`] out and back, std only, no allocation, no transport (that
//! is another layer's), and decoding never panics on any input.
//!
//! ## Wire format v2 (112 bytes, little-endian)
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
//! | 24 | 8 | t_ns | `u64` send time, sender's CLOCK_MONOTONIC ns |
//! | 32 | 8 | origin_t_ns | `u64` time of the device reading the sample came from; `0` if none |
//! | 40 | 24 | sample | `[f64; 3]`, finite |
//! | 64 | 8 | energy | `f64` PSPM energy `ΔE` \[J\] shuffled to the peer, (3.10)-(3.11); finite, `>= 0`, `0` when none |
//! | 72 | 8 | echo_session | `u64` the peer's session of the echoed packet; `0` = no echo yet |
//! | 80 | 8 | echo_seq | `u64` the newest `seq` this sender accepted from its peer; `0` = none yet |
//! | 88 | 8 | echo_t_ns | `u64` that packet's own `t_ns`, copied back |
//! | 96 | 8 | echo_age_ns | `u64` time from receiving it to sending this packet (sender's clock) |
//! | 104 | 4 | flags | `u32`: bit 0 `REENGAGE`, bit 1 `ESTOP`; other bits must be `0` |
//! | 108 | 4 | crc | CRC-32 (IEEE) of bytes `0..108` |
//!
//! The peer's round trip: `rtt = t_received − echo_t_ns − echo_age_ns`
//! ([`Echo::round_trip_ns`]). Session 0 is refused
//! ([`WireError::ZeroSession`]). A wire format v1 frame (72 bytes, no
//! session, no echo) is refused as [`WireError::WrongVersion`]
//! `{ found: 1 }` (magic and version are judged before the length). Check
//! order and the rejection reasons: see [`wire`].
//!
//! ```
//! use teleop_link::{Direction, Echo, Packet, SampleKind, encode, flags};
//!
//! let p = Packet {
//!     direction: Direction::Up,
//!     kind: SampleKind::Position,
//!     session: 0x5eed_0000_0000_0001,
//!     seq: 7,
//!     t_ns: 1_000_000,
//!     origin_t_ns: 0,
//!     sample: [0.1, -0.2, 1.5],
//!     energy: 0.0,
//!     echo: Echo::NONE,
//!     flags: flags::REENGAGE,
//! };
//! let bytes = encode(&p)?;
//! let q = Packet::decode(&bytes)?.expect(Direction::Up, SampleKind::Position)?;
//! assert_eq!(p, q);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![deny(missing_docs)]

pub mod session;
pub mod wire;

pub use session::{Admission, RETIRED_SESSIONS, SessionGate, SessionRefused};
pub use wire::{
    Direction, Echo, EncodeError, Field, MAGIC, Packet, Reason, RejectCounts, SampleKind,
    V1_WIRE_LEN, VERSION, WIRE_LEN, WireError, encode, flags,
};
