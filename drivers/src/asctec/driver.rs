//! [`Asctec`], the Hummingbird behind [`Uav`]: the serial port, the
//! `LL_STATUS` polls, the lifecycle and the control-loss latch, on top of
//! [`super::codec`].

use core::fmt;

use serialport::SerialPort;

use super::codec::{
    CTRL_ATTITUDE_THRUST, CtrlInput, FLIGHTMODE_EMERGENCY, FLIGHTMODE_SERIAL,
    FLIGHTMODE_SERIAL_ACTIVE, FrameError, Framer, LlStatus, PD_LL_STATUS, POLL_LL_STATUS,
};
use crate::error::{Error, ErrorKind, ErrorType};
use crate::lifecycle::{Lifecycle, LifecycleState, State, TransitionError};
use crate::serial::{self, LinkError, OpenError};
use crate::traits::{Uav, UavCommand, UavLimits, UavStatus};
use crate::validate::{self, Invalid, Monotonic};

/// Physical scaling between SI commands and stick units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scaling {
    /// Thrust at stick value 4095, N (linear below it).
    pub thrust_full_scale: f64,
    /// Body rate at stick value ±2047, rad/s.
    pub rate_full_scale: f64,
    /// Battery voltage below which readings are refused as implausible, V.
    pub min_voltage: f64,
    /// Battery voltage above which readings are refused as implausible, V.
    pub max_voltage: f64,
}

impl Default for Scaling {
    /// A Hummingbird-like guess (to be calibrated): 20 N at full stick,
    /// 3 rad/s at full stick, a 3-cell pack (6-13 V plausible).
    fn default() -> Self {
        Self {
            thrust_full_scale: 20.0,
            rate_full_scale: 3.0,
            min_voltage: 6.0,
            max_voltage: 13.0,
        }
    }
}

impl Scaling {
    /// The stick command for an SI command (already range-checked).
    pub fn to_ctrl(&self, c: &UavCommand) -> CtrlInput {
        let stick = |r: f64| {
            (r / self.rate_full_scale * 2047.0)
                .round()
                .clamp(-2047.0, 2047.0) as i16
        };
        CtrlInput {
            // Roll about x, pitch about y, yaw about z (body rates).
            pitch: stick(c.body_rates.y),
            roll: stick(c.body_rates.x),
            yaw: stick(c.body_rates.z),
            thrust: (c.thrust / self.thrust_full_scale * 4095.0)
                .round()
                .clamp(0.0, 4095.0) as i16,
            ctrl: CTRL_ATTITUDE_THRUST,
        }
    }
}

/// What an AscTec operation can fail with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AsctecError {
    /// The serial port could not be opened.
    Open(OpenError),
    /// The port failed.
    Link(LinkError),
    /// No `LL_STATUS` answer within the silence timeout.
    Silent,
    /// Only broken frames arrived in this cycle.
    Malformed(FrameError),
    /// A status of the wrong size, a command out of range, a battery
    /// voltage out of range, or bad cycle arguments.
    Invalid(Invalid),
    /// The vehicle is in emergency mode or has serial commands disabled.
    Refused,
    /// The vehicle took control back while active (serial-active bit
    /// cleared after it had been set, or emergency mode): commands are
    /// refused until `deactivate` and `activate`.
    ControlLost,
    /// Commanded while not active (or after an e-stop).
    NotActive(State),
    /// A lifecycle transition not allowed from the current state.
    Transition(TransitionError),
}

