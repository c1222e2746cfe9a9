//! Pioneer 3-DX over the ARCOS / P2OS client protocol on a serial port
//! (feature `pioneer`).
//!
//! Sources: the public client implementations of the protocol, the
//! Player/ROS `p2os` driver (packet, SIP and handshake code, the P3-DX
//! robot parameters) and ARIA / AriaCoda (`ArRobotPacket` checksum,
//! `ArRobot::processMotorPacket` for the SIP layout including the fields
//! newer ARCOS appends, `params/p3dx-sh.p` for the conversion factors and
//! the sonar ring geometry). The ARCOS manual itself was not available
//! here. Nothing of that code is copied; [`codec`] is written from the
//! layout.
//!
//! - [`codec`]: packet framing and checksum, client commands, the `SYNC2`
//!   identification, the standard SIP, the wrapping position and heading
//!   counters. Pure, allocation-free, tested on its own.
//! - [`Pioneer`]: the driver. It implements [`MobileBase`] in kinematic
//!   mode (ν m/s, ω rad/s, sent as `VEL` mm/s and `RVEL` degrees/s) and
//!   [`RangeFinder`] over the SIP sonar ring (three sensors, each the
//!   nearest of a configured set of ring sonars). One object, one
//!   lifecycle: both traits share the port and the SIP stream.
//!
//! [`MobileBase`]: crate::MobileBase
//! [`RangeFinder`]: crate::RangeFinder

pub mod codec;
mod driver;

#[cfg(test)]
pub(crate) mod fake;

pub use driver::{
    ARCOS_WATCHDOG, ConfigError, Counters, DeviceName, MAX_NU, MAX_OMEGA, Pioneer, PioneerConfig,
    PioneerError, SENSORS,
};
