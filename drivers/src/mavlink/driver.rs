//! [`Mavlink`], a PX4/ArduPilot vehicle over MAVLink/UDP behind [`Uav`]:
//! the socket, the ground-station heartbeat, the setpoint stream and mode
//! requests, the lifecycle and the mode-loss latch, on top of
//! [`super::codec`].

use core::fmt;
use std::io;
use std::net::{SocketAddr, UdpSocket};

use mavlink::MavHeader;
use mavlink::dialects::common::{
    COMMAND_LONG_DATA, HEARTBEAT_DATA, MavAutopilot, MavCmd, MavLandedState, MavMessage,
    MavModeFlag, MavState, MavType,
};

use super::codec::{
    Autopilot, FORCE_DISARM_MAGIC, MAX_DATAGRAM, ParseError, Release, attitude_target, encode,
    parse_datagram,
};
use crate::error::{Error, ErrorKind, ErrorType};
use crate::lifecycle::{Lifecycle, LifecycleState, State, TransitionError};
use crate::traits::{Uav, UavCommand, UavLimits, UavStatus};
use crate::validate::{self, Invalid, Monotonic};

/// Parameters of a MAVLink vehicle link.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MavlinkConfig {
    /// Local address to bind (e.g. `0.0.0.0:14550`).
    pub bind: SocketAddr,
    /// The vehicle's address (PX4 SITL: `127.0.0.1:14580`).
    pub vehicle: SocketAddr,
    /// The vehicle's system id (1 by default on PX4 and ArduPilot).
    pub target_system: u8,
    /// The autopilot component id (1).
    pub target_component: u8,
    /// This ground station's system id (255 is the usual GCS id).
    pub own_system: u8,
    /// Which autopilot (offboard/guided mode number).
    pub autopilot: Autopilot,
    /// Collective thrust at normalised thrust 1.0, N; commands are
    /// refused above it and sent as `thrust / max_thrust`.
    pub max_thrust: f64,
    /// Largest body rate per axis, rad/s.
    pub max_rate: f64,
    /// Largest setpoint rate, Hz (≥ 50); `write` sends at most this often.
    pub stream_rate: f64,
    /// No vehicle heartbeat for this long (s) is [`MavlinkError::Silent`].
    pub silence: f64,
    /// The mode asked for when the driver lets go.
    pub release: Release,
}

impl MavlinkConfig {
    /// A PX4 vehicle at `vehicle`, bound on `bind`, with a guessed 30 N
    /// full-throttle thrust (calibrate it), 6 rad/s rates, 100 Hz
    /// setpoints and a 3 s heartbeat timeout.
    pub fn px4(bind: SocketAddr, vehicle: SocketAddr) -> Self {
        Self {
            bind,
            vehicle,
            target_system: 1,
            target_component: 1,
            own_system: 255,
            autopilot: Autopilot::Px4,
            max_thrust: 30.0,
            max_rate: 6.0,
            stream_rate: 100.0,
            silence: 3.0,
            release: Release::Land,
        }
    }
}

/// What a MAVLink operation can fail with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MavlinkError {
    /// The local UDP socket could not be bound.
    Bind(io::ErrorKind),
    /// The socket failed while sending or receiving.
    Io(io::ErrorKind),
    /// No vehicle heartbeat within the silence timeout.
    Silent,
    /// Only malformed datagrams arrived in this cycle.
    Malformed(ParseError),
    /// A command out of range, a bad battery reading or bad cycle
    /// arguments.
    Invalid(Invalid),
    /// Commanded while not active (or after an e-stop).
    NotActive(State),
    /// The vehicle left the offboard/guided mode while active (its
    /// offboard-loss failsafe, its pilot's mode switch): commands are
    /// refused until `deactivate` and `activate`.
    ModeLost,
    /// A lifecycle transition not allowed from the current state.
    Transition(TransitionError),
}

