//! What the Pioneer driver allocates per cycle once connected, counted by
//! a global allocator (a thread-local count: the robot's side, served
//! from the same thread between cycles, is not counted).
//!
//! Over hundreds of cycles, with SIPs (sonar readings included), empty
//! drains, a corrupted SIP, accepted, rate-limited and refused commands
//! and keep-alives, `MobileBase::read`, `RangeFinder::read` and `write`
//! allocate nothing. The robot side here is a minimal ARCOS server built
//! from the public codec (handshake answers and SIPs only).
#![cfg(feature = "pioneer")]

use std::io::{Read, Write};

use serialport::{SerialPort, TTYPort};
use teleop_drivers::pioneer::codec::{Command, Framer, RobotId, Sip, SonarReading, command};
use teleop_drivers::pioneer::{Pioneer, PioneerConfig};
use teleop_drivers::{BaseCommand, Lifecycle, MobileBase, RangeFinder};

use teleop_alloc_count::{Counting, counted, installed};

#[global_allocator]
static GLOBAL: Counting = Counting::SYSTEM;

/// The robot's side: answers the handshake, then sends a SIP on request.
struct Robot {
    port: TTYPort,
    framer: Framer,
    open: bool,
    x: u16,
}

impl Robot {
    fn serve(&mut self) {
        let mut buf = [0u8; 256];
        while self.port.bytes_to_read().unwrap_or(0) > 0 {
            let n = self.port.read(&mut buf).unwrap_or(0);
            let mut rest = &buf[..n];
            while !rest.is_empty() {
                let took = self.framer.feed(rest);
                rest = &rest[took..];
                while let Some(Ok(p)) = self.framer.next_packet() {
                    let Ok(c) = Command::decode(p.data()) else {
                        continue;
                    };
                    if self.open {
                        continue;
                    }
                    if c == Command::plain(command::SYNC0) || c == Command::plain(command::SYNC1) {
                        self.port.write_all(p.as_bytes()).unwrap();
                    } else if c == Command::plain(command::SYNC2) {
                        let id = RobotId::encode("alloc", "Pioneer", "p3dx-sh").unwrap();
                        self.port.write_all(id.as_bytes()).unwrap();
                        self.open = true;
                    }
                }
            }
        }
    }

    fn sip(&mut self, corrupt: bool) {
        let mut s = Sip::default();
        self.x = (self.x + 10) & 0x7FFF;
        s.x = self.x;
        s.left_vel = 100;
        s.right_vel = 100;
        s.moving = true;
        s.set_sonars(&[
            SonarReading {
                number: 3,
                range: 800,
            },
            SonarReading {
                number: 5,
                range: 6000,
            },
        ])
        .unwrap();
        let p = s.encode();
        let mut bytes = [0u8; 256];
        let n = p.as_bytes().len();
        bytes[..n].copy_from_slice(p.as_bytes());
        if corrupt {
            bytes[5] ^= 1;
        }
        self.port.write_all(&bytes[..n]).unwrap();
    }
}

fn wait_a_little() {
    std::thread::sleep(std::time::Duration::from_millis(1));
}

#[test]
fn connected_cycles_allocate_nothing() {
    let (master, slave) = TTYPort::pair().expect("pseudo-terminal pair");
    let mut robot = Robot {
        port: master,
        framer: Framer::new(),
        open: false,
        x: 0,
    };
    let mut d = Pioneer::from_port(Box::new(slave), PioneerConfig::default()).unwrap();
    d.configure().unwrap();
    let dt = 0.01;
    let mut t = 0.0;
    // Connect (not counted: the handshake happens once).
    for _ in 0..2000 {
        t += dt;
        robot.serve();
        if robot.open {
            robot.sip(false);
        }
        wait_a_little();
        if MobileBase::read(&mut d, t, dt).is_ok() {
            break;
        }
    }
    d.activate().unwrap();

    let mut reads = 0;
    let mut writes = 0;
    let mut errors = 0;
    let mut fresh_ranges = 0;
    let mut refused = 0;
    for k in 0..600 {
        t += dt;
        robot.serve();
        if k % 10 == 0 {
            robot.sip(k == 300);
            wait_a_little();
        }
        let (odometry, n) = counted(|| MobileBase::read(&mut d, t, dt));
        reads += n;
        errors += usize::from(odometry.is_err());
        let (ranges, n) = counted(|| RangeFinder::read(&mut d, t, dt));
        reads += n;
        fresh_ranges += usize::from(ranges.as_ref().is_ok_and(|&f| f));
        let nu = if k % 7 == 0 {
            f64::NAN
        } else {
            0.1 + 0.05 * f64::from(k % 3)
        };
        let (w, n) = counted(|| d.write(t, dt, &BaseCommand::Kinematic { nu, omega: 0.2 }));
        writes += n;
        refused += usize::from(w.is_err());
    }
    assert!(installed(), "zero counted would prove nothing");
    assert_eq!(reads, 0, "read allocations");
    assert_eq!(writes, 0, "write allocations");
    // The cycles did what they should: SIPs taken, the corrupted one an
    // error, commands sent and refused.
    let c = d.counters();
    assert!(c.sips >= 50, "{c:?}");
    assert!(c.broken >= 1 && errors >= 1, "{c:?}, {errors} errors");
    assert!(fresh_ranges >= 50, "{fresh_ranges}");
    assert_eq!(refused, 86);
    assert!(c.sent > 60, "{c:?}");
    d.finalize().unwrap();
}
