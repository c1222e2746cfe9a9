//! AscTec Hummingbird low-level processor serial protocol (feature `asctec`).
//!
//! Sources (public AscTec SDK material and open drivers built on it:
//! the UPenn/Penn `asctec_ll` packet parser, CCNY `asctec_autopilot`,
//! and ground-station code for the same firmware); the SDK manual itself
//! was not available here.
//!
//! - Vehicle → host frames: `>*>`, payload length (u16 LE), packet
//!   descriptor (u8), payload, CRC16 of the payload (u16 LE), `<#<`. The
//!   CRC is the CCITT update used by avr-libc's `_crc_ccitt_update`
//!   (reflected polynomial 0x8408) started at 0xFF. Payload at most 239
//!   bytes (250 with the 11 framing bytes).
//! - Polling: the host sends `>*>p` and a u16 LE bit mask of the packets
//!   wanted; bit 0x0001 asks for `LL_STATUS`, answered with descriptor
//!   0x02 and 16 bytes: battery voltages 1 and 2 (i16, mV), status (i16),
//!   cpu load (i16, cycles/s), compass enabled, checksum error, flying,
//!   motors on (i8 each), flight mode (i16; 0x80 emergency, 0x20 serial
//!   commands enabled by the RC switch, 0x40 serial commands active),
//!   up time (i16).
//! - Commands: `>*>di` and `CTRL_INPUT`: pitch, roll, yaw, thrust, ctrl,
//!   chksum (i16 LE each); pitch/roll/yaw in ±2047, thrust in 0..4095,
//!   ctrl a bit mask of the axes the serial link controls (0x01 pitch,
//!   0x02 roll, 0x04 yaw, 0x08 thrust, 0x10 height, 0x20 GPS), chksum =
//!   pitch + roll + yaw + thrust + ctrl + 0xAAAA (wrapping 16-bit).
//!
//! Not confirmed on a vehicle: the scaling from rad/s and N to stick
//! units (linear here, [`Scaling`]; the stock firmware treats pitch/roll
//! as attitude commands and yaw as a rate, so a lab must set the scaling
//! for its firmware), the exact meaning of `status`, and the motor
//! start/stop stick sequence (not sent: the e-stop commands zero thrust).
//!
//! # Silence
//!
//! What the driver sends, and when: `read` polls `LL_STATUS` (`>*>p`) at
//! most every `poll_period`; `write` sends one `CTRL_INPUT` per call and
//! only while active; nothing else sends anything (no thread, no timer).
//! A caller that stops calling `write` therefore stops the commands on the
//! wire at once; the last command is never repeated for it.
//!
//! What the vehicle does then, from the public sources (the stock
//! firmware that answers `>*>di` is closed; its own serial timeout could
//! not be read):
//! - the HL SDKs that replace it drop serial control when commands stop:
//!   AscTec's own SDK 3 after 200 cycles of its 1 kHz loop (0.2 s,
//!   `asctec-research/asctec_autopilot_sdk` `src/ext_com.c`
//!   `ExtComSpinOnce`, then `SDK_CMD_MODE_OFF`), the ETH framework after
//!   three 100 ms windows without a command (`ethz-asl/asctec_mav_framework`
//!   `asctec_hl_firmware/sdk.c`, `CMD_MAX_PERIOD`). The axes then follow
//!   the R/C transmitter again (a `ctrl` bit cleared gives that axis back
//!   to the sticks: CCNY `asctec_autopilot` `telemetry.h`), and the flight
//!   mode's 0x40 bit ("active when control commands are sent to the LL",
//!   SDK 3 `src/sdkio.c`) clears;
//! - the LL's emergency mode (0x80) is the procedure for a lost R/C link
//!   (SDK 3 `src/sdkio.h`: direct landing 0x01, wait and land 0x02, come
//!   home 0x04, come home high 0x08, set with `SDKSetEmergencyMode`). With
//!   no transmitter the vehicle is in it.
//!
//! So a vehicle flown through this driver needs a safety pilot's
//! transmitter on, its serial switch on (0x20), and its emergency mode set
//! to *direct landing* for the case where the transmitter is lost too.
//!
//! The driver's side: once it has seen 0x40 set while active, a status
//! with 0x40 cleared or 0x80 set means the vehicle took control back;
//! the driver latches that ([`AsctecError::ControlLost`], [`Asctec::control_lost`])
//! and refuses every `write` (nothing sent) until `deactivate` and a
//! deliberate `activate`. `deactivate`, `finalize` and dropping an active
//! driver send one `CTRL_INPUT` with `ctrl = 0` (every axis back to the
//! sticks at once instead of after the vehicle's timeout) and nothing
//! more; only the e-stop sends zero thrust under serial control.

