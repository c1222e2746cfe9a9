//! A fake P3-DX running ARCOS's server side on the master end of a
//! pseudo-terminal, on time the test passes in (tests only).
//!
//! Modelled: the SYNC0/1/2 handshake (echoes, then the identification),
//! `OPEN` (SIPs every `sip_period`), `CLOSE` (back to waiting for SYNC0),
//! `ENABLE`, `VEL`, `RVEL`, `SONAR`, `PULSE`; unicycle motion while the
//! motors are enabled; the communication watchdog (no valid client packet
//! for `watchdog` seconds zeroes both velocity setpoints, as ARCOS stops
//! the robot); a sonar ring firing two sonars per SIP; and faults on
//! request: a corrupted SIP, a truncated one, an injected sonar reading,
//! a position jump, silence, a robot that never answers.

use std::f64::consts::PI;
use std::io::Write;

use serialport::{SerialPort, TTYPort};

use crate::testutil::read_pty;

use super::codec::{
    Command, FLAG_MOTORS_ENABLED, Framer, RobotId, SIP_MOVING, Sip, SipIo, SonarReading, command,
};

/// Where the fake robot is in its connection.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum FakeState {
    /// Waiting for SYNC`n`.
    Waiting(u8),
    /// SYNC2 answered; waiting for OPEN.
    Synced,
    /// Servers open, SIPs flowing.
    Open,
}

/// The fake robot.
pub(crate) struct FakeRobot {
    port: TTYPort,
    framer: Framer,
    pub state: FakeState,
    pub now: f64,
    pub motors: bool,
    pub sonar_on: bool,
    /// Setpoints, mm/s and degrees/s.
    pub vel: i16,
    pub rvel: i16,
    /// True pose: mm, mm, rad (unwrapped).
    pub x: f64,
    pub y: f64,
    pub th: f64,
    pub last_rx: f64,
    pub watchdog: f64,
    pub tripped: bool,
    pub trips: usize,
    pub sip_period: f64,
    next_sip: f64,
    /// Every valid client packet, in order.
    pub received: Vec<Command>,
    pub bad_packets: usize,
    pub sonar_ranges: [u16; 16],
    cursor: usize,
    /// Send the newer SIP fields (io, battery, charge, rotvel, faults).
    pub extended: bool,
    pub corrupt_next: bool,
    pub truncate_next: bool,
    pub inject_sonar: Option<SonarReading>,
    pub jump_next: f64,
    pub silent: bool,
    pub mute: bool,
    /// Bytes written / read on the master end (lockstep with the driver).
    pub bytes_out: u64,
    pub bytes_in: u64,
}

/// The P3-DX's `DiffConvFactor`: ω = (r − l) / 2 × this.
const DIFF_CONV: f64 = 0.0056;

impl FakeRobot {
    pub fn new(port: TTYPort) -> Self {
        Self {
            port,
            framer: Framer::new(),
            state: FakeState::Waiting(0),
            now: 0.0,
            motors: false,
            sonar_on: false,
            vel: 0,
            rvel: 0,
            x: 0.0,
            y: 0.0,
            th: 0.0,
            last_rx: 0.0,
            watchdog: 2.0,
            tripped: false,
            trips: 0,
            sip_period: 0.1,
            next_sip: 0.0,
            received: Vec::new(),
            bad_packets: 0,
            sonar_ranges: [5000; 16],
            cursor: 0,
            extended: true,
            corrupt_next: false,
            truncate_next: false,
            inject_sonar: None,
            jump_next: 0.0,
            silent: false,
            mute: false,
            bytes_out: 0,
            bytes_in: 0,
        }
    }

    /// A robot already open (left so by an earlier client), streaming SIPs.
    pub fn open_already(port: TTYPort) -> Self {
        let mut r = Self::new(port);
        r.state = FakeState::Open;
        r
    }

    /// Bytes not yet read on the master end.
    pub fn pending_input(&self) -> u64 {
        self.port.bytes_to_read().map_or(0, u64::from)
    }

    fn put(&mut self, bytes: &[u8]) {
        self.port.write_all(bytes).expect("fake robot write");
        self.bytes_out += bytes.len() as u64;
    }

    /// How many `c` were received.
    pub fn count(&self, c: Command) -> usize {
        self.received.iter().filter(|&&r| r == c).count()
    }

    /// Run to `now`: move, take in what the driver sent, apply the
    /// watchdog, send the SIPs that are due.
    pub fn service(&mut self, now: f64) {
        self.advance(now);
        self.receive(now);
        self.check_watchdog();
        while self.state == FakeState::Open && self.next_sip <= now + 1e-9 {
            self.next_sip += self.sip_period;
            if !self.silent && !self.mute {
                self.send_sip();
            }
        }
    }

    fn advance(&mut self, now: f64) {
        let dt = (now - self.now).max(0.0);
        self.now = now;
        if self.state == FakeState::Open && self.motors {
            let v = f64::from(self.vel);
            let w = f64::from(self.rvel).to_radians();
            self.x += v * self.th.cos() * dt;
            self.y += v * self.th.sin() * dt;
            self.th += w * dt;
        }
    }