impl fmt::Display for MavlinkError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("MAVLink vehicle (UDP): ")?;
        match self {
            Self::Bind(e) => write!(f, "cannot bind the local UDP socket: {e}"),
            Self::Io(e) => write!(f, "socket error: {e}"),
            Self::Silent => f.write_str(
                "no HEARTBEAT from the vehicle within the timeout (vehicle off, wrong address or system id?)",
            ),
            Self::Malformed(e) => write!(f, "{e}"),
            Self::Invalid(e) => write!(f, "{e}"),
            Self::NotActive(s) => write!(f, "not allowed in state {s:?}"),
            Self::ModeLost => f.write_str(
                "the vehicle left the offboard/guided mode (its failsafe or its pilot); deactivate and activate to command again",
            ),
            Self::Transition(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for MavlinkError {}

impl Error for MavlinkError {
    fn kind(&self) -> ErrorKind {
        match self {
            Self::Bind(_) | Self::Io(_) => ErrorKind::Io,
            Self::Silent => ErrorKind::Timeout,
            Self::Malformed(_) => ErrorKind::Malformed,
            Self::Invalid(e) => e.kind(),
            Self::NotActive(_) | Self::ModeLost | Self::Transition(_) => ErrorKind::NotActive,
        }
    }
}

crate::error::lifecycle_and_validation_errors!(MavlinkError);

/// What the vehicle last said in its HEARTBEAT.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct VehicleHeartbeat {
    /// `base_mode` bits.
    pub base_mode: u8,
    /// Autopilot-specific mode.
    pub custom_mode: u32,
    /// `system_status` (`MAV_STATE_*`).
    pub system_status: u8,
}

/// A PX4/ArduPilot vehicle over MAVLink/UDP, behind [`Uav`].
#[derive(Debug)]
pub struct Mavlink {
    config: MavlinkConfig,
    socket: Option<UdpSocket>,
    life: LifecycleState,
    clock: Monotonic,
    seq: u8,
    heartbeat: Option<VehicleHeartbeat>,
    last_heartbeat: Option<f64>,
    since: Option<f64>,
    battery_mv: Option<u16>,
    last_own_heartbeat: Option<f64>,
    last_setpoint: Option<f64>,
    last_mode_request: Option<f64>,
    sent_setpoints: u64,
    malformed: u64,
    /// `EXTENDED_SYS_STATE.landed_state`, once one arrived.
    landed: Option<MavLandedState>,
    /// The heartbeat showed the offboard mode since the last `activate`.
    engaged: bool,
    /// The vehicle left it since (latched until the next `activate`).
    lost: bool,
    datagrams_out: u64,
    datagrams_in: u64,
}

impl Mavlink {
    /// A vehicle link with `config`, opened by `configure`.
    pub fn new(config: MavlinkConfig) -> Self {
        let pos = |v: f64, d: f64| if v.is_finite() && v > 0.0 { v } else { d };
        let mut config = config;
        config.max_thrust = pos(config.max_thrust, 30.0);
        config.max_rate = pos(config.max_rate, 6.0);
        config.stream_rate = pos(config.stream_rate, 100.0).max(50.0);
        config.silence = pos(config.silence, 3.0);
        Self {
            config,
            socket: None,
            life: LifecycleState::new(),
            clock: Monotonic::new(),
            seq: 0,
            heartbeat: None,
            last_heartbeat: None,
            since: None,
            battery_mv: None,
            last_own_heartbeat: None,
            last_setpoint: None,
            last_mode_request: None,
            sent_setpoints: 0,
            malformed: 0,
            landed: None,
            engaged: false,
            lost: false,
            datagrams_out: 0,
            datagrams_in: 0,
        }
    }

    /// The configuration in force (non-positive values replaced).
    pub fn config(&self) -> &MavlinkConfig {
        &self.config
    }

    /// The bound local address, once configured.
    pub fn local_addr(&self) -> Option<SocketAddr> {
        self.socket.as_ref().and_then(|s| s.local_addr().ok())
    }

    /// The vehicle's last heartbeat, if any.
    pub fn vehicle_heartbeat(&self) -> Option<VehicleHeartbeat> {
        self.heartbeat
    }

    /// Whether the vehicle reports the offboard/guided mode.
    pub fn offboard_engaged(&self) -> bool {
        self.heartbeat
            .is_some_and(|h| self.config.autopilot.is_offboard(h.custom_mode))
    }

    /// Malformed datagrams so far.
    pub fn malformed_datagrams(&self) -> u64 {
        self.malformed
    }

    /// `SET_ATTITUDE_TARGET` messages sent so far.
    pub fn setpoints_sent(&self) -> u64 {
        self.sent_setpoints
    }

    /// Whether the vehicle left the offboard/guided mode since the last
    /// `activate` (see the module documentation); `write` is refused
    /// while it has.
    pub fn offboard_lost(&self) -> bool {
        self.lost
    }

    /// Datagrams sent so far (every message is one).
    pub fn datagrams_sent(&self) -> u64 {
        self.datagrams_out
    }

    /// Datagrams received so far (valid or not).
    pub fn datagrams_received(&self) -> u64 {
        self.datagrams_in
    }

    fn send(&mut self, msg: &MavMessage) -> Result<(), MavlinkError> {
        let header = MavHeader {
            system_id: u32::from(self.config.own_system),
            component_id: mavlink::dialects::common::MavComponent::MAV_COMP_ID_MISSIONPLANNER as u8,
            sequence: self.seq,
        };
        self.seq = self.seq.wrapping_add(1);
        let bytes = encode(header, msg);
        let Some(s) = self.socket.as_ref() else {
            return Err(MavlinkError::Io(io::ErrorKind::NotConnected));
        };
        match s.send_to(&bytes, self.config.vehicle) {
            Ok(_) => {
                self.datagrams_out += 1;
                Ok(())
            }
            // A vehicle not listening yet (ICMP unreachable) is not fatal.
            Err(e) if e.kind() == io::ErrorKind::ConnectionRefused => Ok(()),
            Err(e) => Err(MavlinkError::Io(e.kind())),
        }
    }

    fn command_long(&mut self, command: MavCmd, p: [f32; 7]) -> Result<(), MavlinkError> {
        let msg = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: p[0],
            param2: p[1],
            param3: p[2],
            param4: p[3],
            param5: p[4],
            param6: p[5],
            param7: p[6],
            command,
            target_system: self.config.target_system,
            target_component: self.config.target_component,
            confirmation: 0,
        });
        self.send(&msg)
    }

    fn send_own_heartbeat(&mut self) -> Result<(), MavlinkError> {
        let msg = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: MavType::MAV_TYPE_GCS,
            autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
            base_mode: MavModeFlag::empty(),
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        });
        self.send(&msg)
    }

    /// `MAV_CMD_DO_SET_MODE` with a custom mode `(param2, param3)`.
    fn set_mode(&mut self, (p2, p3): (f32, f32)) -> Result<(), MavlinkError> {
        let p1 = f32::from(MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED.bits());
        self.command_long(
            MavCmd::MAV_CMD_DO_SET_MODE,
            [p1, p2, p3, 0.0, 0.0, 0.0, 0.0],
        )
    }

    fn request_mode(&mut self, time: f64) -> Result<(), MavlinkError> {
        self.last_mode_request = Some(time);
        self.set_mode(self.config.autopilot.set_mode_params())
    }

    /// Ask for the [`Release`] mode if the vehicle last reported the
    /// offboard mode (otherwise its pilot's mode is left alone).
    fn let_go(&mut self) -> Result<(), MavlinkError> {
        if !self.offboard_engaged() {
            return Ok(());
        }
        let release = self
            .config
            .autopilot
            .release_mode_params(self.config.release);
        self.set_mode(release)
    }

    fn time_ms(time: f64) -> u32 {
        (time.max(0.0) * 1e3).round().min(f64::from(u32::MAX)) as u32
    }

    fn send_setpoint(&mut self, time: f64, command: &UavCommand) -> Result<(), MavlinkError> {
        let msg = attitude_target(
            self.config.target_system,
            self.config.target_component,
            Self::time_ms(time),
            command,
            self.config.max_thrust,
        );
        self.send(&msg)?;
        self.sent_setpoints += 1;
        Ok(())
    }

    /// Ask the vehicle to arm (`true`) or disarm (`false`) with
    /// `MAV_CMD_COMPONENT_ARM_DISARM`; the result shows in the heartbeat.
    /// Never sent by the driver itself.
    pub fn request_arm(&mut self, arm: bool) -> Result<(), MavlinkError> {
        let p1 = if arm { 1.0 } else { 0.0 };
        self.command_long(
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [p1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        )
    }

    fn handle(&mut self, h: MavHeader, m: MavMessage, time: f64) {
        if h.system_id != u32::from(self.config.target_system) {
            return;
        }
        match m {
            MavMessage::HEARTBEAT(hb) if hb.mavtype != MavType::MAV_TYPE_GCS => {
                self.heartbeat = Some(VehicleHeartbeat {
                    base_mode: hb.base_mode.bits(),
                    custom_mode: hb.custom_mode,
                    system_status: hb.system_status as u8,
                });
                self.last_heartbeat = Some(time);
                self.watch_mode(hb.custom_mode);
            }
            MavMessage::SYS_STATUS(s) => {
                self.battery_mv = (s.voltage_battery != u16::MAX).then_some(s.voltage_battery);
            }
            MavMessage::EXTENDED_SYS_STATE(s) => {
                self.landed = (s.landed_state != MavLandedState::MAV_LANDED_STATE_UNDEFINED)
                    .then_some(s.landed_state);
            }
            _ => {}
        }
    }

    /// While active: the heartbeat's mode engaged or left (latched).
    fn watch_mode(&mut self, custom_mode: u32) {
        if !self.life.is_active() {
            return;
        }
        if self.config.autopilot.is_offboard(custom_mode) {
            self.engaged = true;
        } else if self.engaged {
            self.lost = true;
        }
    }

    fn zero(&self) -> UavCommand {
        UavCommand::default()
    }
}

