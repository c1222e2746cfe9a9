//! `core/ROLE`: one tick of a role's core, its time, inputs and outputs in
//! their byte form (`teleop_roles::tape`), loop → recorder, every tick, so
//! `teleop replay` feeds any role's recording through a fresh core with no
//! per-role parser.

use iceoryx2::prelude::*;

use crate::header::{Header, stamped};

/// The largest frame, bytes (the roles crate's `tape::MAX_FRAME`; a test
/// there keeps the two equal).
pub const CORE_FRAME_BYTES: usize = 4096;

/// One tick's frame.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("teleop::CoreFrame")]
pub struct CoreFrame {
    /// Sequence and time (the tick's).
    pub header: Header,
    /// Bytes of `bytes` in use.
    pub len: u32,
    /// The frame.
    pub bytes: [u8; CORE_FRAME_BYTES],
}

impl Default for CoreFrame {
    fn default() -> Self {
        Self {
            header: Header::default(),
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