impl fmt::Display for AsctecError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("AscTec Hummingbird (LL serial): ")?;
        match self {
            Self::Open(e) => write!(f, "{e}"),
            Self::Link(e) => write!(f, "{e}"),
            Self::Silent => f.write_str(
                "no LL_STATUS answer within the timeout (vehicle off, wrong port or baud?)",
            ),
            Self::Malformed(e) => write!(f, "{e}"),
            Self::Invalid(e) => write!(f, "{e}"),
            Self::Refused => f.write_str(
                "vehicle in emergency mode or serial commands disabled by the RC switch",
            ),
            Self::ControlLost => f.write_str(
                "the vehicle took serial control back (its command timeout, the RC switch or emergency mode); deactivate and activate to command again",
            ),
            Self::NotActive(s) => write!(f, "not allowed in state {s:?}"),
            Self::Transition(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for AsctecError {}

impl Error for AsctecError {
    fn kind(&self) -> ErrorKind {
        match self {
            Self::Open(e) => e.kind(),
            Self::Link(e) => e.kind(),
            Self::Silent => ErrorKind::Timeout,
            Self::Malformed(_) => ErrorKind::Malformed,
            Self::Invalid(e) => e.kind(),
            Self::Refused => ErrorKind::Other,
            Self::NotActive(_) | Self::ControlLost | Self::Transition(_) => ErrorKind::NotActive,
        }
    }
}

crate::error::lifecycle_and_validation_errors!(AsctecError);

/// A Hummingbird on its low-level serial port, behind [`Uav`].
pub struct Asctec {
    path: Option<String>,
    port: Option<Box<dyn SerialPort>>,
    baud: u32,
    scaling: Scaling,
    max_rate: f64,
    life: LifecycleState,
    framer: Framer,
    status: Option<LlStatus>,
    status_t: f64,
    last_poll: Option<f64>,
    poll_period: f64,
    silence: f64,
    last_good: Option<f64>,
    clock: Monotonic,
    broken: u64,
    /// Serial-active seen set since the last `activate`.
    serial_seen: bool,
    /// The vehicle took control back since the last `activate`.
    lost: bool,
    bytes_out: u64,
    bytes_in: u64,
}

impl fmt::Debug for Asctec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Asctec")
            .field("path", &self.path)
            .field("state", &self.life.state())
            .field("status", &self.status)
            .finish_non_exhaustive()
    }
}

impl Asctec {
    /// The LL serial port's usual baud rate.
    pub const BAUD: u32 = 57600;
    /// `LL_STATUS` poll period used when the given one is not positive, s.
    pub const DEFAULT_POLL_PERIOD: f64 = 0.1;
    /// Silence timeout used when the given one is not positive, s.
    pub const DEFAULT_SILENCE: f64 = 1.0;

    /// A vehicle on `path`, opened by `configure`. `LL_STATUS` is polled
    /// every `poll_period` s; no answer for `silence` s is an error.
    pub fn new(path: &str, scaling: Scaling, poll_period: f64, silence: f64) -> Self {
        let mut s = Self::build(None, scaling, poll_period, silence);
        s.path = Some(path.to_owned());
        s
    }

    /// A vehicle on an already open port (a pseudo-terminal in tests).
    pub fn from_port(
        port: Box<dyn SerialPort>,
        scaling: Scaling,
        poll_period: f64,
        silence: f64,
    ) -> Self {
        Self::build(Some(port), scaling, poll_period, silence)
    }

    fn build(
        port: Option<Box<dyn SerialPort>>,
        scaling: Scaling,
        poll_period: f64,
        silence: f64,
    ) -> Self {
        let pos = |v: f64, d: f64| if v.is_finite() && v > 0.0 { v } else { d };
        Self {
            path: None,
            port,
            baud: Self::BAUD,
            max_rate: pos(scaling.rate_full_scale, 3.0),
            scaling,
            life: LifecycleState::new(),
            framer: Framer::new(),
            status: None,
            status_t: 0.0,
            last_poll: None,
            poll_period: pos(poll_period, Self::DEFAULT_POLL_PERIOD),
            silence: pos(silence, Self::DEFAULT_SILENCE),
            last_good: None,
            clock: Monotonic::new(),
            broken: 0,
            serial_seen: false,
            lost: false,
            bytes_out: 0,
            bytes_in: 0,
        }
    }

    /// Open the port by path at `baud` instead of [`Asctec::BAUD`] (the
    /// rate depends on the vehicle's setup); no effect on a given port.
    pub fn with_baud(mut self, baud: u32) -> Self {
        self.baud = baud;
        self
    }

    /// The latest `LL_STATUS`, if any.
    pub fn ll_status(&self) -> Option<LlStatus> {
        self.status
    }

    /// Broken frames so far.
    pub fn broken_frames(&self) -> u64 {
        self.broken
    }

    /// Whether the vehicle took control back since the last `activate`
    /// (see the module documentation); `write` is refused while it is.
    pub fn control_lost(&self) -> bool {
        self.lost
    }

    /// Bytes written to the port so far.
    pub fn bytes_sent(&self) -> u64 {
        self.bytes_out
    }

    /// Bytes read from the port so far.
    pub fn bytes_received(&self) -> u64 {
        self.bytes_in
    }

