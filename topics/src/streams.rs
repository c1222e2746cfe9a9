//! Every stream of a run (`docs/architecture.md`) with its settings and the
//! reason for them.
//!
//! All streams use safe overflow: no real-time publisher ever blocks on a
//! slow reader, and a reader detects what it lost from the sequence
//! numbers. Subscriber buffers are sized for the slowest reader's period;
//! streams whose old samples must never be acted on (commands, link
//! packets, mocap frames) have no history, so a process that (re)joins
//! starts from fresh data.

use crate::core_frame::CoreFrame;
use crate::diag::LoopDiag;
use crate::flight_inputs::FlightInputs;
use crate::frame::WireFrame;
use crate::haptic::{HapticForce, HapticState};
use crate::link::{DownSample, UpSample};
use crate::master::MasterState;
use crate::master_inputs::MasterInputs;
use crate::topic::{Settings, Topic};
use crate::uav::{MocapSample, UavCommandSample, UavEstimateSample, UavTruth};
use crate::vp::VpState;
use crate::vp_inputs::VpInputs;
use crate::wmr::{
    WmrCommandSample, WmrDownSample, WmrMasterBooks, WmrOdometry, WmrSlaveBooks, WmrSonarSample,
    WmrTruth, WmrUpSample,
};

/// A 1 kHz state stream read newest-only by a loop and the recorder: a
/// late joiner gets the newest sample at once.
const STATE: Settings = Settings {
    history: 1,
    buffer: 4,
    safe_overflow: true,
    max_publishers: 1,
    max_subscribers: 4,
};

/// A command stream: newest-only, no history (a restarted device must not
/// act on a command from before its restart).
const COMMAND: Settings = Settings {
    history: 0,
    buffer: 4,
    safe_overflow: true,
    max_publishers: 1,
    max_subscribers: 4,
};

/// A link stream: every packet matters to the link model (delay, loss,
/// reordering are per packet), so the buffer holds 64 packets (320 ms at
/// the default 5 ms send period) between two reads; no history (a stale
/// packet is refused by PSPM's sequence gate anyway).
const PACKETS: Settings = Settings {
    history: 0,
    buffer: 64,
    safe_overflow: true,
    max_publishers: 1,
    max_subscribers: 4,
};

/// `haptic/state`: plant (or device driver) → master, 1 kHz.
pub const HAPTIC_STATE: Topic<HapticState> = Topic::new("haptic/state", STATE);
/// `haptic/force`: master → plant, 1 kHz.
pub const HAPTIC_FORCE: Topic<HapticForce> = Topic::new("haptic/force", COMMAND);
/// A 1 kHz stream the recorder must see whole (replay refuses gaps): it
/// drains at about 100 Hz, or every 200 ms when idle, so the buffer holds
/// 512 samples (0.5 s); the history gives a recorder that subscribes just
/// after the first ticks those samples too.
const REPLAYED: Settings = Settings {
    history: 64,
    buffer: 512,
    safe_overflow: true,
    max_publishers: 1,
    max_subscribers: 2,
};

/// A 50-100 Hz stream the recorder must see whole (replay refuses gaps):
/// 64 samples are 0.64 s at 100 Hz, three of the recorder's idle waits.
/// Kept small: the publisher's shared-memory segment (a file under
/// `/dev/shm`, so also under `RLIMIT_FSIZE`) grows with buffer × sample
/// size, and a `flight/inputs` sample is 1 kB.
const REPLAYED_SLOW: Settings = Settings {
    history: 16,
    buffer: 64,
    ..REPLAYED
};

