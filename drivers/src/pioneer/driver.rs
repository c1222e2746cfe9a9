//! The Pioneer driver: handshake, keep-alive, commands, odometry and sonar
//! from the SIP stream, on top of [`super::codec`].
//!
//! Connection (driven by the caller's cycles, never by the wall clock):
//! `configure` opens the port and sends `SYNC0`; each `read` then takes
//! the robot's answers: `SYNC0` and `SYNC1` echoed, `SYNC2` answered with
//! the robot's name, class and subclass; the driver sends `OPEN` and
//! `SONAR` (on or off) and SIPs start, one per SIP cycle (100 ms on a
//! P3-DX). An unanswered step restarts from `SYNC0` every `sync_retry`
//! seconds; no connection within `connect_timeout` is
//! [`PioneerError::NoSync`] (a timeout naming the device). A packet that
//! is not the expected answer (a robot still open from a previous client
//! streaming SIPs) is answered once with `CLOSE`, then the handshake
//! starts again. `activate` needs a SIP and sends `ENABLE 1` (motors on)
//! and zero velocities; `deactivate` sends `VEL 0`, `RVEL 0`, `ENABLE 0`;
//! `finalize` does the same if the link was open, then `CLOSE`.
//!
//! Commands: `write` refuses (sends nothing) when not active, a
//! non-finite value, a `Dynamic` command, or |ν| > `max_nu`, |ω| >
//! `max_omega` (refused, not clamped: the caller's controller must know
//! the base did not take its command). An accepted command becomes the
//! target `VEL` (ν rounded to 1 mm/s) and `RVEL` (ω rounded to 1°/s: the
//! protocol's resolution). The target pair is sent when it changes, at
//! most every `command_period`, and again every `keepalive` if unchanged;
//! an inactive but open link sends `PULSE` every `keepalive`. Both happen
//! from `read` and from `write`, so either alone keeps ARCOS's watchdog
//! (about 2 s without a client packet stops the motors) from tripping.
//! Writes queue the bytes without waiting for them to drain (at 9600
//! baud a command pair takes 17 ms on the wire).
//!
//! Readings: odometry from the SIP's 15-bit x, y counters (wrapping at
//! 0x8000, unwrapped the short way), the heading in 4096ths of a turn
//! (unwrapped: φ is continuous, starting at the robot's reported heading),
//! ν the mean of the wheel velocities, ω the robot's own `rotvel` field
//! when the SIP has it, else (right − left) / 2 × `diff_conv`. A SIP whose
//! position moved more than `max_step`, or whose wheel speed or turn rate
//! is beyond the plausibility limits, is refused (an error for that
//! cycle; the counters move on, the step is not added). A sonar reading
//! of `sonar_max` or more is "no echo" (range = `sonar_max`); below
//! `sonar_min`, or from a sonar number the ring does not have, it is
//! refused. A reading carries the caller's `time` of the cycle it arrived
//! in. No valid SIP for `silence` seconds is [`PioneerError::Silent`],
//! naming the device.

use core::fmt;
use std::f64::consts::PI;
use std::io::{self, Write};

use serialport::SerialPort;

use super::codec::{
    self, ANGLE_UNITS, Command, FrameError, Framer, MAX_SONARS, Packet, RobotId, Sip, SipError,
    command,
};
use crate::error::{Error, ErrorKind, ErrorType};
use crate::lifecycle::{Lifecycle, LifecycleState, State, TransitionError};
use crate::serial::{self, LinkError, OpenError};
use crate::traits::{
    BaseCommand, BaseMode, MobileBase, Odometry, RangeFinder, RangeLimits, RangeSample,
};
use crate::validate::{self, Invalid, Monotonic};

/// Range sensors exposed: in `teleop_sim`'s order, right (−30°), front,
/// left (+30°).
pub const SENSORS: usize = 3;
/// ARCOS's default communication watchdog, s: no client packet for this
/// long stops the robot.
pub const ARCOS_WATCHDOG: f64 = 2.0;
/// The P3-DX's absolute translational limit (`MaxVelocity` 2200 mm/s), m/s.
pub const MAX_NU: f64 = 2.2;
/// The P3-DX's absolute rotational limit (`MaxRVelocity` 500°/s), rad/s.
pub const MAX_OMEGA: f64 = 500.0 * PI / 180.0;