    /// Bytes waiting on the port, not read yet (tests' lockstep).
    #[cfg(test)]
    pub(crate) fn pending_input(&self) -> u64 {
        self.port
            .as_ref()
            .and_then(|p| p.bytes_to_read().ok())
            .map_or(0, u64::from)
    }

    fn port(&mut self) -> Result<&mut dyn SerialPort, AsctecError> {
        match self.port.as_mut() {
            Some(p) => Ok(p.as_mut()),
            None => Err(AsctecError::Link(LinkError::Disconnected)),
        }
    }

    fn send(&mut self, bytes: &[u8]) -> Result<(), AsctecError> {
        serial::send(self.port()?, bytes).map_err(AsctecError::Link)?;
        self.bytes_out += bytes.len() as u64;
        Ok(())
    }

    fn send_ctrl(&mut self, c: &CtrlInput) -> Result<(), AsctecError> {
        self.send(&c.encode())
    }

    /// Every axis back to the R/C sticks (`ctrl = 0`, neutral values).
    fn release(&mut self) -> Result<(), AsctecError> {
        self.send_ctrl(&CtrlInput::default())
    }

    /// While active, whether this status shows the vehicle took control
    /// back (latched until the next `activate`).
    fn watch_control(&mut self, s: &LlStatus) {
        if !self.life.is_active() {
            return;
        }
        let active = s.flight_mode & FLIGHTMODE_SERIAL_ACTIVE != 0;
        let emergency = s.flight_mode & FLIGHTMODE_EMERGENCY != 0;
        if emergency || (self.serial_seen && !active) {
            self.lost = true;
        }
        self.serial_seen |= active;
    }

    fn zero_thrust(&mut self) -> Result<(), AsctecError> {
        self.send_ctrl(&CtrlInput {
            ctrl: CTRL_ATTITUDE_THRUST,
            ..CtrlInput::default()
        })
    }
}

impl ErrorType for Asctec {
    type Error = AsctecError;
}

impl Lifecycle for Asctec {
    fn state(&self) -> State {
        self.life.state()
    }

    /// Opens the port (if given by path) and forgets stale input.
    fn configure(&mut self) -> Result<(), AsctecError> {
        self.life.check(State::Inactive)?;
        if self.port.is_none() {
            let path = self.path.as_deref().unwrap_or("");
            self.port = Some(serial::open(path, self.baud).map_err(AsctecError::Open)?);
        }
        if let Some(p) = self.port.as_mut() {
            serial::prepare(p.as_mut()).map_err(AsctecError::Link)?;
            let _ = p.clear(serialport::ClearBuffer::Input);
        }
        self.framer = Framer::new();
        self.last_good = None;
        self.last_poll = None;
        Ok(self.life.go(State::Inactive)?)
    }

    /// Needs a fresh `LL_STATUS` (read at least once) that shows serial
    /// commands enabled and no emergency.
    fn activate(&mut self) -> Result<(), AsctecError> {
        self.life.check(State::Active)?;
        let Some(s) = self.status else {
            return Err(AsctecError::Silent);
        };
        if s.flight_mode & FLIGHTMODE_EMERGENCY != 0 || s.flight_mode & FLIGHTMODE_SERIAL == 0 {
            return Err(AsctecError::Refused);
        }
        self.serial_seen = false;
        self.lost = false;
        Ok(self.life.go(State::Active)?)
    }

    /// Sends one `CTRL_INPUT` with `ctrl = 0` (every axis back to the
    /// safety pilot's sticks, or the vehicle's emergency mode without a
    /// transmitter), then becomes inactive; nothing more is sent but the
    /// polls of `read`. Never zero thrust: that would drop a flying vehicle.
    fn deactivate(&mut self) -> Result<(), AsctecError> {
        self.life.go(State::Inactive)?;
        self.release()
    }

    /// Releases every axis as `deactivate` does if it was active, then
    /// closes the port.
    fn finalize(&mut self) -> Result<(), AsctecError> {
        let was_active = self.life.is_active();
        self.life.go(State::Finalized)?;
        if was_active {
            let _ = self.release();
        }
        self.port = None;
        Ok(())
    }
}

