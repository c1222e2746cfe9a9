//! [`AnyBase`] from a `[base] kind = "pioneer"` config against the fake
//! P3-DX on a pseudo-terminal, opened by path as `teleop run` opens it, in
//! lockstep on the test's time (as the driver's own tests: every byte is
//! waited for, bounded; no check depends on wall-clock durations).

use serialport::{SerialPort, TTYPort};

use super::*;
use crate::hil::testutil::nodes;
use crate::pioneer::codec::{Command, command};
use crate::pioneer::fake::FakeRobot;
use crate::testutil::wait;

const DT: f64 = 0.01;

fn kin(nu: f64, omega: f64) -> BaseCommand {
    BaseCommand::Kinematic { nu, omega }
}

/// `[base]` and `[sonar]` of a run, parsed as the runtime's config does.
fn backends(text: &str) -> (BaseBackend, SonarBackend) {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Two {
        base: BaseBackend,
        sonar: SonarBackend,
    }
    let t: Two = toml::from_str(text).unwrap();
    (t.base, t.sonar)
}

/// The fake robot on a pty's master end and the base opened on the path
/// of its slave end.
struct Rig {
    robot: FakeRobot,
    base: AnyBase,
    t: f64,
}

fn pioneer(b: &AnyBase) -> &Pioneer {
    b.pioneer().expect("a Pioneer base")
}

impl Rig {
    fn new(extra: &str, robot: impl FnOnce(TTYPort) -> FakeRobot) -> (Self, String) {
        let (master, slave) = TTYPort::pair().expect("pseudo-terminal pair");
        let path = slave.name().unwrap();
        drop(slave);
        let (b, s) = backends(&format!(
            "[base]\nkind = \"pioneer\"\nport = \"{path}\"\n{extra}\n[sonar]\nkind = \"pioneer\"\n"
        ));
        let (node, _plant) = nodes("select-pioneer");
        let base = b.open(&s, &node, BaseMode::Kinematic).unwrap();
        assert_eq!(base.backend(), "pioneer");
        (
            Self {
                robot: robot(master),
                base,
                t: 0.0,
            },
            path,
        )
    }

    /// One step of the test's clock: the robot takes in what the driver
    /// sent, runs to the new time and answers; the driver's input is
    /// waited for. Returns the new time.
    fn step(robot: &mut FakeRobot, t: &mut f64, base: &AnyBase) -> f64 {
        let p = pioneer(base);
        let out = p.counters().bytes_out;
        wait("bytes did not reach the robot", || {
            robot.bytes_in + robot.pending_input() >= out
        });
        *t += DT;
        robot.service(*t);
        let sent = robot.bytes_out;
        wait("bytes did not reach the driver", || {
            p.counters().bytes_in + p.pending_input() >= sent
        });
        *t
    }

    fn start(&mut self) -> Result<(), AnyBaseError> {
        let (robot, t) = (&mut self.robot, &mut self.t);
        self.base.start(|b| Self::step(robot, t, b))
    }

    /// One slave cycle: both reads, then the command.
    fn cycle(
        &mut self,
        command: BaseCommand,
    ) -> (Result<Odometry, AnyBaseError>, Result<bool, AnyBaseError>) {
        let t = Self::step(&mut self.robot, &mut self.t, &self.base);
        let o = MobileBase::read(&mut self.base, t, DT);
        let r = RangeFinder::read(&mut self.base, t, DT);
        self.base.write(t, DT, &command).unwrap();
        (o, r)
    }

    fn settle_robot(&mut self) {
        let out = pioneer(&self.base).counters().bytes_out;
        let robot = &self.robot;
        wait("bytes did not reach the robot", || {
            robot.bytes_in + robot.pending_input() >= out
        });
        self.robot.receive(self.t);
    }
}

