//! Sensors of the experiments of ch. 5: the Vicon motion capture of the UAV
//! set-up (5.2) and the three front ultrasonic rangefinders of the WMR
//! (5.1), both sampled at their own rate from the true plant state.
//!
//! Each sensor owns its [`crate::rng::Rng`] (fork it from the scenario
//! seed), allocates its buffers in `new`, and never allocates afterwards.

pub mod error;
pub mod mocap;
pub mod rangefinder;
pub mod schedule;

pub use error::SensorError;
pub use mocap::{Mocap, MocapParams, MocapSample, Pose};
pub use rangefinder::{RANGEFINDER_COUNT, RangefinderParams, Rangefinders, Ranges};
pub use schedule::Schedule;
