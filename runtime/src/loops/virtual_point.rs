//! The slave's virtual environment (100 Hz, §5.2): `q(k)` receptions
//! through the sequence gate, the link watchdog (hold, land, deliberate
//! re-engage), the virtual point (4.25)-(4.28), the feedback `y` (4.35)
//! to the master, and the desired trajectory for the flight loop. The
//! same logic as the simulator's slave tick.

use nalgebra::Vector3;
use teleop_control::pspm::SequenceGate;
use teleop_control::uav::DesiredTrajectory;
use teleop_control::virtual_point::{VirtualPoint, VirtualPointParams, VpOutput};
use teleop_control::watchdog::{LinkState, LinkWatchdog, WatchdogParams};
use teleop_sim::channel::SendTimer;
use teleop_sim::scenario::uav::teleop::link_state_code;
use teleop_topics::{
    DownSample, Publisher, Subscriber, UavEstimateSample, VpState, Wake, all_finite,
};

use super::{arr, due_sends, nanos, secs, v3};
use crate::link::{LinkReceiver, ReceiverCounts};

/// An estimate older than this is no estimate: the virtual point stops
/// (the slave's safe state) until a fresh one arrives \[s\].
pub const ESTIMATE_TIMEOUT: f64 = 0.5;

/// What the virtual-environment loop counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct VpCounts {
    /// `q(k)` packets delivered by the link.
    pub received: u64,
    /// Accepted (newer than the last, finite).
    pub accepted: u64,
    /// Refused (stale, duplicate, non-finite).
    pub rejected: u64,
    /// Ticks without a valid, fresh UAV estimate (virtual point stopped).
    pub bad_inputs: u64,
    /// Feedback packets sent.
    pub sent: u64,
}

/// The wiring of a [`VpLoop`].
pub struct VpPorts {
    /// `q(k)` from the master, through the link.
    pub up: LinkReceiver,
    /// The flight loop's estimate.
    pub estimate_in: Subscriber<UavEstimateSample>,
    /// `y(k)` to the master.
    pub down_out: Publisher<DownSample>,
    /// The desired trajectory and the slave's state.
    pub state_out: Publisher<VpState>,
    /// Wakes the recorder after each state.
    pub wake: Wake,
}

/// The virtual-environment loop.
pub struct VpLoop {
    ports: VpPorts,
    gate: SequenceGate,
    watchdog: LinkWatchdog,
    vp: VirtualPoint,
    timer: SendTimer,
    dt: f64,
    landing_speed: f64,
    ground_z: f64,
    q_k: Vector3<f64>,
    q_origin_t_ns: u64,
    out: VpOutput,
    desired: DesiredTrajectory,
    landing_z: Option<f64>,
    state: LinkState,
    feedback: Vector3<f64>,
    estimate: Option<(f64, Vector3<f64>, Vector3<f64>)>,
    counts: VpCounts,
}

/// The parameters of a [`VpLoop`] (sections of the run's config).
#[derive(Debug, Clone, Copy)]
pub struct VpSettings {
    /// Virtual point and obstacles.
    pub virtual_point: VirtualPointParams,
    /// Link watchdog.
    pub watchdog: WatchdogParams,
    /// Start position (NED) \[m\].
    pub start: Vector3<f64>,
    /// Loop period \[s\].
    pub period: f64,
    /// Feedback send period \[s\].
    pub send_period: f64,
    /// Descent speed when landing \[m/s\].
    pub landing_speed: f64,
    /// Ground altitude `z` (NED) \[m\].
    pub ground_z: f64,
}

impl VpLoop {
    /// The loop starting at `t0` (seconds of `CLOCK_MONOTONIC`).
    pub fn new(
        s: &VpSettings,
        ports: VpPorts,
        t0: f64,
    ) -> Result<Self, teleop_control::ParamError> {
        let vp = VirtualPoint::new(s.virtual_point, s.start)?;
        let out = *vp.output();
        Ok(Self {
            ports,
            gate: SequenceGate::new(),
            watchdog: LinkWatchdog::new(s.watchdog, t0)?,
            timer: SendTimer::from_secs(s.send_period)?.with_phase(nanos(t0)),
            vp,
            dt: s.period,
            landing_speed: s.landing_speed,
            ground_z: s.ground_z,
            q_k: Vector3::zeros(),
            q_origin_t_ns: 0,
            out,
            desired: DesiredTrajectory::hold(s.start),
            landing_z: None,
            state: LinkState::Engaged,
            feedback: Vector3::zeros(),
            estimate: None,
            counts: VpCounts::default(),
        })
    }