#[test]
fn a_pioneer_base_drives_the_fake_robot_reads_its_ring_and_names_its_port_when_silent() {
    let (mut r, path) = Rig::new("max_nu = 0.5\n", FakeRobot::new);
    assert_eq!(pioneer(&r.base).config().max_nu, 0.5);
    assert_eq!(r.base.state(), State::Unconfigured);
    // The handshake through `start`: SYNC0-2, OPEN, SONAR 1, then the
    // first SIP; activated: ENABLE 1 and zero velocities reach the robot.
    r.start().unwrap();
    r.settle_robot();
    assert_eq!(r.base.state(), State::Active);
    assert_eq!(r.base.mode(), BaseMode::Kinematic);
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
    assert!(r.robot.motors && r.robot.sonar_on);
    assert_eq!(
        pioneer(&r.base).robot_id().unwrap().name.as_str(),
        "Fake P3"
    );

    // A velocity command reaches the robot as VEL / RVEL; its motion comes
    // back as odometry; the ring's ranges come back in the simulator's
    // order (right, front = the nearer of sonars 3 and 4, left).
    r.robot.sonar_ranges[2] = 1500;
    r.robot.sonar_ranges[3] = 800;
    r.robot.sonar_ranges[4] = 600;
    r.robot.sonar_ranges[5] = 2500;
    let mut fresh = 0;
    for _ in 0..150 {
        let (o, s) = r.cycle(kin(0.3, 0.2));
        o.unwrap();
        fresh += usize::from(s.unwrap());
    }
    r.settle_robot();
    assert_eq!((r.robot.vel, r.robot.rvel), (300, 11));
    assert!(fresh >= 3, "{fresh} fresh sonar reads in 1.5 s");
    let o = MobileBase::read(&mut r.base, r.t, DT).unwrap();
    assert!((o.nu - 0.3).abs() < 1e-3 && o.x > 0.3, "{o:?}");
    let ranges: Vec<f64> = r
        .base
        .ranges()
        .iter()
        .map(|s| s.expect("every sensor read").range)
        .collect();
    assert_eq!(ranges, [2.5, 0.6, 1.5]);
    assert_eq!(r.base.limits().max, 5.0);
    // Refused beyond the configured max_nu, nothing sent.
    let e = r.base.write(r.t, DT, &kin(0.6, 0.0)).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::OutOfRange, "{e}");

    // The robot goes silent: both traits fail naming the port; the zero
    // command the slave's core then sends reaches the robot.
    r.robot.silent = true;
    let mut seen = None;
    for _ in 0..60 {
        let t = Rig::step(&mut r.robot, &mut r.t, &r.base);
        let o = MobileBase::read(&mut r.base, t, DT);
        let s = RangeFinder::read(&mut r.base, t, DT);
        if let (Err(o), Err(s)) = (o, s) {
            seen = Some((o, s));
            break;
        }
    }
    let (o, s) = seen.expect("silence was an error");
    assert_eq!(o.kind(), ErrorKind::Timeout, "{o}");
    assert_eq!(s.kind(), ErrorKind::Timeout, "{s}");
    assert!(o.to_string().contains(&path), "{o}");
    assert!(s.to_string().contains(&path), "{s}");
    r.base.write(r.t, DT, &kin(0.0, 0.0)).unwrap();
    r.settle_robot();
    assert_eq!((r.robot.vel, r.robot.rvel), (0, 0));

    // Deactivate and finalize: motors off, CLOSE, port closed.
    r.base.deactivate().unwrap();
    r.base.finalize().unwrap();
    r.settle_robot();
    assert!(!r.robot.motors);
    assert_eq!(
        r.robot.received.last(),
        Some(&Command::plain(command::CLOSE))
    );
    assert_eq!(r.base.state(), State::Finalized);
}

