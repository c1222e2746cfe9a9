use super::*;
use crate::testutil::SplitMix;
use mavlink::dialects::common::{MavSysStatusSensor, SYS_STATUS_DATA};
use nalgebra::Vector3;
use std::time::{Duration, Instant};

fn hdr(sys: u8, seq: u8) -> MavHeader {
    MavHeader {
        system_id: u32::from(sys),
        component_id: 1,
        sequence: seq,
    }
}

fn heartbeat(armed: bool, custom_mode: u32, state: MavState) -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode,
        mavtype: MavType::MAV_TYPE_QUADROTOR,
        autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
        base_mode: if armed {
            MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED
                | MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        } else {
            MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        },
        system_status: state,
        mavlink_version: 3,
    })
}

fn sys_status(mv: u16) -> MavMessage {
    MavMessage::SYS_STATUS(SYS_STATUS_DATA {
        onboard_control_sensors_present: MavSysStatusSensor::empty(),
        onboard_control_sensors_enabled: MavSysStatusSensor::empty(),
        onboard_control_sensors_health: MavSysStatusSensor::empty(),
        voltage_battery: mv,
        battery_remaining: -1,
        ..SYS_STATUS_DATA::DEFAULT
    })
}

#[test]
fn round_trip_and_setpoint_fields() {
    let cmd = UavCommand {
        thrust: 15.0,
        rates: Vector3::new(0.5, -0.25, 1.0),
    };
    let msg = attitude_target(1, 1, 1234, &cmd, 30.0);
    let bytes = encode(hdr(255, 7), &msg);
    let mut got = Vec::new();
    assert_eq!(parse_datagram(&bytes, |h, m| got.push((h, m))), Ok(1));
    assert_eq!(got[0].0.sequence, 7);
    let MavMessage::SET_ATTITUDE_TARGET(s) = &got[0].1 else {
        panic!("{:?}", got[0].1)
    };
    assert_eq!(s.type_mask.bits(), 128);
    assert_eq!((s.thrust, s.time_boot_ms), (0.5, 1234));
    assert_eq!(
        (s.body_roll_rate, s.body_pitch_rate, s.body_yaw_rate),
        (0.5, -0.25, 1.0)
    );
    // Two messages in one datagram, garbage between them.
    let mut two = bytes.clone();
    two.extend_from_slice(b"\xfd\x00junk");
    two.extend_from_slice(&encode(hdr(1, 0), &sys_status(12_000)));
    assert_eq!(parse_datagram(&two, |_, _| {}), Ok(2));
    assert_eq!(
        parse_datagram(b"hello", |_, _| {}),
        Err(ParseError::NoMessage)
    );
    let mut bad = bytes;
    let last = bad.len() - 1;
    bad[last] ^= 0xff; // CRC broken
    assert_eq!(parse_datagram(&bad, |_, _| {}), Err(ParseError::NoMessage));
    assert!(Autopilot::Px4.is_offboard(6 << 16));
    assert!(!Autopilot::Px4.is_offboard(3 << 16));
}

#[test]
fn parser_never_panics_on_random_bytes() {
    let mut rng = SplitMix(0x4d41_564c);
    let good = encode(
        hdr(1, 3),
        &heartbeat(true, 6 << 16, MavState::MAV_STATE_ACTIVE),
    );
    for _ in 0..4000 {
        let len = rng.below(300) as usize;
        let mut bytes = rng.bytes(len, b"\xfd\xfe\x00\x01\x09");
        match rng.below(3) {
            0 => bytes.extend_from_slice(&good),
            1 => {
                let mut m = good.clone();
                let i = rng.below(m.len() as u64) as usize;
                m[i] ^= (rng.next_u64() as u8) | 1;
                bytes.extend_from_slice(&m);
            }
            _ => {}
        }
        let _ = parse_datagram(&bytes, |_, _| {});
    }
}

/// A fake vehicle on 127.0.0.1: sends heartbeats and SYS_STATUS,
/// records what the ground station sends.
struct FakeVehicle {
    socket: UdpSocket,
    gcs: Option<SocketAddr>,
    setpoints: Vec<SET_ATTITUDE_TARGET_DATA>,
    commands: Vec<COMMAND_LONG_DATA>,
    gcs_heartbeats: usize,
    seq: u8,
}