/// The driver's settings. [`PioneerConfig::default`] is a P3-DX with
/// ARCOS (`p3dx-sh` conversion factors) at 9600 baud.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PioneerConfig {
    /// Serial baud rate (ARCOS's default host port rate is 9600).
    pub baud: u32,
    /// No valid SIP for this long is [`PioneerError::Silent`], s (default
    /// 0.3: three 100 ms SIP cycles).
    pub silence: f64,
    /// No completed handshake this long after the first read is
    /// [`PioneerError::NoSync`], s (default 2).
    pub connect_timeout: f64,
    /// An unanswered handshake restarts from `SYNC0` after this long, s
    /// (default 0.2).
    pub sync_retry: f64,
    /// Longest gap between two packets to the robot once open, s (default
    /// 0.5; must be below [`ARCOS_WATCHDOG`]).
    pub keepalive: f64,
    /// Shortest gap between two changed velocity commands, s (default 0.1,
    /// one SIP cycle).
    pub command_period: f64,
    /// Largest |ν| accepted, m/s (default 0.75, at most [`MAX_NU`]).
    pub max_nu: f64,
    /// Largest |ω| accepted, rad/s (default 100°/s, at most [`MAX_OMEGA`]).
    pub max_omega: f64,
    /// mm per SIP position unit (`DistConvFactor`, 1 on a P3-DX with ARCOS).
    pub dist_conv: f64,
    /// mm/s per SIP wheel-velocity unit (`VelConvFactor`, 1).
    pub vel_conv: f64,
    /// rad/s per mm/s of (right − left) / 2 (`DiffConvFactor`, 0.0056),
    /// used when the SIP has no `rotvel` field.
    pub diff_conv: f64,
    /// mm per sonar unit (`RangeConvFactor`, 1).
    pub range_conv: f64,
    /// Sonars on the ring (16 on a P3-DX: 0-7 front, 8-15 rear).
    pub sonar_count: u8,
    /// Power the sonar ring (`SONAR 1`) after `OPEN`; `false` sends
    /// `SONAR 0`.
    pub sonar: bool,
    /// For each sensor ([`SENSORS`] order: right, front, left) a bit mask
    /// of the ring sonars it reads (the nearest of them). Default: right
    /// = sonar 5 (−30°), front = sonars 3 and 4 (±10°; the P3-DX has no
    /// 0° sonar), left = sonar 2 (+30°).
    pub sensors: [u32; SENSORS],
    /// Closest sonar reading accepted, m (default 0.1).
    pub sonar_min: f64,
    /// Sonar readings of this or more mean "no echo", m (default 5).
    pub sonar_max: f64,
    /// Largest plausible wheel speed in a SIP, m/s (default 2.5).
    pub max_wheel_speed: f64,
    /// Largest plausible turn rate in a SIP, rad/s (default 10).
    pub max_turn_rate: f64,
    /// Largest plausible position change between two SIPs, m (default 1).
    pub max_step: f64,
}

impl Default for PioneerConfig {
    fn default() -> Self {
        Self {
            baud: 9600,
            silence: 0.3,
            connect_timeout: 2.0,
            sync_retry: 0.2,
            keepalive: 0.5,
            command_period: 0.1,
            max_nu: 0.75,
            max_omega: 100f64.to_radians(),
            dist_conv: 1.0,
            vel_conv: 1.0,
            diff_conv: 0.0056,
            range_conv: 1.0,
            sonar_count: 16,
            sonar: true,
            sensors: [1 << 5, (1 << 3) | (1 << 4), 1 << 2],
            sonar_min: 0.1,
            sonar_max: 5.0,
            max_wheel_speed: 2.5,
            max_turn_rate: 10.0,
            max_step: 1.0,
        }
    }
}

/// A setting out of range: which one, and why.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConfigError {
    /// The field's name.
    pub field: &'static str,
    /// What it must be.
    pub reason: &'static str,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "pioneer.{} {}", self.field, self.reason)
    }
}

impl PioneerConfig {
    /// `Ok` if every setting is usable; else the first bad one, named.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let bad = |field, reason| Err(ConfigError { field, reason });
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if self.baud == 0 {
            return bad("baud", "must be positive");
        }
        for (field, v) in [
            ("silence", self.silence),
            ("connect_timeout", self.connect_timeout),
            ("sync_retry", self.sync_retry),
            ("command_period", self.command_period),
            ("dist_conv", self.dist_conv),
            ("vel_conv", self.vel_conv),
            ("diff_conv", self.diff_conv),
            ("range_conv", self.range_conv),
            ("max_wheel_speed", self.max_wheel_speed),
            ("max_turn_rate", self.max_turn_rate),
            ("max_step", self.max_step),
        ] {
            if !positive(v) {
                return bad(field, "must be finite and positive");
            }
        }
        if !positive(self.keepalive) || self.keepalive >= ARCOS_WATCHDOG {
            return bad(
                "keepalive",
                "must be positive and below the 2 s ARCOS watchdog",
            );
        }
        if !positive(self.max_nu) || self.max_nu > MAX_NU {
            return bad("max_nu", "must be positive and at most 2.2 m/s");
        }
        if !positive(self.max_omega) || self.max_omega > MAX_OMEGA {
            return bad("max_omega", "must be positive and at most 500 deg/s");
        }
        if self.sonar_count == 0 || usize::from(self.sonar_count) > MAX_SONARS {
            return bad("sonar_count", "must be 1..=32");
        }
        let ring = if self.sonar_count >= 32 {
            u32::MAX
        } else {
            (1u32 << self.sonar_count) - 1
        };
        if self.sensors.iter().any(|&m| m == 0 || m & !ring != 0) {
            return bad(
                "sensors",
                "each mask must name at least one sonar, all below sonar_count",
            );
        }
        if !(self.sonar_min.is_finite() && self.sonar_min >= 0.0) {
            return bad("sonar_min", "must be finite and not negative");
        }
        if !(self.sonar_max.is_finite() && self.sonar_max > self.sonar_min) {
            return bad("sonar_max", "must be finite and above sonar_min");
        }
        Ok(())
    }
}

