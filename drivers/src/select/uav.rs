//! The vehicle's backend: the plant's quadrotor over topics, an AscTec
//! Hummingbird on its LL serial port, or a PX4/ArduPilot over MAVLink.

use core::fmt;
use std::net::SocketAddr;

use serde::{Deserialize, Serialize};
use teleop_topics::Node;

use super::{OpenBackendError, dispatch};
use crate::error::{Error, ErrorKind, ErrorType};
use crate::hil::{HilError, HilUavConfig, UavOverTopics};
use crate::lifecycle::{Lifecycle, State};
use crate::traits::{Uav, UavCommand, UavLimits, UavStatus};

#[cfg(feature = "asctec")]
use crate::asctec::{Asctec, AsctecError, Scaling};
#[cfg(feature = "mavlink")]
use crate::mavlink::codec::Autopilot;
#[cfg(feature = "mavlink")]
use crate::mavlink::{Mavlink, MavlinkConfig, MavlinkError};

const DEVICE: &str = "UAV";

/// The autopilot behind a MAVLink link.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MavlinkAutopilot {
    /// PX4 (OFFBOARD mode).
    #[default]
    Px4,
    /// ArduPilot Copter (GUIDED mode, number `guided_mode`).
    Ardupilot,
}

/// Which vehicle a run flies (`kind = "sim"`, `"asctec"` or `"mavlink"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", deny_unknown_fields, rename_all = "snake_case")]
pub enum UavBackend {
    /// The plant's simulated quadrotor, over `uav/cmd` and `uav/truth`.
    Sim(HilUavConfig),
    /// AscTec Hummingbird LL serial (feature `asctec`). Unset scaling
    /// fields are the driver's guesses (`Scaling::default`: 20 N and
    /// 3 rad/s at full stick, 6-13 V).
    Asctec {
        /// Serial device path, e.g. `/dev/ttyUSB0`.
        port: String,
        /// Baud rate (57600, the LL port's usual).
        #[serde(default = "asctec_baud")]
        baud: u32,
        /// `LL_STATUS` poll period, s (0.1).
        #[serde(default = "asctec_poll_period")]
        poll_period: f64,
        /// No `LL_STATUS` answer for this long is an error, s (1).
        #[serde(default = "one_second")]
        silence: f64,
        /// Thrust at full stick, N.
        thrust_full_scale: Option<f64>,
        /// Body rate at full stick, rad/s.
        rate_full_scale: Option<f64>,
        /// Lowest plausible battery voltage, V.
        min_voltage: Option<f64>,
        /// Highest plausible battery voltage, V.
        max_voltage: Option<f64>,
    },
    /// PX4 / ArduPilot over MAVLink on UDP (feature `mavlink`). Unset
    /// fields are the driver's PX4 defaults (`MavlinkConfig::px4`).
    Mavlink {
        /// The vehicle's address (PX4 SITL: `127.0.0.1:14580`).
        address: SocketAddr,
        /// Local address to bind (`0.0.0.0:14550`).
        #[serde(default = "mavlink_bind")]
        bind: SocketAddr,
        /// PX4 or ArduPilot (`px4`).
        #[serde(default)]
        autopilot: MavlinkAutopilot,
        /// ArduPilot's custom mode number for guided control (4 GUIDED,
        /// 20 GUIDED_NOGPS); ignored for PX4.
        guided_mode: Option<u32>,
        /// Vehicle system id (1).
        target_system: Option<u8>,
        /// Autopilot component id (1).
        target_component: Option<u8>,
        /// This ground station's system id (255).
        own_system: Option<u8>,
        /// Thrust at normalised thrust 1, N (a guess: 30 N; calibrate it).
        max_thrust: Option<f64>,
        /// Largest body rate per axis, rad/s (6).
        max_rate: Option<f64>,
        /// Largest setpoint rate, Hz (100, at least 50).
        stream_rate: Option<f64>,
        /// No vehicle heartbeat for this long is an error, s (3).
        silence: Option<f64>,
    },
}

fn asctec_baud() -> u32 {
    57_600
}

fn asctec_poll_period() -> f64 {
    0.1
}

