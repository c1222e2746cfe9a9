//! `master/inputs`: everything the haptic master loop's tick read, so a
//! recording can replay the tick exactly (`teleop replay`).

use iceoryx2::prelude::*;

use crate::header::{Header, stamped};

/// The most feedback packets one master tick takes from the link (more
/// wait for the next tick).
pub const MASTER_MAX_PACKETS: usize = 8;

/// The inputs of one master tick: its clock, the device reading and the
/// feedback packets the link delivered, plus the two construction values
/// that are not in the run's config (start time, device force limit).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("teleop::MasterInputs")]
pub struct MasterInputs {
    /// Sequence and time (the tick's).
    pub header: Header,
    /// The tick's time \[s of `CLOCK_MONOTONIC`\].
    pub t: f64,
    /// Seconds since the previous tick.
    pub dt: f64,
    /// The loop's start time `t0` \[s\].
    pub t0: f64,
    /// The force limit the loop saturates at (law's and device's) \[N\].
    pub force_limit: f64,
    /// Device reading time \[s\].
    pub reading_t: f64,
    /// Device position \[m\].
    pub position: [f64; 3],
    /// Device velocity \[m/s\].
    pub velocity: [f64; 3],
    /// Sessions of the feedback packets taken this tick (the slave's).
    pub packet_session: [u64; MASTER_MAX_PACKETS],
    /// Their sequence numbers.
    pub packet_seq: [u64; MASTER_MAX_PACKETS],
    /// Their samples (the slave's position) \[m\].
    pub packet_sample: [[f64; 3]; MASTER_MAX_PACKETS],
    /// 1 if the device read succeeded, 0 if it failed.
    pub reading_ok: u32,
    /// Device button mask.
    pub buttons: u32,
    /// How many of the packet slots are used.
    pub n_packets: u32,
    /// 1 if the reading said the device's amplifier let go of the last
    /// force (at `released_position`), 0 otherwise.
    pub released: u32,
    /// Where the amplifier let go \[m\] (when `released` is 1).
    pub released_position: [f64; 3],
    /// 1 if the reading reported the actuator's work, 0 otherwise.
    pub actuator_work_reported: u32,
    /// Reserved, zero.
    pub reserved: u32,
    /// The actuator's work the reading reported \[J\] (when
    /// `actuator_work_reported` is 1).
    pub actuator_work: f64,
}

stamped!(MasterInputs);
