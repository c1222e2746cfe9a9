//! The WMR slave's tick (§3.2-3.3): the robot's command from the laws
//! (3.7), (3.9), (3.25), (3.31), (3.33), (3.44) on the master's `q(k)`,
//! the potential-field obstacle force `δ` rendered from the three sonars
//! (§3.2, (3.3)), the feedback packets, and the stops.
//!
//! The robot is stopped (brake in the dynamic modes, zero velocity in the
//! kinematic ones, [`WmrSlave::hold`]) while
//! - the master is silent past `T_hold`, or was restarted, until the
//!   operator's deliberate re-engage (the link watchdog, §4.3's rule kept
//!   for the robot), and before its first packet;
//! - the odometry read fails or is not finite (this tick);
//! - in the dynamic modes, the sonars have been silent for
//!   `sonar_timeout`: the obstacle force `δ` would be stale, and the robot
//!   could drive into what it no longer sees.

use nalgebra::Vector2;
use teleop_control::ParamError;
use teleop_control::watchdog::LinkState;
use teleop_control::wmr::{
    MasterToSlave, ObstacleForce, ObstacleForceParams, SlaveToMaster, WmrCommand, WmrMeasurement,
    WmrMode, WmrScaling, WmrSlave, WmrSlaveParams,
};

use super::{MAX_SENDS, Packets, Sends, WmrCounts, WmrLinkParams};
use crate::peer::{Admitted, PeerLink};
use crate::{Nanos, SendTimer};

/// One tick's inputs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WmrSlaveInputs {
    /// The robot's `(ν, ω, φ)`; `None`: the odometry read failed (stop).
    pub measurement: Option<WmrMeasurement>,
    /// A fresh sonar sample this tick (ranges \[m\], the mounting order of
    /// [`ObstacleForceParams`]); `None`: no new sample.
    pub ranges: Option<[f64; 3]>,
    /// The master's packets that arrived since the last tick.
    pub packets: Packets<MasterToSlave>,
}

/// What the slave publishes each tick (the books of (3.14), (3.40)-(3.42)
/// need these).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WmrSlaveState {
    /// The measurement used (zeros after a bad one).
    pub measurement: WmrMeasurement,
    /// The rendered obstacle force `δ = (δ_ν [N], δ_ω [N m])` in force.
    pub delta: Vector2<f64>,
    /// The command's value (torques or velocities).
    pub command: Vector2<f64>,
    /// The set-points in force.
    pub set_position: Vector2<f64>,
    /// `E_ω(k)` of the heading PSPM (slave units).
    pub energy: f64,
    /// The heading spring's storage at this `φ` (slave units).
    pub heading_storage: f64,
    /// The heading loop's pending dissipation (slave units).
    pub pending_dissipation: f64,
    /// Energy no reservoir covered (slave units; Algorithm 1: 0).
    pub deficit: f64,
    /// Receptions the heading PSPM modulated.
    pub modulated: u64,
    /// The robot is stopped this tick.
    pub stopped: bool,
    /// The sonars are silent past the timeout.
    pub sonar_stale: bool,
    /// The link watchdog.
    pub link: LinkState,
    /// The counts.
    pub counts: WmrCounts,
}

/// One tick's outputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WmrSlaveOutputs {
    /// The command to write to the robot.
    pub command: WmrCommand,
    /// The packets due this tick.
    pub sends: Sends<SlaveToMaster>,
    /// Index in the inputs' packets of the last one accepted, if any.
    pub echo: Option<usize>,
    /// The state to publish.
    pub state: WmrSlaveState,
}

/// The WMR slave: law, obstacle force, session gate, watchdog, send timer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WmrSlaveCore {
    law: WmrSlave,
    field: ObstacleForce,
    peer: PeerLink,
    timer: SendTimer,
    sonar_timeout: Nanos,
    last_ranges: Nanos,
    last_tick: Option<Nanos>,
    delta: Vector2<f64>,
    counts: WmrCounts,
}

