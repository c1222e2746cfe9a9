use super::*;
use crate::mavlink::codec::tests::sys_status;
use crate::mavlink::codec::{ARDUCOPTER_MODE_GUIDED, ARDUCOPTER_MODE_LAND};
use crate::mavlink::fake::FakeVehicle;
use crate::testutil::{UAV_DT, UavLockstep, UavStep, wait};
use nalgebra::Vector3;
use std::time::{Duration, Instant};

const DT: f64 = UAV_DT;

/// The driver against [`FakeVehicle`] on 127.0.0.1, in lockstep: each
/// cycle the vehicle runs to the cycle's time, the driver reads until it
/// has every datagram the vehicle sent (bounded), and the vehicle takes in
/// every datagram the driver sent at the time it was sent. Time is the
/// test's; no check depends on wall-clock durations.
struct Rig {
    v: FakeVehicle,
    d: Mavlink,
    t: f64,
}

fn rig_for(autopilot: Autopilot) -> Rig {
    let v = FakeVehicle::new(autopilot);
    let mut c = MavlinkConfig::px4("127.0.0.1:0".parse().unwrap(), v.addr());
    c.autopilot = autopilot;
    Rig {
        v,
        d: Mavlink::new(c),
        t: 0.0,
    }
}

fn rig() -> Rig {
    rig_for(Autopilot::Px4)
}

/// A command: 12 N (0.4 of 30 N), (0.2, −0.4, 0.8) rad/s.
fn cmd() -> UavCommand {
    UavCommand {
        thrust: 12.0,
        body_rates: Vector3::new(0.2, -0.4, 0.8),
        ..UavCommand::default()
    }
}

impl Rig {
    /// Read at `t` until the driver has every datagram the vehicle sent.
    fn read(&mut self) -> Result<UavStatus, MavlinkError> {
        let mut r = self.d.read(self.t, DT);
        let (d, v, t) = (&mut self.d, &self.v, self.t);
        wait("the vehicle's datagrams did not reach the driver", || {
            if d.datagrams_received() >= v.datagrams_out {
                return true;
            }
            r = d.read(t, DT);
            false
        });
        r
    }

    fn settle_vehicle(&mut self) {
        self.v.receive(self.t, self.d.datagrams_sent());
    }

    /// Configure, cycle until the vehicle's heartbeat arrives (it learns
    /// the ground station's address from the driver's first heartbeat and
    /// answers from its next one), activate.
    fn connect(&mut self) {
        self.d.configure().unwrap();
        assert!(self.until(300, None, |r| r.d.vehicle_heartbeat().is_some()));
        self.d.activate().unwrap();
    }

    /// Connect, then write until the heartbeat shows the offboard mode.
    fn engage(&mut self) {
        self.connect();
        assert!(self.until(300, Some(cmd()), |r| r.d.offboard_engaged()));
    }

    /// `MAV_CMD_DO_SET_MODE` commands the vehicle took in so far.
    fn mode_requests(&self) -> usize {
        self.v
            .commands
            .iter()
            .filter(|(_, c)| c.command == MavCmd::MAV_CMD_DO_SET_MODE)
            .count()
    }
}

impl UavLockstep for Rig {
    type Error = MavlinkError;

    /// The vehicle runs to the cycle's time (sending what is due), the
    /// driver reads it all, writes, the vehicle takes that in.
    fn cycle(&mut self, command: Option<UavCommand>) -> UavStep<MavlinkError> {
        self.t += DT;
        self.v.service(self.t);
        let status = self.read();
        let write = command.map(|c| self.d.write(self.t, DT, &c));
        self.settle_vehicle();
        (status, write)
    }
}

