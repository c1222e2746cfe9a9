//! A fake AscTec vehicle on the master end of a pseudo-terminal, on time
//! the test passes in (tests only).
//!
//! Modelled: `LL_STATUS` answers to `>*>p` polls (the first one corrupted
//! on request), checked `>*>di` commands, and the vehicle's behaviour when
//! they stop, as the public HL SDKs implement it (see the module
//! documentation of [`crate::asctec`]): a command with a non-zero `ctrl`
//! mask makes serial control active (flight-mode bit 0x40); no valid
//! command for `serial_timeout` (0.2 s, AscTec SDK 3's `ExtComSpinOnce`)
//! or a command with `ctrl = 0` hands every axis back to the R/C sticks
//! (0x40 cleared). Polls are not commands: they never keep serial control
//! alive. Without an R/C link (`rc_link = false`) the vehicle is then in
//! its emergency mode (0x80), set to direct landing: it descends at
//! `descent_rate` from `height` and stops its motors on the ground. The
//! descent figures are the fake's, not AscTec's.

use std::io::Write;

use serialport::{SerialPort, TTYPort};

use crate::testutil::read_pty;

use super::codec::{
    CtrlInput, FLIGHTMODE_EMERGENCY, FLIGHTMODE_SERIAL_ACTIVE, LlStatus, PD_LL_STATUS, encode_frame,
};

/// The fake vehicle.
pub(crate) struct FakeVehicle {
    port: TTYPort,
    rx: Vec<u8>,
    /// The vehicle's clock, s (the time of the last `service`/`receive`).
    pub now: f64,
    /// The status it reports; bits 0x40 and 0x80 of `flight_mode` and
    /// `flying`/`motors_on` are its own state, set on each answer.
    pub status: LlStatus,
    /// No valid command for this long ends serial control, s.
    pub serial_timeout: f64,
    /// A safety pilot's transmitter is on.
    pub rc_link: bool,
    /// Serial commands control the vehicle.
    pub serial_active: bool,
    /// Emergency mode (direct landing).
    pub emergency: bool,
    /// Height above the ground, m.
    pub height: f64,
    /// Emergency descent speed, m/s.
    pub descent_rate: f64,
    /// Time of the last valid command, s.
    pub last_command: Option<f64>,
    /// Times serial control ended by the timeout, and the first of them.
    pub timeouts: usize,
    pub timed_out_at: Option<f64>,
    /// Every valid command with the time it was taken in.
    pub commands: Vec<(f64, CtrlInput)>,
    pub bad_commands: usize,
    pub polls: usize,
    pub corrupt_next: bool,
    /// Bytes written / read on the master end (lockstep with the driver).
    pub bytes_out: u64,
    pub bytes_in: u64,
}

impl FakeVehicle {
    /// A flying vehicle 1 m up, serial switch on, transmitter on.
    pub fn new(port: TTYPort, status: LlStatus) -> Self {
        Self {
            port,
            rx: Vec::new(),
            now: 0.0,
            status,
            serial_timeout: 0.2,
            rc_link: true,
            serial_active: false,
            emergency: false,
            height: 1.0,
            descent_rate: 0.5,
            last_command: None,
            timeouts: 0,
            timed_out_at: None,
            commands: Vec::new(),
            bad_commands: 0,
            polls: 0,
            corrupt_next: false,
            bytes_out: 0,
            bytes_in: 0,
        }
    }

    /// Bytes not yet read on the master end.
    pub fn pending_input(&self) -> u64 {
        self.port.bytes_to_read().map_or(0, u64::from)
    }

    /// Run to `now`: the command timeout, then the emergency descent.
    pub fn service(&mut self, now: f64) {
        let dt = (now - self.now).max(0.0);
        self.now = now;
        if self.serial_active
            && self
                .last_command
                .is_some_and(|c| now - c > self.serial_timeout)
        {
            self.timeouts += 1;
            self.timed_out_at.get_or_insert(now);
            self.hand_back();
        }
        if self.emergency && self.height > 0.0 {
            self.height = (self.height - self.descent_rate * dt).max(0.0);
        }
    }

    /// Control back to the sticks, or to the emergency mode without them.
    fn hand_back(&mut self) {
        self.serial_active = false;
        if !self.rc_link {
            self.emergency = true;
        }
    }

    /// Take in and act on what the driver sent, at time `now`.
    pub fn receive(&mut self, now: f64) {
        self.now = self.now.max(now);
        let mut buf = [0u8; 256];
        loop {
            let n = read_pty(&self.port, &mut buf);
            if n == 0 {
                break;
            }
            self.bytes_in += n as u64;
            self.rx.extend_from_slice(&buf[..n]);
        }
        loop {
            if self.rx.starts_with(b">*>p") && self.rx.len() >= 6 {
                self.rx.drain(..6);
                self.polls += 1;
                self.answer();
            } else if self.rx.starts_with(b">*>di") && self.rx.len() >= CtrlInput::WIRE {
                let body: [u8; 12] = self.rx[5..17].try_into().expect("12 bytes");
                self.rx.drain(..CtrlInput::WIRE);
                match CtrlInput::decode(&body) {
                    Some(c) => self.command(now, c),
                    None => self.bad_commands += 1,
                }
            } else if !self.rx.is_empty()
                && !b">*>di".starts_with(&self.rx[..self.rx.len().min(5)])
                && !self.rx.starts_with(b">*>p")
            {
                self.rx.remove(0);
            } else {
                break;
            }
        }
    }

    fn command(&mut self, now: f64, c: CtrlInput) {
        self.commands.push((now, c));
        if self.emergency {
            return; // the emergency procedure is not interrupted by serial
        }
        if c.ctrl == 0 {
            self.hand_back();
        } else {
            self.serial_active = true;
            self.last_command = Some(now);
        }
    }

    fn answer(&mut self) {
        let mut s = self.status;
        s.flight_mode &= !(FLIGHTMODE_SERIAL_ACTIVE | FLIGHTMODE_EMERGENCY);
        if self.serial_active {
            s.flight_mode |= FLIGHTMODE_SERIAL_ACTIVE;
        }
        if self.emergency {
            s.flight_mode |= FLIGHTMODE_EMERGENCY;
        }
        let landed = self.height <= 0.0;
        s.flying = i8::from(!landed && s.flying != 0);
        s.motors_on = i8::from(!landed && s.motors_on != 0);
        let mut f = encode_frame(PD_LL_STATUS, &s.encode()).expect("16-byte payload");
        if std::mem::take(&mut self.corrupt_next) {
            let mut bad = f.clone();
            bad[8] ^= 0xff;
            bad.extend_from_slice(&f);
            f = bad;
        }
        self.port.write_all(&f).expect("fake vehicle write");
        self.bytes_out += f.len() as u64;
    }
}