fn one_second() -> f64 {
    1.0
}

fn mavlink_bind() -> SocketAddr {
    SocketAddr::from(([0, 0, 0, 0], 14550))
}

impl Default for UavBackend {
    fn default() -> Self {
        Self::Sim(HilUavConfig::default())
    }
}

impl UavBackend {
    /// The backend's `kind`.
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Sim(_) => "sim",
            Self::Asctec { .. } => "asctec",
            Self::Mavlink { .. } => "mavlink",
        }
    }

    /// Build the vehicle (a `sim` backend opens its topics on `node`).
    pub fn open(&self, node: &Node) -> Result<AnyUav, OpenBackendError> {
        match self {
            Self::Sim(c) => UavOverTopics::new(node, c)
                .map(AnyUav::Sim)
                .map_err(|error| OpenBackendError::Sim {
                    device: DEVICE,
                    error,
                }),
            #[cfg(feature = "asctec")]
            Self::Asctec {
                port,
                baud,
                poll_period,
                silence,
                thrust_full_scale,
                rate_full_scale,
                min_voltage,
                max_voltage,
            } => {
                let config_error = |error| OpenBackendError::Config {
                    device: DEVICE,
                    backend: "asctec",
                    error,
                };
                let check = |field, v| super::positive_opt(field, v).map_err(config_error);
                check("poll_period", Some(*poll_period))?;
                check("silence", Some(*silence))?;
                check("thrust_full_scale", *thrust_full_scale)?;
                check("rate_full_scale", *rate_full_scale)?;
                check("min_voltage", *min_voltage)?;
                check("max_voltage", *max_voltage)?;
                if *baud == 0 {
                    return Err(config_error(teleop_control::ParamError::new(
                        "baud",
                        "must be > 0",
                    )));
                }
                let d = Scaling::default();
                let scaling = Scaling {
                    thrust_full_scale: thrust_full_scale.unwrap_or(d.thrust_full_scale),
                    rate_full_scale: rate_full_scale.unwrap_or(d.rate_full_scale),
                    min_voltage: min_voltage.unwrap_or(d.min_voltage),
                    max_voltage: max_voltage.unwrap_or(d.max_voltage),
                };
                if scaling.min_voltage >= scaling.max_voltage {
                    return Err(config_error(teleop_control::ParamError::new(
                        "min_voltage",
                        "must be below max_voltage",
                    )));
                }
                let driver = Asctec::new(port, scaling, *poll_period, *silence).with_baud(*baud);
                Ok(AnyUav::Asctec(driver))
            }
            #[cfg(feature = "mavlink")]
            Self::Mavlink {
                address,
                bind,
                autopilot,
                guided_mode,
                target_system,
                target_component,
                own_system,
                max_thrust,
                max_rate,
                stream_rate,
                silence,
            } => {
                let config_error = |error| OpenBackendError::Config {
                    device: DEVICE,
                    backend: "mavlink",
                    error,
                };
                let check = |field, v| super::positive_opt(field, v).map_err(config_error);
                check("max_thrust", *max_thrust)?;
                check("max_rate", *max_rate)?;
                check("stream_rate", *stream_rate)?;
                check("silence", *silence)?;
                let mut c = MavlinkConfig::px4(*bind, *address);
                if *autopilot == MavlinkAutopilot::Ardupilot {
                    c.autopilot = Autopilot::ArduPilot {
                        mode: guided_mode.unwrap_or(4),
                    };
                }
                c.target_system = target_system.unwrap_or(c.target_system);
                c.target_component = target_component.unwrap_or(c.target_component);
                c.own_system = own_system.unwrap_or(c.own_system);
                c.max_thrust = max_thrust.unwrap_or(c.max_thrust);
                c.max_rate = max_rate.unwrap_or(c.max_rate);
                c.stream_rate = stream_rate.unwrap_or(c.stream_rate);
                c.silence = silence.unwrap_or(c.silence);
                Ok(AnyUav::Mavlink(Mavlink::new(c)))
            }
            #[cfg(not(feature = "asctec"))]
            Self::Asctec { .. } => Err(OpenBackendError::FeatureMissing {
                device: DEVICE,
                backend: "asctec",
                feature: "asctec",
            }),
            #[cfg(not(feature = "mavlink"))]
            Self::Mavlink { .. } => Err(OpenBackendError::FeatureMissing {
                device: DEVICE,
                backend: "mavlink",
                feature: "mavlink",
            }),
        }
    }
}