#[test]
fn fake_vehicle_on_loopback_values_stream_rate_mode_and_stop() {
    let mut r = rig();
    assert_eq!(
        r.d.write(0.0, DT, &cmd()).unwrap_err().kind(),
        ErrorKind::NotActive
    );
    r.d.configure().unwrap();
    assert_eq!(r.d.activate().unwrap_err(), MavlinkError::Silent);
    // The first read sends the GCS heartbeat: the vehicle learns the
    // address from it.
    let _ = r.cycle(None);
    assert_eq!(r.v.gcs_heartbeats, 1);
    let gcs = r.v.gcs().unwrap();
    r.v.send(&sys_status(11_800));
    r.v.send_bytes(gcs, b"\xfd\x09garbage");
    assert!(r.until(200, None, |r| r.d.vehicle_heartbeat().is_some()
        && r.d.malformed_datagrams() == 1));
    let s = r.cycle(None).0.unwrap();
    assert!(s.armed && s.flying && (s.battery_voltage - 11.8).abs() < 1e-9);
    assert!(!r.d.offboard_engaged());

    // Activation sends nothing; a disarmed vehicle refuses OFFBOARD, and
    // the request goes with the setpoints, once a second.
    r.v.armed = false;
    let sent = r.d.datagrams_sent();
    r.d.activate().unwrap();
    assert_eq!(r.d.datagrams_sent(), sent);
    r.fly(2.5, cmd());
    assert_eq!(r.v.setpoints.len(), 250);
    assert_eq!((r.mode_requests(), r.v.refused_modes), (3, 3));
    for (_, c) in &r.v.commands {
        assert_eq!((c.param1, c.param2, c.target_system), (1.0, 6.0, 1));
    }
    // Armed: the next request engages; once the heartbeat shows it, no
    // more requests.
    r.v.armed = true;
    assert!(r.until(300, Some(cmd()), |r| r.d.offboard_engaged()));
    assert!(r.v.offboard());
    let requests = r.mode_requests();
    r.fly(2.0, cmd());
    assert_eq!(r.mode_requests(), requests);

    // Refused commands send nothing.
    let sent = r.d.datagrams_sent();
    for bad in [
        UavCommand {
            thrust: f64::NAN,
            ..cmd()
        },
        UavCommand {
            thrust: 31.0,
            ..cmd()
        },
        UavCommand {
            thrust: -1.0,
            ..cmd()
        },
        UavCommand {
            body_rates: Vector3::new(0.0, 7.0, 0.0),
            ..cmd()
        },
    ] {
        assert!(r.d.write(r.t, DT, &bad).is_err());
    }
    assert_eq!(r.d.datagrams_sent(), sent);

    // Stream rate: 1 s of a 1 kHz loop sends 100 setpoints (100 Hz cap),
    // 1 s of a 50 Hz loop sends 50 (every cycle).
    let before = r.v.setpoints.len();
    let t0 = (r.t * 1e3).ceil() / 1e3 + 0.01;
    for i in 0..1000 {
        r.d.write(t0 + f64::from(i) * 1e-3, 1e-3, &cmd()).unwrap();
    }
    let t1 = t0 + 1.0;
    for i in 0..50 {
        r.d.write(t1 + f64::from(i) * 0.02, 0.02, &cmd()).unwrap();
    }
    r.t = t1 + 1.0;
    r.settle_vehicle();
    assert_eq!(r.v.setpoints.len(), before + 150);
    for (_, s) in &r.v.setpoints {
        assert_eq!(s.type_mask.bits(), 128, "attitude ignored");
        assert_eq!(s.thrust, 0.4, "12 N of 30 N");
        assert_eq!(
            (s.body_roll_rate, s.body_pitch_rate, s.body_yaw_rate),
            (0.2, -0.4, 0.8)
        );
        assert_eq!((s.target_system, s.target_component), (1, 1));
    }
    // Time stamps of the 1 kHz part: 10 ms apart.
    let ms: Vec<u32> = r.v.setpoints[before..before + 100]
        .iter()
        .map(|(_, s)| s.time_boot_ms)
        .collect();
    assert!(ms.windows(2).all(|w| w[1] - w[0] == 10), "{ms:?}");

    // E-stop: zero thrust and a forced disarm, then nothing accepted.
    let (setpoints, commands) = (r.v.setpoints.len(), r.v.commands.len());
    r.d.emergency_stop().unwrap();
    r.settle_vehicle();
    assert_eq!(r.v.setpoints.len(), setpoints + 1);
    assert_eq!(r.v.setpoints[setpoints].1.thrust, 0.0);
    assert_eq!(r.v.commands.len(), commands + 1);
    let c = &r.v.commands[commands].1;
    assert_eq!(c.command, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM);
    assert_eq!((c.param1, c.param2), (0.0, FORCE_DISARM_MAGIC));
    assert!(!r.v.armed);
    assert_eq!(
        r.d.write(r.t + DT, DT, &cmd()).unwrap_err().kind(),
        ErrorKind::NotActive
    );

    // Silence: no heartbeat for more than 3 s of loop time.
    let e = r.d.read(r.t + 3.5, DT).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Timeout);
    assert!(
        e.to_string()
            .starts_with("MAVLink vehicle (UDP): no HEARTBEAT")
    );
    r.d.finalize().unwrap();
}

