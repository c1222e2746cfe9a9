//! `teleop replay`: the determinism contract. A `teleop run --mcap`
//! recording holds every input of the master loop's ticks
//! (`master/inputs`) and every state it published (`master/state`);
//! [`rt::replay`] feeds the inputs in order to a fresh
//! [`MasterCore`](crate::loops::master_core::MasterCore) built from the
//! recorded config and compares each state it produces, serialised as the
//! recorder serialises it, byte for byte with the recorded one. A
//! `teleop sim --mcap` recording is re-run from its recorded config and
//! seed ([`sim::replay`]) and every message compared.

pub mod json_tokens;
pub mod rt;
pub mod sim;