    fn check_watchdog(&mut self) {
        if self.state == FakeState::Open && !self.tripped && self.now - self.last_rx > self.watchdog
        {
            self.tripped = true;
            self.trips += 1;
            self.vel = 0;
            self.rvel = 0;
        }
    }

    /// Take in and act on what the driver sent, at time `now`.
    pub fn receive(&mut self, now: f64) {
        let mut buf = [0u8; 512];
        loop {
            let n = read_pty(&self.port, &mut buf);
            if n == 0 {
                break;
            }
            self.bytes_in += n as u64;
            let mut rest = &buf[..n];
            while !rest.is_empty() {
                let took = self.framer.feed(rest);
                rest = &rest[took..];
                while let Some(r) = self.framer.next_packet() {
                    match r.ok().and_then(|p| Command::decode(p.data()).ok()) {
                        Some(c) => self.handle(c, now),
                        None => self.bad_packets += 1,
                    }
                }
            }
        }
    }

    fn handle(&mut self, c: Command, now: f64) {
        self.received.push(c);
        if self.mute {
            return;
        }
        let plain = |k: u8| c == Command::plain(k);
        match self.state {
            FakeState::Waiting(n) => {
                if plain(n) {
                    if n < 2 {
                        self.put(c.encode().as_bytes());
                        self.state = FakeState::Waiting(n + 1);
                    } else {
                        let id = RobotId::encode("Fake P3", "Pioneer", "p3dx-sh").unwrap();
                        self.put(id.as_bytes());
                        self.state = FakeState::Synced;
                    }
                } else if plain(command::SYNC0) {
                    self.put(c.encode().as_bytes());
                    self.state = FakeState::Waiting(1);
                } else {
                    self.state = FakeState::Waiting(0);
                }
            }
            FakeState::Synced => {
                if plain(command::OPEN) {
                    self.state = FakeState::Open;
                    self.last_rx = now;
                    self.next_sip = now;
                } else if plain(command::SYNC0) {
                    self.put(c.encode().as_bytes());
                    self.state = FakeState::Waiting(1);
                }
            }
            FakeState::Open => {
                self.last_rx = now;
                self.tripped = false;
                match (c.code, c.arg) {
                    (command::CLOSE, super::codec::Arg::None) => {
                        self.state = FakeState::Waiting(0);
                        self.motors = false;
                        self.vel = 0;
                        self.rvel = 0;
                    }
                    (command::ENABLE, super::codec::Arg::Int(v)) => self.motors = v != 0,
                    (command::SONAR, super::codec::Arg::Int(v)) => self.sonar_on = v != 0,
                    (command::VEL, super::codec::Arg::Int(v)) => self.vel = v as i16,
                    (command::RVEL, super::codec::Arg::Int(v)) => self.rvel = v as i16,
                    _ => {} // PULSE and the rest: the watchdog reset above.
                }
            }
        }
    }

    fn send_sip(&mut self) {
        self.x += self.jump_next;
        self.jump_next = 0.0;
        let units = (self.th / (2.0 * PI) * 4096.0).round() as i64;
        let theta = {
            let t = units.rem_euclid(4096);
            (if t >= 2048 { t - 4096 } else { t }) as i16
        };
        let moving = self.motors && (self.vel != 0 || self.rvel != 0);
        let v = if self.motors {
            f64::from(self.vel)
        } else {
            0.0
        };
        let w = if self.motors {
            f64::from(self.rvel).to_radians()
        } else {
            0.0
        };
        let half = w / DIFF_CONV;
        let mut s = Sip::default();
        s.moving = moving;
        s.x = (self.x.round() as i64).rem_euclid(0x8000) as u16;
        s.y = (self.y.round() as i64).rem_euclid(0x8000) as u16;
        s.theta = theta;
        s.left_vel = (v - half).round() as i16;
        s.right_vel = (v + half).round() as i16;
        s.battery = 125;
        s.flags = if self.motors { FLAG_MOTORS_ENABLED } else { 0 };
        if self.extended {
            s.io = Some(SipIo::default());
            s.battery_x10 = Some(125);
            s.charge_state = Some(0);
            s.rot_vel = Some((f64::from(if self.motors { self.rvel } else { 0 }) * 10.0) as i16);
            s.fault_flags = Some(0);
        }
        let mut readings = Vec::new();
        if self.sonar_on {
            for _ in 0..2 {
                let n = self.cursor % 16;
                self.cursor += 1;
                readings.push(SonarReading {
                    number: n as u8,
                    range: self.sonar_ranges[n],
                });
            }
        }
        if let Some(r) = self.inject_sonar.take() {
            readings = vec![r];
        }
        s.set_sonars(&readings).unwrap();
        let p = s.encode();
        debug_assert!(p.kind() == SIP_MOVING || !moving);
        let mut bytes = p.as_bytes().to_vec();
        if std::mem::take(&mut self.corrupt_next) {
            bytes[6] ^= 0x10;
        } else if std::mem::take(&mut self.truncate_next) {
            bytes.truncate(bytes.len() / 2);
        }
        self.put(&bytes);
    }
}
