//! The driver against the fake robot on a pseudo-terminal pair, in
//! lockstep: each cycle the fake robot runs to the cycle's time, every
//! byte it sent is waited for (bounded) before the driver reads, and every
//! byte the driver sent is taken in by the robot at the time it was sent.
//! Time is the test's; no check depends on wall-clock durations.

use super::*;
use crate::pioneer::codec::{Command, FrameError, SonarReading, command};
use crate::pioneer::fake::{FakeRobot, FakeState};
use crate::testutil::wait;
use serialport::TTYPort;

const DT: f64 = 0.01;

struct Rig {
    robot: FakeRobot,
    d: Pioneer,
    t: f64,
}

struct Step {
    odometry: Result<Odometry, PioneerError>,
    ranges: Result<bool, PioneerError>,
    write: Option<Result<(), PioneerError>>,
}

fn pair() -> (TTYPort, TTYPort) {
    TTYPort::pair().expect("pseudo-terminal pair")
}

fn rig_with(config: PioneerConfig, robot: impl FnOnce(TTYPort) -> FakeRobot) -> Rig {
    let (master, slave) = pair();
    Rig {
        robot: robot(master),
        d: Pioneer::from_port(Box::new(slave), config).unwrap(),
        t: 0.0,
    }
}

fn rig() -> Rig {
    rig_with(PioneerConfig::default(), FakeRobot::new)
}

impl Rig {
    fn settle_driver(&mut self) {
        let (d, r) = (&self.d, &self.robot);
        wait("bytes did not cross the pseudo-terminal", || {
            d.counters().bytes_in + d.pending_input() >= r.bytes_out
        });
    }

    fn settle_robot(&mut self) {
        let (d, r) = (&self.d, &self.robot);
        wait("bytes did not cross the pseudo-terminal", || {
            r.bytes_in + r.pending_input() >= d.counters().bytes_out
        });
        self.robot.receive(self.t);
    }

    /// One cycle of `DT`: robot, both reads, an optional write.
    fn cycle(&mut self, command: Option<BaseCommand>) -> Step {
        self.t += DT;
        self.robot.service(self.t);
        self.settle_driver();
        let odometry = MobileBase::read(&mut self.d, self.t, DT);
        let ranges = RangeFinder::read(&mut self.d, self.t, DT);
        let write = command.map(|c| self.d.write(self.t, DT, &c));
        self.settle_robot();
        Step {
            odometry,
            ranges,
            write,
        }
    }

    /// Cycles (at most `max`) until `done`; whether it happened.
    fn until(
        &mut self,
        max: usize,
        command: Option<BaseCommand>,
        mut done: impl FnMut(&Step, &Rig) -> bool,
    ) -> bool {
        for _ in 0..max {
            let s = self.cycle(command);
            if done(&s, self) {
                return true;
            }
        }
        false
    }

    /// Configure, cycle until odometry arrives, activate.
    fn connect(&mut self) {
        self.d.configure().unwrap();
        self.settle_robot();
        assert!(
            self.until(100, None, |s, _| s.odometry.is_ok()),
            "connected"
        );
        self.d.activate().unwrap();
        self.settle_robot();
    }

    /// Cycle for `seconds` with `command`, every step's result checked.
    fn run(&mut self, seconds: f64, command: Option<BaseCommand>) {
        let n = (seconds / DT).round() as usize;
        for _ in 0..n {
            let s = self.cycle(command);
            s.odometry.unwrap();
            s.ranges.unwrap();
            if let Some(w) = s.write {
                w.unwrap();
            }
        }
    }

    fn path(&self) -> String {
        self.d.device().as_str().to_owned()
    }
}

fn kin(nu: f64, omega: f64) -> BaseCommand {
    BaseCommand::Kinematic { nu, omega }
}

