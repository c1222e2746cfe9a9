//! A loop's record of its core: every tick's frame (time, inputs, outputs
//! in their byte form, [`teleop_roles::tape`]) published on the core's
//! `core/ROLE` stream for the recorder, so `teleop replay` feeds the
//! recording through a fresh core with no per-role parser.
//! Allocation-free: the frame is encoded into a sample-sized buffer.

use std::marker::PhantomData;

use teleop_roles::tape::{MAX_FRAME, encode_frame};
use teleop_roles::{Core, Nanos};
use teleop_topics::{CORE_FRAME_BYTES, CoreFrame, Publisher};

use crate::record::core_starts::CoreStart;

const _: () = assert!(
    MAX_FRAME == CORE_FRAME_BYTES,
    "a core frame must fit the stream's sample"
);

/// The `core/ROLE` publisher of a loop whose core is `C`.
pub struct CoreFrames<C: Core> {
    out: Publisher<CoreFrame>,
    frame: CoreFrame,
    too_big: u64,
    _core: PhantomData<C>,
}

impl<C: Core> CoreFrames<C> {
    /// Publish on `out` (the stream of `C`'s role) the frames of a core
    /// built as `start` says.
    pub fn new(out: Publisher<CoreFrame>, start: CoreStart) -> Self {
        let mut frame = CoreFrame::default();
        start.stamp(&mut frame);
        Self {
            out,
            frame,
            too_big: 0,
            _core: PhantomData,
        }
    }

    /// Record one tick. A frame that does not fit is counted (then replay
    /// finds the gap), never truncated; a failed send is counted by the
    /// publisher.
    pub fn publish(&mut self, now: Nanos, inputs: &C::Inputs, outputs: &C::Outputs) {
        match encode_frame::<C>(now, inputs, outputs, &mut self.frame.bytes) {
            Ok(n) => {
                self.frame.len = n as u32;
                self.frame.frames_lost = self.lost();
                let _ = self.out.publish(now.0, self.frame);
            }
            Err(_) => self.too_big += 1,
        }
    }

    /// Ticks not recorded: frames too big, sends that failed.
    pub fn lost(&self) -> u64 {
        self.too_big + self.out.failures()
    }
}