/// The device's name in errors: its path, at most 64 bytes (a longer one
/// keeps its end, after `...`). `Copy`, so errors stay `Copy`.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct DeviceName {
    len: u8,
    bytes: [u8; 64],
}

impl DeviceName {
    /// Room for the name, bytes.
    pub const CAPACITY: usize = 64;

    /// The name of `path`.
    pub fn new(path: &str) -> Self {
        let mut bytes = [0u8; Self::CAPACITY];
        let len = if path.len() <= Self::CAPACITY {
            bytes[..path.len()].copy_from_slice(path.as_bytes());
            path.len()
        } else {
            let mut start = path.len() - (Self::CAPACITY - 3);
            while !path.is_char_boundary(start) {
                start += 1;
            }
            let tail = &path.as_bytes()[start..];
            bytes[..3].copy_from_slice(b"...");
            bytes[3..3 + tail.len()].copy_from_slice(tail);
            3 + tail.len()
        };
        Self {
            len: len as u8,
            bytes,
        }
    }

    /// The name as text.
    pub fn as_str(&self) -> &str {
        core::str::from_utf8(&self.bytes[..usize::from(self.len)]).unwrap_or("?")
    }
}

impl fmt::Debug for DeviceName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:?}", self.as_str())
    }
}

impl fmt::Display for DeviceName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// What a Pioneer operation can fail with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PioneerError {
    /// A setting is out of range.
    Config(ConfigError),
    /// The serial port could not be opened.
    Open {
        /// The device.
        device: DeviceName,
        /// Why.
        error: OpenError,
    },
    /// The port failed while reading or writing.
    Link {
        /// The device.
        device: DeviceName,
        /// Why.
        error: LinkError,
    },
    /// The handshake did not complete within `connect_timeout`.
    NoSync {
        /// The device.
        device: DeviceName,
        /// The SYNC step waited for (0, 1, 2).
        step: u8,
    },
    /// The handshake is under way, or no SIP has arrived yet.
    Connecting {
        /// The device.
        device: DeviceName,
    },
    /// No valid SIP within `silence`.
    Silent {
        /// The device.
        device: DeviceName,
    },
    /// Bytes that did not frame as a packet (the only news of the cycle).
    Frame(FrameError),
    /// A packet of SIP type that is not a valid SIP.
    Sip(SipError),
    /// A sonar reading from a sonar number the ring does not have.
    SonarNumber(u8),
    /// A `Dynamic` command to this kinematic base.
    WrongMode,
    /// A command out of range or not finite, an implausible reading, or
    /// bad cycle arguments.
    Invalid(Invalid),
    /// Commanded while not active, or read while not configured.
    NotActive(State),
    /// A lifecycle transition not allowed from the current state.
    Transition(TransitionError),
}

impl fmt::Display for PioneerError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("Pioneer (ARCOS)")?;
        match self {
            Self::Open { device, error } => write!(f, " {device}: {error}"),
            Self::Link { device, error } => write!(f, " {device}: {error}"),
            Self::NoSync { device, step } => write!(
                f,
                " {device}: no answer to SYNC{step} within the connect timeout (robot off, wrong port or baud?)"
            ),
            Self::Connecting { device } => {
                write!(
                    f,
                    " {device}: not connected yet (handshake under way, no SIP yet)"
                )
            }
            Self::Silent { device } => write!(
                f,
                " {device}: no SIP within the silence timeout (robot off or link lost?)"
            ),
            Self::Config(e) => write!(f, ": {e}"),
            Self::Frame(e) => write!(f, ": {e}"),
            Self::Sip(e) => write!(f, ": {e}"),
            Self::SonarNumber(n) => write!(f, ": reading from sonar {n}, beyond the ring"),
            Self::WrongMode => f.write_str(": a Dynamic command to a kinematic base"),
            Self::Invalid(e) => write!(f, ": {e}"),
            Self::NotActive(s) => write!(f, ": not allowed in state {s:?}"),
            Self::Transition(e) => write!(f, ": {e}"),
        }
    }
}