#[test]
fn handshake_commands_odometry_sonars_and_stop_on_a_fake_p3dx() {
    let mut r = rig();
    assert_eq!(
        r.d.write(0.0, DT, &kin(0.1, 0.0)).unwrap_err().kind(),
        ErrorKind::NotActive
    );
    r.d.configure().unwrap();
    r.settle_robot();
    assert_eq!(r.d.activate().unwrap_err().kind(), ErrorKind::Disconnected);
    // The handshake takes a few cycles; until the first SIP reads say so.
    let first = r.cycle(None);
    let e = first.odometry.unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Disconnected, "{e}");
    assert!(e.to_string().contains(&r.path()), "{e}");
    assert!(r.until(20, None, |s, _| s.odometry.is_ok()));
    let id = r.d.robot_id().unwrap();
    assert_eq!(
        (id.name.as_str(), id.class.as_str(), id.subclass.as_str()),
        ("Fake P3", "Pioneer", "p3dx-sh")
    );
    assert_eq!(
        r.robot.received[..5],
        [
            Command::plain(command::SYNC0),
            Command::plain(command::SYNC1),
            Command::plain(command::SYNC2),
            Command::plain(command::OPEN),
            Command::sonar(true),
        ]
    );
    assert!(!r.robot.motors);
    r.d.activate().unwrap();
    r.settle_robot();
    assert!(r.robot.motors, "ENABLE 1 reached the robot");
    assert_eq!(r.d.state(), State::Active);

    // Refused commands send nothing.
    let sent = r.d.counters().sent;
    for (bad, kind) in [
        (kin(f64::NAN, 0.0), ErrorKind::Malformed),
        (kin(0.0, f64::INFINITY), ErrorKind::Malformed),
        (kin(0.76, 0.0), ErrorKind::OutOfRange),
        (kin(0.0, -1.8), ErrorKind::OutOfRange),
        (
            BaseCommand::Dynamic {
                force: 1.0,
                torque: 0.0,
            },
            ErrorKind::Malformed,
        ),
    ] {
        let e = r.d.write(r.t, DT, &bad).unwrap_err();
        assert_eq!(e.kind(), kind, "{bad:?}: {e}");
    }
    assert_eq!(
        r.d.write(r.t, 0.0, &kin(0.1, 0.0)).unwrap_err().kind(),
        ErrorKind::OutOfRange
    );
    r.settle_robot();
    assert_eq!(r.d.counters().sent, sent);
    assert_eq!((r.robot.vel, r.robot.rvel), (0, 0));

    // ν = 0.3 m/s, ω = 0.5 rad/s: VEL 300, RVEL 29 (28.6°/s rounded).
    r.robot.sonar_ranges[2] = 1500;
    r.robot.sonar_ranges[3] = 800;
    r.robot.sonar_ranges[4] = 600;
    r.robot.sonar_ranges[5] = 2500;
    r.run(1.0, Some(kin(0.3, 0.5)));
    assert_eq!((r.robot.vel, r.robot.rvel), (300, 29));
    let o = MobileBase::read(&mut r.d, r.t, DT).unwrap();
    // The odometry is at most one SIP cycle behind the robot.
    let lag = 0.3 * 0.1 + 1e-3;
    assert!(
        (o.x - r.robot.x * 1e-3).abs() < lag,
        "{o:?} vs {}",
        r.robot.x
    );
    assert!(
        (o.y - r.robot.y * 1e-3).abs() < lag,
        "{o:?} vs {}",
        r.robot.y
    );
    assert!((o.phi - r.robot.th).abs() < 0.06, "{o:?} vs {}", r.robot.th);
    assert!(o.x > 0.15 && o.phi > 0.3, "{o:?}");
    assert!((o.nu - 0.3).abs() < 1e-9, "{o:?}");
    assert!((o.omega - 29f64.to_radians()).abs() < 1e-9, "{o:?}");
    assert!(o.t <= r.t && o.t > r.t - 0.1 - 1e-9);
    // A whole ring cycle (8 SIPs) has passed: right = sonar 5, front =
    // nearest of 3 and 4, left = sonar 2.
    let got: Vec<_> = r.d.ranges().iter().map(|s| s.unwrap()).collect();
    assert_eq!(
        got.iter().map(|s| (s.range, s.echo)).collect::<Vec<_>>(),
        vec![(2.5, true), (0.6, true), (1.5, true)]
    );
    assert_eq!(r.d.limits(), RangeLimits { min: 0.1, max: 5.0 });
    // Sonar 4 loses its echo (6 m reads as the 5 m maximum), 3 is free.
    r.robot.sonar_ranges[3] = 5000;
    r.robot.sonar_ranges[4] = 6000;
    r.run(1.0, Some(kin(0.3, 0.5)));
    let front = r.d.ranges()[1].unwrap();
    assert_eq!((front.range, front.echo), (5.0, false));
    assert!(r.d.motors_enabled().unwrap());

    // Deactivate: zero velocities, motors off, commands refused.
    r.d.deactivate().unwrap();
    r.settle_robot();
    let n = r.robot.received.len();
    assert_eq!(
        r.robot.received[n - 3..],
        [Command::vel(0), Command::rvel(0), Command::enable(false)]
    );
    assert!(!r.robot.motors && r.robot.vel == 0 && r.robot.rvel == 0);
    assert_eq!(
        r.d.write(r.t, DT, &kin(0.1, 0.0)).unwrap_err().kind(),
        ErrorKind::NotActive
    );
    r.run(0.3, None);
    let o = MobileBase::read(&mut r.d, r.t, DT).unwrap();
    assert_eq!((o.nu, o.omega), (0.0, 0.0));
    assert_eq!(r.d.motors_enabled(), Some(false));

    // Finalize: CLOSE, and the robot waits for a new handshake.
    r.d.finalize().unwrap();
    r.settle_robot();
    assert_eq!(
        r.robot.received.last(),
        Some(&Command::plain(command::CLOSE))
    );
    assert_eq!(r.robot.state, FakeState::Waiting(0));
    let e = MobileBase::read(&mut r.d, r.t + DT, DT).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::NotActive);
    assert_eq!(r.robot.bad_packets, 0, "every packet's checksum was good");
}

