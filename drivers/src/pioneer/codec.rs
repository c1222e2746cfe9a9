//! The ARCOS / P2OS client-protocol codec: packet framing and checksum,
//! client commands (encoded by the driver, decoded by fake robots), the
//! `SYNC2` robot identification and the standard SIP (decoded by the
//! driver, encoded by fake robots). No I/O, no allocation, never panics.
//!
//! Wire format (both directions): `0xFA 0xFB`, a byte count (the data
//! bytes plus the two checksum bytes, 3..=200), the data (first byte: the
//! command number or the packet type), then the checksum, high byte first.
//! The checksum adds the data as big-endian 16-bit words (wrapping); an
//! odd last byte is XORed into the low byte.
//!
//! A client command is its number alone, or its number, an argument type
//! (`0x3B` positive integer, `0x1B` negative integer) and the magnitude as
//! a little-endian u16. Everything inside the data is little-endian.

use core::fmt;

use crate::frame_sync::SyncBuffer;

/// The two header bytes of every packet, both directions.
pub const HEADER: [u8; 2] = [0xFA, 0xFB];
/// Smallest byte count: one data byte and the checksum.
pub const MIN_COUNT: u8 = 3;
/// Largest byte count (ARCOS: packets are at most 200 bytes after the count).
pub const MAX_COUNT: u8 = 200;
/// Largest data part, bytes.
pub const MAX_DATA: usize = MAX_COUNT as usize - 2;
/// Largest packet on the wire, bytes.
pub const MAX_PACKET: usize = 3 + MAX_COUNT as usize;

/// Client command numbers (ARCOS; the SYNC numbers are only meaningful
/// before `OPEN`, so `SYNC0` and `PULSE` share 0).
pub mod command {
    /// First handshake packet (echoed).
    pub const SYNC0: u8 = 0;
    /// Second handshake packet (echoed).
    pub const SYNC1: u8 = 1;
    /// Third handshake packet (answered with the robot's identification).
    pub const SYNC2: u8 = 2;
    /// Keep-alive: resets the robot's communication watchdog.
    pub const PULSE: u8 = 0;
    /// Start the servers: SIPs begin.
    pub const OPEN: u8 = 1;
    /// Close the connection: the robot stops and waits for a new handshake.
    pub const CLOSE: u8 = 2;
    /// Motors on (1) or off (0).
    pub const ENABLE: u8 = 4;
    /// Reset the odometry to the origin.
    pub const SETO: u8 = 7;
    /// Translational velocity, mm/s (signed).
    pub const VEL: u8 = 11;
    /// Rotational velocity, degrees/s (signed).
    pub const RVEL: u8 = 21;
    /// Sonar ring on (1) or off (0).
    pub const SONAR: u8 = 28;
    /// Stop both wheels (motors stay enabled).
    pub const STOP: u8 = 29;
    /// Emergency stop, overriding the deceleration limits.
    pub const E_STOP: u8 = 55;
}

/// Argument type: positive integer (or zero), magnitude u16 LE follows.
pub const ARG_INT: u8 = 0x3B;
/// Argument type: negative integer, magnitude u16 LE follows.
pub const ARG_NINT: u8 = 0x1B;
/// Argument type: string (length byte first); not used by this driver.
pub const ARG_STR: u8 = 0x2B;

/// SIP type: standard SIP, motors stopped.
pub const SIP_STOPPED: u8 = 0x32;
/// SIP type: standard SIP, robot moving.
pub const SIP_MOVING: u8 = 0x33;
/// SIP `flags` bit: motors enabled.
pub const FLAG_MOTORS_ENABLED: u16 = 0x0001;
/// Largest sonar number (and readings per SIP) the codec accepts.
pub const MAX_SONARS: usize = 32;
/// The SIP positions are 15-bit counters: they wrap at this value.
pub const POSITION_MODULUS: i32 = 0x8000;
/// Angle units per revolution (SIP `theta`, `control`).
pub const ANGLE_UNITS: i32 = 4096;

/// The packet checksum of `data` (the bytes after the count, without the
/// checksum itself).
pub fn checksum(data: &[u8]) -> u16 {
    let mut words = data.chunks_exact(2);
    let mut c = 0u16;
    for w in &mut words {
        c = c.wrapping_add(u16::from_be_bytes([w[0], w[1]]));
    }
    if let [last] = words.remainder() {
        c ^= u16::from(*last);
    }
    c
}

/// Why a packet could not be built.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EncodeError {
    /// No data byte.
    Empty,
    /// More than [`MAX_DATA`] bytes.
    TooLong,
}