impl std::error::Error for PioneerError {}

impl Error for PioneerError {
    fn kind(&self) -> ErrorKind {
        match self {
            Self::Config(_) => ErrorKind::Other,
            Self::Open { error, .. } => error.kind(),
            Self::Link { error, .. } => error.kind(),
            Self::NoSync { .. } | Self::Silent { .. } => ErrorKind::Timeout,
            Self::Connecting { .. } => ErrorKind::Disconnected,
            Self::Frame(_) | Self::Sip(_) | Self::SonarNumber(_) | Self::WrongMode => {
                ErrorKind::Malformed
            }
            Self::Invalid(e) => e.kind(),
            Self::NotActive(_) | Self::Transition(_) => ErrorKind::NotActive,
        }
    }
}

crate::error::lifecycle_and_validation_errors!(PioneerError);

/// Traffic counts since construction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Counters {
    /// Packets sent.
    pub sent: u64,
    /// Bytes sent.
    pub bytes_out: u64,
    /// Bytes read.
    pub bytes_in: u64,
    /// Valid packets received (any type).
    pub packets: u64,
    /// Valid SIPs received.
    pub sips: u64,
    /// Framing and SIP decoding errors.
    pub broken: u64,
    /// Readings refused by validation (odometry steps, sonar readings).
    pub refused: u64,
    /// Packets ignored (other types, late handshake echoes).
    pub ignored: u64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Link {
    /// No port, or finalized.
    Closed,
    /// Waiting for the echo of SYNC`step`.
    Syncing {
        step: u8,
        started: Option<f64>,
        sent: Option<f64>,
        closed: bool,
    },
    /// `OPEN` sent: SIPs expected.
    Open,
}

/// Unwrapped odometry in robot units.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Accumulated {
    x: i64,
    y: i64,
    theta: i64,
}

/// A Pioneer 3-DX (or another ARCOS robot) on a serial port, behind
/// [`MobileBase`] (kinematic) and [`RangeFinder`] (the sonar ring).
pub struct Pioneer {
    device: DeviceName,
    path: Option<String>,
    port: Option<Box<dyn SerialPort>>,
    config: PioneerConfig,
    life: LifecycleState,
    link: Link,
    framer: Framer,
    clock: Monotonic,
    id: Option<RobotId>,
    sip: Option<Sip>,
    last_sip: Option<f64>,
    raw: Option<(u16, u16, i16)>,
    acc: Option<Accumulated>,
    odometry: Option<Odometry>,
    odometry_fresh: bool,
    base_error: Option<PioneerError>,
    ring: [Option<(f64, bool)>; MAX_SONARS],
    samples: [Option<RangeSample>; SENSORS],
    ranges_fresh: bool,
    range_error: Option<PioneerError>,
    target: (i16, i16),
    sent_target: Option<(i16, i16)>,
    last_command: Option<f64>,
    last_sent: Option<f64>,
    counters: Counters,
}

impl fmt::Debug for Pioneer {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Pioneer")
            .field("device", &self.device)
            .field("state", &self.life.state())
            .field("link", &self.link)
            .field("id", &self.id)
            .finish_non_exhaustive()
    }
}

fn write_error(e: &io::Error) -> LinkError {
    match e.kind() {
        io::ErrorKind::BrokenPipe | io::ErrorKind::NotConnected | io::ErrorKind::WriteZero => {
            LinkError::Disconnected
        }
        // EIO: the other side of a tty hung up.
        _ if e.raw_os_error() == Some(5) => LinkError::Disconnected,
        _ => LinkError::Io,
    }
}

impl Pioneer {
    /// A robot on the serial device `path`, opened by `configure`.
    pub fn new(path: &str, config: PioneerConfig) -> Result<Self, PioneerError> {
        let mut s = Self::build(DeviceName::new(path), None, config)?;
        s.path = Some(path.to_owned());
        Ok(s)
    }

    /// A robot on an already open port (a pseudo-terminal in tests); the
    /// port's name, if it has one, names the device in errors.
    pub fn from_port(
        port: Box<dyn SerialPort>,
        config: PioneerConfig,
    ) -> Result<Self, PioneerError> {
        let name = port.name().unwrap_or_else(|| "serial port".to_owned());
        Self::build(DeviceName::new(&name), Some(port), config)
    }

