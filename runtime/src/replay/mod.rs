//! `teleop replay`: the determinism contract. Every role's tick is one
//! [`Core`](teleop_roles::Core), and a recording holds each core's ticks
//! (`core/ROLE`: `now`, the inputs, the outputs in their byte form); a
//! replay feeds them through a fresh core built as the run built it (from
//! the recorded config and the `cores` record), comparing every output
//! byte for byte ([`cores`]). The same code for every role and for `teleop
//! run` and `teleop sim` recordings alike; the JSON channels beside them
//! (`master/inputs`, `vp/inputs`, `flight/inputs`, the states) are for
//! viewing. A `teleop sim --mcap` recording is also re-run from its
//! recorded config, seed and exogenous inputs ([`sim::replay`]) and every
//! message compared.

pub mod cores;
pub mod sim;
