use super::*;
use crate::asctec::codec::tests::status;
use crate::asctec::fake::FakeVehicle;
use crate::testutil::{UAV_DT, UavLockstep, UavStep, wait};
use nalgebra::Vector3;
use serialport::TTYPort;

const DT: f64 = UAV_DT;

/// The driver against [`FakeVehicle`] on a pseudo-terminal pair, in
/// lockstep: each cycle the vehicle runs to the cycle's time, every byte
/// it sent is waited for (bounded) before the driver reads, and every byte
/// the driver sent is taken in by the vehicle at the time it was sent.
/// Time is the test's; no check depends on wall-clock durations.
struct Rig {
    v: FakeVehicle,
    d: Asctec,
    t: f64,
}

fn rig() -> Rig {
    let (master, slave) = TTYPort::pair().expect("pseudo-terminal pair");
    Rig {
        v: FakeVehicle::new(master, status(11_100, FLIGHTMODE_SERIAL)),
        // Polled every cycle (a poll period below the cycle's), so each
        // change of the vehicle shows in the driver's next read.
        d: Asctec::from_port(Box::new(slave), Scaling::default(), DT / 2.0, 0.5),
        t: 0.0,
    }
}

/// A command: 10 N, (0.3, −0.3, 1.5) rad/s.
fn cmd() -> UavCommand {
    UavCommand {
        thrust: 10.0,
        body_rates: Vector3::new(0.3, -0.3, 1.5),
        ..UavCommand::default()
    }
}

impl Rig {
    fn settle_driver(&mut self) {
        let (d, v) = (&self.d, &self.v);
        wait("the vehicle's bytes did not reach the driver", || {
            d.bytes_received() + d.pending_input() >= v.bytes_out
        });
    }

    fn settle_vehicle(&mut self) {
        let (d, v) = (&self.d, &self.v);
        wait("the driver's bytes did not reach the vehicle", || {
            v.bytes_in + v.pending_input() >= d.bytes_sent()
        });
        self.v.receive(self.t);
    }

    /// Configure, cycle until a status arrives, activate.
    fn connect(&mut self) {
        self.d.configure().unwrap();
        assert!(self.until(50, None, |r| r.d.ll_status().is_some()));
        self.d.activate().unwrap();
    }

    /// Commands the vehicle took in so far.
    fn commands(&self) -> usize {
        self.v.commands.len()
    }
}

impl UavLockstep for Rig {
    type Error = AsctecError;

    /// The vehicle runs to the cycle's time, the driver reads what it sent
    /// (polling again), writes, the vehicle takes that in.
    fn cycle(&mut self, command: Option<UavCommand>) -> UavStep<AsctecError> {
        self.t += DT;
        self.v.service(self.t);
        self.settle_driver();
        let status = self.d.read(self.t, DT);
        let write = command.map(|c| self.d.write(self.t, DT, &c));
        self.settle_vehicle();
        (status, write)
    }
}