#[test]
fn a_written_driver_keeps_px4_in_offboard_and_a_caller_that_stops_writing_trips_its_failsafe() {
    let mut r = rig();
    r.engage();
    // 5 s of a 100 Hz loop: OFFBOARD throughout.
    for _ in 0..500 {
        let (s, w) = r.cycle(Some(cmd()));
        s.unwrap();
        w.unwrap().unwrap();
        assert!(r.v.offboard() && r.v.timeouts == 0);
    }

    // The loop stays alive (reads, so GCS heartbeats) but writes nothing:
    // PX4 leaves OFFBOARD for COM_OBL_RC_ACT's mode COM_OF_LOSS_T after
    // the last setpoint it received; the driver repeats nothing.
    let last = r.v.last_setpoint.unwrap();
    let setpoints = r.v.setpoints.len();
    let hb = r.v.gcs_heartbeats;
    assert!(r.until(200, None, |r| r.v.timeouts == 1));
    let after = r.v.timed_out_at.unwrap() - last;
    assert!(
        after > 1.0 && after <= 1.0 + DT + 1e-9,
        "OFFBOARD left {after} s after the last setpoint"
    );
    assert_eq!(r.v.custom_mode, r.v.loss_mode, "AUTO.LAND");
    assert_eq!(r.v.setpoints.len(), setpoints, "nothing re-sent");
    assert!(r.v.gcs_heartbeats > hb, "the loop was alive");

    // The driver sees the mode in the next heartbeat and commands no
    // more: a refused write sends nothing, and it never asks for OFFBOARD
    // again while the caller keeps writing for 4 s.
    assert!(r.until(110, None, |r| r.d.offboard_lost()));
    let requests = r.mode_requests();
    for _ in 0..400 {
        let (_, w) = r.cycle(Some(cmd()));
        assert_eq!(w.unwrap(), Err(MavlinkError::ModeLost));
    }
    assert_eq!(r.v.setpoints.len(), setpoints);
    assert_eq!(r.mode_requests(), requests);
    let e = MavlinkError::ModeLost;
    assert_eq!(e.kind(), ErrorKind::NotActive);
    assert!(e.to_string().contains("left the offboard/guided mode"));

    // The vehicle lands and disarms (COM_DISARM_LAND), as its status
    // shows.
    assert!(r.until(600, None, |r| {
        r.d.vehicle_heartbeat()
            .is_some_and(|h| h.base_mode & 128 == 0)
    }));
    let s = r.cycle(None).0.unwrap();
    assert!(!s.armed && !s.flying, "{s:?}");
}

#[test]
fn a_dead_loop_trips_px4s_offboard_loss_on_the_vehicles_clock() {
    let mut r = rig();
    r.engage();
    r.fly(1.0, cmd());
    let last = r.v.last_setpoint.unwrap();
    let hb = r.v.gcs_heartbeats;
    let setpoints = r.v.setpoints.len();
    // Neither reads nor writes: the vehicle's clock alone runs on, and it
    // takes in whatever still arrives (1 ms of wall time a step lets a
    // driver that sends by itself be heard; nothing is timed by it).
    while r.v.now < last + 2.0 {
        let t = r.v.now + DT;
        r.v.service(t);
        std::thread::sleep(Duration::from_millis(1));
        r.v.drain(t);
        if r.v.timed_out_at.is_none() {
            assert!(r.v.offboard());
        }
    }
    assert_eq!(r.v.setpoints.len(), setpoints, "nothing sent by itself");
    let after = r.v.timed_out_at.unwrap() - last;
    assert!(after > 1.0 && after <= 1.0 + DT + 1e-9, "{after} s");
    assert_eq!(r.v.custom_mode, r.v.loss_mode);
    assert_eq!(r.v.gcs_heartbeats, hb, "the GCS heartbeat stopped too");
}

