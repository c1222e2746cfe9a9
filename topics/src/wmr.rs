//! The wheeled robot's streams (ch. 3, §5.1): the simulated robot's
//! odometry and sonar ring from the plant, the slave's command to it, the
//! two sides' link packets and their energy books for the recorder.

use iceoryx2::prelude::*;

use crate::header::{Header, stamped};
use crate::link::LinkEcho;

/// `wmr/odometry`: the robot's pose and velocities (3.1) as its wheel
/// encoders report them, written by the plant every robot step.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("teleop::WmrOdometry")]
pub struct WmrOdometry {
    /// Sequence and time.
    pub header: Header,
    /// Position x, y \[m\].
    pub position: [f64; 2],
    /// Heading φ \[rad\].
    pub phi: f64,
    /// Linear velocity ν \[m/s\].
    pub nu: f64,
    /// Angular velocity ω \[rad/s\].
    pub omega: f64,
}

/// `wmr/cmd`: the slave's command to the base: force and torque (dynamic
/// model (3.3)) or ν and ω (kinematic model (3.4)), per `kinematic`.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("teleop::WmrCommandSample")]
pub struct WmrCommandSample {
    /// Sequence and time.
    pub header: Header,
    /// `(F, τ)` \[N, N m\] or `(ν, ω)` \[m/s, rad/s\].
    pub u: [f64; 2],
    /// 0: force and torque; 1: velocities.
    pub kinematic: u32,
    /// Reserved, zero.
    pub reserved: u32,
}

/// `wmr/sonar`: one reading of the three forward sonars (§5.1), at the
/// sensor's own rate (20 Hz for a MaxBotix-class ranger).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("teleop::WmrSonarSample")]
pub struct WmrSonarSample {
    /// Sequence and delivery time.
    pub header: Header,
    /// The sensors' reading number (the plant's schedule).
    pub reading: u64,
    /// `CLOCK_MONOTONIC` ns of the measurement.
    pub t_measured_ns: u64,
    /// Ranges \[m\], right (−30°), centre, left (+30°).
    pub ranges: [f64; 3],
    /// Bit `i`: sensor `i` got an echo (else its range is the maximum).
    pub echoes: u32,
    /// Reserved, zero.
    pub reserved: u32,
}

/// `wmr/truth`: the plant's ground truth for the recorder, one sample per
/// device step (the WMR is stepped every second one): the hand on the
/// 2-DOF device (3.5), its work per axis, the robot and its distance to
/// the world.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("teleop::WmrTruth")]
pub struct WmrTruth {
    /// Sequence and time (the `haptic/state` sample of the same step has
    /// the same time).
    pub header: Header,
    /// Device position `q` \[m\].
    pub q: [f64; 2],
    /// Device velocity `q̇` \[m/s\].
    pub q_dot: [f64; 2],
    /// The human force `f` \[N\].
    pub human: [f64; 2],
    /// `∫fᵢ dqᵢ` per axis since the plant started \[J\].
    pub work: [f64; 2],
    /// `½hᵢq̇ᵢ²` per axis \[J\].
    pub kinetic: [f64; 2],
    /// Largest `|qᵢ|` so far per axis \[m\].
    pub max_abs_q: [f64; 2],
    /// Robot x, y \[m\], φ \[rad\], ν \[m/s\], ω \[rad/s\].
    pub pose: [f64; 5],
    /// ν̇ \[m/s²\], ω̇ \[rad/s²\] over the last robot step.
    pub accel: [f64; 2],
    /// Distance of the footprint centre to the nearest obstacle \[m\].
    pub distance: f64,
    /// The smallest `distance` over every step so far \[m\].
    pub min_distance: f64,
    /// When the waypoint driver finished its route \[ns\]; 0: not (yet).
    pub route_finished_ns: u64,
    /// The operator's hand is on the device (its force is not zero).
    pub engaged: u32,
    /// Plant steps refused (state kept).
    pub refused_steps: u32,
}