impl fmt::Display for EncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Empty => "packet without data",
            Self::TooLong => "packet data longer than 198 bytes",
        })
    }
}

/// One packet: header, count, data, checksum, in a fixed buffer.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct Packet {
    len: usize,
    wire: [u8; MAX_PACKET],
}

impl fmt::Debug for Packet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Packet")
            .field("data", &self.data())
            .finish()
    }
}

impl Packet {
    /// Frame `data` (command or packet type first) with header, count and
    /// checksum.
    pub fn new(data: &[u8]) -> Result<Self, EncodeError> {
        if data.is_empty() {
            return Err(EncodeError::Empty);
        }
        if data.len() > MAX_DATA {
            return Err(EncodeError::TooLong);
        }
        let mut wire = [0u8; MAX_PACKET];
        wire[..2].copy_from_slice(&HEADER);
        wire[2] = (data.len() + 2) as u8;
        wire[3..3 + data.len()].copy_from_slice(data);
        let c = checksum(data).to_be_bytes();
        wire[3 + data.len()..5 + data.len()].copy_from_slice(&c);
        Ok(Self {
            len: data.len() + 5,
            wire,
        })
    }

    /// The data: command number or packet type, then the payload.
    pub fn data(&self) -> &[u8] {
        &self.wire[3..self.len - 2]
    }

    /// The packet type (SIP) or command number (client): the first data byte.
    pub fn kind(&self) -> u8 {
        self.wire[3]
    }

    /// The whole packet as sent on the wire.
    pub fn as_bytes(&self) -> &[u8] {
        &self.wire[..self.len]
    }
}

/// Why bytes did not form a packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameError {
    /// A count byte outside 3..=200.
    BadCount(u8),
    /// The checksum does not match the data.
    BadChecksum,
}

impl fmt::Display for FrameError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::BadCount(c) => write!(f, "packet byte count {c} outside 3..=200"),
            Self::BadChecksum => f.write_str("packet checksum mismatch"),
        }
    }
}

/// Splits a byte stream into checked packets. After a bad count or
/// checksum it rescans from the byte after the bad header, so a real
/// header inside a corrupted or truncated packet is found again. A
/// truncated packet at the end of the stream waits for more bytes (the
/// next packet then either completes it, and fails its checksum, or
/// follows it). Fixed buffer, no allocation, never panics.
#[derive(Debug, Clone, Default)]
pub struct Framer {
    buf: SyncBuffer<{ 2 * MAX_PACKET }>,
}

impl Framer {
    /// An empty framer.
    pub fn new() -> Self {
        Self::default()
    }

    /// Append bytes; returns how many were taken. When fewer than given,
    /// call [`Framer::next_packet`] until `None`, then feed the rest.
    pub fn feed(&mut self, bytes: &[u8]) -> usize {
        self.buf.feed(bytes)
    }

    /// Bytes held waiting for the rest of a packet.
    pub fn pending(&self) -> usize {
        self.buf.len()
    }

    /// The next packet or framing error in what has been fed, if any.
    pub fn next_packet(&mut self) -> Option<Result<Packet, FrameError>> {
        // Align on a header (keep a lone 0xFA at the very end).
        if self.buf.align(&HEADER) < 3 {
            return None;
        }
        let held = self.buf.bytes();
        let count = held[2];
        if !(MIN_COUNT..=MAX_COUNT).contains(&count) {
            self.buf.drop_front(1);
            return Some(Err(FrameError::BadCount(count)));
        }
        let total = 3 + usize::from(count);
        if held.len() < total {
            return None;
        }
        let data = &held[3..total - 2];
        let sent = u16::from_be_bytes([held[total - 2], held[total - 1]]);
        if sent != checksum(data) {
            self.buf.drop_front(1);
            return Some(Err(FrameError::BadChecksum));
        }
        let mut wire = [0u8; MAX_PACKET];
        wire[..total].copy_from_slice(&held[..total]);
        self.buf.drop_front(total);
        Some(Ok(Packet { len: total, wire }))
    }
}

/// A command's argument.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Arg {
    /// No argument.
    None,
    /// An integer, |value| ≤ 65535 (larger magnitudes are clamped when
    /// encoded).
    Int(i32),
}

/// Why a client packet's data is not a command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CommandError {
    /// No data.
    Empty,
    /// An argument of a type other than integer, or of the wrong length.
    BadArgument,
}

