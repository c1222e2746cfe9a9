//! `core/ROLE`: one tick of a role's core, its time, inputs and outputs in
//! their byte form (`teleop_roles::tape`), loop → recorder, every tick, so
//! `teleop replay` feeds any role's recording through a fresh core with no
//! per-role parser.

use iceoryx2::prelude::*;

use crate::header::{Header, stamped};

/// The largest frame, bytes (the roles crate's `tape::MAX_FRAME`; a test
/// there keeps the two equal).
pub const CORE_FRAME_BYTES: usize = 4096;

/// One tick's frame, with how its core was built (the same in every
/// frame of a run: a recorder in any process, or one that starts late,
/// learns from any frame how replay must build the fresh core).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("teleop::CoreFrame")]
pub struct CoreFrame {
    /// Sequence and time (the tick's).
    pub header: Header,
    /// The time the core was built to start at (ns).
    pub started_ns: u64,
    /// The force limit the core was built with \[N\] (the haptic master's,
    /// the smaller of the law's and the device's); NaN for a core without
    /// one.
    pub force_limit: f64,
    /// Ticks its loop could not publish before this one.
    pub frames_lost: u64,
    /// 1: the core started held, awaiting the operator's re-engage.
    pub held_at_start: u32,
    /// Bytes of `bytes` in use.
    pub len: u32,
    /// The frame.
    pub bytes: [u8; CORE_FRAME_BYTES],
}

impl Default for CoreFrame {
    fn default() -> Self {
        Self {
            header: Header::default(),
            started_ns: 0,
            force_limit: f64::NAN,
            frames_lost: 0,
            held_at_start: 0,
            len: 0,
            bytes: [0; CORE_FRAME_BYTES],
        }
    }
}

impl CoreFrame {
    /// The frame's bytes (`len` clamped to the capacity).
    pub fn frame(&self) -> &[u8] {
        &self.bytes[..(self.len as usize).min(CORE_FRAME_BYTES)]
    }
}

stamped!(CoreFrame);