/// The WMR link packet types, one per direction (the relay's wire
/// direction is a property of the type), with identical fields.
macro_rules! wmr_packet {
    ($(#[$doc:meta] $t:ident, $name:literal;)*) => {$(
        #[$doc]
        ///
        /// `teleop_control::wmr::{MasterToSlave, SlaveToMaster}` with the
        /// sender's session and echo (wire format v2, sample kind 3).
        #[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
        #[repr(C)]
        #[type_name($name)]
        pub struct $t {
            /// Sequence (the packet's own number) and send time.
            pub header: Header,
            /// Session and echo.
            pub link: LinkEcho,
            /// The two samples \[m\].
            pub sample: [f64; 2],
            /// Shuffled PSPM energy `ΔE` \[J\], (3.10)-(3.11).
            pub energy: f64,
            /// `CLOCK_MONOTONIC` ns of the reading the sample came from.
            pub origin_t_ns: u64,
            /// `teleop_control::wmr::PacketFlags` (fault, mode).
            pub law_flags: u32,
            /// Wire flags (`teleop_link::wire::flags`).
            pub flags: u32,
        }
    )*};
}

wmr_packet! {
    /// `wmr/to_slave`: the WMR master's packets `q(k)` as sent.
    WmrUpSample, "teleop::WmrUpSample";
    /// `wmr/to_master`: the WMR slave's feedback packets as sent.
    WmrDownSample, "teleop::WmrDownSample";
}

/// `wmr/master`: the WMR master's books after its tick, for the recorder's
/// port and storage checks (3.12), (3.19), (3.39) and the trace.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("teleop::WmrMasterBooks")]
pub struct WmrMasterBooks {
    /// Sequence and time.
    pub header: Header,
    /// The device reading the law used \[ns\] (pairs with `wmr/truth`).
    pub reading_t_ns: u64,
    /// Force commanded `c` \[N\].
    pub force: [f64; 2],
    /// Modulated set-position `ȳ` \[m\].
    pub ybar: [f64; 2],
    /// PSPM reservoirs `E₁, E₂` \[J\].
    pub energy: [f64; 2],
    /// Spring energies at the reading's `q` \[J\].
    pub spring: [f64; 2],
    /// PSPM energy in (shuffled in and credited) per axis \[J\].
    pub energy_in: [f64; 2],
    /// PSPM energy out (shuffled out and discarded) per axis \[J\].
    pub energy_out: [f64; 2],
    /// PSPM pending dissipation per axis \[J\] (errata item 8).
    pub pending: [f64; 2],
    /// PSPM deficit per axis \[J\].
    pub deficit: [f64; 2],
    /// Receptions modulated per axis.
    pub modulated: [u64; 2],
    /// Ticks whose force the law saturated.
    pub saturations: u64,
    /// Device readings refused (zero force those ticks).
    pub bad_readings: u64,
    /// Link state code (0 engaged, 1 holding, 2 awaiting re-engage).
    pub link_state: u32,
    /// 1: the reading of this tick was usable.
    pub reading_ok: u32,
}

/// `wmr/slave`: the WMR slave's books after its tick, for the two-port
/// storage of the heading modes (3.14), (3.40)-(3.42) and the trace.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("teleop::WmrSlaveBooks")]
pub struct WmrSlaveBooks {
    /// Sequence and time.
    pub header: Header,
    /// The odometry reading the law used \[ns\].
    pub reading_t_ns: u64,
    /// The obstacle force `δ = (δ_ν, δ_ω)` rendered from the sonars.
    pub delta: [f64; 2],
    /// The command `u` (force and torque, or ν and ω).
    pub command: [f64; 2],
    /// The set-position in force (`ν` set-point first) .
    pub set_position: [f64; 2],
    /// `V_ω` of the heading law at the reading's φ plus `½Iω²` \[slave J\].
    pub storage: f64,
    /// The heading PSPM's reservoir `E_ω` \[slave J\].
    pub energy: f64,
    /// Its pending dissipation \[slave J\].
    pub pending: f64,
    /// Its deficit \[slave J\].
    pub deficit: f64,
    /// `∫δ_ω dφ` of the rendered torque \[slave J\].
    pub env_work: f64,
    /// Receptions the heading PSPM modulated.
    pub modulated: u64,
    /// Odometry readings refused (the robot stopped).
    pub bad_readings: u64,
    /// Link state code (0 engaged, 1 holding, 2 awaiting re-engage).
    pub link_state: u32,
    /// 1: the robot is stopped by a silence (link, odometry, sonar).
    pub stopped: u32,
}

stamped!(
    WmrOdometry,
    WmrCommandSample,
    WmrSonarSample,
    WmrTruth,
    WmrUpSample,
    WmrDownSample,
    WmrMasterBooks,
    WmrSlaveBooks,
);