impl FakeVehicle {
    fn new() -> Self {
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        socket
            .set_read_timeout(Some(Duration::from_millis(200)))
            .unwrap();
        Self {
            socket,
            gcs: None,
            setpoints: Vec::new(),
            commands: Vec::new(),
            gcs_heartbeats: 0,
            seq: 0,
        }
    }

    fn addr(&self) -> SocketAddr {
        self.socket.local_addr().unwrap()
    }

    fn send(&mut self, to: SocketAddr, msg: &MavMessage) {
        self.seq = self.seq.wrapping_add(1);
        self.socket
            .send_to(&encode(hdr(1, self.seq), msg), to)
            .unwrap();
    }

    /// Receive until `done` or a bounded deadline.
    fn pump(&mut self, done: impl Fn(&Self) -> bool) -> bool {
        let deadline = Instant::now() + Duration::from_secs(5);
        let mut buf = [0u8; 2048];
        while !done(self) {
            if Instant::now() > deadline {
                return false;
            }
            let Ok((n, from)) = self.socket.recv_from(&mut buf) else {
                continue;
            };
            self.gcs = Some(from);
            let mut got = Vec::new();
            let _ = parse_datagram(&buf[..n], |h, m| got.push((h, m)));
            for (h, m) in got {
                assert_eq!(h.system_id, 255);
                match m {
                    MavMessage::SET_ATTITUDE_TARGET(s) => self.setpoints.push(s),
                    MavMessage::COMMAND_LONG(c) => self.commands.push(c),
                    MavMessage::HEARTBEAT(hb) => {
                        assert_eq!(hb.mavtype, MavType::MAV_TYPE_GCS);
                        self.gcs_heartbeats += 1;
                    }
                    other => panic!("unexpected {other:?}"),
                }
            }
        }
        true
    }
}

fn link(v: &FakeVehicle, silence: f64) -> Mavlink {
    let mut c = MavlinkConfig::px4("127.0.0.1:0".parse().unwrap(), v.addr());
    c.silence = silence;
    Mavlink::new(c)
}

/// Read cycles (bounded) until the driver has seen a heartbeat.
fn read_until_heartbeat(d: &mut Mavlink, t: &mut f64, want: impl Fn(&Mavlink) -> bool) {
    let deadline = Instant::now() + Duration::from_secs(5);
    loop {
        let _ = d.read(*t, 0.01);
        if want(d) {
            return;
        }
        assert!(Instant::now() < deadline, "no heartbeat reached the driver");
        *t += 0.001;
        std::thread::sleep(Duration::from_millis(1));
    }
}

