//! What every role's core is: a function of its state and its inputs
//! (Drake style), `tick(now, &Inputs) -> Outputs`, whose inputs and outputs
//! have a byte form ([`Record`]), so any role's recording replays through
//! a fresh core with no per-role parser ([`tape`](crate::tape)).

use crate::Nanos;
use crate::record::Record;

/// One role's pure tick.
pub trait Core {
    /// The role's name: the recording's channel is `core/ROLE`.
    const ROLE: &'static str;
    /// Everything one tick reads.
    type Inputs: Record;
    /// Everything one tick produces.
    type Outputs: Record;

    /// One tick at `now`. Allocation-free.
    fn tick(&mut self, now: Nanos, inputs: &Self::Inputs) -> Self::Outputs;
}
