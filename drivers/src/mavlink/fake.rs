//! A fake PX4 or ArduCopter vehicle on 127.0.0.1, on time the test passes
//! in (tests only).
//!
//! Modelled, from the autopilots' sources (see the module documentation
//! of [`crate::mavlink`]):
//! - PX4: `MAV_CMD_DO_SET_MODE` to OFFBOARD is accepted only when armed
//!   and a setpoint arrived within `COM_OF_LOSS_T` (the offboard signal);
//!   in OFFBOARD, no setpoint for `COM_OF_LOSS_T` switches at once to the
//!   mode of `COM_OBL_RC_ACT` (`loss_mode`; Land here, the setting
//!   `drivers/README.md` asks for);
//! - ArduCopter: GUIDED is accepted when armed; no setpoint for
//!   `GUID_TIMEOUT` makes it level and hold altitude (`holding`), still in
//!   GUIDED, until the next setpoint;
//! - both: in a land mode it descends at `land_speed` from `altitude` and
//!   disarms `disarm_after` seconds after touching down (PX4
//!   `COM_DISARM_LAND`, 2 s); other modes hold altitude. `HEARTBEAT`
//!   (mode, armed, `MAV_STATE_ACTIVE` while armed) and `EXTENDED_SYS_STATE`
//!   (landed state) go out every `heartbeat_period` (1 s, PX4's rate) to
//!   the ground station it heard last.
//!
//! Every datagram the driver sent is waited for (bounded) and taken in at
//! the time the test gives; the failsafe runs on that clock from the last
//! setpoint it received.

use std::net::{SocketAddr, UdpSocket};
use std::time::Duration;

use mavlink::MavHeader;
use mavlink::dialects::common::{
    COMMAND_LONG_DATA, EXTENDED_SYS_STATE_DATA, HEARTBEAT_DATA, MavAutopilot, MavCmd,
    MavLandedState, MavMessage, MavModeFlag, MavState, MavType, MavVtolState,
    SET_ATTITUDE_TARGET_DATA,
};

use super::codec::{
    ARDUCOPTER_MODE_LAND, ARDUCOPTER_MODE_LOITER, Autopilot, FORCE_DISARM_MAGIC,
    PX4_MAIN_MODE_AUTO, PX4_SUB_MODE_AUTO_LAND, encode, parse_datagram,
};

/// PX4 main mode POSCTL (the pilot's mode before offboard).
const PX4_MAIN_MODE_POSCTL: u32 = 3;

/// The fake vehicle.
pub(crate) struct FakeVehicle {
    socket: UdpSocket,
    gcs: Option<SocketAddr>,
    seq: u8,
    pub autopilot: Autopilot,
    /// PX4 `COM_OF_LOSS_T` / ArduCopter `GUID_TIMEOUT`, s.
    pub loss_timeout: f64,
    /// PX4: the `custom_mode` entered on offboard loss (`COM_OBL_RC_ACT`).
    pub loss_mode: u32,
    /// The vehicle's clock, s.
    pub now: f64,
    pub custom_mode: u32,
    pub armed: bool,
    /// Height above the ground, m.
    pub altitude: f64,
    pub land_speed: f64,
    pub disarm_after: f64,
    landed_at: Option<f64>,
    /// ArduCopter: levelled and holding after `GUID_TIMEOUT`.
    pub holding: bool,
    /// Time of the newest setpoint, s.
    pub last_setpoint: Option<f64>,
    /// Times the loss timeout fired, and the first time it did.
    pub timeouts: usize,
    pub timed_out_at: Option<f64>,
    /// Mode requests refused (PX4: not armed or no offboard signal).
    pub refused_modes: usize,
    pub setpoints: Vec<(f64, SET_ATTITUDE_TARGET_DATA)>,
    pub commands: Vec<(f64, COMMAND_LONG_DATA)>,
    pub gcs_heartbeats: usize,
    pub heartbeat_period: f64,
    next_heartbeat: f64,
    /// Datagrams taken in / sent (lockstep with the driver).
    pub datagrams_in: u64,
    pub datagrams_out: u64,
}