#[test]
fn fake_vehicle_on_loopback_rate_values_mode_and_stop() {
    let mut v = FakeVehicle::new();
    let mut d = link(&v, 10.0);
    let cmd = UavCommand {
        thrust: 12.0,
        rates: Vector3::new(0.2, -0.4, 0.8),
    };
    assert_eq!(
        d.write(0.0, 0.01, &cmd).unwrap_err().kind(),
        ErrorKind::NotActive
    );
    d.configure().unwrap();
    assert_eq!(d.activate().unwrap_err(), MavlinkError::Silent);
    let mut t = 0.0;
    // The first read sends the GCS heartbeat; the vehicle learns our
    // address from it and answers.
    let _ = d.read(t, 0.01);
    assert!(v.pump(|v| v.gcs_heartbeats == 1));
    let gcs = v.gcs.unwrap();
    v.send(gcs, &heartbeat(true, 3 << 16, MavState::MAV_STATE_STANDBY));
    v.send(gcs, &sys_status(11_800));
    v.socket.send_to(b"\xfd\x09garbage", gcs).unwrap();
    read_until_heartbeat(&mut d, &mut t, |d| {
        d.vehicle_heartbeat().is_some() && d.malformed_datagrams() == 1
    });
    // SYS_STATUS may lag the heartbeat by a cycle.
    let s = loop {
        t += 0.001;
        let s = d.read(t, 0.01).unwrap();
        if s.battery_voltage > 0.0 {
            break s;
        }
        std::thread::sleep(Duration::from_millis(1));
    };
    assert!(s.armed && !s.flying && (s.battery_voltage - 11.8).abs() < 1e-9);
    assert!(!d.offboard_engaged());

    // Activation: one neutral setpoint and the OFFBOARD request.
    d.activate().unwrap();
    assert!(v.pump(|v| v.setpoints.len() == 1 && v.commands.len() == 1));
    assert_eq!(v.setpoints[0].thrust, 0.0);
    let c = &v.commands[0];
    assert_eq!(c.command, MavCmd::MAV_CMD_DO_SET_MODE);
    assert_eq!((c.param1, c.param2, c.target_system), (1.0, 6.0, 1));

    // Refused commands send nothing.
    for bad in [
        UavCommand {
            thrust: f64::NAN,
            ..cmd
        },
        UavCommand {
            thrust: 31.0,
            ..cmd
        },
        UavCommand {
            thrust: -1.0,
            ..cmd
        },
        UavCommand {
            rates: Vector3::new(0.0, 7.0, 0.0),
            ..cmd
        },
    ] {
        assert!(d.write(t, 0.01, &bad).is_err());
    }

    // Stream rate: 1 s of a 1 kHz loop sends 100 setpoints (100 Hz
    // cap), 1 s of a 50 Hz loop sends 50 (every cycle).
    let t0 = (t * 1e3).ceil() / 1e3 + 1.0;
    for i in 0..1000 {
        d.write(t0 + f64::from(i) * 1e-3, 1e-3, &cmd).unwrap();
    }
    let t1 = t0 + 1.0;
    for i in 0..50 {
        d.write(t1 + f64::from(i) * 0.02, 0.02, &cmd).unwrap();
    }
    assert!(v.pump(|v| v.setpoints.len() == 1 + 100 + 50));
    assert_eq!(d.setpoints_sent(), 151);
    for s in &v.setpoints[1..] {
        assert_eq!(s.type_mask.bits(), 128, "attitude ignored");
        assert_eq!(s.thrust, 0.4, "12 N of 30 N");
        assert_eq!(
            (s.body_roll_rate, s.body_pitch_rate, s.body_yaw_rate),
            (0.2, -0.4, 0.8)
        );
        assert_eq!((s.target_system, s.target_component), (1, 1));
    }
    // Time stamps of the 1 kHz part: 10 ms apart.
    let ms: Vec<u32> = v.setpoints[1..101].iter().map(|s| s.time_boot_ms).collect();
    assert!(ms.windows(2).all(|w| w[1] - w[0] == 10), "{ms:?}");

    // The request repeats once a second until the mode shows; then the
    // heartbeat says OFFBOARD and flying.
    t = t1 + 1.0;
    let _ = d.read(t, 0.01);
    assert!(v.pump(|v| v.commands.len() == 2));
    v.send(gcs, &heartbeat(true, 6 << 16, MavState::MAV_STATE_ACTIVE));
    read_until_heartbeat(&mut d, &mut t, |d| d.offboard_engaged());
    let s = d.read(t + 0.001, 0.01).unwrap();
    assert!(s.armed && s.flying);

    // E-stop: zero thrust and a forced disarm, then nothing accepted.
    d.emergency_stop().unwrap();
    assert!(v.pump(|v| v.commands.len() == 3 && v.setpoints.len() == 152));
    assert_eq!(v.setpoints[151].thrust, 0.0);
    let c = &v.commands[2];
    assert_eq!(c.command, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM);
    assert_eq!((c.param1, c.param2), (0.0, FORCE_DISARM_MAGIC));
    assert_eq!(
        d.write(t + 0.01, 0.01, &cmd).unwrap_err().kind(),
        ErrorKind::NotActive
    );

    // Silence: no heartbeat for more than 10 s of loop time.
    let e = d.read(t + 10.5, 0.01).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Timeout);
    assert!(
        e.to_string()
            .starts_with("MAVLink vehicle (UDP): no HEARTBEAT")
    );
    d.finalize().unwrap();
}

#[test]
fn silent_vehicle_is_a_named_timeout_and_garbage_is_counted() {
    let v = FakeVehicle::new();
    let mut d = link(&v, 0.5);
    d.configure().unwrap();
    let me = d.local_addr().unwrap();
    for _ in 0..3 {
        v.socket.send_to(&[0xfd; 40], me).unwrap();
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
