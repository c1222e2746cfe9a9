//! The UAV's streams: commands to the vehicle, motion-capture frames from
//! it, the flight stack's estimate, and the plant's ground truth.

use iceoryx2::prelude::*;

use crate::header::{Header, stamped};

/// `uav/cmd`: the collective thrust and body rates of (4.15), written by
/// the backstepping loop through the UAV driver.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("teleop::UavCommandSample")]
pub struct UavCommandSample {
    /// Sequence and time.
    pub header: Header,
    /// Collective thrust `λ` \[N\].
    pub thrust: f64,
    /// Body rates `ω` \[rad/s\].
    pub rates: [f64; 3],
    /// 1: emergency stop (motors off).
    pub estop: u32,
    /// Reserved, zero.
    pub reserved: u32,
}

/// `uav/mocap`: one motion-capture frame of the vehicle, as the Vicon
/// delivers it (after its latency).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("teleop::MocapSample")]
pub struct MocapSample {
    /// Sequence and time of delivery.
    pub header: Header,
    /// The capture system's frame counter.
    pub frame: u64,
    /// `CLOCK_MONOTONIC` ns when the frame was captured (delivery minus
    /// the system's latency).
    pub t_capture_ns: u64,
    /// Position (NED) \[m\].
    pub position: [f64; 3],
    /// Attitude as a unit quaternion `[w, x, y, z]` (body to NED).
    pub quaternion: [f64; 4],
}

/// `uav/estimate`: the flight stack's latency-compensated estimate at its
/// tick, which the virtual-environment loop reads for the feedback (4.35).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("teleop::UavEstimateSample")]
pub struct UavEstimateSample {
    /// Sequence and time.
    pub header: Header,
    /// Estimated position \[m\].
    pub position: [f64; 3],
    /// Estimated velocity \[m/s\].
    pub velocity: [f64; 3],
    /// 1 when the estimate is valid (a frame has arrived).
    pub valid: u32,
    /// 1 when the command carried a saturation flag.
    pub saturated: u32,
    /// The command sent at this tick: thrust \[N\].
    pub thrust: f64,
    /// The command sent at this tick: body rates \[rad/s\].
    pub rates: [f64; 3],
    /// Bad or missing inputs so far (safe state held).
    pub bad_inputs: u64,
    /// Device-reading time of the `q(k)` behind the trajectory this tick's
    /// command followed (0 before the first) \[ns\]: `header.t_ns` minus
    /// it is the haptic-sample-to-UAV-command latency.
    pub origin_t_ns: u64,
}

/// `uav/truth`: the simulated vehicle's true state, for the recorder and
/// the report only (no controller reads it).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("teleop::UavTruth")]
pub struct UavTruth {
    /// Sequence and time.
    pub header: Header,
    /// Position (NED) \[m\].
    pub position: [f64; 3],
    /// Velocity \[m/s\].
    pub velocity: [f64; 3],
    /// Attitude `[w, x, y, z]`.
    pub quaternion: [f64; 4],
    /// Norm of the acceleration over the last plant step \[m/s²\].
    pub accel_norm: f64,
    /// Wind force of the last step \[N\].
    pub disturbance: [f64; 3],
    /// Commands refused by the plant (non-finite, out of range).
    pub rejected_commands: u64,
}

stamped!(UavCommandSample, MocapSample, UavEstimateSample, UavTruth);