    fn build(
        device: DeviceName,
        port: Option<Box<dyn SerialPort>>,
        config: PioneerConfig,
    ) -> Result<Self, PioneerError> {
        config.validate().map_err(PioneerError::Config)?;
        Ok(Self {
            device,
            path: None,
            port,
            config,
            life: LifecycleState::new(),
            link: Link::Closed,
            framer: Framer::new(),
            clock: Monotonic::new(),
            id: None,
            sip: None,
            last_sip: None,
            raw: None,
            acc: None,
            odometry: None,
            odometry_fresh: false,
            base_error: None,
            ring: [None; MAX_SONARS],
            samples: [None; SENSORS],
            ranges_fresh: false,
            range_error: None,
            target: (0, 0),
            sent_target: None,
            last_command: None,
            last_sent: None,
            counters: Counters::default(),
        })
    }

    /// The device named in errors.
    pub fn device(&self) -> &DeviceName {
        &self.device
    }

    /// The settings.
    pub fn config(&self) -> &PioneerConfig {
        &self.config
    }

    /// The robot's `SYNC2` identification, once connected.
    pub fn robot_id(&self) -> Option<RobotId> {
        self.id
    }

    /// The latest valid SIP (battery, bumpers, flags, the raw fields).
    pub fn sip(&self) -> Option<&Sip> {
        self.sip.as_ref()
    }

    /// Whether the latest SIP shows the motors enabled.
    pub fn motors_enabled(&self) -> Option<bool> {
        self.sip.map(|s| s.motors_enabled())
    }

    /// Whether the handshake has completed (`OPEN` sent).
    pub fn is_open(&self) -> bool {
        self.link == Link::Open
    }

    /// Traffic counts.
    pub fn counters(&self) -> Counters {
        self.counters
    }

    /// Bytes waiting in the port's input queue (tests: lockstep with a
    /// fake robot).
    #[cfg(test)]
    pub(crate) fn pending_input(&self) -> u64 {
        self.port
            .as_ref()
            .and_then(|p| p.bytes_to_read().ok())
            .map_or(0, u64::from)
    }

    fn link_error(&self, error: LinkError) -> PioneerError {
        PioneerError::Link {
            device: self.device,
            error,
        }
    }

    /// Queue one packet (no wait for it to drain).
    fn send(&mut self, c: Command) -> Result<(), PioneerError> {
        let p: Packet = c.encode();
        let bytes = p.as_bytes();
        let Some(port) = self.port.as_mut() else {
            return Err(self.link_error(LinkError::Disconnected));
        };
        if let Err(e) = port.write_all(bytes) {
            return Err(self.link_error(write_error(&e)));
        }
        self.counters.sent += 1;
        self.counters.bytes_out += bytes.len() as u64;
        self.last_sent = self.clock.last();
        Ok(())
    }

    fn send_all(&mut self, commands: &[Command]) -> Result<(), PioneerError> {
        commands.iter().try_for_each(|&c| self.send(c))
    }

    /// Zero velocities, motors off.
    fn stop(&mut self) -> Result<(), PioneerError> {
        self.target = (0, 0);
        self.sent_target = Some((0, 0));
        self.last_command = self.clock.last();
        self.send_all(&[Command::vel(0), Command::rvel(0), Command::enable(false)])
    }

    fn restart_sync(&mut self, time: Option<f64>, closed: bool) -> Result<(), PioneerError> {
        let started = match self.link {
            Link::Syncing { started, .. } => started,
            _ => None,
        };
        self.link = Link::Syncing {
            step: 0,
            started: started.or(time),
            sent: time,
            closed,
        };
        self.send(Command::plain(command::SYNC0))
    }

    /// Take in everything that has arrived.
    fn pump(&mut self, time: f64) -> Result<(), PioneerError> {
        let mut buf = [0u8; 256];
        let device = self.device;
        // Bounded: 64 reads of 256 bytes is 17 s of 9600-baud traffic.
        for _ in 0..64 {
            let Some(port) = self.port.as_mut() else {
                return Err(self.link_error(LinkError::Disconnected));
            };
            // Ask first: `serialport`'s read of an empty port allocates
            // its time-out error. A failing ask (a hang-up) goes to the
            // read, which names it.
            let room = match port.bytes_to_read() {
                Ok(0) => break,
                Ok(k) => buf.len().min(k as usize),
                Err(_) => buf.len(),
            };
            let n = serial::drain(port.as_mut(), &mut buf[..room])
                .map_err(|error| PioneerError::Link { device, error })?;
            self.counters.bytes_in += n as u64;
            let mut rest = &buf[..n];
            loop {
                let took = self.framer.feed(rest);
                rest = &rest[took..];
                while let Some(r) = self.framer.next_packet() {
                    match r {
                        Ok(p) => {
                            self.counters.packets += 1;
                            self.handle(&p, time)?;
                        }
                        Err(e) => self.broken(PioneerError::Frame(e)),
                    }
                }
                if rest.is_empty() {
                    break;
                }
            }
            if n == 0 {
                break;
            }
        }
        Ok(())
    }