use core::fmt;

use serialport::SerialPort;

use crate::error::{Error, ErrorKind, ErrorType};
use crate::lifecycle::{Lifecycle, LifecycleState, State, TransitionError};
use crate::serial::{self, LinkError, OpenError};
use crate::traits::{Uav, UavCommand, UavLimits, UavStatus};
use crate::validate::{self, Invalid, Monotonic};

/// Start of a vehicle frame.
pub const START: &[u8; 3] = b">*>";
/// End of a vehicle frame.
pub const STOP: &[u8; 3] = b"<#<";
/// Framing bytes around a payload.
pub const OVERHEAD: usize = 11;
/// Largest payload, bytes.
pub const MAX_PAYLOAD: usize = 250 - OVERHEAD;
/// Descriptor of `LL_STATUS`.
pub const PD_LL_STATUS: u8 = 0x02;
/// Poll mask bit for `LL_STATUS`.
pub const POLL_LL_STATUS: u16 = 0x0001;
/// `LL_STATUS` payload size.
pub const LL_STATUS_SIZE: usize = 16;
/// Flight-mode bit: emergency mode.
pub const FLIGHTMODE_EMERGENCY: i16 = 0x80;
/// Flight-mode bit: serial commands enabled (RC switch).
pub const FLIGHTMODE_SERIAL: i16 = 0x20;
/// Flight-mode bit: serial commands active (commands are arriving and
/// control the axes of their `ctrl` mask).
pub const FLIGHTMODE_SERIAL_ACTIVE: i16 = 0x40;
/// `ctrl` bits: pitch, roll, yaw, thrust through the serial link.
pub const CTRL_ATTITUDE_THRUST: i16 = 0x0F;

/// One CCITT CRC step (avr-libc `_crc_ccitt_update`).
pub fn crc_update(crc: u16, byte: u8) -> u16 {
    let mut d = byte ^ (crc & 0xff) as u8;
    d ^= d << 4;
    ((u16::from(d) << 8) | (crc >> 8)) ^ u16::from(d >> 4) ^ (u16::from(d) << 3)
}

/// The AscTec CRC16 of `data` (start value 0xFF).
pub fn crc16(data: &[u8]) -> u16 {
    data.iter().fold(0xff, |c, &b| crc_update(c, b))
}

/// Encode a vehicle frame (for fake vehicles and tests); `None` if the
/// payload is too long.
pub fn encode_frame(descriptor: u8, payload: &[u8]) -> Option<Vec<u8>> {
    if payload.len() > MAX_PAYLOAD {
        return None;
    }
    let mut f = Vec::with_capacity(payload.len() + OVERHEAD);
    f.extend_from_slice(START);
    f.extend_from_slice(&(payload.len() as u16).to_le_bytes());
    f.push(descriptor);
    f.extend_from_slice(payload);
    f.extend_from_slice(&crc16(payload).to_le_bytes());
    f.extend_from_slice(STOP);
    Some(f)
}

