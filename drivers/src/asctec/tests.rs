use super::*;
use crate::testutil::SplitMix;
use nalgebra::Vector3;
use serialport::TTYPort;
use std::io::{Read, Write};

fn status(mv: i16, mode: i16) -> LlStatus {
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

/// A fake vehicle on the master side of a pty: answers LL_STATUS
/// polls, checks and records `>*>di` commands.
struct FakeVehicle {
    port: TTYPort,
    rx: Vec<u8>,
    status: LlStatus,
    commands: Vec<CtrlInput>,
    bad_commands: usize,
    polls: usize,
    corrupt_next: bool,
}

impl FakeVehicle {
    fn service(&mut self) {
        let mut buf = [0u8; 256];
        while self.port.bytes_to_read().unwrap_or(0) > 0 {
            let n = self.port.read(&mut buf).unwrap_or(0);
            self.rx.extend_from_slice(&buf[..n]);
        }
        loop {
            if self.rx.starts_with(b">*>p") && self.rx.len() >= 6 {
                self.polls += 1;
                self.rx.drain(..6);
                let mut f = encode_frame(PD_LL_STATUS, &self.status.encode()).unwrap();
                if self.corrupt_next {
                    self.corrupt_next = false;
                    let mut bad = f.clone();
                    bad[8] ^= 0xff;
                    bad.extend_from_slice(&f);
                    f = bad;
                }
                self.port.write_all(&f).unwrap();
            } else if self.rx.starts_with(b">*>di") && self.rx.len() >= CtrlInput::WIRE {
                let body: [u8; 12] = self.rx[5..17].try_into().unwrap();
                match CtrlInput::decode(&body) {
                    Some(c) => self.commands.push(c),
                    None => self.bad_commands += 1,
                }
                self.rx.drain(..CtrlInput::WIRE);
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
}

fn setup() -> (FakeVehicle, Asctec) {
    let (master, slave) = TTYPort::pair().expect("pseudo-terminal pair");
    let v = FakeVehicle {
        port: master,
        rx: Vec::new(),
        status: status(11_100, FLIGHTMODE_SERIAL),
        commands: Vec::new(),
        bad_commands: 0,
        polls: 0,
        corrupt_next: false,
    };
    (
        v,
        Asctec::from_port(Box::new(slave), Scaling::default(), 0.01, 0.5),
    )
}

/// Run cycles (bounded) until `done`.
fn cycles(
    v: &mut FakeVehicle,
    d: &mut Asctec,
    t: &mut f64,
    done: impl Fn(&FakeVehicle, &Asctec) -> bool,
) -> bool {
    for _ in 0..300 {
        *t += 0.01;
        let _ = d.read(*t, 0.01);
        v.service();
        if done(v, d) {
            return true;
        }
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    false
}

#[test]
fn fake_vehicle_on_a_pty_polls_commands_and_stops() {
    let (mut v, mut d) = setup();
    let cmd = UavCommand {
        thrust: 10.0,
        rates: Vector3::new(0.3, -0.3, 1.5),
    };
    assert_eq!(
        d.write(0.0, 0.02, &cmd).unwrap_err().kind(),
        ErrorKind::NotActive
    );
    d.configure().unwrap();
    assert_eq!(
        d.activate().unwrap_err(),
        AsctecError::Silent,
        "no status yet"
    );
    let mut t = 0.0;
    v.corrupt_next = true;
    assert!(cycles(&mut v, &mut d, &mut t, |_, d| d
        .ll_status()
        .is_some()));
    assert!(d.broken_frames() >= 1, "the corrupted answer was counted");
    let s = d.read(t + 0.001, 0.01).unwrap();
    assert!(s.armed && s.flying && (s.battery_voltage - 11.1).abs() < 1e-9);
    d.activate().unwrap();

    // Refused commands send nothing.
    for bad in [
        UavCommand {
            thrust: f64::NAN,
            ..cmd
        },
        UavCommand {
            thrust: 25.0,
            ..cmd
        },
        UavCommand {
            rates: Vector3::new(0.0, 0.0, 9.0),
            ..cmd
        },
    ] {
        assert!(d.write(t, 0.02, &bad).is_err());
    }
    d.write(t, 0.02, &cmd).unwrap();
    assert!(cycles(&mut v, &mut d, &mut t, |v, _| !v
        .commands
        .is_empty()));
    assert_eq!(v.bad_commands, 0);
    assert_eq!(v.commands.len(), 1);
    let c = v.commands[0];
    assert_eq!((c.thrust, c.ctrl), (2048, CTRL_ATTITUDE_THRUST));
    assert_eq!((c.roll, c.pitch, c.yaw), (205, -205, 1024));

    // E-stop: zero thrust on the wire, no more commands accepted.
    d.emergency_stop().unwrap();
    assert!(cycles(&mut v, &mut d, &mut t, |v, _| v.commands.len() == 2));
    assert_eq!(v.commands[1].thrust, 0);
    assert_eq!(
        d.write(t, 0.02, &cmd).unwrap_err().kind(),
        ErrorKind::NotActive
    );
    assert!(v.polls >= 2);

    // Emergency mode on the vehicle: activation refused.
    v.status.flight_mode |= FLIGHTMODE_EMERGENCY;
    assert!(cycles(&mut v, &mut d, &mut t, |_, d| d
        .ll_status()
        .is_some_and(|s| s.flight_mode & FLIGHTMODE_EMERGENCY != 0)));
    assert_eq!(d.activate().unwrap_err(), AsctecError::Refused);

    // Silence: the vehicle stops answering.
    let e = loop {
        t += 0.1;
        match d.read(t, 0.01) {
            Err(e) => break e,
            Ok(_) => assert!(t < 10.0),
        }
    };
    assert_eq!(e.kind(), ErrorKind::Timeout);
    assert!(e.to_string().starts_with("AscTec Hummingbird"));
    d.finalize().unwrap();
}

#[test]
fn vehicle_hang_up_is_disconnected() {
    let (v, mut d) = setup();
    d.configure().unwrap();
    drop(v);
    let e = d.read(0.0, 0.01).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Disconnected, "{e}");
    assert!(
        e.to_string()
            .contains("AscTec Hummingbird (LL serial): serial device disconnected")
    );
    let e = d.emergency_stop().unwrap_err();
    assert_eq!(
        e.kind(),
        ErrorKind::Disconnected,
        "the e-stop reports it could not send"
    );
}

#[test]
fn absent_vehicle_is_a_named_open_error() {
    let mut d = Asctec::new("/dev/teleop-no-such-asctec", Scaling::default(), 0.02, 1.0);
    let e = d.configure().unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Disconnected);
    assert!(
        e.to_string()
            .contains("AscTec Hummingbird (LL serial): no such serial device")
    );
}
