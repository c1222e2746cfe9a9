//! MAVLink as this driver speaks it, alone: the mode numbers of PX4 and
//! ArduCopter ([`Autopilot`], [`Release`]), datagram parsing
//! ([`parse_datagram`]: every CRC-valid message of the common dialect, junk
//! skipped), MAVLink 2 encoding ([`encode`]) and the setpoint message
//! ([`attitude_target`]). Pure: no I/O.

use core::fmt;

use mavlink::dialects::common::{AttitudeTargetTypemask, MavMessage, SET_ATTITUDE_TARGET_DATA};
use mavlink::{MavHeader, MavlinkReader, MavlinkVersion};

use crate::traits::UavCommand;

/// PX4 main mode OFFBOARD.
pub const PX4_MAIN_MODE_OFFBOARD: u32 = 6;
/// ArduCopter mode GUIDED.
pub const ARDUCOPTER_MODE_GUIDED: u32 = 4;
/// PX4 main mode AUTO.
pub const PX4_MAIN_MODE_AUTO: u32 = 4;
/// PX4 AUTO sub mode LOITER (Hold).
pub const PX4_SUB_MODE_AUTO_LOITER: u32 = 3;
/// PX4 AUTO sub mode LAND.
pub const PX4_SUB_MODE_AUTO_LAND: u32 = 6;
/// ArduCopter mode LOITER.
pub const ARDUCOPTER_MODE_LOITER: u32 = 5;
/// ArduCopter mode LAND.
pub const ARDUCOPTER_MODE_LAND: u32 = 9;
/// `MAV_CMD_COMPONENT_ARM_DISARM` param2 that forces a disarm in flight.
pub const FORCE_DISARM_MAGIC: f32 = 21196.0;
/// Largest datagram read, bytes.
pub const MAX_DATAGRAM: usize = 2048;

/// Which autopilot runs on the vehicle (decides the offboard mode).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Autopilot {
    /// PX4: OFFBOARD (main mode 6).
    Px4,
    /// ArduPilot Copter: `mode` (4 = GUIDED, 20 = GUIDED_NOGPS).
    ArduPilot {
        /// The copter custom mode number.
        mode: u32,
    },
}

impl Autopilot {
    /// `(param2, param3)` of `MAV_CMD_DO_SET_MODE` for the offboard mode.
    pub fn set_mode_params(&self) -> (f32, f32) {
        match self {
            Self::Px4 => (PX4_MAIN_MODE_OFFBOARD as f32, 0.0),
            Self::ArduPilot { mode } => (*mode as f32, 0.0),
        }
    }

    /// `(param2, param3)` of `MAV_CMD_DO_SET_MODE` for the mode the
    /// driver hands the vehicle to when it lets go.
    pub fn release_mode_params(&self, release: Release) -> (f32, f32) {
        let (main, sub) = match (self, release) {
            (Self::Px4, Release::Land) => (PX4_MAIN_MODE_AUTO, PX4_SUB_MODE_AUTO_LAND),
            (Self::Px4, Release::Hold) => (PX4_MAIN_MODE_AUTO, PX4_SUB_MODE_AUTO_LOITER),
            (Self::ArduPilot { .. }, Release::Land) => (ARDUCOPTER_MODE_LAND, 0),
            (Self::ArduPilot { .. }, Release::Hold) => (ARDUCOPTER_MODE_LOITER, 0),
        };
        (main as f32, sub as f32)
    }

    /// The heartbeat's `custom_mode` for `MAV_CMD_DO_SET_MODE`'s
    /// `(param2, param3)`: PX4 packs main and sub mode into bytes 2 and 3
    /// (`px4_custom_mode.h`), ArduPilot sends the mode number.
    pub fn custom_mode(&self, param2: f32, param3: f32) -> u32 {
        match self {
            Self::Px4 => ((param2 as u32 & 0xff) << 16) | ((param3 as u32 & 0xff) << 24),
            Self::ArduPilot { .. } => param2 as u32,
        }
    }