impl FakeVehicle {
    /// An armed vehicle 1 m up in its pilot's mode (PX4 POSCTL,
    /// ArduCopter LOITER), with the autopilot's default timeout and PX4's
    /// loss action set to Land.
    pub fn new(autopilot: Autopilot) -> Self {
        let socket = UdpSocket::bind("127.0.0.1:0").expect("fake vehicle socket");
        // A bound on waiting for the driver's datagrams (a failure, never
        // a measurement).
        socket
            .set_read_timeout(Some(Duration::from_secs(5)))
            .expect("read timeout");
        let (loss_timeout, custom_mode) = match autopilot {
            Autopilot::Px4 => (1.0, PX4_MAIN_MODE_POSCTL << 16),
            Autopilot::ArduPilot { .. } => (3.0, ARDUCOPTER_MODE_LOITER),
        };
        Self {
            socket,
            gcs: None,
            seq: 0,
            autopilot,
            loss_timeout,
            loss_mode: (PX4_MAIN_MODE_AUTO << 16) | (PX4_SUB_MODE_AUTO_LAND << 24),
            now: 0.0,
            custom_mode,
            armed: true,
            altitude: 1.0,
            land_speed: 0.7,
            disarm_after: 2.0,
            landed_at: None,
            holding: false,
            last_setpoint: None,
            timeouts: 0,
            timed_out_at: None,
            refused_modes: 0,
            setpoints: Vec::new(),
            commands: Vec::new(),
            gcs_heartbeats: 0,
            heartbeat_period: 1.0,
            next_heartbeat: 0.0,
            datagrams_in: 0,
            datagrams_out: 0,
        }
    }

    pub fn addr(&self) -> SocketAddr {
        self.socket.local_addr().expect("bound")
    }

    /// The ground station's address, once it was heard.
    pub fn gcs(&self) -> Option<SocketAddr> {
        self.gcs
    }

    /// Whether the vehicle is in the offboard/guided mode.
    pub fn offboard(&self) -> bool {
        self.autopilot.is_offboard(self.custom_mode)
    }

    fn landing(&self) -> bool {
        match self.autopilot {
            Autopilot::Px4 => {
                self.custom_mode == (PX4_MAIN_MODE_AUTO << 16) | (PX4_SUB_MODE_AUTO_LAND << 24)
            }
            Autopilot::ArduPilot { .. } => self.custom_mode == ARDUCOPTER_MODE_LAND,
        }
    }

    /// Send one message to the ground station (if heard).
    pub fn send(&mut self, msg: &MavMessage) {
        let Some(to) = self.gcs else { return };
        let header = self.header();
        self.send_bytes(to, &encode(header, msg));
    }

    /// Send raw bytes (garbage, tests of the parser) to `to`.
    pub fn send_bytes(&mut self, to: SocketAddr, bytes: &[u8]) {
        self.socket.send_to(bytes, to).expect("fake vehicle send");
        self.datagrams_out += 1;
    }