    fn broken(&mut self, e: PioneerError) {
        self.counters.broken += 1;
        self.base_error = Some(e);
        self.range_error = Some(e);
    }

    fn handle(&mut self, p: &Packet, time: f64) -> Result<(), PioneerError> {
        match self.link {
            Link::Closed => {
                self.counters.ignored += 1;
                Ok(())
            }
            Link::Syncing { step, closed, .. } => {
                let data = p.data();
                let echo = |k: u8| data == [k];
                if step < 2 && echo(step) {
                    self.link = Link::Syncing {
                        step: step + 1,
                        started: Some(self.sync_started(time)),
                        sent: Some(time),
                        closed,
                    };
                    return self.send(Command::plain(step + 1));
                }
                if step == 2
                    && let Some(id) = RobotId::decode(data)
                {
                    self.id = Some(id);
                    self.link = Link::Open;
                    self.last_sip = Some(time);
                    self.raw = None;
                    self.acc = None;
                    return self.send_all(&[
                        Command::plain(command::OPEN),
                        Command::sonar(self.config.sonar),
                    ]);
                }
                if (0..step).any(echo) || closed {
                    // A late echo of an earlier step, or the tail of what
                    // an open robot was sending before our CLOSE.
                    self.counters.ignored += 1;
                    return Ok(());
                }
                // Something else: a robot still open from an earlier client.
                self.send(Command::plain(command::CLOSE))?;
                let started = self.sync_started(time);
                self.link = Link::Syncing {
                    step: 0,
                    started: Some(started),
                    sent: Some(time),
                    closed: true,
                };
                Ok(())
            }
            Link::Open => match Sip::decode(p.data()) {
                Ok(s) => {
                    self.take_sip(&s, time);
                    Ok(())
                }
                Err(SipError::NotSip(_)) => {
                    self.counters.ignored += 1;
                    Ok(())
                }
                Err(e) => {
                    self.broken(PioneerError::Sip(e));
                    Ok(())
                }
            },
        }
    }

    fn sync_started(&self, time: f64) -> f64 {
        match self.link {
            Link::Syncing {
                started: Some(t), ..
            } => t,
            _ => time,
        }
    }

    fn take_sip(&mut self, s: &Sip, time: f64) {
        self.counters.sips += 1;
        self.sip = Some(*s);
        self.last_sip = Some(time);
        match self.odometry_of(s, time) {
            Ok(o) => {
                self.odometry = Some(o);
                self.odometry_fresh = true;
            }
            Err(e) => {
                self.counters.refused += 1;
                self.base_error = Some(e);
            }
        }
        self.take_sonars(s, time);
    }

    fn odometry_of(&mut self, s: &Sip, time: f64) -> Result<Odometry, PioneerError> {
        let c = self.config;
        let delta = self.raw.map(|(x, y, th)| {
            (
                codec::position_delta(x, s.x),
                codec::position_delta(y, s.y),
                codec::angle_delta(th, s.theta),
            )
        });
        // The reference moves on even if this SIP is refused.
        self.raw = Some((s.x, s.y, s.theta));
        if let Some((dx, dy, _)) = delta {
            let step = f64::from(dx).hypot(f64::from(dy)) * c.dist_conv / 1000.0;
            if step > c.max_step {
                return Err(Invalid::OutOfRange.into());
            }
        }
        let left = f64::from(s.left_vel) * c.vel_conv / 1000.0;
        let right = f64::from(s.right_vel) * c.vel_conv / 1000.0;
        if left.abs() > c.max_wheel_speed || right.abs() > c.max_wheel_speed {
            return Err(Invalid::OutOfRange.into());
        }
        let omega = match s.rot_vel {
            Some(v) => (f64::from(v) * 0.1).to_radians(),
            None => (right - left) * 1e3 / 2.0 * c.diff_conv,
        };
        if omega.abs() > c.max_turn_rate {
            return Err(Invalid::OutOfRange.into());
        }
        let acc = match (self.acc, delta) {
            (Some(a), Some((dx, dy, dth))) => Accumulated {
                x: a.x + i64::from(dx),
                y: a.y + i64::from(dy),
                theta: a.theta + i64::from(dth),
            },
            _ => Accumulated {
                x: i64::from(s.x),
                y: i64::from(s.y),
                theta: i64::from(codec::angle_delta(0, s.theta)),
            },
        };
        let o = Odometry {
            t: time,
            x: acc.x as f64 * c.dist_conv / 1000.0,
            y: acc.y as f64 * c.dist_conv / 1000.0,
            phi: acc.theta as f64 * 2.0 * PI / f64::from(ANGLE_UNITS),
            nu: (left + right) / 2.0,
            omega,
        };
        validate::all_finite(&[o.x, o.y, o.phi, o.nu, o.omega])?;
        self.acc = Some(acc);
        Ok(o)
    }