impl Drop for Asctec {
    /// An active driver dropped (a caller that panicked or forgot to
    /// deactivate) releases every axis as `deactivate` does, best effort.
    fn drop(&mut self) {
        if self.life.is_active() && self.port.is_some() {
            let _ = self.release();
        }
    }
}

impl Uav for Asctec {
    fn limits(&self) -> UavLimits {
        UavLimits {
            max_thrust: self.scaling.thrust_full_scale,
            max_rate: self.max_rate,
        }
    }

    /// Polls `LL_STATUS` every `poll_period` and parses the answers. The
    /// returned status is the latest valid one (timestamped when it arrived).
    fn read(&mut self, time: f64, period: f64) -> Result<UavStatus, AsctecError> {
        if !self.life.is_readable() {
            return Err(AsctecError::NotActive(self.life.state()));
        }
        validate::cycle(time, period)?;
        self.clock.check(time)?;
        let since = *self.last_good.get_or_insert(time);
        if self.last_poll.is_none_or(|p| time - p >= self.poll_period) {
            let mut req = *b">*>p\0\0";
            req[4..6].copy_from_slice(&POLL_LL_STATUS.to_le_bytes());
            self.send(&req)?;
            self.last_poll = Some(time);
        }
        let mut fresh = false;
        let mut last_err = None;
        let mut buf = [0u8; 256];
        loop {
            let n = serial::drain(self.port()?, &mut buf).map_err(AsctecError::Link)?;
            self.bytes_in += n as u64;
            let mut rest = &buf[..n];
            loop {
                let took = self.framer.feed(rest);
                rest = &rest[took..];
                while let Some(r) = self.framer.next_frame() {
                    match r {
                        Ok(f) if f.descriptor == PD_LL_STATUS => {
                            match LlStatus::decode(f.payload()) {
                                Some(s) => {
                                    let v = f64::from(s.battery_voltage_1) * 1e-3;
                                    if validate::in_range(
                                        v,
                                        self.scaling.min_voltage,
                                        self.scaling.max_voltage,
                                    )
                                    .is_ok()
                                    {
                                        self.watch_control(&s);
                                        self.status = Some(s);
                                        self.status_t = time;
                                        fresh = true;
                                    } else {
                                        self.broken += 1;
                                        last_err = Some(AsctecError::Invalid(Invalid::OutOfRange));
                                    }
                                }
                                None => {
                                    self.broken += 1;
                                    last_err = Some(AsctecError::Invalid(Invalid::OutOfRange));
                                }
                            }
                        }
                        Ok(_) => {} // other packets: not asked for, ignored
                        Err(e) => {
                            self.broken += 1;
                            last_err = Some(AsctecError::Malformed(e));
                        }
                    }
                }
                if rest.is_empty() {
                    break;
                }
            }
            if n < buf.len() {
                break;
            }
        }
        if fresh {
            self.last_good = Some(time);
        } else if let Some(e) = last_err {
            return Err(e);
        } else if time - since > self.silence {
            return Err(AsctecError::Silent);
        }
        let Some(s) = self.status else {
            return Err(AsctecError::Silent);
        };
        Ok(UavStatus {
            t: self.status_t,
            armed: s.motors_on != 0,
            flying: s.flying != 0,
            battery_voltage: f64::from(s.battery_voltage_1) * 1e-3,
        })
    }

    /// Sends one `>*>di` `CTRL_INPUT` with the scaled command; refused
    /// (nothing sent) unless active, or once the vehicle took control
    /// back ([`AsctecError::ControlLost`]).
    fn write(&mut self, time: f64, period: f64, command: &UavCommand) -> Result<(), AsctecError> {
        if !self.life.is_active() {
            return Err(AsctecError::NotActive(self.life.state()));
        }
        if self.lost {
            return Err(AsctecError::ControlLost);
        }
        validate::cycle(time, period)?;
        validate::in_range(command.thrust, 0.0, self.scaling.thrust_full_scale)?;
        validate::all_within(command.body_rates.iter(), self.max_rate)?;
        let c = self.scaling.to_ctrl(command);
        self.send_ctrl(&c)
    }

    /// Sends zero thrust (neutral sticks) at once and leaves the vehicle
    /// inactive; commanding again needs an explicit `activate`.
    fn emergency_stop(&mut self) -> Result<(), AsctecError> {
        if self.life.is_active() {
            self.life.go(State::Inactive)?;
        }
        if self.port.is_some() {
            self.zero_thrust()?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;