#[test]
fn odometry_unwraps_the_15_bit_position_and_the_heading() {
    let mut r = rig();
    // Start 27 cm before the x counter wraps, heading just below +π.
    r.robot.x = 32_500.0;
    r.robot.th = PI - 0.05;
    // Backwards at heading ≈ π (x grows), turning left (across π).
    r.connect();
    let mut prev: Option<Odometry> = None;
    let mut steps = 0;
    for _ in 0..300 {
        let s = r.cycle(Some(kin(-0.5, 0.4)));
        let o = s.odometry.unwrap();
        if let Some(p) = prev {
            assert!((o.x - p.x).abs() < 0.06, "{p:?} -> {o:?}");
            assert!((o.phi - p.phi).abs() < 0.05, "{p:?} -> {o:?}");
        }
        prev = Some(o);
        steps += 1;
    }
    let o = prev.unwrap();
    assert_eq!(steps, 300);
    // The x counter wrapped past 32767 and the heading crossed π (the
    // SIP's theta from +2047 to -2048); odometry follows the robot's
    // unwrapped pose (within one SIP cycle).
    assert!(r.robot.x > 32_767.0 + 300.0, "{}", r.robot.x);
    assert!(r.robot.th > PI + 0.5, "{}", r.robot.th);
    assert!(
        (o.x - r.robot.x * 1e-3).abs() < 0.06,
        "{o:?} vs {}",
        r.robot.x
    );
    assert!((o.phi - r.robot.th).abs() < 0.05, "{o:?} vs {}", r.robot.th);

    // Without the rotvel field, ω comes from the wheel speeds.
    r.robot.extended = false;
    r.run(0.3, Some(kin(0.2, 0.3)));
    let o = MobileBase::read(&mut r.d, r.t, DT).unwrap();
    assert_eq!(r.robot.rvel, 17);
    assert!(r.d.sip().unwrap().rot_vel.is_none());
    assert!((o.omega - 17f64.to_radians()).abs() < 0.01, "{o:?}");
    assert!((o.nu - 0.2).abs() < 1e-3, "{o:?}");
}

