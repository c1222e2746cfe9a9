//! Vicon Tracker UDP object stream (feature `vicon`).
//!
//! Format (Vicon Tracker manual, "UDP Object Stream"; cross-checked with
//! public parsers): one datagram per frame, little-endian:
//!
//! | offset | size | field |
//! | --- | --- | --- |
//! | 0 | 4 | frame number, u32 |
//! | 4 | 1 | items in block, u8 |
//! | 5 | … | items |
//!
//! Each item: item id (u8; 0 = object), item data size (u16), then that
//! many bytes. An object's data (72 bytes): name (24 bytes, NUL padded),
//! translation x, y, z (3 × f64, mm), rotation x, y, z (3 × f64, Euler
//! XYZ, rad). Items of other ids are skipped by their size. Tracker's
//! default destination port is 51001.
//!
//! Not confirmed against a live Tracker: the Euler convention (taken here
//! as `R = Rz(z) Ry(y) Rx(x)`, nalgebra's `from_euler_angles(x, y, z)`),
//! and that an untracked object is sent as an all-zero pose (such an
//! object is dropped from the frame).
//!
//! - [`codec`]: [`codec::parse`] and [`codec::encode_object`]. Pure,
//!   tested on its own.
//! - [`Vicon`]: the receiver behind [`MotionCapture`](crate::MotionCapture),
//!   and its [`ViconError`].

pub mod codec;
mod driver;

pub use driver::{Vicon, ViconError};
