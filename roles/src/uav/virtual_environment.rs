//! The slave's virtual environment (§4.3.1, 100 Hz): one tick is the
//! `q(k)` receptions through the session and sequence gates, the link
//! watchdog (hold, land, deliberate re-engage), the virtual point
//! (4.25)-(4.28) and the feedback `y(k)` (4.35) to the master; its
//! desired trajectory feeds the flight role.
//!
//! A packet of a new master session (the master restarted) resets the
//! sequence gate and is a link loss: the virtual point stops until the
//! operator re-engages; a packet of a retired session is refused.
//!
//! The virtual point is placed where the vehicle's first fresh estimate
//! puts it, and stops (the slave's safe state) whenever the estimate goes
//! stale ([`ESTIMATE_TIMEOUT`]). A slave started at any time but the
//! run's scheduled start (a restart) begins in its hold state, exactly as
//! after a link loss: the virtual point stays where it was placed (motors
//! idle if the vehicle is on the ground), and only a packet with the
//! operator's re-engage flag makes it follow `q(k)`.

use nalgebra::Vector3;
use teleop_control::pspm::SequenceGate;
use teleop_control::uav::DesiredTrajectory;
use teleop_control::virtual_point::{VirtualPoint, VirtualPointParams, VpOutput};
use teleop_control::watchdog::{LinkState, LinkWatchdog, WatchdogParams};
use teleop_link::Admission;

use crate::received::Received;
use crate::send_timer::SendTimer;
use crate::session::SessionLedger;
use crate::time::Nanos;

/// An estimate older than this is no estimate: the virtual point stops
/// (the slave's safe state) until a fresh one arrives (0.5 s).
pub const ESTIMATE_TIMEOUT: Nanos = Nanos(500_000_000);

/// A vehicle this close above the ground (or below it) when the virtual
/// point is placed in the hold state is on the ground: its motors stay
/// idle until the operator re-engages \[m\] (3 cm: the simulator's
/// touch-down margin).
pub const ON_GROUND: f64 = 0.03;

/// The `q(k)` packets one tick takes at most (more wait a tick).
pub const MAX_UP: usize = 8;

/// The feedback sends one tick makes at most.
pub const MAX_SENDS: u64 = 4;

/// A `q(k)` packet (4.35) as the virtual point uses it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct UpPacket {
    /// The master's session (the session gate's).
    pub session: u64,
    /// Sequence number (the gate's).
    pub seq: u64,
    /// When the master read the device.
    pub origin_t: Nanos,
    /// The master's position `q(k)` \[m\]; finite.
    pub sample: Vector3<f64>,
    /// The operator asks to re-engage.
    pub reengage: bool,
}

/// The vehicle's state as the flight role estimated it (from the
/// latency-compensated motion capture, §5.2).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct UavEstimate {
    /// When it was estimated.
    pub t: Nanos,
    /// Position `x` (NED) \[m\].
    pub position: Vector3<f64>,
    /// Velocity `ẋ` \[m/s\].
    pub velocity: Vector3<f64>,
    /// The estimator has a frame (false: no estimate, e.g. at start-up).
    pub valid: bool,
}

/// The inputs of one virtual-environment tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VeInputs {
    /// The flight role's estimate read this tick (`None`: nothing new,
    /// the last is kept).
    pub estimate: Option<UavEstimate>,
    /// The `q(k)` packets delivered since the last tick, in order.
    pub packets: Received<UpPacket, MAX_UP>,
}

/// The slave's state after a tick: the desired trajectory of the flight
/// role (4.28) and what the checks read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VeState {
    /// The desired trajectory `x_d` and its derivatives (4.28).
    pub desired: DesiredTrajectory,
    /// The virtual point `p` \[m\].
    pub p: Vector3<f64>,
    /// Its velocity `ṗ` (4.25) \[m/s\].
    pub p_dot: Vector3<f64>,
    /// The obstacle potential's gradient `∂φ_o/∂p` \[m/s\].
    pub gradient: Vector3<f64>,
    /// The feedback `y` (4.35) \[m\].
    pub feedback: Vector3<f64>,
    /// The slave's link watchdog.
    pub link_state: LinkState,
    /// The desired trajectory is the landed one (motors idle).
    pub landed: bool,
    /// The virtual point was placed at the vehicle (the trajectory may be
    /// followed).
    pub placed: bool,
    /// `q(k)` packets received.
    pub up_received: u64,
    /// Accepted by the gates.
    pub up_accepted: u64,
    /// Refused by the gates.
    pub up_rejected: u64,
    /// Ticks without a valid, fresh estimate.
    pub bad_inputs: u64,
    /// The device-reading time of the newest `q(k)` accepted.
    pub origin_t: Nanos,
}