#[test]
fn corrupted_truncated_and_implausible_sips_are_errors_never_values() {
    let mut r = rig();
    r.connect();
    r.run(0.5, Some(kin(0.2, 0.0)));
    // A corrupted SIP, the only news of its cycle: an error from both
    // traits in that cycle.
    let before = r.d.counters();
    r.robot.corrupt_next = true;
    let mut seen = None;
    for _ in 0..20 {
        let s = r.cycle(Some(kin(0.2, 0.0)));
        if let Err(e) = s.odometry {
            seen = Some((e, s.ranges));
            break;
        }
        s.ranges.unwrap();
    }
    let (e, ranges) = seen.expect("the corrupted SIP was an error");
    assert_eq!(e, PioneerError::Frame(FrameError::BadChecksum));
    assert_eq!(ranges, Err(e));
    assert!(r.d.counters().broken > before.broken);
    assert_eq!(r.d.counters().sips, before.sips);

    // Truncated: half a SIP, then the next one completes it (checksum
    // fails) and the rescan finds the next SIP inside.
    let before = r.d.counters();
    r.robot.truncate_next = true;
    let mut fresh_after = false;
    for _ in 0..30 {
        let s = r.cycle(Some(kin(0.2, 0.0)));
        if r.d.counters().broken > before.broken && s.odometry.is_ok() {
            fresh_after = true;
            break;
        }
    }
    assert!(fresh_after, "{:?}", r.d.counters());
    assert!(r.d.counters().sips > before.sips);
    r.run(0.3, Some(kin(0.2, 0.0)));
    let o = MobileBase::read(&mut r.d, r.t, DT).unwrap();
    assert!(
        (o.x - r.robot.x * 1e-3).abs() < 0.03,
        "{o:?} vs {}",
        r.robot.x
    );

    // A 3 m position jump between two SIPs is refused; the odometry goes
    // on from the new counters without the jump.
    let x0 = o.x;
    r.robot.jump_next = 3000.0;
    assert!(r.until(20, Some(kin(0.2, 0.0)), |s, _| {
        s.odometry
            .as_ref()
            .is_err_and(|e| e.kind() == ErrorKind::OutOfRange)
    }));
    r.run(0.3, Some(kin(0.2, 0.0)));
    let o = MobileBase::read(&mut r.d, r.t, DT).unwrap();
    assert!(o.x - x0 < 0.5, "no 3 m jump: {x0} -> {}", o.x);
    assert!(o.x > x0, "still moving: {x0} -> {}", o.x);

    // A sonar the ring does not have, a reading below the minimum: the
    // range finder's error, the base's odometry unaffected, the samples
    // unchanged.
    let samples: Vec<_> = r.d.ranges().to_vec();
    for bad in [
        SonarReading {
            number: 20,
            range: 1000,
        },
        SonarReading {
            number: 3,
            range: 50,
        },
    ] {
        r.robot.inject_sonar = Some(bad);
        let mut seen = None;
        for _ in 0..20 {
            let s = r.cycle(Some(kin(0.2, 0.0)));
            s.odometry.unwrap();
            if let Err(e) = s.ranges {
                seen = Some(e);
                break;
            }
        }
        let e = seen.expect("refused reading");
        let want = if bad.number == 20 {
            PioneerError::SonarNumber(20)
        } else {
            PioneerError::Invalid(Invalid::OutOfRange)
        };
        assert_eq!(e, want);
        assert_eq!(r.d.ranges(), &samples[..]);
    }
    assert!(r.d.counters().refused >= 3);
}