/// The `CTRL_INPUT` stick command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CtrlInput {
    /// Pitch, ±2047.
    pub pitch: i16,
    /// Roll, ±2047.
    pub roll: i16,
    /// Yaw, ±2047.
    pub yaw: i16,
    /// Thrust, 0..4095.
    pub thrust: i16,
    /// Axes under serial control.
    pub ctrl: i16,
}

impl CtrlInput {
    /// Wire size of `>*>di` plus the struct.
    pub const WIRE: usize = 5 + 12;

    /// The checksum field.
    pub fn checksum(&self) -> i16 {
        self.pitch
            .wrapping_add(self.roll)
            .wrapping_add(self.yaw)
            .wrapping_add(self.thrust)
            .wrapping_add(self.ctrl)
            .wrapping_add(0xAAAAu16 as i16)
    }

    /// `>*>di` + the struct with its checksum.
    pub fn encode(&self) -> [u8; Self::WIRE] {
        let mut out = [0u8; Self::WIRE];
        out[..5].copy_from_slice(b">*>di");
        let fields = [
            self.pitch,
            self.roll,
            self.yaw,
            self.thrust,
            self.ctrl,
            self.checksum(),
        ];
        for (i, v) in fields.iter().enumerate() {
            out[5 + 2 * i..7 + 2 * i].copy_from_slice(&v.to_le_bytes());
        }
        out
    }

    /// Decode the 12 bytes after `>*>di`; `None` on a bad checksum.
    pub fn decode(b: &[u8; 12]) -> Option<Self> {
        let f = |i: usize| i16::from_le_bytes([b[2 * i], b[2 * i + 1]]);
        let c = Self {
            pitch: f(0),
            roll: f(1),
            yaw: f(2),
            thrust: f(3),
            ctrl: f(4),
        };
        (c.checksum() == f(5)).then_some(c)
    }
}

/// The `LL_STATUS` packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LlStatus {
    /// Battery voltage 1, mV.
    pub battery_voltage_1: i16,
    /// Battery voltage 2, mV.
    pub battery_voltage_2: i16,
    /// Status word (not documented further).
    pub status: i16,
    /// Controller cycles per second (about 1000).
    pub cpu_load: i16,
    /// Compass enabled.
    pub compass_enabled: i8,
    /// Checksum errors seen by the vehicle.
    pub chksum_error: i8,
    /// Flying.
    pub flying: i8,
    /// Motors on.
    pub motors_on: i8,
    /// Flight mode bits.
    pub flight_mode: i16,
    /// Time the motors have been turning.
    pub up_time: i16,
}

impl LlStatus {
    /// Decode a 16-byte payload.
    pub fn decode(p: &[u8]) -> Option<Self> {
        let p: &[u8; LL_STATUS_SIZE] = p.try_into().ok()?;
        let w = |i: usize| i16::from_le_bytes([p[i], p[i + 1]]);
        Some(Self {
            battery_voltage_1: w(0),
            battery_voltage_2: w(2),
            status: w(4),
            cpu_load: w(6),
            compass_enabled: p[8] as i8,
            chksum_error: p[9] as i8,
            flying: p[10] as i8,
            motors_on: p[11] as i8,
            flight_mode: w(12),
            up_time: w(14),
        })
    }

    /// Encode as a 16-byte payload (fake vehicles, tests).
    pub fn encode(&self) -> [u8; LL_STATUS_SIZE] {
        let mut p = [0u8; LL_STATUS_SIZE];
        for (i, v) in [
            self.battery_voltage_1,
            self.battery_voltage_2,
            self.status,
            self.cpu_load,
        ]
        .iter()
        .enumerate()
        {
            p[2 * i..2 * i + 2].copy_from_slice(&v.to_le_bytes());
        }
        p[8] = self.compass_enabled as u8;
        p[9] = self.chksum_error as u8;
        p[10] = self.flying as u8;
        p[11] = self.motors_on as u8;
        p[12..14].copy_from_slice(&self.flight_mode.to_le_bytes());
        p[14..16].copy_from_slice(&self.up_time.to_le_bytes());
        p
    }
}