    /// Whether the heartbeat's `custom_mode` is the offboard mode.
    pub fn is_offboard(&self, custom_mode: u32) -> bool {
        match self {
            Self::Px4 => (custom_mode >> 16) & 0xff == PX4_MAIN_MODE_OFFBOARD,
            Self::ArduPilot { mode } => custom_mode == *mode,
        }
    }
}

/// The mode the driver asks for when it lets go of the vehicle
/// (`deactivate`, `finalize`, drop).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Release {
    /// Land where it is (PX4 AUTO.LAND, ArduCopter LAND): the simulated
    /// vehicle's failsafe too. Needs no position estimate.
    #[default]
    Land,
    /// Hold position (PX4 AUTO.LOITER, ArduCopter LOITER); needs a
    /// position estimate (motion capture indoors).
    Hold,
}

/// Why a datagram held no usable MAVLink message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParseError {
    /// No CRC-valid MAVLink 1 or 2 frame of the common dialect in it.
    NoMessage,
    /// Larger than [`MAX_DATAGRAM`].
    TooLong,
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::NoMessage => "datagram without a valid MAVLink message",
            Self::TooLong => "datagram too long",
        })
    }
}

/// Decode every valid message in a datagram, calling `on` for each;
/// bytes that are not valid frames are skipped. Returns how many messages
/// were decoded; never panics.
pub fn parse_datagram(
    bytes: &[u8],
    mut on: impl FnMut(MavHeader, MavMessage),
) -> Result<usize, ParseError> {
    if bytes.len() > MAX_DATAGRAM {
        return Err(ParseError::TooLong);
    }
    let mut reader = MavlinkReader::new(bytes);
    let mut n = 0;
    // A frame is at least 8 bytes, so this bounds the loop.
    for _ in 0..=bytes.len() / 8 {
        match reader.read_any_message::<MavMessage>() {
            Ok((h, m)) => {
                n += 1;
                on(h, m);
            }
            Err(mavlink::error::MessageReadError::Io(_)) => break,
            Err(mavlink::error::MessageReadError::Parse(_)) => {}
        }
    }
    if n == 0 {
        Err(ParseError::NoMessage)
    } else {
        Ok(n)
    }
}

/// Encode one MAVLink 2 message (for the driver, fake vehicles and tests).
pub fn encode(header: MavHeader, msg: &MavMessage) -> Vec<u8> {
    let mut out = Vec::with_capacity(64);
    // Writing into a Vec cannot fail.
    let _ = mavlink::write_versioned_msg(&mut out, MavlinkVersion::V2, header, msg);
    out
}

/// The setpoint message for a (validated) command.
pub fn attitude_target(
    target_system: u8,
    target_component: u8,
    time_boot_ms: u32,
    command: &UavCommand,
    max_thrust: f64,
) -> MavMessage {
    let thrust = if max_thrust > 0.0 {
        (command.thrust / max_thrust).clamp(0.0, 1.0)
    } else {
        0.0
    };
    // `..DEFAULT` covers the MAVLink 2 extension fields (`thrust_body`)
    // present when another crate enables `mav2-message-extensions`.
    #[allow(clippy::needless_update)]
    MavMessage::SET_ATTITUDE_TARGET(SET_ATTITUDE_TARGET_DATA {
        time_boot_ms,
        q: [1.0, 0.0, 0.0, 0.0],
        body_roll_rate: command.body_rates.x as f32,
        body_pitch_rate: command.body_rates.y as f32,
        body_yaw_rate: command.body_rates.z as f32,
        thrust: thrust as f32,
        target_system,
        target_component,
        type_mask: AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE,
        ..SET_ATTITUDE_TARGET_DATA::DEFAULT
    })
}