#[test]
fn keepalive_holds_off_the_robot_watchdog_and_a_stopped_cycle_trips_it() {
    let mut r = rig();
    r.connect();
    // 6 s of the same command at 100 Hz: the pair is sent once, then
    // refreshed every 0.5 s; the watchdog never trips.
    let sent = r.d.counters().sent;
    r.run(6.0, Some(kin(0.2, 0.0)));
    assert_eq!(r.robot.trips, 0);
    assert_eq!(r.robot.vel, 200);
    assert!((r.robot.x - 1200.0).abs() < 50.0, "{}", r.robot.x);
    let pairs = (r.d.counters().sent - sent) / 2;
    assert!((12..=14).contains(&pairs), "{pairs} VEL/RVEL pairs in 6 s");

    // Inactive: reads alone send PULSE every 0.5 s.
    r.d.deactivate().unwrap();
    r.settle_robot();
    let pulses = r.robot.count(Command::plain(command::PULSE));
    r.run(5.0, None);
    assert_eq!(r.robot.trips, 0);
    let pulses = r.robot.count(Command::plain(command::PULSE)) - pulses;
    assert!((9..=11).contains(&pulses), "{pulses} PULSEs in 5 s");

    // Writes alone (no reads) keep it alive too.
    r.d.activate().unwrap();
    for _ in 0..300 {
        r.t += DT;
        r.robot.service(r.t);
        r.d.write(r.t, DT, &kin(0.1, 0.0)).unwrap();
        r.settle_robot();
    }
    assert_eq!(r.robot.trips, 0);
    assert_eq!(r.robot.vel, 100);
    r.settle_driver();

    // The driver stops being cycled: 2 s after its last packet the robot
    // stops itself.
    let t_stop = r.t;
    let last_rx = r.robot.last_rx;
    assert!(
        t_stop - last_rx <= 0.5 + 1e-9,
        "kept fresh: {last_rx} at {t_stop}"
    );
    let mut x_at_trip = None;
    while r.robot.now < t_stop + 3.0 {
        let t = r.robot.now + DT;
        r.robot.service(t);
        if r.robot.trips == 1 && x_at_trip.is_none() {
            x_at_trip = Some(r.robot.x);
            let after = t - last_rx;
            assert!(
                after > 2.0 && after <= 2.0 + DT + 1e-9,
                "tripped {after} s after"
            );
        }
        if x_at_trip.is_none() {
            assert_eq!(r.robot.vel, 100, "moving until the trip");
        }
    }
    assert_eq!(r.robot.trips, 1);
    assert_eq!((r.robot.vel, r.robot.rvel), (0, 0));
    assert_eq!(Some(r.robot.x), x_at_trip, "no motion after the trip");
}

#[test]
fn silent_robot_is_a_timeout_naming_the_device() {
    let mut r = rig_with(PioneerConfig::default(), |p| {
        let mut f = FakeRobot::new(p);
        f.mute = true;
        f
    });
    r.d.configure().unwrap();
    let path = r.path();
    assert!(path.starts_with("/dev/"), "{path}");
    let mut last = None;
    for _ in 0..250 {
        let s = r.cycle(None);
        last = Some(s.odometry.unwrap_err());
        let e = last.unwrap();
        if e.kind() == ErrorKind::Timeout {
            break;
        }
        assert_eq!(e.kind(), ErrorKind::Disconnected, "{e}");
        assert!(r.t < 2.0 + 2.0 * DT, "no timeout by {}", r.t);
    }
    let e = last.unwrap();
    assert_eq!(e.kind(), ErrorKind::Timeout, "{e}");
    assert!(matches!(e, PioneerError::NoSync { step: 0, .. }), "{e:?}");
    assert!(r.t > 2.0, "not before connect_timeout: {}", r.t);
    let msg = e.to_string();
    assert!(msg.contains(&path) && msg.contains("SYNC0"), "{msg}");
    // SYNC0 was retried every 0.2 s.
    let syncs = r.robot.count(Command::plain(command::SYNC0));
    assert!((10..=12).contains(&syncs), "{syncs} SYNC0");
    let e = RangeFinder::read(&mut r.d, r.t, DT).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Timeout);
}

#[test]
fn robot_going_silent_after_connecting_is_a_timeout_naming_the_device() {
    let mut r = rig();
    r.connect();
    r.run(0.5, Some(kin(0.1, 0.0)));
    r.robot.silent = true;
    let t0 = r.t;
    let mut err = None;
    for _ in 0..100 {
        let s = r.cycle(Some(kin(0.1, 0.0)));
        s.write.unwrap().unwrap();
        if let Err(e) = s.odometry {
            err = Some(e);
            break;
        }
    }
    let e = err.unwrap();
    assert_eq!(e.kind(), ErrorKind::Timeout, "{e}");
    // The last SIP came at most one SIP cycle before t0.
    assert!(r.t - t0 > 0.2 && r.t - t0 < 0.3 + 2.0 * DT, "{}", r.t - t0);
    assert!(e.to_string().contains(&r.path()), "{e}");
    let e = RangeFinder::read(&mut r.d, r.t, DT).unwrap_err();
    assert!(matches!(e, PioneerError::Silent { .. }), "{e:?}");
}