impl ErrorType for Mavlink {
    type Error = MavlinkError;
}

impl Lifecycle for Mavlink {
    fn state(&self) -> State {
        self.life.state()
    }

    /// Binds the local socket (non-blocking).
    fn configure(&mut self) -> Result<(), MavlinkError> {
        self.life.check(State::Inactive)?;
        if self.socket.is_none() {
            let s = UdpSocket::bind(self.config.bind).map_err(|e| MavlinkError::Bind(e.kind()))?;
            s.set_nonblocking(true)
                .map_err(|e| MavlinkError::Bind(e.kind()))?;
            self.socket = Some(s);
        }
        self.since = None;
        self.last_heartbeat = None;
        self.last_own_heartbeat = None;
        Ok(self.life.go(State::Inactive)?)
    }

    /// Needs a vehicle heartbeat (read at least once). Sends nothing: the
    /// first `write` starts the setpoint stream and asks for the
    /// offboard/guided mode.
    fn activate(&mut self) -> Result<(), MavlinkError> {
        self.life.check(State::Active)?;
        if self.heartbeat.is_none() {
            return Err(MavlinkError::Silent);
        }
        self.last_setpoint = None;
        self.last_mode_request = None;
        self.engaged = false;
        self.lost = false;
        Ok(self.life.go(State::Active)?)
    }