    /// One tick at `t` (seconds of `CLOCK_MONOTONIC`).
    pub fn tick(&mut self, t: f64) {
        self.read_estimate(t);
        while let Some(p) = self.ports.up.receive() {
            self.counts.received += 1;
            // The decoder has checked the sample is finite.
            if self.gate.accept(p.seq).is_ok() {
                self.counts.accepted += 1;
                self.q_k = v3(&p.sample);
                self.q_origin_t_ns = p.origin_t_ns;
                self.watchdog.packet(t, p.reengage());
            } else {
                self.counts.rejected += 1;
            }
        }
        let state = self.watchdog.update(t);
        let fresh = self.estimate.filter(|(te, ..)| t - te <= ESTIMATE_TIMEOUT);
        if fresh.is_none() && self.estimate.is_some() {
            // Stale (the flight loop stopped publishing): safe state.
            self.counts.bad_inputs += 1;
        }
        match state {
            LinkState::Engaged if fresh.is_some() => {
                if self.state != LinkState::Engaged || self.vp.is_stopped() {
                    // Coming back: restart the virtual point where the
                    // UAV is, so it does not jump.
                    if let Some((_, p, _)) = fresh {
                        let _ = self.vp.reset(p);
                    }
                    self.vp.resume();
                    self.landing_z = None;
                }
                self.out = self.vp.step(self.dt, &self.q_k);
                self.desired = self.out.trajectory();
            }
            LinkState::Engaged | LinkState::Holding | LinkState::AwaitingReengage => {
                if self.landing_z.is_none() {
                    self.vp.stop();
                    self.out = self.vp.step(self.dt, &self.q_k);
                    self.desired = self.out.trajectory();
                }
            }
            LinkState::Landing => self.land(),
        }
        self.state = state;
        let velocity = fresh.map_or_else(Vector3::zeros, |(_, _, v)| v);
        self.feedback = self.vp.feedback(&velocity);
        for _ in 0..due_sends(&mut self.timer, t, 4) {
            let y = arr(&self.feedback);
            if self
                .ports
                .down_out
                .publish(
                    nanos(t),
                    DownSample {
                        y,
                        ..Default::default()
                    },
                )
                .is_ok()
            {
                self.counts.sent += 1;
            }
        }
        self.publish(t);
    }

    fn read_estimate(&mut self, t: f64) {
        match self.ports.estimate_in.latest() {
            Ok(Some(e)) if e.valid != 0 && all_finite(&e.position) && all_finite(&e.velocity) => {
                let te = secs(e.header.t_ns).min(t);
                self.estimate = Some((te, v3(&e.position), v3(&e.velocity)));
            }
            // No frame yet (start-up, or the estimator lost the vehicle).
            Ok(Some(e)) if e.valid == 0 => self.estimate = None,
            Ok(Some(_)) => {
                self.counts.bad_inputs += 1;
                self.estimate = None;
            }
            Ok(None) | Err(_) => {}
        }
    }

    fn land(&mut self) {
        self.vp.halt();
        let z = self.landing_z.get_or_insert(self.desired.x.z);
        *z = (*z + self.landing_speed * self.dt).min(self.ground_z);
        let z = *z;
        let x = self.desired.x;
        self.desired = DesiredTrajectory::hold(Vector3::new(x.x, x.y, z));
        self.desired.v.z = if z < self.ground_z {
            self.landing_speed
        } else {
            0.0
        };
    }

    fn publish(&mut self, t: f64) {
        let d = &self.desired;
        let landed = self.landing_z.is_some_and(|z| z >= self.ground_z);
        let _ = self.ports.state_out.publish(
            nanos(t),
            VpState {
                x: arr(&d.x),
                v: arr(&d.v),
                a: arr(&d.a),
                j: arr(&d.j),
                p: arr(&self.out.p),
                p_dot: arr(&self.out.p_dot),
                gradient: arr(&self.out.gradient),
                feedback: arr(&self.feedback),
                link_state: link_state_code(self.state) as u32,
                landed: u32::from(landed),
                up_received: self.counts.received,
                up_accepted: self.counts.accepted,
                up_rejected: self.counts.rejected,
                bad_inputs: self.counts.bad_inputs,
                origin_t_ns: self.q_origin_t_ns,
                ..Default::default()
            },
        );
        let _ = self.ports.wake.notify();
    }

    /// The counts so far.
    pub fn counts(&self) -> VpCounts {
        self.counts
    }

    /// The watchdog (trips, state).
    pub fn watchdog(&self) -> &LinkWatchdog {
        &self.watchdog
    }

    /// The `q(k)` link's counts.
    pub fn link(&self) -> ReceiverCounts {
        self.ports.up.counts()
    }
}