#[test]
fn robot_left_open_by_an_earlier_client_is_closed_and_resynchronised() {
    let mut r = rig_with(PioneerConfig::default(), FakeRobot::open_already);
    r.d.configure().unwrap();
    r.settle_robot();
    assert!(r.until(100, None, |s, _| s.odometry.is_ok()));
    let got = &r.robot.received;
    let close = got
        .iter()
        .position(|&c| c == Command::plain(command::CLOSE))
        .expect("CLOSE sent");
    assert_eq!(
        got[close + 1..close + 5],
        [
            Command::plain(command::SYNC0),
            Command::plain(command::SYNC1),
            Command::plain(command::SYNC2),
            Command::plain(command::OPEN),
        ]
    );
    assert!(r.d.is_open());
}

#[test]
fn hang_up_is_disconnected_naming_the_device() {
    let mut r = rig();
    r.connect();
    let path = r.path();
    let Rig { robot, mut d, t } = r;
    drop(robot);
    let e = MobileBase::read(&mut d, t + DT, DT).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Disconnected, "{e}");
    assert!(e.to_string().contains(&path), "{e}");
    assert!(matches!(e, PioneerError::Link { .. }), "{e:?}");
}

#[test]
fn absent_device_is_a_named_open_error() {
    let path = "/dev/teleop-no-such-pioneer";
    let mut d = Pioneer::new(path, PioneerConfig::default()).unwrap();
    let e = d.configure().unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Disconnected);
    assert!(
        e.to_string()
            .contains("Pioneer (ARCOS) /dev/teleop-no-such-pioneer: no such serial device"),
        "{e}"
    );
    assert_eq!(d.state(), State::Unconfigured);
}

#[test]
fn opens_a_pty_by_path_and_connects() {
    let (master, slave) = pair();
    let path = slave.name().unwrap();
    drop(slave);
    let mut r = Rig {
        robot: FakeRobot::new(master),
        d: Pioneer::new(&path, PioneerConfig::default()).unwrap(),
        t: 0.0,
    };
    r.connect();
    r.run(0.5, Some(kin(0.1, 0.0)));
    assert_eq!(r.robot.vel, 100);
    assert_eq!(r.path(), path);
}

#[test]
fn settings_are_checked_naming_the_field() {
    let d = PioneerConfig::default();
    assert_eq!(d.validate(), Ok(()));
    for (c, field) in [
        (
            PioneerConfig {
                keepalive: 2.0,
                ..d
            },
            "keepalive",
        ),
        (
            PioneerConfig {
                silence: f64::NAN,
                ..d
            },
            "silence",
        ),
        (PioneerConfig { max_nu: 3.0, ..d }, "max_nu"),
        (
            PioneerConfig {
                max_omega: 10.0,
                ..d
            },
            "max_omega",
        ),
        (
            PioneerConfig {
                sensors: [1 << 5, 1 << 16, 1 << 2],
                ..d
            },
            "sensors",
        ),
        (
            PioneerConfig {
                sensors: [1 << 5, 0, 1 << 2],
                ..d
            },
            "sensors",
        ),
        (
            PioneerConfig {
                sonar_count: 0,
                ..d
            },
            "sonar_count",
        ),
        (
            PioneerConfig {
                sonar_max: 0.05,
                ..d
            },
            "sonar_max",
        ),
        (PioneerConfig { baud: 0, ..d }, "baud"),
    ] {
        let e = c.validate().unwrap_err();
        assert_eq!(e.field, field);
        let e = Pioneer::new("/dev/null", c).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Other);
        assert!(e.to_string().contains(&format!("pioneer.{field}")), "{e}");
    }
    // A 32-sonar ring may use sonar 31.
    let c = PioneerConfig {
        sonar_count: 32,
        sensors: [1 << 31, 1, 2],
        ..d
    };
    assert_eq!(c.validate(), Ok(()));
}

#[test]
fn device_names_keep_their_end() {
    assert_eq!(DeviceName::new("/dev/ttyUSB0").as_str(), "/dev/ttyUSB0");
    let long = format!(
        "/dev/serial/by-id/usb-FTDI_FT232R_USB_UART_{}-if00-port0",
        "Ä".repeat(20)
    );
    let n = DeviceName::new(&long);
    assert!(n.as_str().starts_with("...") && long.ends_with(&n.as_str()[3..]));
    assert!(n.as_str().len() <= DeviceName::CAPACITY);
}
