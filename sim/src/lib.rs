//! # teleop-sim
//!
//! Plants, sensors, operator models, the network channel and the thesis's
//! chapter-5 experiments as scenarios, stepped in deterministic lockstep on a
//! simulated clock. Same seed, same bytes.

pub mod channel;
pub mod clock;
pub mod figure;
pub mod integrate;
pub mod operator;
pub mod plant;
pub mod rng;
pub mod scenario;
pub mod sensor;
pub mod summary;
pub mod tape;
pub mod trace;
pub mod world;