#[test]
fn deactivate_finalize_and_drop_ask_for_land_and_send_nothing_more() {
    let mut r = rig();
    r.engage();
    r.fly(1.0, cmd());
    let setpoints = r.v.setpoints.len();
    let commands = r.v.commands.len();
    r.d.deactivate().unwrap();
    r.settle_vehicle();
    assert_eq!(
        r.v.setpoints.len(),
        setpoints,
        "no setpoint, no zero thrust"
    );
    assert_eq!(r.v.commands.len(), commands + 1);
    let c = &r.v.commands[commands].1;
    assert_eq!(c.command, MavCmd::MAV_CMD_DO_SET_MODE);
    assert_eq!((c.param1, c.param2, c.param3), (1.0, 4.0, 6.0), "AUTO.LAND");
    assert_eq!(r.v.custom_mode, r.v.loss_mode, "landing at once");
    assert_eq!(r.v.timeouts, 0, "not by the vehicle's timeout");

    // Inactive for 3 s with a caller still writing: the GCS heartbeat
    // only.
    let sent = r.d.datagrams_sent();
    let hb = r.v.gcs_heartbeats;
    for _ in 0..300 {
        let (s, w) = r.cycle(Some(cmd()));
        s.unwrap();
        assert_eq!(w.unwrap().unwrap_err().kind(), ErrorKind::NotActive);
    }
    assert_eq!(r.v.setpoints.len(), setpoints);
    assert_eq!(r.v.commands.len(), commands + 1);
    let heartbeats = (r.v.gcs_heartbeats - hb) as u64;
    assert_eq!(heartbeats, 3);
    assert_eq!(r.d.datagrams_sent() - sent, heartbeats);

    // A driver that never engaged leaves the pilot's mode alone.
    let mut r = rig();
    r.connect();
    let mode = r.v.custom_mode;
    r.d.deactivate().unwrap();
    let _ = r.cycle(None);
    assert_eq!((r.v.commands.len(), r.v.custom_mode), (0, mode));

    // Finalize and drop of an engaged driver land it the same way.
    let mut r = rig();
    r.engage();
    r.d.finalize().unwrap();
    r.settle_vehicle();
    assert_eq!(r.v.custom_mode, r.v.loss_mode);
    let mut r = rig();
    r.engage();
    let total = r.d.datagrams_sent() + 1;
    let Rig { mut v, d, t } = r;
    drop(d);
    v.receive(t, total);
    assert_eq!(v.custom_mode, v.loss_mode);
}

#[test]
fn arducopter_levels_after_guid_timeout_stays_guided_and_deactivate_lands() {
    let mut r = rig_for(Autopilot::ArduPilot {
        mode: ARDUCOPTER_MODE_GUIDED,
    });
    r.engage();
    assert_eq!(r.v.custom_mode, ARDUCOPTER_MODE_GUIDED);
    r.fly(1.0, cmd());
    let last = r.v.last_setpoint.unwrap();
    assert!(r.until(400, None, |r| r.v.timeouts == 1));
    let after = r.v.timed_out_at.unwrap() - last;
    assert!(
        after > 3.0 && after <= 3.0 + DT + 1e-9,
        "levelled {after} s after the last setpoint"
    );
    assert!(
        r.v.holding && r.v.offboard(),
        "level and hold, still GUIDED"
    );
    // Still GUIDED, so the driver may command again: the next setpoint
    // ends the hold.
    r.fly(2.0, cmd());
    assert!(!r.d.offboard_lost() && !r.v.holding);
    r.d.deactivate().unwrap();
    r.settle_vehicle();
    let c = &r.v.commands.last().unwrap().1;
    assert_eq!((c.command, c.param2), (MavCmd::MAV_CMD_DO_SET_MODE, 9.0));
    assert_eq!(r.v.custom_mode, ARDUCOPTER_MODE_LAND);
}

#[test]
fn silent_vehicle_is_a_named_timeout_and_garbage_is_counted() {
    let peer = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut c = MavlinkConfig::px4("127.0.0.1:0".parse().unwrap(), peer.local_addr().unwrap());
    c.silence = 0.5;
    let mut d = Mavlink::new(c);
    d.configure().unwrap();
    let me = d.local_addr().unwrap();
    for _ in 0..3 {
        peer.send_to(&[0xfd; 40], me).unwrap();
    }
    let deadline = Instant::now() + Duration::from_secs(5);
    let mut t = 0.0;
    while d.malformed_datagrams() < 3 {
        let e = d.read(t, 0.01).unwrap_err();
        assert!(matches!(
            e,
            MavlinkError::Malformed(_) | MavlinkError::Silent
        ));
        assert!(Instant::now() < deadline);
        t += 0.001;
        std::thread::sleep(Duration::from_millis(1));
    }
    let e = d.read(t + 1.0, 0.01).unwrap_err();
    assert_eq!(e, MavlinkError::Silent);
    assert_eq!(e.kind(), ErrorKind::Timeout);
    assert!(e.to_string().contains("MAVLink vehicle"));
    // Time going back is refused.
    assert!(d.read(0.0, 0.01).is_err());
}

#[test]
fn bind_failure_is_named() {
    let taken = UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap();
    let mut d = Mavlink::new(MavlinkConfig::px4(addr, addr));
    let e = d.configure().unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Io);
    assert!(e.to_string().contains("MAVLink vehicle (UDP): cannot bind"));
}
