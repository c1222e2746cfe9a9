//! A core's recording and its replay (copper-rs style: record, replay,
//! compare byte for byte).
//!
//! A recording is one frame per tick: `now`, the inputs, the outputs, each
//! in its [`Record`] byte form. [`replay`] feeds the recorded inputs of
//! each frame to a fresh core on the recorded clock, encodes what it
//! returns and compares those bytes with the recorded outputs: the first
//! tick that differs is reported. An altered input differs at its tick (or
//! at the first later tick whose outputs it changes).

use core::fmt;

use crate::Nanos;
use crate::record::{Reader, Record, RecordError, Writer, decode};
use crate::role::Core;

/// The largest frame (the WMR master's inputs with 16 packets are under
/// 1 kB).
pub const MAX_FRAME: usize = 4096;

/// One tick's frame: `now`, inputs, outputs.
pub fn encode_frame<C: Core>(
    now: Nanos,
    inputs: &C::Inputs,
    outputs: &C::Outputs,
    buf: &mut [u8],
) -> Result<usize, RecordError> {
    let mut w = Writer::new(buf);
    now.put(&mut w)?;
    inputs.put(&mut w)?;
    outputs.put(&mut w)?;
    Ok(w.len())
}

/// A core's frames, kept in memory (the simulator's recording; the
/// runtime publishes each frame to its recorder instead).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct CoreTape {
    /// [`Core::ROLE`].
    pub role: &'static str,
    /// Each frame's bytes.
    pub frames: Vec<Vec<u8>>,
}

impl CoreTape {
    /// An empty tape of `C`'s role.
    pub fn of<C: Core>() -> Self {
        Self {
            role: C::ROLE,
            frames: Vec::new(),
        }
    }

    /// Record one tick of `C`.
    pub fn record<C: Core>(&mut self, now: Nanos, inputs: &C::Inputs, outputs: &C::Outputs) {
        let mut buf = [0u8; MAX_FRAME];
        let n = encode_frame::<C>(now, inputs, outputs, &mut buf)
            .expect("every core's frame fits MAX_FRAME");
        self.frames.push(buf[..n].to_vec());
    }
}

/// Why a replay stopped.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ReplayMismatch {
    /// A frame did not decode.
    Bad {
        /// Its index.
        tick: u64,
        /// Why.
        error: RecordError,
    },
    /// The fresh core's outputs differ from the recorded ones.
    Differs {
        /// The frame's index.
        tick: u64,
        /// Its time.
        now: Nanos,
        /// The first differing byte within the outputs.
        byte: usize,
    },
}

impl fmt::Display for ReplayMismatch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Bad { tick, error } => write!(f, "tick #{tick}: bad frame: {error}"),
            Self::Differs { tick, now, byte } => write!(
                f,
                "tick #{tick} (t = {} ns): the outputs differ from byte {byte}",
                now.0
            ),
        }
    }
}

impl std::error::Error for ReplayMismatch {}

/// Feed each recorded frame's inputs to `core` and compare its outputs with
/// the recorded ones, byte for byte; the ticks replayed.
pub fn replay<'a, C: Core>(
    core: &mut C,
    frames: impl IntoIterator<Item = &'a [u8]>,
) -> Result<u64, ReplayMismatch> {
    let mut ticks = 0u64;
    let mut buf = [0u8; MAX_FRAME];
    for (tick, frame) in frames.into_iter().enumerate() {
        let tick = tick as u64;
        let bad = |error| ReplayMismatch::Bad { tick, error };
        let mut r = Reader::new(frame);
        let now = Nanos::take(&mut r).map_err(bad)?;
        let inputs = C::Inputs::take(&mut r).map_err(bad)?;
        let recorded = &frame[r.position()..];
        decode::<C::Outputs>(recorded).map_err(bad)?;
        let outputs = core.tick(now, &inputs);
        let mut w = Writer::new(&mut buf);
        outputs.put(&mut w).map_err(bad)?;
        let n = w.len();
        let replayed = &buf[..n];
        if replayed != recorded {
            let byte = replayed
                .iter()
                .zip(recorded)
                .position(|(a, b)| a != b)
                .unwrap_or(replayed.len().min(recorded.len()));
            return Err(ReplayMismatch::Differs { tick, now, byte });
        }
        ticks += 1;
    }
    Ok(ticks)
}