/// What one virtual-environment tick produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VeOutputs {
    /// How many feedback packets to send this tick (each carries
    /// `state.feedback`).
    pub sends: u64,
    /// The state after the tick.
    pub state: VeState,
    /// The last of this tick's packets the gates accepted (the one to
    /// echo back), if any.
    pub echo: Option<usize>,
}

/// The parameters of a [`VirtualEnvironment`].
#[derive(Debug, Clone, Copy)]
pub struct VeSettings {
    /// Virtual point and obstacles (4.25)-(4.27).
    pub virtual_point: VirtualPointParams,
    /// Link watchdog.
    pub watchdog: WatchdogParams,
    /// Start position (NED) \[m\].
    pub start: Vector3<f64>,
    /// Tick period (the virtual point's step).
    pub period: Nanos,
    /// Feedback send period.
    pub send_period: Nanos,
    /// Descent speed when landing \[m/s\].
    pub landing_speed: f64,
    /// Ground altitude `z` (NED) \[m\].
    pub ground_z: f64,
    /// Start in the hold state, awaiting the operator's re-engage: any
    /// start but the run's scheduled one (see the module documentation).
    pub start_held: bool,
}

/// What the virtual environment counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct VeCounts {
    /// `q(k)` packets given to the core.
    pub received: u64,
    /// Accepted by the sequence gate.
    pub accepted: u64,
    /// Refused by the gates (stale, duplicate, retired session).
    pub rejected: u64,
    /// Ticks without a valid, fresh UAV estimate (virtual point stopped).
    pub bad_inputs: u64,
}

/// The slave's gates, watchdog, virtual point and send timer, stepped by
/// [`tick`](Self::tick).
pub struct VirtualEnvironment {
    sessions: SessionLedger,
    gate: SequenceGate,
    watchdog: LinkWatchdog,
    vp: VirtualPoint,
    timer: SendTimer,
    dt: f64,
    landing_speed: f64,
    ground_z: f64,
    q_k: Vector3<f64>,
    q_origin_t: Nanos,
    out: VpOutput,
    desired: DesiredTrajectory,
    landing_z: Option<f64>,
    placed: bool,
    state: LinkState,
    feedback: Vector3<f64>,
    estimate: Option<(Nanos, Vector3<f64>, Vector3<f64>)>,
    counts: VeCounts,
}

impl VirtualEnvironment {
    /// The core with settings `s`, started at `t0`.
    pub fn new(s: &VeSettings, t0: Nanos) -> Result<Self, teleop_control::ParamError> {
        let vp = VirtualPoint::new(s.virtual_point, s.start)?;
        let out = *vp.output();
        let (watchdog, state) = if s.start_held {
            let w = LinkWatchdog::awaiting_reengage(s.watchdog, t0.secs())?;
            (w, LinkState::AwaitingReengage)
        } else {
            (
                LinkWatchdog::new(s.watchdog, t0.secs())?,
                LinkState::Engaged,
            )
        };
        Ok(Self {
            sessions: SessionLedger::new(),
            gate: SequenceGate::new(),
            watchdog,
            timer: SendTimer::new(s.send_period.0)?.with_phase(t0.0),
            vp,
            dt: s.period.secs(),
            landing_speed: s.landing_speed,
            ground_z: s.ground_z,
            q_k: Vector3::zeros(),
            q_origin_t: Nanos::ZERO,
            out,
            desired: DesiredTrajectory::hold(s.start),
            landing_z: None,
            placed: false,
            state,
            feedback: Vector3::zeros(),
            estimate: None,
            counts: VeCounts::default(),
        })
    }