    fn take_sonars(&mut self, s: &Sip, time: f64) {
        let c = self.config;
        let mut touched = [false; SENSORS];
        for r in s.sonars() {
            if r.number >= c.sonar_count {
                self.counters.refused += 1;
                self.range_error = Some(PioneerError::SonarNumber(r.number));
                continue;
            }
            let m = f64::from(r.range) * c.range_conv / 1000.0;
            let reading = if m >= c.sonar_max {
                (c.sonar_max, false)
            } else if m < c.sonar_min {
                self.counters.refused += 1;
                self.range_error = Some(Invalid::OutOfRange.into());
                continue;
            } else {
                (m, true)
            };
            self.ring[usize::from(r.number)] = Some(reading);
            for (t, mask) in touched.iter_mut().zip(c.sensors) {
                *t |= mask & (1 << r.number) != 0;
            }
        }
        for (i, mask) in c.sensors.iter().enumerate() {
            if !touched[i] {
                continue;
            }
            let nearest = self
                .ring
                .iter()
                .enumerate()
                .filter(|(n, _)| mask & (1 << n) != 0)
                .filter_map(|(_, r)| *r)
                .min_by(|a, b| a.0.total_cmp(&b.0));
            if let Some((range, echo)) = nearest {
                self.samples[i] = Some(RangeSample {
                    t: time,
                    range,
                    echo,
                });
                self.ranges_fresh = true;
            }
        }
    }

    /// Handshake retries, then the velocity command or the keep-alive.
    fn keep_alive(&mut self, time: f64) -> Result<(), PioneerError> {
        let c = self.config;
        match self.link {
            Link::Closed => Ok(()),
            Link::Syncing { sent, closed, .. } => {
                if sent.is_none_or(|s| time - s >= c.sync_retry) {
                    if sent.is_none() {
                        // SYNC0 went out in `configure`: the clock starts now.
                        self.link = Link::Syncing {
                            step: 0,
                            started: Some(time),
                            sent: Some(time),
                            closed,
                        };
                        return Ok(());
                    }
                    self.restart_sync(Some(time), closed)?;
                }
                Ok(())
            }
            Link::Open => {
                let quiet = self.last_sent.is_none_or(|s| time - s >= c.keepalive);
                if self.life.is_active() {
                    let changed = self.sent_target != Some(self.target)
                        && self
                            .last_command
                            .is_none_or(|s| time - s >= c.command_period);
                    if changed || quiet {
                        let (v, r) = self.target;
                        self.send_all(&[Command::vel(v), Command::rvel(r)])?;
                        self.sent_target = Some(self.target);
                        self.last_command = Some(time);
                    }
                } else if quiet {
                    self.send(Command::plain(command::PULSE))?;
                }
                Ok(())
            }
        }
    }

    /// The part of a cycle both traits share: checks, input, output.
    fn service(&mut self, time: f64, period: f64) -> Result<(), PioneerError> {
        if !self.life.is_readable() {
            return Err(PioneerError::NotActive(self.life.state()));
        }
        validate::cycle(time, period)?;
        self.clock.check(time)?;
        self.pump(time)?;
        self.keep_alive(time)?;
        match self.link {
            Link::Open => Ok(()),
            Link::Syncing { step, started, .. } => {
                if started.is_some_and(|s| time - s > self.config.connect_timeout) {
                    Err(PioneerError::NoSync {
                        device: self.device,
                        step,
                    })
                } else {
                    Err(PioneerError::Connecting {
                        device: self.device,
                    })
                }
            }
            Link::Closed => Err(self.link_error(LinkError::Disconnected)),
        }
    }

    fn silent(&self, time: f64) -> Result<(), PioneerError> {
        if self
            .last_sip
            .is_some_and(|t| time - t > self.config.silence)
        {
            Err(PioneerError::Silent {
                device: self.device,
            })
        } else {
            Ok(())
        }
    }
}

impl ErrorType for Pioneer {
    type Error = PioneerError;
}

impl Lifecycle for Pioneer {
    fn state(&self) -> State {
        self.life.state()
    }

    /// Opens the port (if given by path), forgets stale input and sends
    /// `SYNC0`; the handshake completes in the following reads.
    fn configure(&mut self) -> Result<(), PioneerError> {
        self.life.check(State::Inactive)?;
        if self.port.is_none() {
            let path = self.path.as_deref().unwrap_or("");
            let port =
                serial::open(path, self.config.baud).map_err(|error| PioneerError::Open {
                    device: self.device,
                    error,
                })?;
            self.port = Some(port);
        }
        if let Some(p) = self.port.as_mut() {
            let prepared = serial::prepare(p.as_mut());
            let _ = p.clear(serialport::ClearBuffer::Input);
            prepared.map_err(|e| self.link_error(e))?;
        }
        self.framer = Framer::new();
        self.link = Link::Syncing {
            step: 0,
            started: None,
            sent: None,
            closed: false,
        };
        self.send(Command::plain(command::SYNC0))?;
        Ok(self.life.go(State::Inactive)?)
    }