impl fmt::Display for CommandError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Empty => "command packet without data",
            Self::BadArgument => "command argument is not a 16-bit integer",
        })
    }
}

/// A client command: its number and argument.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Command {
    /// The command number ([`command`]).
    pub code: u8,
    /// The argument.
    pub arg: Arg,
}

impl Command {
    /// Largest integer argument magnitude.
    pub const MAX_INT: i32 = 0xFFFF;

    /// A command without argument.
    pub const fn plain(code: u8) -> Self {
        Self {
            code,
            arg: Arg::None,
        }
    }

    /// A command with an integer argument (clamped to ±65535 when encoded).
    pub const fn int(code: u8, value: i32) -> Self {
        Self {
            code,
            arg: Arg::Int(value),
        }
    }

    /// `VEL`: translational velocity, mm/s.
    pub const fn vel(mm_per_s: i16) -> Self {
        Self::int(command::VEL, mm_per_s as i32)
    }

    /// `RVEL`: rotational velocity, degrees/s.
    pub const fn rvel(deg_per_s: i16) -> Self {
        Self::int(command::RVEL, deg_per_s as i32)
    }

    /// `ENABLE`: motors on or off.
    pub const fn enable(on: bool) -> Self {
        Self::int(command::ENABLE, on as i32)
    }

    /// `SONAR`: sonar ring on or off.
    pub const fn sonar(on: bool) -> Self {
        Self::int(command::SONAR, on as i32)
    }

    /// The framed packet.
    pub fn encode(&self) -> Packet {
        let mut data = [self.code, 0, 0, 0];
        let n = match self.arg {
            Arg::None => 1,
            Arg::Int(v) => {
                data[1] = if v < 0 { ARG_NINT } else { ARG_INT };
                let m = v.unsigned_abs().min(Self::MAX_INT as u32) as u16;
                data[2..4].copy_from_slice(&m.to_le_bytes());
                4
            }
        };
        // 1 or 4 data bytes always fit.
        Packet::new(&data[..n]).unwrap_or_else(|_| unreachable!())
    }

    /// Decode a client packet's data (for fake robots and tests).
    pub fn decode(data: &[u8]) -> Result<Self, CommandError> {
        match data {
            [] => Err(CommandError::Empty),
            [code] => Ok(Self::plain(*code)),
            [code, t @ (ARG_INT | ARG_NINT), lo, hi] => {
                let m = i32::from(u16::from_le_bytes([*lo, *hi]));
                Ok(Self::int(*code, if *t == ARG_NINT { -m } else { m }))
            }
            _ => Err(CommandError::BadArgument),
        }
    }
}

/// One identification string of the `SYNC2` answer (at most 24 bytes
/// kept).
#[derive(Clone, Copy, PartialEq, Eq, Default)]
pub struct IdString {
    len: u8,
    bytes: [u8; 24],
}

impl IdString {
    fn from_bytes(b: &[u8]) -> Self {
        let b = &b[..b.len().min(24)];
        let mut bytes = [0u8; 24];
        bytes[..b.len()].copy_from_slice(b);
        Self {
            len: b.len() as u8,
            bytes,
        }
    }

    /// The text (empty if it was not UTF-8).
    pub fn as_str(&self) -> &str {
        core::str::from_utf8(&self.bytes[..usize::from(self.len)]).unwrap_or("")
    }
}

impl fmt::Debug for IdString {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:?}", self.as_str())
    }
}

/// The robot's answer to `SYNC2`: its name, class and subclass (e.g.
/// `Pioneer`, `p3dx-sh`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RobotId {
    /// The robot's name.
    pub name: IdString,
    /// Its class (`Pioneer`).
    pub class: IdString,
    /// Its subclass (`p3dx-sh`).
    pub subclass: IdString,
}

impl RobotId {
    /// Decode the data of a `SYNC2` answer: 2, then up to three
    /// NUL-terminated strings (missing ones are empty). `None` if the
    /// first byte is not 2.
    pub fn decode(data: &[u8]) -> Option<Self> {
        let (&first, rest) = data.split_first()?;
        if first != command::SYNC2 {
            return None;
        }
        let mut parts = rest.split(|&b| b == 0);
        let mut next = || IdString::from_bytes(parts.next().unwrap_or(&[]));
        Some(Self {
            name: next(),
            class: next(),
            subclass: next(),
        })
    }

