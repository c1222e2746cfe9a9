//! `teleop run`'s WMR slave on a Pioneer base (`[backends.base] kind =
//! "pioneer"`, `[backends.sonar] kind = "pioneer"`; feature `pioneer`, in
//! `real`): the slave role's builder (`roles::slave`, as `teleop run
//! --role slave` calls it) opens the configured serial port, runs the
//! ARCOS handshake and activates the robot; the slave loop's ticks then
//! read its SIPs (odometry and the sonar ring) and keep it commanded; a
//! robot that goes silent makes the loop's reads fail, and its end stops
//! the robot (`ENABLE 0`, `CLOSE`). A port where nothing answers, or no
//! port, fails the slave's build with an error naming the device.
//!
//! The robot here is a small ARCOS responder on the master end of a
//! pseudo-terminal, on its own thread in real time (the loop's clock is
//! `CLOCK_MONOTONIC`, as in a run). Every wait is bounded and is a bound
//! on a failure, never a measurement. The driver's protocol details (the
//! velocity commands' encoding, odometry, the ring's mapping, broken
//! SIPs) are tested in lockstep against `teleop-drivers`' fake P3-DX
//! (`pioneer::driver::tests`, `select::base::tests`).

#![cfg(feature = "real")]

use std::ffi::CStr;
use std::fs::File;
use std::io::{Read, Write};
use std::os::fd::{FromRawFd, OwnedFd};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use teleop_drivers::pioneer::codec::{
    Arg, Command, FLAG_MOTORS_ENABLED, Framer, RobotId, Sip, SonarReading, command,
};
use teleop_rt::{Clock, MonotonicClock};
use teleop_runtime::config::AnyRunConfig;
use teleop_runtime::run::thread::RtLoop;
use teleop_runtime::run::wmr::roles;
use teleop_topics::open_node;

/// A pseudo-terminal: its master end (the robot's side) and the path of
/// its slave end (the port the config names).
fn pty() -> (File, String) {
    // SAFETY: plain libc calls on a descriptor this function owns; the
    // name buffer is NUL-terminated by ptsname_r on success.
    unsafe {
        let fd = libc::posix_openpt(libc::O_RDWR | libc::O_NOCTTY | libc::O_NONBLOCK);
        assert!(fd >= 0, "posix_openpt");
        let fd = OwnedFd::from_raw_fd(fd);
        use std::os::fd::AsRawFd;
        assert_eq!(libc::grantpt(fd.as_raw_fd()), 0);
        assert_eq!(libc::unlockpt(fd.as_raw_fd()), 0);
        let mut buf = [0 as libc::c_char; 128];
        assert_eq!(
            libc::ptsname_r(fd.as_raw_fd(), buf.as_mut_ptr(), buf.len()),
            0
        );
        let name = CStr::from_ptr(buf.as_ptr()).to_str().unwrap().to_owned();
        (File::from(fd), name)
    }
}

/// What the responder saw and does.
#[derive(Default)]
struct Robot {
    /// Every client command, in order.
    received: Vec<Command>,
    /// Stop sending SIPs.
    silent: bool,
    motors: bool,
    /// Setpoints, mm/s and °/s.
    vel: i16,
    rvel: i16,
}