/// `master/state`: master → recorder, 1 kHz, every sample (replay
/// compares each one).
pub const MASTER_STATE: Topic<MasterState> = Topic::new("master/state", REPLAYED);
/// `master/inputs`: what each master tick read (clock, device reading,
/// feedback packets) → recorder, 1 kHz, every sample (replay feeds them).
pub const MASTER_INPUTS: Topic<MasterInputs> = Topic::new("master/inputs", REPLAYED);
/// `master/to_slave`: the master's packets as sent, before the network.
pub const MASTER_TO_SLAVE: Topic<UpSample> = Topic::new("master/to_slave", PACKETS);
/// `slave/to_master`: the slave's packets as sent, before the network.
pub const SLAVE_TO_MASTER: Topic<DownSample> = Topic::new("slave/to_master", PACKETS);
/// `master/from_slave`: the feedback packets the network delivered to the
/// master (the link relay publishes them, undecoded, at their arrival).
pub const MASTER_FROM_SLAVE: Topic<WireFrame> = Topic::new("master/from_slave", PACKETS);
/// `slave/from_master`: the `q(k)` packets the network delivered to the
/// slave.
pub const SLAVE_FROM_MASTER: Topic<WireFrame> = Topic::new("slave/from_master", PACKETS);
/// `uav/mocap`: motion capture → flight stack, 100 Hz, read at 50 Hz, so
/// the buffer holds several frames and every one reaches the estimator.
pub const UAV_MOCAP: Topic<MocapSample> = Topic::new(
    "uav/mocap",
    Settings {
        buffer: 16,
        ..COMMAND
    },
);
/// `uav/cmd`: flight stack → vehicle, 50 Hz.
pub const UAV_CMD: Topic<UavCommandSample> = Topic::new("uav/cmd", COMMAND);
/// `uav/estimate`: flight stack → virtual environment, 50 Hz.
pub const UAV_ESTIMATE: Topic<UavEstimateSample> = Topic::new("uav/estimate", STATE);
/// `uav/truth`: the simulated vehicle's true state → recorder, 1 kHz.
pub const UAV_TRUTH: Topic<UavTruth> = Topic::new("uav/truth", STATE);
/// `vp/state`: virtual environment → flight stack and recorder, 100 Hz.
pub const VP_STATE: Topic<VpState> = Topic::new("vp/state", STATE);
/// `vp/inputs`: what each virtual-environment tick read (clock, estimate,
/// `q(k)` packets) → recorder, 100 Hz, every sample (replay feeds them).
pub const VP_INPUTS: Topic<VpInputs> = Topic::new("vp/inputs", REPLAYED_SLOW);
/// `flight/inputs`: what each flight tick read (clock, motion-capture
/// frames, desired trajectory) → recorder, 50 Hz, every sample (replay
/// feeds them).
pub const FLIGHT_INPUTS: Topic<FlightInputs> = Topic::new("flight/inputs", REPLAYED_SLOW);
/// `core/wmr_master`: every tick of the WMR master's core (time, inputs,
/// outputs) → recorder, 1 kHz, every sample (replay feeds them to a fresh
/// core).
pub const CORE_WMR_MASTER: Topic<CoreFrame> = Topic::new("core/wmr_master", REPLAYED);
/// `core/wmr_slave`: every tick of the WMR slave's core → recorder, 500 Hz.
pub const CORE_WMR_SLAVE: Topic<CoreFrame> = Topic::new("core/wmr_slave", REPLAYED);
/// `core/haptic_master`: every tick of the UAV teleoperation's haptic
/// master core → recorder, 1 kHz.
pub const CORE_HAPTIC_MASTER: Topic<CoreFrame> = Topic::new("core/haptic_master", REPLAYED);
/// `core/virtual_environment`: every tick of the virtual-environment core
/// → recorder, 100 Hz.
pub const CORE_VIRTUAL_ENVIRONMENT: Topic<CoreFrame> =
    Topic::new("core/virtual_environment", REPLAYED_SLOW);
/// `core/flight`: every tick of the flight core → recorder, 50 Hz.
pub const CORE_FLIGHT: Topic<CoreFrame> = Topic::new("core/flight", REPLAYED_SLOW);
/// `diag/loops`: every loop's deadline statistics, about 1 Hz each; one
/// publisher per loop.
pub const DIAG_LOOPS: Topic<LoopDiag> = Topic::new(
    "diag/loops",
    Settings {
        history: 0,
        buffer: 32,
        safe_overflow: true,
        max_publishers: 8,
        max_subscribers: 4,
    },
);

/// `wmr/odometry`: plant (or the robot's driver) → WMR slave, 500 Hz,
/// newest only.
pub const WMR_ODOMETRY: Topic<WmrOdometry> = Topic::new("wmr/odometry", STATE);
/// `wmr/cmd`: WMR slave → base, 500 Hz, no history (a restarted base
/// never acts on an old command).
pub const WMR_CMD: Topic<WmrCommandSample> = Topic::new("wmr/cmd", COMMAND);
/// `wmr/sonar`: the sonar ring → WMR slave at the sensors' rate (20 Hz);
/// every reading reaches the slave (a buffer of 8 is 0.4 s), none from
/// before a restart.
pub const WMR_SONAR: Topic<WmrSonarSample> = Topic::new(
    "wmr/sonar",
    Settings {
        buffer: 8,
        ..COMMAND
    },
);
/// `wmr/truth`: the plant's ground truth → recorder, 1 kHz, every sample
/// (the recorder pairs each master book with the step it read).
pub const WMR_TRUTH: Topic<WmrTruth> = Topic::new("wmr/truth", REPLAYED);
/// `wmr/to_slave`: the WMR master's packets as sent, before the network.
pub const WMR_TO_SLAVE: Topic<WmrUpSample> = Topic::new("wmr/to_slave", PACKETS);
/// `wmr/to_master`: the WMR slave's packets as sent, before the network.
pub const WMR_TO_MASTER: Topic<WmrDownSample> = Topic::new("wmr/to_master", PACKETS);
/// `wmr/master`: the WMR master's books → recorder, 1 kHz, every sample.
pub const WMR_MASTER: Topic<WmrMasterBooks> = Topic::new("wmr/master", REPLAYED);
/// `wmr/slave`: the WMR slave's books → recorder, 500 Hz, every sample.
pub const WMR_SLAVE: Topic<WmrSlaveBooks> = Topic::new("wmr/slave", REPLAYED);
