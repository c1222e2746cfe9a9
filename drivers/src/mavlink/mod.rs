//! PX4 / ArduPilot through MAVLink (common dialect) over UDP (feature
//! `mavlink`).
//!
//! Messages and constants are those of the MAVLink common dialect as the
//! `mavlink` crate (0.21) generates them:
//!
//! - `HEARTBEAT` (id 0) sent by this ground station once a second
//!   (`MAV_TYPE_GCS`, `MAV_AUTOPILOT_INVALID`), and read from the vehicle:
//!   armed = `base_mode & MAV_MODE_FLAG_SAFETY_ARMED` (128), flying =
//!   `system_status == MAV_STATE_ACTIVE` (4), mode = `custom_mode`.
//! - `SYS_STATUS` (id 1): `voltage_battery` in mV (`u16::MAX` = unknown).
//! - Mode request: `COMMAND_LONG` `MAV_CMD_DO_SET_MODE` (176) with param1 =
//!   `MAV_MODE_FLAG_CUSTOM_MODE_ENABLED` (1) and the autopilot's custom mode:
//!   PX4 OFFBOARD is main mode 6 (`custom_mode = 6 << 16` in its
//!   heartbeat), ArduCopter GUIDED is mode 4 (GUIDED_NOGPS 20 can be
//!   chosen with [`codec::Autopilot::ArduPilot`]'s `mode`).
//! - Setpoints: `SET_ATTITUDE_TARGET` (id 82) with `type_mask =
//!   ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE` (128): body rates (rad/s,
//!   body FRD, the same NED/FRD convention as the simulator's quadrotor)
//!   and `thrust` normalised to `0..=1` as `thrust_N / max_thrust`
//!   ([`MavlinkConfig::max_thrust`], the thrust at full throttle, to be
//!   identified for the vehicle).
//! - E-stop: `MAV_CMD_COMPONENT_ARM_DISARM` (400) with param1 = 0 and
//!   param2 = 21196 (force disarm, also in flight), after a zero-thrust
//!   setpoint.
//!
//! - Let go: `MAV_CMD_DO_SET_MODE` to the [`Release`](codec::Release) mode (PX4 AUTO.LAND,
//!   main mode 4 sub mode 6, or AUTO.LOITER, sub mode 3; ArduCopter LAND 9
//!   or LOITER 5).
//! - `EXTENDED_SYS_STATE` (id 245): `landed_state`, which decides
//!   *flying* when the vehicle sends it (PX4's `MAV_STATE_ACTIVE` only
//!   means armed).
//!
//! Streaming: `write` sends a setpoint when at least `1 / stream_rate` s of
//! simulated/loop time have passed since the last one (default 100 Hz), so
//! a loop calling `write` at 50 Hz or more streams at ≥ 50 Hz. The mode
//! request goes out from `write`, after a setpoint (PX4 engages OFFBOARD
//! only with a setpoint stream already arriving), and is repeated once a
//! second of writes until the heartbeat shows the mode.
//!
//! # Silence
//!
//! What the driver sends, and when: `read` sends the ground station's
//! 1 Hz `HEARTBEAT` and nothing else; `write` sends the setpoints and the
//! mode request, only while active; the lifecycle calls send what they
//! document. No thread, no timer: a caller that stops calling `write`
//! stops the setpoint stream at once; the last setpoint is never repeated
//! for it.
//!
//! What the vehicle does then:
//! - PX4: OFFBOARD needs its offboard signal, lost when the newest
//!   setpoint is older than `COM_OF_LOSS_T` (default 1 s; PX4
//!   `src/modules/commander/HealthAndArmingChecks/checks/offboardCheck.cpp`).
//!   It then switches to the mode of `COM_OBL_RC_ACT` at once, without
//!   the `COM_FAIL_ACT_T` hold (`failsafe/failsafe.cpp`
//!   `checkModeFallback`, user takeover *Always*); the default is
//!   0 = Position mode, which needs a pilot on the sticks. Set
//!   `COM_OBL_RC_ACT = 4` (Land) unless a safety pilot flies the fallback,
//!   and `COM_OF_LOSS_T` no longer than the flight loop's own silence
//!   budget (PX4 `commander_params.yaml`; the docs' "> 2 Hz" stream is the
//!   same rule at `COM_OF_LOSS_T = 0.5 s`). The GCS heartbeat is a
//!   separate failsafe (`NAV_DLL_ACT`, `COM_DL_LOSS_T`, default disabled).
//! - ArduCopter: in GUIDED / GUIDED_NOGPS an attitude or rate target older
//!   than `GUID_TIMEOUT` (default 3 s, range 0.1-5) makes it level, stop
//!   rotating and hold altitude, still in GUIDED (`ArduCopter/mode_guided.cpp`
//!   `angle_control_run`, `Parameters.cpp`); it does not land by itself.
//!   Set `GUID_TIMEOUT` to the loop's silence budget (e.g. 0.5 s); a dead
//!   loop also stops the GCS heartbeat, for the GCS failsafe
//!   (`FS_GCS_ENABLE`) to land it.
//!
//! The driver's side: once the heartbeat has shown the offboard/guided
//! mode while active, another mode means the vehicle (or its pilot) took
//! over: the driver latches it ([`MavlinkError::ModeLost`],
//! [`Mavlink::offboard_lost`]), refuses every `write` (nothing sent) and
//! never asks for the mode again until `deactivate` and a deliberate
//! `activate`. `deactivate`, `finalize` and dropping an active driver send
//! no setpoint; if the vehicle last reported the offboard/guided mode they
//! ask for the [`Release`](codec::Release) mode (default Land) at once rather than leaving
//! it to fly the last setpoint until its timeout. Only the e-stop sends
//! zero thrust (and a forced disarm).
//!
//! Not tried on a vehicle: PX4's and ArduPilot's acceptance of the mode
//! request sequence, the thrust normalisation (ArduPilot's hover-thrust
//! interpretation differs), and arming (left to the operator;
//! [`Mavlink::request_arm`] exists).
//!
//! - [`codec`]: the mode numbers, datagram parsing, encoding and the
//!   setpoint message. Pure, tested on its own.
//! - [`Mavlink`]: the driver behind [`Uav`](crate::Uav), its
//!   [`MavlinkConfig`], [`MavlinkError`] and [`VehicleHeartbeat`].

pub mod codec;
mod driver;

#[cfg(test)]
mod fake;

pub use driver::{Mavlink, MavlinkConfig, MavlinkError, VehicleHeartbeat};