impl WmrSlaveCore {
    /// The slave in `mode` with the robot at `start`, the obstacle force
    /// `field`, started at `t0`; the sonars count as heard at `t0`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        mode: WmrMode,
        params: WmrSlaveParams,
        scaling: &WmrScaling,
        start: &WmrMeasurement,
        field: ObstacleForceParams,
        link: WmrLinkParams,
        sonar_timeout: Nanos,
        t0: Nanos,
    ) -> Result<Self, ParamError> {
        if sonar_timeout == Nanos::ZERO {
            return Err(ParamError::new("sonar_timeout", "must be positive"));
        }
        Ok(Self {
            law: WmrSlave::new(mode, params, scaling, start)?,
            field: ObstacleForce::new(field)?,
            peer: PeerLink::new(link.watchdog, link.held_at_start)?,
            timer: SendTimer::new(link.send_period.0)?.with_phase(t0.0),
            sonar_timeout,
            last_ranges: t0,
            last_tick: None,
            delta: Vector2::zeros(),
            counts: WmrCounts::default(),
        })
    }

    /// One tick at `now`: the sonar sample rendered, the packets through
    /// the session gate and the law, the stops decided, the law stepped,
    /// the sends due. Allocation-free.
    pub fn tick(&mut self, now: Nanos, inputs: &WmrSlaveInputs) -> WmrSlaveOutputs {
        let period = self
            .last_tick
            .map_or(self.law.params().servo_period, |l| now.since(l).secs());
        self.last_tick = Some(now);
        if let Some(r) = inputs.ranges {
            self.delta = self.field.render(&r).delta;
            self.last_ranges = now;
        }
        let nan = WmrMeasurement {
            nu: f64::NAN,
            omega: f64::NAN,
            phi: f64::NAN,
        };
        let meas = inputs.measurement.filter(WmrMeasurement::is_finite);
        let received = inputs.packets.as_slice();
        let overflow = u64::from(inputs.packets.overflow());
        self.counts.received += received.len() as u64 + overflow;
        self.counts.rejected += overflow;
        let mut echo = None;
        match &meas {
            Some(m) => {
                for (i, p) in received.iter().enumerate() {
                    if self.receive(now, p.session, &p.packet, m) {
                        echo = Some(i);
                    }
                }
            }
            None => {
                self.counts.bad_readings += 1;
                self.counts.rejected += received.len() as u64;
            }
        }
        let link = self.peer.update(now);
        let sonar_stale =
            self.law.mode().is_dynamic() && now.since(self.last_ranges) > self.sonar_timeout;
        self.law.hold(link != LinkState::Engaged || sonar_stale);
        // A bad measurement: the law's own stop (and its PSPM's chain broken).
        let out = self.law.step(period, &meas.unwrap_or(nan), &self.delta);
        let mut sends = Sends::new();
        for _ in 0..self.timer.due(now, MAX_SENDS as u64) {
            sends.push(self.law.packet());
            self.counts.sent += 1;
        }
        let m = meas.unwrap_or_default();
        WmrSlaveOutputs {
            command: out.command,
            sends,
            echo,
            state: WmrSlaveState {
                measurement: m,
                delta: self.delta,
                command: out.command.value(),
                set_position: self.law.set_position(),
                energy: self.law.energy(),
                heading_storage: self.law.heading_storage(m.phi),
                pending_dissipation: self.law.pending_dissipation(m.phi),
                deficit: self.law.heading_pspm_stats().map_or(0.0, |s| s.deficit),
                modulated: self.law.heading_pspm_stats().map_or(0, |s| s.modulated),
                stopped: out.stopped,
                sonar_stale,
                link,
                counts: self.counts,
            },
        }
    }

    /// One packet through the session gate and the law; true if accepted.
    fn receive(
        &mut self,
        now: Nanos,
        session: u64,
        packet: &MasterToSlave,
        m: &WmrMeasurement,
    ) -> bool {
        match self.peer.admit(now, session) {
            None => {
                self.counts.rejected += 1;
                return false;
            }
            Some(Admitted::Switched) => self.law.new_session(),
            Some(Admitted::Current | Admitted::Adopted) => {}
        }
        match self.law.receive(packet, m) {
            Ok(r) => {
                self.counts.accepted += 1;
                self.counts.modulated += u64::from(r.modulated);
                self.peer.accepted(now, packet.flags.reengage());
                true
            }
            Err(_) => {
                self.counts.rejected += 1;
                false
            }
        }
    }

    /// The law (its PSPM, energies and stats, for the books).
    pub fn law(&self) -> &WmrSlave {
        &self.law
    }

    /// The master's sessions and the watchdog.
    pub fn peer(&self) -> &PeerLink {
        &self.peer
    }

    /// The counts so far.
    pub fn counts(&self) -> WmrCounts {
        self.counts
    }
}
