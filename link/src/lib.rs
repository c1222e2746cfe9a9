//! # teleop-link
//!
//! The wire format of the PSPM link between the master (the operator's
//! haptic device) and the slave (the WMR or UAV), thesis ch. 3-5.
//!
//! A *link* is the one-way stream of small fixed-size packets each side
//! sends to the other over the Internet: the master sends its position or
//! set-point "up", the slave sends its feedback "down". Each packet carries a
//! sequence number (the receiver uses only a packet newer than the last one
//! it used, so no sample and no energy is used twice), the send time, the
//! time of the device reading it came from, a 3-vector sample and the PSPM
//! energy `ΔE` shuffled with it (lost energy is dissipated, never re-sent).
//!
//! This crate is the codec only: bytes in, [`Packet`] out and back, std
//! only, no allocation, no transport (that is another layer's), and decoding
//! never panics on any input.
//!
//! ## Wire format v1 (72 bytes, little-endian)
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
//! Check order and the rejection reasons: see [`wire`].
//!
//! ```
//! use teleop_link::{Direction, Packet, SampleKind, encode, flags};
//!
//! let p = Packet {
//!     direction: Direction::Up,
//!     kind: SampleKind::Position,
//!     seq: 7,
//!     t_ns: 1_000_000,
//!     origin_t_ns: 0,
//!     sample: [0.1, -0.2, 1.5],
//!     energy: 0.0,
//!     flags: flags::REENGAGE,
//! };
//! let bytes = encode(&p)?;
//! let q = Packet::decode(&bytes)?.expect(Direction::Up, SampleKind::Position)?;
//! assert_eq!(p, q);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![deny(missing_docs)]

pub mod wire;

pub use wire::{
    Direction, EncodeError, Field, MAGIC, Packet, Reason, RejectCounts, SampleKind, VERSION,
    WIRE_LEN, WireError, encode, flags,
};
