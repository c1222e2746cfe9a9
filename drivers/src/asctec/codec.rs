//! The AscTec LL serial protocol alone: vehicle frames (`>*>` … `<#<`)
//! with their CRC16, the `LL_STATUS` payload, the `>*>di` `CTRL_INPUT`
//! command and its checksum, and [`Framer`], which splits a byte stream
//! into checked frames and resynchronises after a bad one. Pure: no I/O,
//! no allocation on the decoding side (the layout is in the
//! [module documentation](super)).

use core::fmt;

use crate::frame_sync::SyncBuffer;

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
#[derive(Debug, Clone, Default)]
pub struct Framer {
    buf: SyncBuffer<{ 2 * (MAX_PAYLOAD + OVERHEAD) }>,
}

impl Framer {
    /// An empty framer.
    pub fn new() -> Self {
        Self::default()
    }

    /// Append bytes; returns how many were taken (stop and call
    /// [`Framer::next_frame`] until it returns `None` when fewer).
    pub fn feed(&mut self, bytes: &[u8]) -> usize {
        self.buf.feed(bytes)
    }

    /// The next frame or framing error in what has been fed, if any.
    pub fn next_frame(&mut self) -> Option<Result<Frame, FrameError>> {
        // Align on a start string (keep a partial one at the end).
        if self.buf.align(START) < 6 {
            return None;
        }
        let data = self.buf.bytes();
        let plen = usize::from(u16::from_le_bytes([data[3], data[4]]));
        if plen > MAX_PAYLOAD {
            self.buf.drop_front(1);
            return Some(Err(FrameError::BadLength));
        }
        let total = plen + OVERHEAD;
        if data.len() < total {
            return None;
        }
        let payload = &data[6..6 + plen];
        let crc = u16::from_le_bytes([data[6 + plen], data[7 + plen]]);
        let err = if crc != crc16(payload) {
            Some(FrameError::BadCrc)
        } else if &data[8 + plen..11 + plen] != STOP {
            Some(FrameError::BadStop)
        } else {
            None
        };
        if let Some(e) = err {
            self.buf.drop_front(1);
            return Some(Err(e));
        }
        let mut frame = Frame {
            descriptor: data[5],
            len: plen,
            payload: [0; MAX_PAYLOAD],
        };
        frame.payload[..plen].copy_from_slice(payload);
        self.buf.drop_front(total);
        Some(Ok(frame))
    }
}

#[cfg(test)]
pub(in crate::asctec) mod tests {
    use super::*;
    use crate::testutil::SplitMix;

    /// An `LL_STATUS` with battery `mv` and flight mode `mode`, flying.
    pub(in crate::asctec) fn status(mv: i16, mode: i16) -> LlStatus {
        LlStatus {
            battery_voltage_1: mv,
            battery_voltage_2: mv,
            cpu_load: 1000,
            motors_on: 1,
            flying: 1,
            flight_mode: mode,
            ..LlStatus::default()
        }
    }

    #[test]
    fn crc_and_ctrl_input_checksum() {
        // The update is CRC-16/MCRF4XX's (reflected 0x8408): its check
        // value for "123456789" from 0xFFFF is 0x6F91. AscTec starts at 0xFF.
        let full = b"123456789".iter().fold(0xffff, |c, &b| crc_update(c, b));
        assert_eq!(full, 0x6F91);
        let c = CtrlInput {
            pitch: 0,
            roll: 0,
            yaw: -2048,
            thrust: 0,
            ctrl: 0xF,
        };
        assert_eq!(
            c.checksum(),
            (-2048i16).wrapping_add(0xF).wrapping_add(0xAAAAu16 as i16)
        );
        let wire = c.encode();
        assert_eq!(&wire[..5], b">*>di");
        let body: [u8; 12] = wire[5..].try_into().unwrap();
        assert_eq!(CtrlInput::decode(&body), Some(c));
        let mut bad = body;
        bad[0] ^= 1;
        assert_eq!(CtrlInput::decode(&bad), None);
    }

    #[test]
    fn framer_finds_frames_in_corrupted_streams() {
        let s = status(11_000, FLIGHTMODE_SERIAL);
        let good = encode_frame(PD_LL_STATUS, &s.encode()).unwrap();
        let mut bad_crc = good.clone();
        bad_crc[7] ^= 0x40;
        let mut stream = b"\x00>*".to_vec();
        stream.extend_from_slice(&bad_crc);
        stream.extend_from_slice(&good[..5]); // truncated start…
        stream.extend_from_slice(&good); // …then a whole frame
        stream.extend_from_slice(b">*>\xff\xff");
        stream.extend_from_slice(&good);
        let mut f = Framer::new();
        let mut ok = 0;
        let mut errs = 0;
        let mut rest = &stream[..];
        while !rest.is_empty() {
            let n = f.feed(rest);
            rest = &rest[n..];
            while let Some(r) = f.next_frame() {
                match r {
                    Ok(fr) => {
                        assert_eq!(LlStatus::decode(fr.payload()), Some(s));
                        ok += 1;
                    }
                    Err(_) => errs += 1,
                }
            }
        }
        assert_eq!(ok, 2);
        assert!(errs >= 2, "{errs}");
    }

    #[test]
    fn framer_never_panics_on_random_bytes() {
        let mut rng = SplitMix(0x4153_4354);
        let good = encode_frame(PD_LL_STATUS, &status(11_000, 0).encode()).unwrap();
        let mut f = Framer::new();
        for _ in 0..3000 {
            let len = rng.below(300) as usize;
            let mut bytes = rng.bytes(len, b">*<#\x02\x10\x00");
            if rng.below(3) == 0 {
                bytes.extend_from_slice(&good);
            }
            let mut rest = &bytes[..];
            while !rest.is_empty() {
                let n = f.feed(rest);
                rest = &rest[n..];
                while let Some(r) = f.next_frame() {
                    if let Ok(fr) = r {
                        assert!(fr.payload().len() <= MAX_PAYLOAD);
                    }
                }
            }
        }
    }
}