#[test]
fn fake_vehicle_on_a_pty_polls_commands_and_stops() {
    let mut r = rig();
    assert_eq!(
        r.d.write(0.0, 0.02, &cmd()).unwrap_err().kind(),
        ErrorKind::NotActive
    );
    r.d.configure().unwrap();
    assert_eq!(
        r.d.activate().unwrap_err(),
        AsctecError::Silent,
        "no status yet"
    );
    r.v.corrupt_next = true;
    assert!(r.until(50, None, |r| r.d.ll_status().is_some()));
    assert!(r.d.broken_frames() >= 1, "the corrupted answer was counted");
    let s = r.cycle(None).0.unwrap();
    assert!(s.armed && s.flying && (s.battery_voltage - 11.1).abs() < 1e-9);
    r.d.activate().unwrap();

    // Refused commands send nothing.
    for bad in [
        UavCommand {
            thrust: f64::NAN,
            ..cmd()
        },
        UavCommand {
            thrust: 25.0,
            ..cmd()
        },
        UavCommand {
            body_rates: Vector3::new(0.0, 0.0, 9.0),
            ..cmd()
        },
    ] {
        assert!(r.d.write(r.t, 0.02, &bad).is_err());
    }
    r.cycle(Some(cmd())).1.unwrap().unwrap();
    assert_eq!(r.v.bad_commands, 0);
    assert_eq!(r.commands(), 1);
    let c = r.v.commands[0].1;
    assert_eq!((c.thrust, c.ctrl), (2048, CTRL_ATTITUDE_THRUST));
    assert_eq!((c.roll, c.pitch, c.yaw), (205, -205, 1024));

    // E-stop: zero thrust under serial control on the wire, no more
    // commands accepted.
    r.d.emergency_stop().unwrap();
    r.settle_vehicle();
    assert_eq!(r.commands(), 2);
    let c = r.v.commands[1].1;
    assert_eq!((c.thrust, c.ctrl), (0, CTRL_ATTITUDE_THRUST));
    assert_eq!(
        r.d.write(r.t, 0.02, &cmd()).unwrap_err().kind(),
        ErrorKind::NotActive
    );
    assert!(r.v.polls >= 2);

    // Emergency mode on the vehicle: activation refused.
    r.v.rc_link = false;
    r.v.serial_active = false;
    r.v.emergency = true;
    assert!(r.until(5, None, |r| {
        r.d.ll_status()
            .is_some_and(|s| s.flight_mode & FLIGHTMODE_EMERGENCY != 0)
    }));
    assert_eq!(r.d.activate().unwrap_err(), AsctecError::Refused);

    // Silence: the vehicle stops answering (its bytes are never taken).
    let e = loop {
        r.t += 0.1;
        match r.d.read(r.t, 0.01) {
            Err(e) => break e,
            Ok(_) => assert!(r.t < 10.0),
        }
    };
    assert_eq!(e.kind(), ErrorKind::Timeout);
    assert!(e.to_string().starts_with("AscTec Hummingbird"));
    r.d.finalize().unwrap();
}

#[test]
fn a_written_driver_keeps_serial_control_and_a_caller_that_stops_writing_loses_it() {
    let mut r = rig();
    r.connect();
    // 3 s of commands at 100 Hz: serial control throughout.
    r.fly(3.0, cmd());
    assert_eq!(r.commands(), 300);
    assert!(r.v.serial_active);
    assert_eq!(r.v.timeouts, 0);
    assert!(!r.d.control_lost());
    let s = r.d.ll_status().unwrap();
    assert_ne!(
        s.flight_mode & FLIGHTMODE_SERIAL_ACTIVE,
        0,
        "the driver saw it"
    );

    // The loop stays alive (reads, so polls) but writes nothing: the
    // vehicle's timeout runs from the last command it received; the polls
    // do not hold it off and the driver repeats nothing.
    let last = r.v.last_command.unwrap();
    let polls = r.v.polls;
    assert!(r.until(100, None, |r| r.v.timeouts == 1));
    let after = r.v.timed_out_at.unwrap() - last;
    assert!(
        after > 0.2 && after <= 0.2 + DT + 1e-9,
        "serial control ended {after} s after the last command"
    );
    assert!(r.v.polls >= polls + 20, "polled throughout");
    assert_eq!(r.commands(), 300, "nothing re-sent");

    // The driver sees the hand-back in the next status and commands no
    // more: a refused write sends nothing.
    assert!(r.until(3, None, |r| r.d.control_lost()));
    let (_, w) = r.cycle(Some(cmd()));
    let e = w.unwrap().unwrap_err();
    assert_eq!(e, AsctecError::ControlLost);
    assert_eq!(e.kind(), ErrorKind::NotActive);
    assert!(e.to_string().contains("took serial control back"), "{e}");
    assert_eq!(r.commands(), 300);

    // Commanding again takes a deliberate deactivate and activate.
    r.d.deactivate().unwrap();
    r.d.activate().unwrap();
    r.fly(0.5, cmd());
    assert!(r.v.serial_active && !r.d.control_lost());
}