    /// The `SYNC2` answer a robot sends (fake robots, tests).
    pub fn encode(name: &str, class: &str, subclass: &str) -> Result<Packet, EncodeError> {
        let mut data = [0u8; MAX_DATA];
        data[0] = command::SYNC2;
        let mut n = 1;
        for s in [name, class, subclass] {
            let b = s.as_bytes();
            if n + b.len() + 1 > MAX_DATA {
                return Err(EncodeError::TooLong);
            }
            data[n..n + b.len()].copy_from_slice(b);
            n += b.len() + 1;
        }
        Packet::new(&data[..n])
    }
}

/// One sonar reading of a SIP.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SonarReading {
    /// The sonar's number on the ring (0 = front left on a P3-DX).
    pub number: u8,
    /// The range in sonar units (mm on a P3-DX).
    pub range: u16,
}

/// The I/O block of a SIP (after the sonar readings).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SipIo {
    /// Gripper state (low byte) and selected analog port (high byte).
    pub grip_anport: u16,
    /// Analog reading of the selected port (0..255 = 0..5 V).
    pub analog: u8,
    /// Digital inputs.
    pub digin: u8,
    /// Digital outputs.
    pub digout: u8,
}

/// Why a packet is not a valid standard SIP.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SipError {
    /// The packet type is not 0x32 / 0x33.
    NotSip(u8),
    /// The data ends inside a field.
    Truncated,
    /// More sonar readings than [`MAX_SONARS`].
    TooManySonars(u8),
    /// A sonar number of [`MAX_SONARS`] or more.
    SonarNumber(u8),
}

impl fmt::Display for SipError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NotSip(t) => write!(f, "packet type 0x{t:02x} is not a standard SIP"),
            Self::Truncated => f.write_str("SIP ends inside a field"),
            Self::TooManySonars(n) => write!(f, "SIP claims {n} sonar readings (at most 32)"),
            Self::SonarNumber(n) => write!(f, "SIP sonar number {n} (at most 31)"),
        }
    }
}

/// A standard server information packet (type 0x32 or 0x33), every
/// field in robot units. The optional fields are those newer ARCOS
/// versions append; each is present only if the ones before it are.
/// Anything after `fault_flags` is ignored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sip {
    /// Type 0x33 (moving) rather than 0x32 (stopped).
    pub moving: bool,
    /// x position, 15-bit wrapping counter (mm on a P3-DX).
    pub x: u16,
    /// y position, 15-bit wrapping counter.
    pub y: u16,
    /// Heading, 4096 units per revolution.
    pub theta: i16,
    /// Left wheel velocity (mm/s on a P3-DX).
    pub left_vel: i16,
    /// Right wheel velocity.
    pub right_vel: i16,
    /// Battery voltage, 0.1 V.
    pub battery: u8,
    /// Left stall and rear bumpers (low byte), right stall and front
    /// bumpers (high byte); bit 0 of each byte is the stall.
    pub stall_bumpers: u16,
    /// Heading setpoint of the robot's heading servo, angle units.
    pub control: i16,
    /// Flags: bit 0 motors enabled, bits 1-4 sonar arrays.
    pub flags: u16,
    /// Compass heading, 2 degrees.
    pub compass: u8,
    sonar_len: u8,
    sonars: [SonarReading; MAX_SONARS],
    /// The I/O block.
    pub io: Option<SipIo>,
    /// Battery voltage, 0.1 V, 16 bits.
    pub battery_x10: Option<u16>,
    /// Charger state.
    pub charge_state: Option<u8>,
    /// Rotational velocity, 0.1 degrees/s (computed by the robot).
    pub rot_vel: Option<i16>,
    /// Fault flags.
    pub fault_flags: Option<u16>,
}

impl Default for Sip {
    fn default() -> Self {
        Self {
            moving: false,
            x: 0,
            y: 0,
            theta: 0,
            left_vel: 0,
            right_vel: 0,
            battery: 0,
            stall_bumpers: 0,
            control: 0,
            flags: 0,
            compass: 0,
            sonar_len: 0,
            sonars: [SonarReading::default(); MAX_SONARS],
            io: None,
            battery_x10: None,
            charge_state: None,
            rot_vel: None,
            fault_flags: None,
        }
    }
}

