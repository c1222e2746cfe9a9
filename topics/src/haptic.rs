//! The haptic device's streams between the plant (the simulated Phantom
//! and the operator's hand, or a real device's driver) and the master.

use iceoryx2::prelude::*;

use crate::header::{Header, stamped};

/// `haptic/state`: the device tip as its encoders report it, written by
/// the plant at the servo rate.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("teleop::HapticState")]
pub struct HapticState {
    /// Sequence and time.
    pub header: Header,
    /// Tip position `q` \[m\] (device frame).
    pub position: [f64; 3],
    /// Tip velocity `q̇` \[m/s\].
    pub velocity: [f64; 3],
    /// Ground truth for the report, not read by the master: the human
    /// force `f` on the tip \[N\] (simulated hand only; zero otherwise).
    pub human_force: [f64; 3],
    /// Ground truth: `∫ fᵀ q̇ dt` since the plant started \[J\].
    pub port_energy: f64,
    /// Ground truth: the minimum of `port_energy` over every plant step so
    /// far \[J\] (the recorder sees only some samples).
    pub min_port_energy: f64,
    /// Ground truth: kinetic plus end-stop energy of the device \[J\].
    pub device_energy: f64,
    /// Button bit mask.
    pub buttons: u32,
    /// 1 if `actuator_work` is the device's booked work, 0 if the device
    /// does not report it (the master then assumes its force held).
    pub actuator_work_reported: u32,
    /// Sequence number of the [`HapticForce`] the plant was applying.
    pub applied_force_seq: u64,
    /// Since when the amplifier has pushed nothing \[ns\] (it let go of a
    /// command no newer one renewed within its hold, refused one, or was
    /// told zero); 0 while it applies a force.
    pub zero_force_since_ns: u64,
    /// Where the tip was (encoder position, as `position`) when that
    /// stretch without force began \[m\].
    pub zero_force_position: [f64; 3],
    /// `∫τᵀdq` of the force the actuator really applied since the device
    /// started, over the encoder positions \[J\] (when
    /// `actuator_work_reported` is 1): what the master books its period
    /// from, whatever the timing of its commands.
    pub actuator_work: f64,
}

/// `haptic/force`: the force command `τ` to the device, written by the
/// master at its servo rate.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("teleop::HapticForce")]
pub struct HapticForce {
    /// Sequence and time.
    pub header: Header,
    /// Force on the tip \[N\], already saturated to the device limit.
    pub force: [f64; 3],
}

stamped!(HapticState, HapticForce);