#[test]
fn a_robot_that_never_answers_fails_start_naming_the_port() {
    let (mut r, path) = Rig::new("connect_timeout = 0.5\n", |p| {
        let mut f = FakeRobot::new(p);
        f.mute = true;
        f
    });
    let e = r.start().unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Timeout, "{e}");
    let text = e.to_string();
    assert!(
        text.contains(&path) && text.contains("no answer to SYNC0"),
        "{text}"
    );
    // Given up after the configured 0.5 s of the caller's time, not the
    // default 2 s.
    assert!(r.t < 1.0, "{}", r.t);
    assert_eq!(r.base.state(), State::Finalized);
}

#[test]
fn an_absent_port_fails_start_naming_it() {
    let (b, s) = backends(
        "[base]\nkind = \"pioneer\"\nport = \"/dev/teleop-no-such-pioneer\"\n[sonar]\nkind = \"pioneer\"\n",
    );
    let (node, _plant) = nodes("select-pioneer-absent");
    let mut base = b.open(&s, &node, BaseMode::Kinematic).unwrap();
    let e = base.start(|_| 0.0).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Disconnected);
    assert!(e.to_string().contains("/dev/teleop-no-such-pioneer"), "{e}");
}

#[test]
fn bad_pairs_modes_and_settings_are_refused_naming_them() {
    let (node, _plant) = nodes("select-pioneer-bad");
    let pioneer = "[base]\nkind = \"pioneer\"\nport = \"/dev/null\"\n";
    let cases = [
        // The Pioneer's ring without a Pioneer.
        (
            "[base]\nkind = \"sim\"\n[sonar]\nkind = \"pioneer\"\n".to_owned(),
            BaseMode::Kinematic,
            "WMR sonar ring: invalid parameter `kind`: \"pioneer\" is the sonar ring of a Pioneer base",
        ),
        // The plant's sonars with a real robot.
        (
            format!("{pioneer}[sonar]\nkind = \"sim\"\n"),
            BaseMode::Kinematic,
            "backend `sim` for the WMR sonar ring: invalid parameter `kind`",
        ),
        (
            format!("{pioneer}[sonar]\nkind = \"pioneer\"\n"),
            BaseMode::Dynamic,
            "backend `pioneer` for the WMR base: invalid parameter `kind`: a Pioneer takes velocity commands",
        ),
        (
            format!("{pioneer}max_nu = 3.0\n[sonar]\nkind = \"pioneer\"\n"),
            BaseMode::Kinematic,
            "WMR base: invalid parameter `max_nu`",
        ),
        (
            format!("{pioneer}connect_timeout = 0.0\n[sonar]\nkind = \"pioneer\"\n"),
            BaseMode::Kinematic,
            "WMR base: invalid parameter `connect_timeout`",
        ),
        (
            format!("{pioneer}[sonar]\nkind = \"pioneer\"\nsensors = [[5], [], [2]]\n"),
            BaseMode::Kinematic,
            "WMR sonar ring: invalid parameter `sensors`",
        ),
        (
            format!("{pioneer}[sonar]\nkind = \"pioneer\"\nsensors = [[5], [16], [2]]\n"),
            BaseMode::Kinematic,
            "WMR sonar ring: invalid parameter `sensors`",
        ),
        (
            format!("{pioneer}[sonar]\nkind = \"pioneer\"\nmin_range = 0.3\nmax_range = 0.2\n"),
            BaseMode::Kinematic,
            "WMR sonar ring: invalid parameter `max_range`",
        ),
    ];
    for (text, mode, want) in cases {
        let (b, s) = backends(&text);
        let e = b.open(&s, &node, mode).unwrap_err().to_string();
        assert!(e.contains(want), "{text:?}: {e}");
    }
    // A misspelt key of the Pioneer is a parse error naming it.
    let e = toml::from_str::<BaseBackend>("kind = \"pioneer\"\nport = \"/dev/null\"\nbuad = 1\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("buad"), "{e}");
    let e = toml::from_str::<BaseBackend>("kind = \"pioneer\"\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("port"), "{e}");
}