/// A little-endian reader over a SIP's data.
struct Reader<'a> {
    data: &'a [u8],
}

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> Result<[u8; N], SipError> {
        let (head, rest) = self
            .data
            .split_first_chunk::<N>()
            .ok_or(SipError::Truncated)?;
        self.data = rest;
        Ok(*head)
    }
    fn u8(&mut self) -> Result<u8, SipError> {
        Ok(self.take::<1>()?[0])
    }
    fn u16(&mut self) -> Result<u16, SipError> {
        self.take::<2>().map(u16::from_le_bytes)
    }
    fn i16(&mut self) -> Result<i16, SipError> {
        self.take::<2>().map(i16::from_le_bytes)
    }
    /// The next optional field: `None` at the end of the data.
    fn opt<T>(
        &mut self,
        read: impl FnOnce(&mut Self) -> Result<T, SipError>,
    ) -> Result<Option<T>, SipError> {
        if self.data.is_empty() {
            Ok(None)
        } else {
            read(self).map(Some)
        }
    }
}

impl Sip {
    /// The sonar readings this SIP carries (the sonars that fired since
    /// the previous SIP).
    pub fn sonars(&self) -> &[SonarReading] {
        &self.sonars[..usize::from(self.sonar_len)]
    }

    /// Set the sonar readings; `Err` if more than [`MAX_SONARS`] or a
    /// number of [`MAX_SONARS`] or more.
    pub fn set_sonars(&mut self, readings: &[SonarReading]) -> Result<(), SipError> {
        if readings.len() > MAX_SONARS {
            return Err(SipError::TooManySonars(readings.len().min(255) as u8));
        }
        if let Some(r) = readings
            .iter()
            .find(|r| usize::from(r.number) >= MAX_SONARS)
        {
            return Err(SipError::SonarNumber(r.number));
        }
        self.sonars[..readings.len()].copy_from_slice(readings);
        self.sonar_len = readings.len() as u8;
        Ok(())
    }

    /// Whether the motors are enabled (`flags` bit 0).
    pub fn motors_enabled(&self) -> bool {
        self.flags & FLAG_MOTORS_ENABLED != 0
    }

    /// Decode a packet's data (type byte first).
    pub fn decode(data: &[u8]) -> Result<Self, SipError> {
        let mut r = Reader { data };
        let kind = r.u8()?;
        if kind != SIP_STOPPED && kind != SIP_MOVING {
            return Err(SipError::NotSip(kind));
        }
        let mut s = Self {
            moving: kind == SIP_MOVING,
            x: r.u16()? & 0x7FFF,
            y: r.u16()? & 0x7FFF,
            theta: r.i16()?,
            left_vel: r.i16()?,
            right_vel: r.i16()?,
            battery: r.u8()?,
            stall_bumpers: r.u16()?,
            control: r.i16()?,
            flags: r.u16()?,
            compass: r.u8()?,
            ..Self::default()
        };
        let n = r.u8()?;
        if usize::from(n) > MAX_SONARS {
            return Err(SipError::TooManySonars(n));
        }
        for i in 0..usize::from(n) {
            let number = r.u8()?;
            if usize::from(number) >= MAX_SONARS {
                return Err(SipError::SonarNumber(number));
            }
            s.sonars[i] = SonarReading {
                number,
                range: r.u16()?,
            };
        }
        s.sonar_len = n;
        s.io = r.opt(|r| {
            Ok(SipIo {
                grip_anport: r.u16()?,
                analog: r.u8()?,
                digin: r.u8()?,
                digout: r.u8()?,
            })
        })?;
        s.battery_x10 = r.opt(Reader::u16)?;
        s.charge_state = r.opt(Reader::u8)?;
        s.rot_vel = r.opt(Reader::i16)?;
        s.fault_flags = r.opt(Reader::u16)?;
        Ok(s)
    }

    /// Encode as a packet (fake robots, tests). Optional fields are
    /// written in order up to the first `None`.
    pub fn encode(&self) -> Packet {
        let mut d = [0u8; MAX_DATA];
        let mut n = 0;
        let mut put = |bytes: &[u8]| {
            d[n..n + bytes.len()].copy_from_slice(bytes);
            n += bytes.len();
        };
        put(&[if self.moving { SIP_MOVING } else { SIP_STOPPED }]);
        put(&(self.x & 0x7FFF).to_le_bytes());
        put(&(self.y & 0x7FFF).to_le_bytes());
        put(&self.theta.to_le_bytes());
        put(&self.left_vel.to_le_bytes());
        put(&self.right_vel.to_le_bytes());
        put(&[self.battery]);
        put(&self.stall_bumpers.to_le_bytes());
        put(&self.control.to_le_bytes());
        put(&self.flags.to_le_bytes());
        put(&[self.compass, self.sonar_len]);
        for s in self.sonars() {
            put(&[s.number]);
            put(&s.range.to_le_bytes());
        }
        // At most 21 + 3 * 32 + 12 = 129 bytes: always fits.
        if let Some(io) = self.io {
            put(&io.grip_anport.to_le_bytes());
            put(&[io.analog, io.digin, io.digout]);
            if let Some(b) = self.battery_x10 {
                put(&b.to_le_bytes());
                if let Some(c) = self.charge_state {
                    put(&[c]);
                    if let Some(v) = self.rot_vel {
                        put(&v.to_le_bytes());
                        if let Some(f) = self.fault_flags {
                            put(&f.to_le_bytes());
                        }
                    }
                }
            }
        }
        Packet::new(&d[..n]).unwrap_or_else(|_| unreachable!())
    }
}