/// Why bytes did not form a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameError {
    /// Payload length above [`MAX_PAYLOAD`].
    BadLength,
    /// CRC mismatch.
    BadCrc,
    /// Missing `<#<`.
    BadStop,
}

impl fmt::Display for FrameError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::BadLength => "frame length too large",
            Self::BadCrc => "frame CRC mismatch",
            Self::BadStop => "frame stop string missing",
        })
    }
}

/// A complete, checked frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Frame {
    /// Packet descriptor.
    pub descriptor: u8,
    len: usize,
    payload: [u8; MAX_PAYLOAD],
}

impl Frame {
    /// The payload.
    pub fn payload(&self) -> &[u8] {
        &self.payload[..self.len]
    }
}

/// Splits a byte stream into frames. After a bad frame it rescans from
/// the byte after the bad start, so a real start inside a corrupted frame
/// is not lost. Fixed buffer, no allocation, never panics.
#[derive(Debug, Clone)]
pub struct Framer {
    buf: [u8; 2 * (MAX_PAYLOAD + OVERHEAD)],
    len: usize,
}

impl Default for Framer {
    fn default() -> Self {
        Self::new()
    }
}

impl Framer {
    /// An empty framer.
    pub fn new() -> Self {
        Self {
            buf: [0; 2 * (MAX_PAYLOAD + OVERHEAD)],
            len: 0,
        }
    }

    /// Append bytes; returns how many were taken (stop and call
    /// [`Framer::next_frame`] until it returns `None` when fewer).
    pub fn feed(&mut self, bytes: &[u8]) -> usize {
        let n = bytes.len().min(self.buf.len() - self.len);
        self.buf[self.len..self.len + n].copy_from_slice(&bytes[..n]);
        self.len += n;
        n
    }

    fn drop_front(&mut self, n: usize) {
        let n = n.min(self.len);
        self.buf.copy_within(n..self.len, 0);
        self.len -= n;
    }

    /// The next frame or framing error in what has been fed, if any.
    pub fn next_frame(&mut self) -> Option<Result<Frame, FrameError>> {
        // Align on a start string (keep a partial one at the end).
        let data = &self.buf[..self.len];
        let start = (0..data.len())
            .find(|&i| {
                let tail = &data[i..];
                let k = tail.len().min(3);
                tail[..k] == START[..k]
            })
            .unwrap_or(data.len());
        self.drop_front(start);
        if self.len < 6 {
            return None;
        }
        let plen = usize::from(u16::from_le_bytes([self.buf[3], self.buf[4]]));
        if plen > MAX_PAYLOAD {
            self.drop_front(1);
            return Some(Err(FrameError::BadLength));
        }
        let total = plen + OVERHEAD;
        if self.len < total {
            return None;
        }
        let payload = &self.buf[6..6 + plen];
        let crc = u16::from_le_bytes([self.buf[6 + plen], self.buf[7 + plen]]);
        let err = if crc != crc16(payload) {
            Some(FrameError::BadCrc)
        } else if &self.buf[8 + plen..11 + plen] != STOP {
            Some(FrameError::BadStop)
        } else {
            None
        };
        if let Some(e) = err {
            self.drop_front(1);
            return Some(Err(e));
        }
        let mut frame = Frame {
            descriptor: self.buf[5],
            len: plen,
            payload: [0; MAX_PAYLOAD],
        };
        frame.payload[..plen].copy_from_slice(payload);
        self.drop_front(total);
        Some(Ok(frame))
    }
}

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
            pitch: stick(c.rates.y),
            roll: stick(c.rates.x),
            yaw: stick(c.rates.z),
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
        validate::all_within(command.rates.iter(), self.max_rate)?;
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
mod fake;
#[cfg(test)]
mod tests;