#[cfg(test)]
pub(in crate::mavlink) mod tests {
    use super::*;
    use crate::testutil::SplitMix;
    use mavlink::dialects::common::{
        HEARTBEAT_DATA, MavAutopilot, MavModeFlag, MavState, MavSysStatusSensor, MavType,
        SYS_STATUS_DATA,
    };
    use nalgebra::Vector3;

    fn hdr(sys: u8, seq: u8) -> MavHeader {
        MavHeader {
            system_id: u32::from(sys),
            component_id: 1,
            sequence: seq,
        }
    }

    fn heartbeat(armed: bool, custom_mode: u32, state: MavState) -> MavMessage {
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode,
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
            base_mode: if armed {
                MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED
                    | MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            } else {
                MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            },
            system_status: state,
            mavlink_version: 3,
        })
    }

    /// A `SYS_STATUS` reporting `mv` millivolts.
    pub(in crate::mavlink) fn sys_status(mv: u16) -> MavMessage {
        MavMessage::SYS_STATUS(SYS_STATUS_DATA {
            onboard_control_sensors_present: MavSysStatusSensor::empty(),
            onboard_control_sensors_enabled: MavSysStatusSensor::empty(),
            onboard_control_sensors_health: MavSysStatusSensor::empty(),
            voltage_battery: mv,
            battery_remaining: -1,
            ..SYS_STATUS_DATA::DEFAULT
        })
    }

    #[test]
    fn round_trip_and_setpoint_fields() {
        let cmd = UavCommand {
            thrust: 15.0,
            body_rates: Vector3::new(0.5, -0.25, 1.0),
            ..UavCommand::default()
        };
        let msg = attitude_target(1, 1, 1234, &cmd, 30.0);
        let bytes = encode(hdr(255, 7), &msg);
        let mut got = Vec::new();
        assert_eq!(parse_datagram(&bytes, |h, m| got.push((h, m))), Ok(1));
        assert_eq!(got[0].0.sequence, 7);
        let MavMessage::SET_ATTITUDE_TARGET(s) = &got[0].1 else {
            panic!("{:?}", got[0].1)
        };
        assert_eq!(s.type_mask.bits(), 128);
        assert_eq!((s.thrust, s.time_boot_ms), (0.5, 1234));
        assert_eq!(
            (s.body_roll_rate, s.body_pitch_rate, s.body_yaw_rate),
            (0.5, -0.25, 1.0)
        );
        // Two messages in one datagram, garbage between them.
        let mut two = bytes.clone();
        two.extend_from_slice(b"\xfd\x00junk");
        two.extend_from_slice(&encode(hdr(1, 0), &sys_status(12_000)));
        assert_eq!(parse_datagram(&two, |_, _| {}), Ok(2));
        assert_eq!(
            parse_datagram(b"hello", |_, _| {}),
            Err(ParseError::NoMessage)
        );
        let mut bad = bytes;
        let last = bad.len() - 1;
        bad[last] ^= 0xff; // CRC broken
        assert_eq!(parse_datagram(&bad, |_, _| {}), Err(ParseError::NoMessage));
        assert!(Autopilot::Px4.is_offboard(6 << 16));
        assert!(!Autopilot::Px4.is_offboard(3 << 16));
    }

    #[test]
    fn parser_never_panics_on_random_bytes() {
        let mut rng = SplitMix(0x4d41_564c);
        let good = encode(
            hdr(1, 3),
            &heartbeat(true, 6 << 16, MavState::MAV_STATE_ACTIVE),
        );
        for _ in 0..4000 {
            let len = rng.below(300) as usize;
            let mut bytes = rng.bytes(len, b"\xfd\xfe\x00\x01\x09");
            match rng.below(3) {
                0 => bytes.extend_from_slice(&good),
                1 => {
                    let mut m = good.clone();
                    let i = rng.below(m.len() as u64) as usize;
                    m[i] ^= (rng.next_u64() as u8) | 1;
                    bytes.extend_from_slice(&m);
                }
                _ => {}
            }
            let _ = parse_datagram(&bytes, |_, _| {});
        }
    }
}