/// The vehicle of whichever backend the config chose.
#[derive(Debug)]
#[allow(
    clippy::large_enum_variant,
    reason = "one per device for the whole run, never moved in a loop; a box would add an indirection to every call"
)]
pub enum AnyUav {
    /// The plant's quadrotor over topics.
    Sim(UavOverTopics),
    /// AscTec Hummingbird.
    #[cfg(feature = "asctec")]
    Asctec(Asctec),
    /// PX4 / ArduPilot.
    #[cfg(feature = "mavlink")]
    Mavlink(Mavlink),
}

impl AnyUav {
    /// The backend's `kind`.
    pub fn backend(&self) -> &'static str {
        match self {
            Self::Sim(_) => "sim",
            #[cfg(feature = "asctec")]
            Self::Asctec(_) => "asctec",
            #[cfg(feature = "mavlink")]
            Self::Mavlink(_) => "mavlink",
        }
    }
}

/// The error of [`AnyUav`]: its backend's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AnyUavError {
    /// From the topic-backed quadrotor.
    Sim(HilError),
    /// From the AscTec driver.
    #[cfg(feature = "asctec")]
    Asctec(AsctecError),
    /// From the MAVLink driver.
    #[cfg(feature = "mavlink")]
    Mavlink(MavlinkError),
}

/// Dispatch `$body` (with the inner value bound to `d`) over every variant.
macro_rules! each {
    ($on:expr, $d:ident => $body:expr) => {
        dispatch!(
            $on, $d => $body;
            Sim,
            #[cfg(feature = "asctec")] Asctec,
            #[cfg(feature = "mavlink")] Mavlink,
        )
    };
}

impl fmt::Display for AnyUavError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        each!(self, e => write!(f, "{e}"))
    }
}

impl std::error::Error for AnyUavError {}

impl Error for AnyUavError {
    fn kind(&self) -> ErrorKind {
        each!(self, e => e.kind())
    }
}

impl From<HilError> for AnyUavError {
    fn from(e: HilError) -> Self {
        Self::Sim(e)
    }
}

#[cfg(feature = "asctec")]
impl From<AsctecError> for AnyUavError {
    fn from(e: AsctecError) -> Self {
        Self::Asctec(e)
    }
}

#[cfg(feature = "mavlink")]
impl From<MavlinkError> for AnyUavError {
    fn from(e: MavlinkError) -> Self {
        Self::Mavlink(e)
    }
}

impl ErrorType for AnyUav {
    type Error = AnyUavError;
}

impl Lifecycle for AnyUav {
    fn state(&self) -> State {
        each!(self, d => d.state())
    }
    fn configure(&mut self) -> Result<(), AnyUavError> {
        each!(self, d => Ok(d.configure()?))
    }
    fn activate(&mut self) -> Result<(), AnyUavError> {
        each!(self, d => Ok(d.activate()?))
    }
    fn deactivate(&mut self) -> Result<(), AnyUavError> {
        each!(self, d => Ok(d.deactivate()?))
    }
    fn finalize(&mut self) -> Result<(), AnyUavError> {
        each!(self, d => Ok(d.finalize()?))
    }
}

impl Uav for AnyUav {
    fn limits(&self) -> UavLimits {
        each!(self, d => d.limits())
    }
    fn read(&mut self, time: f64, period: f64) -> Result<UavStatus, AnyUavError> {
        each!(self, d => Ok(d.read(time, period)?))
    }
    fn write(&mut self, time: f64, period: f64, command: &UavCommand) -> Result<(), AnyUavError> {
        each!(self, d => Ok(d.write(time, period, command)?))
    }
    fn emergency_stop(&mut self) -> Result<(), AnyUavError> {
        each!(self, d => Ok(d.emergency_stop()?))
    }
}
