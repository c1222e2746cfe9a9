//! `teleop replay`: the determinism contract. A `teleop run --mcap`
//! recording holds every input of each loop's ticks (`master/inputs`,
//! `vp/inputs`, `flight/inputs`: clock, device readings, received
//! packets, motion-capture frames, the trajectory read) and every output
//! it published (`master/state`, `vp/state`, `uav/estimate`);
//! [`rt::replay`] feeds each loop's inputs in order to a fresh core
//! ([`Master`](teleop_roles::uav::Master),
//! [`VirtualEnvironment`](teleop_roles::uav::VirtualEnvironment),
//! [`Flight`](teleop_roles::uav::Flight), the roles' cores) built from the
//! recorded config, on the recorded clock, and compares each output it
//! produces, serialised as the recorder serialises it, byte for byte with
//! the recorded one. A `teleop sim --mcap` recording is re-run from its
//! recorded config and seed ([`sim::replay`]) and every message compared.
//! A recording's core channels (`core/ROLE`: every tick's inputs and
//! outputs of a role's core; a `teleop sim --mcap` recording's and a WMR
//! `teleop run --mcap` one's) replay through fresh cores the same way for
//! every role ([`cores::replay_cores`], [`cores::replay_run`]).

pub mod cores;
pub mod flight;
pub mod json_tokens;
pub mod master;
pub mod rt;
pub mod sim;
pub mod virtual_point;