    /// Stops the stream (no setpoint sent) and, if the vehicle last
    /// reported the offboard mode, asks for the [`Release`] mode at once;
    /// then sends nothing but `read`'s heartbeat.
    fn deactivate(&mut self) -> Result<(), MavlinkError> {
        self.life.go(State::Inactive)?;
        self.let_go()
    }

    /// Lets go as `deactivate` does if it was active, then closes the
    /// socket.
    fn finalize(&mut self) -> Result<(), MavlinkError> {
        let was_active = self.life.is_active();
        self.life.go(State::Finalized)?;
        if was_active {
            let _ = self.let_go();
        }
        self.socket = None;
        Ok(())
    }
}

impl Drop for Mavlink {
    /// An active driver dropped (a caller that panicked or forgot to
    /// deactivate) lets go as `deactivate` does, best effort.
    fn drop(&mut self) {
        if self.life.is_active() && self.socket.is_some() {
            let _ = self.let_go();
        }
    }
}

impl Uav for Mavlink {
    fn limits(&self) -> UavLimits {
        UavLimits {
            max_thrust: self.config.max_thrust,
            max_rate: self.config.max_rate,
        }
    }

    /// Drains the socket, sends the 1 Hz ground-station heartbeat (its
    /// only message), and returns the vehicle's status: armed from its
    /// heartbeat, flying from `EXTENDED_SYS_STATE.landed_state` (in air,
    /// taking off or landing) or, before one arrives, from the heartbeat's
    /// `MAV_STATE_ACTIVE`, battery voltage from `SYS_STATUS` (0 V until
    /// one arrives or when the vehicle reports it unknown).
    fn read(&mut self, time: f64, period: f64) -> Result<UavStatus, MavlinkError> {
        if !self.life.is_readable() {
            return Err(MavlinkError::NotActive(self.life.state()));
        }
        validate::cycle(time, period)?;
        self.clock.check(time)?;
        let since = *self.since.get_or_insert(time);
        if self
            .last_own_heartbeat
            .is_none_or(|last| time - last >= 1.0)
        {
            self.last_own_heartbeat = Some(time);
            self.send_own_heartbeat()?;
        }
        let mut buf = [0u8; MAX_DATAGRAM + 1];
        let mut good = 0usize;
        let mut last_err = None;
        // Bounded drain: at most 256 datagrams a cycle.
        for _ in 0..256 {
            let Some(s) = self.socket.as_ref() else {
                return Err(MavlinkError::Io(io::ErrorKind::NotConnected));
            };
            let n = match s.recv_from(&mut buf) {
                Ok((n, _)) => {
                    self.datagrams_in += 1;
                    n
                }
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => break,
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::ConnectionRefused | io::ErrorKind::ConnectionReset
                    ) =>
                {
                    continue;
                }
                Err(e) => return Err(MavlinkError::Io(e.kind())),
            };
            let mut msgs: [Option<(MavHeader, MavMessage)>; 8] = Default::default();
            let mut k = 0;
            match parse_datagram(&buf[..n], |h, m| {
                if let Some(slot) = msgs.get_mut(k) {
                    *slot = Some((h, m));
                    k += 1;
                }
            }) {
                Ok(_) => {
                    good += 1;
                    for (h, m) in msgs.into_iter().flatten() {
                        self.handle(h, m, time);
                    }
                }
                Err(e) => {
                    self.malformed += 1;
                    last_err = Some(MavlinkError::Malformed(e));
                }
            }
        }
        let fresh_hb = self.last_heartbeat.unwrap_or(since);
        if time - fresh_hb > self.config.silence {
            return Err(MavlinkError::Silent);
        }
        if good == 0
            && let Some(e) = last_err
        {
            return Err(e);
        }
        let Some(hb) = self.heartbeat else {
            return Err(MavlinkError::Silent);
        };
        let battery_voltage = match self.battery_mv {
            Some(mv) => validate::in_range(f64::from(mv) * 1e-3, 0.0, 100.0)?,
            None => 0.0,
        };
        Ok(UavStatus {
            t: time,
            armed: hb.base_mode & MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED.bits() != 0,
            flying: match self.landed {
                Some(s) => s != MavLandedState::MAV_LANDED_STATE_ON_GROUND,
                None => hb.system_status == MavState::MAV_STATE_ACTIVE as u8,
            },
            battery_voltage,
        })
    }

    /// Sends a `SET_ATTITUDE_TARGET` (body rates + normalised thrust) when
    /// `1 / stream_rate` s have passed since the last one, then, until the
    /// heartbeat shows the offboard mode, the mode request once a second;
    /// the command is validated every call. Refused (nothing sent) unless
    /// active, or once the vehicle left the mode ([`MavlinkError::ModeLost`]).
    fn write(&mut self, time: f64, period: f64, command: &UavCommand) -> Result<(), MavlinkError> {
        if !self.life.is_active() {
            return Err(MavlinkError::NotActive(self.life.state()));
        }
        if self.lost {
            return Err(MavlinkError::ModeLost);
        }
        validate::cycle(time, period)?;
        validate::in_range(command.thrust, 0.0, self.config.max_thrust)?;
        validate::all_within(command.body_rates.iter(), self.config.max_rate)?;
        let due = 1.0 / self.config.stream_rate;
        // A small tolerance so that a loop at exactly the stream rate
        // sends every cycle despite rounding.
        if self
            .last_setpoint
            .is_none_or(|last| time < last || time - last >= due * (1.0 - 1e-6))
        {
            self.last_setpoint = Some(time);
            self.send_setpoint(time, command)?;
        }
        if !self.engaged
            && self
                .last_mode_request
                .is_none_or(|last| time < last || time - last >= 1.0)
        {
            self.request_mode(time)?;
        }
        Ok(())
    }

    /// Sends a zero-thrust setpoint and a forced disarm at once and leaves
    /// the vehicle inactive; commanding again needs `activate`.
    fn emergency_stop(&mut self) -> Result<(), MavlinkError> {
        if self.life.is_active() {
            self.life.go(State::Inactive)?;
        }
        if self.socket.is_some() {
            let t = self.clock.last().unwrap_or(0.0);
            let zero = self.zero();
            self.send_setpoint(t, &zero)?;
            self.command_long(
                MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                [0.0, FORCE_DISARM_MAGIC, 0.0, 0.0, 0.0, 0.0, 0.0],
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;