/// An ARCOS server: the SYNC0/1/2 handshake, then after `OPEN` a SIP
/// every 100 ms (odometry at rest, two of the 16 sonars per SIP, every
/// one at 1.2 m), until `stop`.
fn responder(mut port: File, robot: Arc<Mutex<Robot>>, stop: Arc<AtomicBool>) -> JoinHandle<()> {
    std::thread::spawn(move || {
        let mut framer = Framer::new();
        let mut waiting = Some(0u8);
        let mut open = false;
        let mut next_sip = Instant::now();
        let mut cursor = 0u8;
        let mut buf = [0u8; 512];
        while !stop.load(Ordering::Relaxed) {
            let n = port.read(&mut buf).unwrap_or(0);
            let mut rest = &buf[..n];
            while !rest.is_empty() {
                let took = framer.feed(rest);
                rest = &rest[took..];
                while let Some(p) = framer.next_packet() {
                    let Some(c) = p.ok().and_then(|p| Command::decode(p.data()).ok()) else {
                        continue;
                    };
                    let mut r = robot.lock().unwrap();
                    r.received.push(c);
                    match (waiting, c.code, c.arg) {
                        (Some(k), code, Arg::None) if code == k && k < 2 => {
                            port.write_all(c.encode().as_bytes()).unwrap();
                            waiting = Some(k + 1);
                        }
                        (Some(_), command::SYNC0, Arg::None) => {
                            // A retried handshake starts again.
                            port.write_all(c.encode().as_bytes()).unwrap();
                            waiting = Some(1);
                        }
                        (Some(2), command::SYNC2, Arg::None) => {
                            let id = RobotId::encode("Bench P3", "Pioneer", "p3dx-sh").unwrap();
                            port.write_all(id.as_bytes()).unwrap();
                            waiting = None;
                        }
                        (None, command::OPEN, _) if !open => {
                            open = true;
                            next_sip = Instant::now();
                        }
                        (None, command::CLOSE, _) => {
                            open = false;
                            waiting = Some(0);
                            r.motors = false;
                        }
                        (None, command::ENABLE, Arg::Int(v)) => r.motors = v != 0,
                        (None, command::VEL, Arg::Int(v)) => r.vel = v as i16,
                        (None, command::RVEL, Arg::Int(v)) => r.rvel = v as i16,
                        _ => {}
                    }
                }
            }
            let now = Instant::now();
            if open && now >= next_sip {
                next_sip += Duration::from_millis(100);
                let r = robot.lock().unwrap();
                if !r.silent {
                    let mut s = Sip::default();
                    s.flags = if r.motors { FLAG_MOTORS_ENABLED } else { 0 };
                    let readings: Vec<SonarReading> = (0..2)
                        .map(|_| {
                            cursor = (cursor + 1) % 16;
                            SonarReading {
                                number: cursor,
                                range: 1200,
                            }
                        })
                        .collect();
                    s.set_sonars(&readings).unwrap();
                    port.write_all(s.encode().as_bytes()).unwrap();
                }
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    })
}

fn user(path: &str, extra: &str) -> String {
    format!(
        "[backends.base]\nkind = \"pioneer\"\nport = \"{path}\"\n{extra}\n\
         [backends.sonar]\nkind = \"pioneer\"\n"
    )
}

/// The slave of `wmr_fig5_12_kin_heading_short` (a kinematic mode) with
/// `user` merged, built as `teleop run --role slave` builds it.
fn slave(user: &str, name: &str) -> Result<roles::Slave, String> {
    let AnyRunConfig::Wmr(cfg) =
        AnyRunConfig::load(Some(user), Some("wmr_fig5_12_kin_heading_short")).unwrap()
    else {
        panic!("not a WMR run")
    };
    let ns = format!("teleop-test-{}-{name}", std::process::id());
    let node = open_node(&ns, "slave").unwrap();
    let t0 = MonotonicClock::new().now() as f64 * 1e-9;
    roles::slave(Arc::new(cfg), false, 7)(&node, t0)
}

/// Wait (bounded: 5 s, looking every ms) until the robot shows `done`.
fn wait_for(robot: &Mutex<Robot>, what: &str, done: impl Fn(&Robot) -> bool) {
    for _ in 0..5000 {
        if done(&robot.lock().unwrap()) {
            return;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    panic!("{what} within 5 s: {:?}", robot.lock().unwrap().received);
}

fn count(r: &Mutex<Robot>, c: Command) -> usize {
    r.lock()
        .unwrap()
        .received
        .iter()
        .filter(|&&x| x == c)
        .count()
}

#[test]
fn the_slave_connects_to_a_pioneer_reads_its_ring_and_stops_it() {
    let (port, path) = pty();
    let robot = Arc::new(Mutex::new(Robot::default()));
    let stop = Arc::new(AtomicBool::new(false));
    let peer = responder(port, robot.clone(), stop.clone());
    let mut slave = slave(&user(&path, "connect_timeout = 3.0\n"), "pioneer-slave")
        .expect("the slave connects");
    // The handshake and the activation reached the robot.
    wait_for(&robot, "ENABLE 1 reached the robot", |r| r.motors);
    {
        let r = robot.lock().unwrap();
        assert_eq!(
            r.received[..5],
            [
                Command::plain(command::SYNC0),
                Command::plain(command::SYNC1),
                Command::plain(command::SYNC2),
                Command::plain(command::OPEN),
                Command::sonar(true),
            ],
            "{:?}",
            r.received
        );
    }
    // The loop at 500 Hz on CLOCK_MONOTONIC until the whole ring has been
    // read (16 sonars at two per 100 ms SIP) and the keep-alive refreshed
    // the zero command (every 0.5 s), bounded at 10 s.
    let clock = MonotonicClock::new();
    let secs = || clock.now() as f64 * 1e-9;
    let vel0 = count(&robot, Command::vel(0));
    let mut ticks = 0;
    while ticks < 5000 {
        slave.tick(secs(), 0.002);
        ticks += 1;
        std::thread::sleep(Duration::from_millis(2));
        let s = slave.summary();
        if s.counts.sonar_readings >= 2 && count(&robot, Command::vel(0)) >= vel0 + 2 {
            break;
        }
    }
    let s = slave.summary();
    assert!(s.counts.sonar_readings >= 2, "{s:?} after {ticks} ticks");
    assert!(count(&robot, Command::vel(0)) >= vel0 + 2, "{s:?}");
    assert_eq!(s.counts.write_errors, 0, "{s:?}");
    let bad = s.counts.bad_readings;
    // Silence: the loop's reads fail (the odometry silent, the ring
    // silent), the robot's setpoints stay zero.
    robot.lock().unwrap().silent = true;
    for _ in 0..2500 {
        slave.tick(secs(), 0.002);
        std::thread::sleep(Duration::from_millis(2));
        let c = slave.summary().counts;
        if c.bad_readings > bad + 10 && c.sonar_errors > 10 {
            break;
        }
    }
    let c = slave.summary().counts;
    assert!(c.bad_readings > bad + 10 && c.sonar_errors > 10, "{c:?}");
    {
        let r = robot.lock().unwrap();
        assert_eq!((r.vel, r.rvel), (0, 0));
    }
    // The run's end: motors off, CLOSE.
    slave.safe_stop(secs());
    wait_for(&robot, "CLOSE reached the robot", |r| {
        r.received.last() == Some(&Command::plain(command::CLOSE))
    });
    stop.store(true, Ordering::Relaxed);
    peer.join().unwrap();
    let r = robot.lock().unwrap();
    assert!(!r.motors, "ENABLE 0 reached the robot");
    assert_eq!(r.received.last(), Some(&Command::plain(command::CLOSE)));
}

#[test]
fn a_port_where_no_robot_answers_fails_the_slave_naming_it() {
    let (_port, path) = pty();
    let e = slave(&user(&path, "connect_timeout = 0.3\n"), "pioneer-mute")
        .err()
        .expect("nothing answers");
    assert!(e.contains(&path) && e.contains("no answer to SYNC0"), "{e}");
    let e = slave(&user("/dev/teleop-no-such-pioneer", ""), "pioneer-absent")
        .err()
        .expect("no such port");
    assert!(e.contains("/dev/teleop-no-such-pioneer"), "{e}");
}

/// Not a check: a robot for a manual `teleop run --role slave` (run with
/// `-- --ignored --nocapture serve`; it prints the port to put in
/// `[backends.base] port` and answers for `TELEOP_SERVE_SECONDS`, 30 by
/// default, then prints what it received).
#[test]
#[ignore = "not a check: an ARCOS responder serving a manual `teleop run --role slave` for TELEOP_SERVE_SECONDS (run with `-- --ignored --nocapture serve`)"]
fn serve_a_responder_for_a_manual_run() {
    let (port, path) = pty();
    let robot = Arc::new(Mutex::new(Robot::default()));
    let stop = Arc::new(AtomicBool::new(false));
    let peer = responder(port, robot.clone(), stop.clone());
    // Keep the slave end open too: the master end reads EIO while no
    // process has it open (between two runs).
    let _hold = File::options().read(true).write(true).open(&path).unwrap();
    println!("port = \"{path}\"");
    let secs = std::env::var("TELEOP_SERVE_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(30);
    std::thread::sleep(Duration::from_secs(secs));
    stop.store(true, Ordering::Relaxed);
    peer.join().unwrap();
    let r = robot.lock().unwrap();
    let codes: Vec<u8> = r.received.iter().map(|c| c.code).collect();
    println!(
        "received {} commands: first {:?}, last {:?}; VEL 0 x{}, motors {}",
        r.received.len(),
        &codes[..codes.len().min(8)],
        r.received.last(),
        r.received.iter().filter(|&&c| c == Command::vel(0)).count(),
        r.motors
    );
}