/// The change of a 15-bit SIP position counter from `from` to `to`, taken
/// the short way round (|change| < 0x4000).
pub fn position_delta(from: u16, to: u16) -> i32 {
    let d = (i32::from(to) - i32::from(from)).rem_euclid(POSITION_MODULUS);
    if d >= POSITION_MODULUS / 2 {
        d - POSITION_MODULUS
    } else {
        d
    }
}

/// The change of a SIP heading from `from` to `to` in angle units, taken
/// the short way round (in `-2048..2048`).
pub fn angle_delta(from: i16, to: i16) -> i32 {
    let d = (i32::from(to) - i32::from(from)).rem_euclid(ANGLE_UNITS);
    if d >= ANGLE_UNITS / 2 {
        d - ANGLE_UNITS
    } else {
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::SplitMix;

    fn frame_all(f: &mut Framer, bytes: &[u8]) -> (Vec<Packet>, Vec<FrameError>) {
        let mut ok = Vec::new();
        let mut bad = Vec::new();
        let mut rest = bytes;
        loop {
            let n = f.feed(rest);
            rest = &rest[n..];
            while let Some(r) = f.next_packet() {
                match r {
                    Ok(p) => ok.push(p),
                    Err(e) => bad.push(e),
                }
            }
            if rest.is_empty() {
                return (ok, bad);
            }
        }
    }

    fn sip(x: u16, sonars: &[SonarReading]) -> Sip {
        let mut s = Sip {
            moving: true,
            x,
            y: 32_000,
            theta: -1024,
            left_vel: 250,
            right_vel: 350,
            battery: 125,
            stall_bumpers: 0x0100,
            control: 12,
            flags: FLAG_MOTORS_ENABLED,
            compass: 45,
            io: Some(SipIo {
                grip_anport: 0x0102,
                analog: 200,
                digin: 0x0f,
                digout: 0xf0,
            }),
            battery_x10: Some(126),
            charge_state: Some(0),
            rot_vel: Some(-286),
            fault_flags: Some(0),
            ..Sip::default()
        };
        s.set_sonars(sonars).unwrap();
        s
    }

    #[test]
    fn checksum_and_handshake_packets_match_the_protocol() {
        // Worked by hand: SYNC0/1/2 are the documented FA FB 03 0n 00 0n.
        assert_eq!(
            Command::plain(command::SYNC0).encode().as_bytes(),
            &[0xFA, 0xFB, 3, 0, 0, 0]
        );
        assert_eq!(
            Command::plain(command::SYNC1).encode().as_bytes(),
            &[0xFA, 0xFB, 3, 1, 0, 1]
        );
        assert_eq!(
            Command::plain(command::SYNC2).encode().as_bytes(),
            &[0xFA, 0xFB, 3, 2, 0, 2]
        );
        // VEL 300: data 0B 3B 2C 01; words 0x0B3B + 0x2C01 = 0x373C.
        assert_eq!(
            Command::vel(300).encode().as_bytes(),
            &[0xFA, 0xFB, 6, 0x0B, 0x3B, 0x2C, 0x01, 0x37, 0x3C]
        );
        // RVEL -20: 15 1B 14 00 -> 0x151B + 0x1400 = 0x291B.
        assert_eq!(
            Command::rvel(-20).encode().as_bytes(),
            &[0xFA, 0xFB, 6, 0x15, 0x1B, 0x14, 0x00, 0x29, 0x1B]
        );
        // Odd length: 0x1234 + 0xFFFF wraps to 0x1233, then ^ 0x56.
        assert_eq!(checksum(&[0x12, 0x34, 0xFF, 0xFF, 0x56]), 0x1233 ^ 0x56);
        assert_eq!(checksum(&[]), 0);
        assert_eq!(Packet::new(&[]), Err(EncodeError::Empty));
        assert_eq!(Packet::new(&[0; MAX_DATA + 1]), Err(EncodeError::TooLong));
        assert_eq!(Packet::new(&[7; MAX_DATA]).unwrap().as_bytes().len(), 203);
    }

    #[test]
    fn commands_round_trip_and_clamp() {
        for c in [
            Command::plain(command::PULSE),
            Command::plain(command::OPEN),
            Command::plain(command::CLOSE),
            Command::enable(true),
            Command::enable(false),
            Command::sonar(true),
            Command::vel(-750),
            Command::vel(0),
            Command::rvel(100),
            Command::int(command::SETO, 0),
            Command::int(command::VEL, -65_535),
        ] {
            let p = c.encode();
            assert_eq!(Command::decode(p.data()), Ok(c), "{c:?}");
        }
        let big = Command::int(command::VEL, 100_000).encode();
        assert_eq!(
            Command::decode(big.data()),
            Ok(Command::int(command::VEL, 65_535))
        );
        assert_eq!(Command::decode(&[]), Err(CommandError::Empty));
        assert_eq!(
            Command::decode(&[11, ARG_STR, 1, 0]),
            Err(CommandError::BadArgument)
        );
        assert_eq!(
            Command::decode(&[11, ARG_INT]),
            Err(CommandError::BadArgument)
        );
    }

    #[test]
    fn robot_id_round_trip() {
        let p = RobotId::encode("Lab P3", "Pioneer", "p3dx-sh").unwrap();
        let id = RobotId::decode(p.data()).unwrap();
        assert_eq!(
            (id.name.as_str(), id.class.as_str(), id.subclass.as_str()),
            ("Lab P3", "Pioneer", "p3dx-sh")
        );
        // Missing strings are empty; a wrong first byte is not an answer.
        let id = RobotId::decode(&[2, b'x']).unwrap();
        assert_eq!((id.name.as_str(), id.class.as_str()), ("x", ""));
        assert_eq!(RobotId::decode(&[1, b'x']), None);
        assert_eq!(RobotId::decode(&[]), None);
    }

    #[test]
    fn sip_round_trips_with_and_without_the_optional_fields() {
        let s = sip(
            100,
            &[
                SonarReading {
                    number: 3,
                    range: 1234,
                },
                SonarReading {
                    number: 15,
                    range: 5000,
                },
            ],
        );
        let p = s.encode();
        assert_eq!(p.kind(), SIP_MOVING);
        let d = Sip::decode(p.data()).unwrap();
        assert_eq!(d, s);
        assert_eq!(d.sonars().len(), 2);
        assert!(d.motors_enabled());
        // The short (older) SIP: nothing after the sonar readings.
        let short = Sip {
            io: None,
            moving: false,
            ..s
        };
        let d = Sip::decode(short.encode().data()).unwrap();
        assert_eq!(
            d,
            Sip {
                battery_x10: None,
                charge_state: None,
                rot_vel: None,
                fault_flags: None,
                ..short
            }
        );
        // Bit 15 of a position is not part of the 15-bit counter.
        let mut data = s.encode().data().to_vec();
        data[2] |= 0x80;
        assert_eq!(Sip::decode(&data).unwrap().x, 100);
        // Trailing fields of newer firmware are ignored.
        data.extend_from_slice(&[1, 2, 3, 4, 5]);
        assert_eq!(Sip::decode(&data).unwrap().fault_flags, Some(0));
    }

    #[test]
    fn sip_decoding_refuses_truncated_and_inconsistent_data() {
        let s = sip(
            1,
            &[SonarReading {
                number: 4,
                range: 900,
            }],
        );
        let data = s.encode().data().to_vec();
        // Cutting anywhere inside a field is refused; cutting between
        // optional fields is the shorter SIP of older firmware.
        let boundaries = [23, 28, 30, 31, 33];
        for cut in 1..data.len() {
            let r = Sip::decode(&data[..cut]);
            if boundaries.contains(&cut) {
                assert!(r.is_ok(), "cut {cut}: {r:?}");
            } else {
                assert_eq!(r, Err(SipError::Truncated), "cut {cut}");
            }
        }
        let mut bad = data.clone();
        bad[0] = 0x90;
        assert_eq!(Sip::decode(&bad), Err(SipError::NotSip(0x90)));
        let mut bad = data.clone();
        bad[19] = 33; // sonar count
        assert_eq!(Sip::decode(&bad), Err(SipError::TooManySonars(33)));
        let mut bad = data;
        bad[20] = 32; // sonar number
        assert_eq!(Sip::decode(&bad), Err(SipError::SonarNumber(32)));
        let mut s = Sip::default();
        assert_eq!(
            s.set_sonars(&[SonarReading {
                number: 40,
                range: 0
            }]),
            Err(SipError::SonarNumber(40))
        );
        assert_eq!(
            s.set_sonars(&[SonarReading::default(); 33]),
            Err(SipError::TooManySonars(33))
        );
    }

    #[test]
    fn framer_finds_packets_in_corrupted_truncated_and_resynchronising_streams() {
        let a = sip(10, &[]).encode();
        let b = Command::vel(-5).encode();
        let mut bad_checksum = a.as_bytes().to_vec();
        bad_checksum[7] ^= 0x01;
        let mut stream = vec![0x00, 0xFA, 0x00, 0xFB]; // noise, a false start
        stream.extend_from_slice(&bad_checksum);
        stream.extend_from_slice(&a.as_bytes()[..12]); // truncated…
        stream.extend_from_slice(b.as_bytes()); // …then a whole packet
        stream.extend_from_slice(&[0xFA, 0xFB, 0x02]); // count too small
        stream.extend_from_slice(&[0xFA, 0xFB, 0xC9]); // count too large
        stream.extend_from_slice(a.as_bytes());
        stream.extend_from_slice(&[0xFA]); // a header split across feeds
        let mut f = Framer::new();
        let (ok, bad) = frame_all(&mut f, &stream);
        assert_eq!(f.pending(), 1, "the lone 0xFA is kept");
        let (ok2, bad2) = frame_all(&mut f, &b.as_bytes()[1..]);
        assert!(bad2.is_empty());
        assert_eq!(ok2, vec![b]);
        // The truncated SIP swallowed the VEL packet's bytes, failed its
        // checksum, and the rescan found the VEL header inside it.
        assert_eq!(ok, vec![b, a]);
        assert!(bad.contains(&FrameError::BadChecksum), "{bad:?}");
        assert!(bad.contains(&FrameError::BadCount(2)), "{bad:?}");
        assert!(bad.contains(&FrameError::BadCount(201)), "{bad:?}");
        // Byte at a time gives the same packets.
        let mut f = Framer::new();
        let mut ones = Vec::new();
        for &byte in &stream {
            ones.extend(frame_all(&mut f, &[byte]).0);
        }
        assert_eq!(ones, ok);
    }

    #[test]
    fn framer_and_decoders_never_panic_on_random_bytes() {
        let mut rng = SplitMix(0x5032_4f53);
        let good = sip(
            7,
            &[SonarReading {
                number: 2,
                range: 700,
            }],
        )
        .encode();
        let mut f = Framer::new();
        let mut found = 0;
        for _ in 0..4000 {
            let len = rng.below(260) as usize;
            let mut bytes = rng.bytes(len, &[0xFA, 0xFB, 0x03, 0x32, 0x33, 0x00, 0xC8]);
            let inject = rng.below(3) == 0;
            if inject {
                bytes.extend_from_slice(good.as_bytes());
            }
            let mut rest = &bytes[..];
            while !rest.is_empty() {
                let n = f.feed(rest);
                rest = &rest[n..];
                while let Some(r) = f.next_packet() {
                    if let Ok(p) = r {
                        assert!(p.as_bytes().len() <= MAX_PACKET);
                        assert_eq!(
                            checksum(p.data()).to_be_bytes(),
                            p.as_bytes()[p.as_bytes().len() - 2..]
                        );
                        if p == good {
                            found += 1;
                        }
                        let _ = Sip::decode(p.data());
                        let _ = Command::decode(p.data());
                        let _ = RobotId::decode(p.data());
                    }
                }
            }
            let _ = Sip::decode(&bytes);
        }
        // Most injected packets survive the noise before them (a noise
        // header whose count spans the packet can hide one).
        assert!(found > 1000, "{found} good packets found");
    }

    #[test]
    fn wrapping_deltas_take_the_short_way() {
        assert_eq!(position_delta(32_760, 5), 13);
        assert_eq!(position_delta(5, 32_760), -13);
        assert_eq!(position_delta(100, 200), 100);
        assert_eq!(position_delta(0, 0x4000), -0x4000);
        assert_eq!(angle_delta(2040, -2040), 16);
        assert_eq!(angle_delta(4090, 6), 12);
        assert_eq!(angle_delta(-2040, 2040), -16);
        assert_eq!(angle_delta(0, 1024), 1024);
    }
}