    fn header(&mut self) -> MavHeader {
        self.seq = self.seq.wrapping_add(1);
        MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: self.seq,
        }
    }

    /// Run to `now`: the loss timeout, the landing, the heartbeats due.
    pub fn service(&mut self, now: f64) {
        let dt = (now - self.now).max(0.0);
        self.now = now;
        let silent = self
            .last_setpoint
            .is_none_or(|t| now - t > self.loss_timeout);
        match self.autopilot {
            Autopilot::Px4 if self.offboard() && silent => {
                self.custom_mode = self.loss_mode;
                self.timed_out();
            }
            Autopilot::ArduPilot { .. } if self.offboard() && silent && !self.holding => {
                self.holding = true;
                self.timed_out();
            }
            _ => {}
        }
        if self.armed && self.landing() {
            self.altitude = (self.altitude - self.land_speed * dt).max(0.0);
            if self.altitude == 0.0 {
                let at = *self.landed_at.get_or_insert(now);
                if now - at >= self.disarm_after {
                    self.armed = false;
                }
            }
        }
        while self.now >= self.next_heartbeat - 1e-9 {
            self.next_heartbeat += self.heartbeat_period;
            self.send_status();
        }
    }

    fn timed_out(&mut self) {
        self.timeouts += 1;
        self.timed_out_at.get_or_insert(self.now);
    }

    fn send_status(&mut self) {
        let base = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
        let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: self.custom_mode,
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot: match self.autopilot {
                Autopilot::Px4 => MavAutopilot::MAV_AUTOPILOT_PX4,
                Autopilot::ArduPilot { .. } => MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            },
            base_mode: if self.armed {
                base | MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED
            } else {
                base
            },
            system_status: if self.armed {
                MavState::MAV_STATE_ACTIVE
            } else {
                MavState::MAV_STATE_STANDBY
            },
            mavlink_version: 3,
        });
        self.send(&hb);
        let landed_state = if self.altitude > 0.0 && self.landing() {
            MavLandedState::MAV_LANDED_STATE_LANDING
        } else if self.altitude > 0.0 {
            MavLandedState::MAV_LANDED_STATE_IN_AIR
        } else {
            MavLandedState::MAV_LANDED_STATE_ON_GROUND
        };
        let ext = MavMessage::EXTENDED_SYS_STATE(EXTENDED_SYS_STATE_DATA {
            vtol_state: MavVtolState::MAV_VTOL_STATE_UNDEFINED,
            landed_state,
        });
        self.send(&ext);
    }

    /// Take in, at time `now`, datagrams until `total` have arrived since
    /// the start (the driver's [`super::Mavlink::datagrams_sent`]).
    pub fn receive(&mut self, now: f64, total: u64) {
        let mut buf = [0u8; 2048];
        while self.datagrams_in < total {
            let (n, from) = self
                .socket
                .recv_from(&mut buf)
                .expect("the driver's datagrams did not arrive within 5 s");
            self.take(now, from, &buf[..n]);
        }
    }

    /// Take in, at time `now`, whatever datagrams are queued, waiting for
    /// none (what a driver nobody calls might still send).
    pub fn drain(&mut self, now: f64) {
        self.socket.set_nonblocking(true).expect("non-blocking");
        let mut buf = [0u8; 2048];
        while let Ok((n, from)) = self.socket.recv_from(&mut buf) {
            self.take(now, from, &buf[..n]);
        }
        self.socket.set_nonblocking(false).expect("blocking");
    }

    fn take(&mut self, now: f64, from: SocketAddr, bytes: &[u8]) {
        self.now = self.now.max(now);
        self.datagrams_in += 1;
        self.gcs = Some(from);
        let mut got = Vec::new();
        let _ = parse_datagram(bytes, |h, m| got.push((h, m)));
        for (h, m) in got {
            assert_eq!(h.system_id, 255, "the ground station's id");
            self.handle(now, m);
        }
    }

    fn handle(&mut self, now: f64, m: MavMessage) {
        match m {
            MavMessage::SET_ATTITUDE_TARGET(s) => {
                self.setpoints.push((now, s));
                self.last_setpoint = Some(now);
                self.holding = false;
            }
            MavMessage::COMMAND_LONG(c) => {
                self.command(now, &c);
                self.commands.push((now, c));
            }
            MavMessage::HEARTBEAT(hb) => {
                assert_eq!(hb.mavtype, MavType::MAV_TYPE_GCS);
                self.gcs_heartbeats += 1;
            }
            other => panic!("unexpected {other:?}"),
        }
    }

    fn command(&mut self, now: f64, c: &COMMAND_LONG_DATA) {
        match c.command {
            MavCmd::MAV_CMD_DO_SET_MODE => {
                let mode = self.autopilot.custom_mode(c.param2, c.param3);
                let signal = self
                    .last_setpoint
                    .is_some_and(|t| now - t <= self.loss_timeout);
                let needs_signal = matches!(self.autopilot, Autopilot::Px4);
                if self.autopilot.is_offboard(mode) && !(self.armed && (signal || !needs_signal)) {
                    self.refused_modes += 1;
                } else {
                    self.custom_mode = mode;
                    self.holding = false;
                }
            }
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM => {
                let force = c.param2 == FORCE_DISARM_MAGIC;
                if c.param1 == 0.0 && (force || self.altitude == 0.0) {
                    self.armed = false;
                } else if c.param1 == 1.0 {
                    self.armed = true;
                }
            }
            _ => {}
        }
    }
}
