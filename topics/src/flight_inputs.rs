//! `flight/inputs`: everything the flight loop's tick read, so a recording
//! can replay the tick exactly (`teleop replay`).

use iceoryx2::prelude::*;

use crate::header::{Header, stamped};

/// The most motion-capture frames one flight tick takes (more wait for
/// the next tick; at 100 Hz capture and a 50 Hz loop two arrive per tick).
pub const FLIGHT_MAX_FRAMES: usize = 8;

/// How the tick's motion-capture reads ended.
pub mod mocap_end {
    /// No frame left (or the slots were full).
    pub const NONE: u32 = 0;
    /// The driver timed out or is disconnected.
    pub const TIMEOUT: u32 = 1;
    /// The driver refused a frame (malformed, out of order, ...).
    pub const REFUSED: u32 = 2;
}

/// The inputs of one flight tick: its clock, the vehicle's motion-capture
/// frames (capture time, position, attitude), how reading them ended, and
/// the desired trajectory as the loop read it from `vp/state`, plus the
/// loop's start time (not in the run's config).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("teleop::FlightInputs")]
pub struct FlightInputs {
    /// Sequence and time (the tick's).
    pub header: Header,
    /// The tick's time \[s of `CLOCK_MONOTONIC`\].
    pub t: f64,
    /// Seconds since the previous tick.
    pub dt: f64,
    /// The loop's start time `t0` \[s\].
    pub t0: f64,
    /// The frames' capture times \[s\].
    pub frame_t: [f64; FLIGHT_MAX_FRAMES],
    /// The vehicle's position in each frame (NED) \[m\].
    pub frame_position: [[f64; 3]; FLIGHT_MAX_FRAMES],
    /// Its attitude (body to NED) as the rotation matrix, column-major.
    pub frame_attitude: [[f64; 9]; FLIGHT_MAX_FRAMES],
    /// The desired trajectory's time stamp \[ns\] (if `desired_read`).
    pub desired_t_ns: u64,
    /// The trajectory's `origin_t_ns`.
    pub desired_origin_t_ns: u64,
    /// Desired position, velocity, acceleration, jerk (`vp/state`'s
    /// `x`, `v`, `a`, `j`).
    pub desired: [[f64; 3]; 4],
    /// How many of the frame slots are used.
    pub n_frames: u32,
    /// How the reads ended ([`mocap_end`]).
    pub mocap_end: u32,
    /// 1 if a `vp/state` sample was read this tick.
    pub desired_read: u32,
    /// Its `landed` field.
    pub desired_landed: u32,
    /// Its `placed` field.
    pub desired_placed: u32,
    /// Reserved, zero.
    pub reserved: u32,
}

stamped!(FlightInputs);