    /// Needs the handshake done and a SIP; sends `ENABLE 1` and zero
    /// velocities.
    fn activate(&mut self) -> Result<(), PioneerError> {
        self.life.check(State::Active)?;
        if self.link != Link::Open || self.sip.is_none() {
            return Err(PioneerError::Connecting {
                device: self.device,
            });
        }
        self.target = (0, 0);
        self.sent_target = Some((0, 0));
        self.last_command = self.clock.last();
        self.send_all(&[Command::enable(true), Command::vel(0), Command::rvel(0)])?;
        Ok(self.life.go(State::Active)?)
    }

    /// Becomes inactive, then sends `VEL 0`, `RVEL 0`, `ENABLE 0`.
    fn deactivate(&mut self) -> Result<(), PioneerError> {
        self.life.go(State::Inactive)?;
        self.stop()
    }

    /// Stops the robot and disables the motors if the link was open, sends
    /// `CLOSE`, and closes the port (even if sending failed; the error is
    /// returned).
    fn finalize(&mut self) -> Result<(), PioneerError> {
        self.life.go(State::Finalized)?;
        let mut result = Ok(());
        if self.port.is_some() {
            if self.link == Link::Open {
                result = self.stop();
            }
            if self.link != Link::Closed {
                result = result.and(self.send(Command::plain(command::CLOSE)));
            }
            // Let the stop sequence leave before the port closes (tcdrain;
            // at 9600 baud about 30 ms).
            if let Some(p) = self.port.as_mut() {
                let _ = p.flush();
            }
        }
        self.link = Link::Closed;
        self.port = None;
        result
    }
}

impl MobileBase for Pioneer {
    fn mode(&self) -> BaseMode {
        BaseMode::Kinematic
    }

    /// Takes in the SIPs that arrived (driving the handshake before), sends
    /// the keep-alive if due, and returns the newest odometry. The newest
    /// SIP's odometry if one arrived since the previous call; otherwise an
    /// error seen since then (a broken packet, a refused reading), or
    /// [`PioneerError::Silent`] after `silence`, or the previous odometry.
    fn read(&mut self, time: f64, period: f64) -> Result<Odometry, PioneerError> {
        self.service(time, period)?;
        if self.odometry_fresh {
            self.odometry_fresh = false;
            self.base_error = None;
        } else if let Some(e) = self.base_error.take() {
            return Err(e);
        } else {
            self.silent(time)?;
        }
        self.odometry.ok_or(PioneerError::Connecting {
            device: self.device,
        })
    }

    /// Sets the target velocities (sent as described in the module doc).
    fn write(&mut self, time: f64, period: f64, command: &BaseCommand) -> Result<(), PioneerError> {
        if !self.life.is_active() {
            return Err(PioneerError::NotActive(self.life.state()));
        }
        validate::cycle(time, period)?;
        let BaseCommand::Kinematic { nu, omega } = *command else {
            return Err(PioneerError::WrongMode);
        };
        let c = self.config;
        validate::in_range(nu, -c.max_nu, c.max_nu)?;
        validate::in_range(omega, -c.max_omega, c.max_omega)?;
        self.clock.check(time)?;
        // |ν| ≤ 2200 mm/s and |ω| ≤ 500°/s: both fit an i16.
        self.target = ((nu * 1e3).round() as i16, omega.to_degrees().round() as i16);
        self.keep_alive(time)
    }
}

impl RangeFinder for Pioneer {
    fn limits(&self) -> RangeLimits {
        RangeLimits {
            min: self.config.sonar_min,
            max: self.config.sonar_max,
        }
    }

    /// Takes in the SIPs that arrived (as [`MobileBase::read`] does);
    /// `Ok(true)` if a sensor got a reading since the previous call,
    /// otherwise an error seen since then, or [`PioneerError::Silent`].
    fn read(&mut self, time: f64, period: f64) -> Result<bool, PioneerError> {
        self.service(time, period)?;
        if self.ranges_fresh {
            self.ranges_fresh = false;
            self.range_error = None;
            return Ok(true);
        }
        if let Some(e) = self.range_error.take() {
            return Err(e);
        }
        self.silent(time)?;
        Ok(false)
    }

    fn ranges(&self) -> &[Option<RangeSample>] {
        &self.samples
    }
}

#[cfg(test)]
mod tests;