    /// One tick at `now`. An invalid or non-finite estimate, or one older
    /// than [`ESTIMATE_TIMEOUT`], stops the virtual point (safe state).
    /// Allocation-free.
    pub fn tick(&mut self, now: Nanos, inputs: &VeInputs) -> VeOutputs {
        let t = now.secs();
        self.read_estimate(now, inputs.estimate.as_ref());
        let mut echo = None;
        for (i, p) in inputs.packets.as_slice().iter().enumerate() {
            self.counts.received += 1;
            let opened = match self.sessions.admit(now, p.session) {
                Ok(Admission::Switched { .. }) => {
                    // The master restarted: its numbers start again, and
                    // nothing moves until the operator re-engages.
                    self.gate = SequenceGate::new();
                    self.watchdog.peer_restarted(t);
                    true
                }
                Ok(_) => false,
                Err(_) => {
                    self.counts.rejected += 1;
                    continue;
                }
            };
            if self.gate.accept(p.seq).is_ok() {
                self.counts.accepted += 1;
                self.sessions.accepted();
                echo = Some(i);
                self.q_k = p.sample;
                self.q_origin_t = p.origin_t;
                self.watchdog.packet(t, !opened && p.reengage);
            } else {
                self.counts.rejected += 1;
                self.sessions.rejected();
            }
        }
        let state = self.watchdog.update(t);
        let fresh = self
            .estimate
            .filter(|(te, ..)| now.since(*te) <= ESTIMATE_TIMEOUT);
        if fresh.is_none() && self.estimate.is_some() {
            // Stale (the flight role stopped estimating): safe state.
            self.counts.bad_inputs += 1;
        }
        match fresh {
            Some((_, p, _)) if !self.placed => self.place(state, p),
            Some(_) => {}
            // No estimate: no trajectory the flight role could trust.
            None => self.placed = false,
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
        VeOutputs {
            sends: self.timer.due(now, MAX_SENDS),
            state: self.state(),
            echo,
        }
    }

    fn read_estimate(&mut self, now: Nanos, estimate: Option<&UavEstimate>) {
        match estimate {
            Some(e)
                if e.valid
                    && e.position
                        .iter()
                        .chain(e.velocity.iter())
                        .all(|v| v.is_finite()) =>
            {
                self.estimate = Some((e.t.min(now), e.position, e.velocity));
            }
            // No frame yet (start-up, or the estimator lost the vehicle).
            Some(e) if !e.valid => self.estimate = None,
            Some(_) => {
                self.counts.bad_inputs += 1;
                self.estimate = None;
            }
            None => {}
        }
    }

    /// Put the virtual point at the vehicle's estimated position `p` (the
    /// first fresh estimate since none was): stopped there unless the link
    /// is engaged, and, in the hold state, on the ground the motors stay
    /// idle (the landed target) until the operator re-engages.
    /// A vehicle inside an obstacle's floor sphere cannot be placed: the
    /// point stays unplaced and the flight role holds the vehicle.
    fn place(&mut self, state: LinkState, p: Vector3<f64>) {
        if self.vp.reset(p).is_err() {
            return;
        }
        self.vp.stop();
        self.out = *self.vp.output();
        self.desired = DesiredTrajectory::hold(p);
        self.placed = true;
        if state != LinkState::Engaged && p.z >= self.ground_z - ON_GROUND {
            self.landing_z = Some(self.ground_z);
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

    /// The state as the last tick left it (before the first: the virtual
    /// point at the start, unplaced).
    pub fn state(&self) -> VeState {
        VeState {
            desired: self.desired,
            p: self.out.p,
            p_dot: self.out.p_dot,
            gradient: self.out.gradient,
            feedback: self.feedback,
            link_state: self.state,
            landed: self.landing_z.is_some_and(|z| z >= self.ground_z),
            placed: self.placed,
            up_received: self.counts.received,
            up_accepted: self.counts.accepted,
            up_rejected: self.counts.rejected,
            bad_inputs: self.counts.bad_inputs,
            origin_t: self.q_origin_t,
        }
    }

    /// The counts so far.
    pub fn counts(&self) -> VeCounts {
        self.counts
    }

    /// The watchdog (trips, state).
    pub fn watchdog(&self) -> &LinkWatchdog {
        &self.watchdog
    }

    /// The master's sessions seen (switches, refusals, per-session counts).
    pub fn sessions(&self) -> &SessionLedger {
        &self.sessions
    }
}