#[test]
fn a_dead_loop_ends_serial_control_and_without_a_transmitter_the_vehicle_lands() {
    let mut r = rig();
    r.v.rc_link = false;
    r.connect();
    r.fly(1.0, cmd());
    let last = r.v.last_command.unwrap();

    // The flight loop dies: neither reads nor writes. The vehicle's clock
    // alone runs on, and it takes in whatever still arrives (1 ms of wall
    // time a step lets a driver that sends by itself be heard; nothing is
    // timed by it).
    let commands = r.commands();
    while r.v.now < last + 3.0 {
        let t = r.v.now + DT;
        r.v.service(t);
        std::thread::sleep(std::time::Duration::from_millis(1));
        r.v.receive(t);
        if r.v.timed_out_at.is_none() {
            assert!(r.v.serial_active && !r.v.emergency);
        }
    }
    assert_eq!(r.commands(), commands, "nothing sent by itself");
    let after = r.v.timed_out_at.unwrap() - last;
    assert!(after > 0.2 && after <= 0.2 + DT + 1e-9, "{after} s");
    assert!(r.v.emergency, "no transmitter: emergency mode");
    assert_eq!(r.v.height, 0.0, "direct landing: 1 m at 0.5 m/s");

    // A driver that reads again sees a landed vehicle with its motors
    // off, latches the loss and cannot be activated.
    r.t = r.v.now;
    assert!(r.until(3, None, |r| r.d.control_lost()));
    let s = r.cycle(None).0.unwrap();
    assert!(!s.armed && !s.flying);
    assert_eq!(r.d.write(r.t, DT, &cmd()), Err(AsctecError::ControlLost));
    r.d.deactivate().unwrap();
    r.settle_vehicle();
    assert_eq!(r.d.activate(), Err(AsctecError::Refused));
}

#[test]
fn deactivate_finalize_and_drop_hand_every_axis_back_at_once_and_send_nothing_more() {
    let mut r = rig();
    r.connect();
    r.fly(1.0, cmd());
    r.d.deactivate().unwrap();
    r.settle_vehicle();
    assert_eq!(r.commands(), 101);
    let c = r.v.commands[100].1;
    assert_eq!(c, CtrlInput::default(), "ctrl 0: every axis to the sticks");
    assert!(!r.v.serial_active, "handed back at once");
    assert_eq!(r.v.timeouts, 0, "not by the vehicle's timeout");

    // Inactive for 3 s with a caller still writing: polls only.
    let sent = r.d.bytes_sent();
    let polls = r.v.polls;
    for _ in 0..300 {
        let (s, w) = r.cycle(Some(cmd()));
        s.unwrap();
        assert_eq!(w.unwrap().unwrap_err().kind(), ErrorKind::NotActive);
    }
    assert_eq!(r.commands(), 101);
    let polled = (r.v.polls - polls) as u64;
    assert_eq!(polled, 300);
    assert_eq!(r.d.bytes_sent() - sent, 6 * polled, "nothing but polls");

    // Finalize and drop of an active driver release the same way.
    r.d.activate().unwrap();
    r.fly(0.1, cmd());
    r.d.finalize().unwrap();
    r.v.receive(r.t);
    wait("the release on finalize", || {
        r.v.receive(r.t);
        r.v.commands.last().unwrap().1 == CtrlInput::default()
    });
    assert!(!r.v.serial_active);

    let mut r = rig();
    r.connect();
    r.fly(0.1, cmd());
    let Rig { mut v, d, t } = r;
    drop(d);
    wait("the release on drop", || {
        v.receive(t);
        v.commands.len() == 11
    });
    assert_eq!(v.commands[10].1, CtrlInput::default());
    assert!(!v.serial_active);
}

#[test]
fn vehicle_hang_up_is_disconnected() {
    let Rig { v, mut d, .. } = rig();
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
