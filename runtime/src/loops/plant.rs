//! The plant role: hardware in the loop. The simulator's Phantom with the
//! operator's hand on it, and the quadrotor with its wind and its Vicon,
//! stepped in real time at the servo rate and exposed on topics exactly
//! as the devices would be: `haptic/state`, `uav/mocap`, `uav/truth` out;
//! `haptic/force`, `uav/cmd` in.

use nalgebra::{UnitQuaternion, Vector3};
use teleop_sim::operator::Operator;
use teleop_sim::plant::{Failsafe, Phantom, PhantomInput, Quadrotor, QuadrotorInput, Wind};
use teleop_sim::rng::Rng;
use teleop_sim::scenario::ScenarioError;
use teleop_sim::scenario::config::invalid;
use teleop_sim::scenario::uav::reengage::Presses;
use teleop_sim::scenario::uav::teleop::{Config, operator_for};
use teleop_sim::sensor::{Mocap, Pose};
use teleop_topics::{
    HapticForce, HapticState, MocapSample, Node, OpenError, Publisher, Subscriber,
    UavCommandSample, UavTruth, all_finite, streams,
};

use super::amplifier::Amplifier;
use super::{arr, v3};
use teleop_roles::Nanos;

/// Why the plant could not start.
#[derive(Debug)]
pub enum PlantError {
    /// A configuration value is invalid (names the key).
    Config(ScenarioError),
    /// A topic could not be opened.
    Topic(OpenError),
}

impl core::fmt::Display for PlantError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Config(e) => write!(f, "plant: {e}"),
            Self::Topic(e) => write!(f, "plant: {e}"),
        }
    }
}

impl std::error::Error for PlantError {}

impl From<OpenError> for PlantError {
    fn from(e: OpenError) -> Self {
        Self::Topic(e)
    }
}

/// What the plant counted (its safe reactions to bad or missing input).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PlantCounts {
    /// Force commands refused (non-finite or above the device limit).
    pub bad_forces: u64,
    /// Plant periods with no force command within the amplifier's hold
    /// ([`HOLD_PERIODS`](super::amplifier::HOLD_PERIODS)): the simulated
    /// amplifier output zero force.
    pub stale_force_ticks: u64,
    /// UAV commands refused (non-finite, negative or excessive thrust).
    pub bad_commands: u64,
    /// Mocap frames published.
    pub frames: u64,
    /// Plant integration steps that failed (state kept).
    pub failed_steps: u64,
    /// Plant periods not integrated after a stall longer than
    /// [`MAX_CATCH_UP`] periods.
    pub dropped_steps: u64,
    /// Times the simulated vehicle's own failsafe took over because no
    /// valid UAV command came for `quadrotor.failsafe.timeout`.
    pub failsafe_trips: u64,
    /// Ticks flown by the failsafe (levelling and descending, or motors
    /// off on the ground).
    pub failsafe_ticks: u64,
    /// Touch-downs while the failsafe flew.
    pub failsafe_landings: u64,
}

/// At most this many plant periods are integrated in one tick after
/// missed deadlines (100 ms at 1 kHz).
pub const MAX_CATCH_UP: u64 = 100;

/// The plant loop.
pub struct PlantLoop {
    phantom: Phantom,
    operator: Operator<3>,
    quad: Quadrotor,
    failsafe: Failsafe,
    wind: Wind,
    mocap: Mocap,
    t0: f64,
    dt: f64,
    /// The time the physics has been integrated to \[s\].
    world_t: f64,
    amplifier: Amplifier,
    thrust: f64,
    rates: Vector3<f64>,
    estop: bool,
    human: Vector3<f64>,
    port_energy: f64,
    min_port_energy: f64,
    last_frame: Option<u64>,
    prev_v: Vector3<f64>,
    accel: f64,
    disturbance: Vector3<f64>,
    presses: Presses,
    force_in: Subscriber<HapticForce>,
    cmd_in: Subscriber<UavCommandSample>,
    haptic_out: Publisher<HapticState>,
    mocap_out: Publisher<MocapSample>,
    truth_out: Publisher<UavTruth>,
    counts: PlantCounts,
}

impl PlantLoop {
    /// The plant of `cfg` starting at `t0` (seconds of `CLOCK_MONOTONIC`;
    /// the operator's script and the sensors' schedules count from it),
    /// stepped every `cfg.loops.master` seconds.
    pub fn new(cfg: &Config, seed: u64, node: &Node, t0: f64) -> Result<Self, PlantError> {
        let c = PlantError::Config;
        let phantom = Phantom::new(cfg.phantom).map_err(|e| c(invalid("phantom", e)))?;
        let operator = operator_for(cfg, seed)
            .map_err(c)?
            .build()
            .map_err(|e| c(invalid("operator", e)))?;
        let start = Vector3::from(cfg.start);
        let quad = Quadrotor::at(cfg.quadrotor, start).map_err(|e| c(invalid("quadrotor", e)))?;
        let failsafe =
            Failsafe::new(cfg.quadrotor.failsafe).map_err(|e| c(invalid("quadrotor", e)))?;
        let wind =
            Wind::new(cfg.wind, Rng::fork(seed, "wind")).map_err(|e| c(invalid("wind", e)))?;
        let mocap =
            Mocap::new(cfg.mocap, Rng::fork(seed, "mocap")).map_err(|e| c(invalid("mocap", e)))?;
        let hover = cfg.backstepping.hover_thrust();
        Ok(Self {
            phantom,
            operator,
            quad,
            failsafe,
            wind,
            mocap,
            t0,
            dt: cfg.loops.master,
            world_t: t0 - cfg.loops.master,
            amplifier: Amplifier::new(cfg.loops.master),
            thrust: hover,
            rates: Vector3::zeros(),
            estop: false,
            human: Vector3::zeros(),
            port_energy: 0.0,
            min_port_energy: 0.0,
            last_frame: None,
            prev_v: Vector3::zeros(),
            accel: 0.0,
            disturbance: Vector3::zeros(),
            presses: cfg.presses(),
            force_in: node.subscriber(&streams::HAPTIC_FORCE)?,
            cmd_in: node.subscriber(&streams::UAV_CMD)?,
            haptic_out: node.publisher(&streams::HAPTIC_STATE)?,
            mocap_out: node.publisher(&streams::UAV_MOCAP)?,
            truth_out: node.publisher(&streams::UAV_TRUTH)?,
            counts: PlantCounts::default(),
        })
    }

    /// One tick at `t` (seconds of `CLOCK_MONOTONIC`): the physics from
    /// where the last tick left it up to `t`, one plant period per step
    /// (more than one after missed deadlines or a late wake-up), so the
    /// sample it publishes stamped `t` is the world at `t`.
    pub fn tick(&mut self, t: f64) {
        let steps = ((t - self.world_t) / self.dt).round().max(1.0) as u64;
        self.world_t += steps as f64 * self.dt;
        self.take_commands(t);
        // The vehicle's own failsafe: no valid command for its timeout
        // (the flight loop died or hangs) and it levels and lands instead
        // of flying the last command on.
        let failsafe = self.failsafe.update(t);
        if failsafe {
            self.counts.failsafe_ticks += 1;
        }
        self.counts.failsafe_trips = self.failsafe.trips();
        let rel = t - self.t0;
        // A stall longer than MAX_CATCH_UP steps (the process was stopped,
        // the host froze) is not integrated step by step: that would make
        // this one tick as long as the stall. The time is dropped, counted.
        let n = steps.clamp(1, MAX_CATCH_UP);
        self.counts.dropped_steps += steps.saturating_sub(n);
        for k in 0..n {
            let back = (n - 1 - k) as f64 * self.dt;
            // The amplifier decides per step: a command can go stale
            // within a catch-up.
            let tau = self
                .amplifier
                .force_at(t - back, &self.phantom.encoder_position());
            self.step(rel - back, &tau, failsafe);
        }
        self.counts.stale_force_ticks = self.amplifier.stale_steps();
        self.sense(rel);
        self.publish(t);
    }

    fn take_commands(&mut self, t: f64) {
        let limit = self.phantom.params().max_force * (1.0 + 1e-9);
        if let Ok(Some(f)) = self.force_in.latest() {
            let ok = all_finite(&f.force) && v3(&f.force).norm() <= limit;
            if !ok {
                self.counts.bad_forces += 1;
            }
            self.amplifier
                .take(t, f.header.seq, ok.then(|| v3(&f.force)));
        }
        if let Ok(Some(c)) = self.cmd_in.latest() {
            let max = self.quad.params().max_thrust;
            if c.thrust.is_finite() && (0.0..=max).contains(&c.thrust) && all_finite(&c.rates) {
                self.thrust = c.thrust;
                self.rates = v3(&c.rates);
                self.estop |= c.estop != 0;
                self.failsafe.command(t);
            } else {
                self.counts.bad_commands += 1;
            }
        }
    }

    /// One plant period: the Phantom under `tau` and the hand, the
    /// quadrotor under the last command, or under its failsafe's law.
    fn step(&mut self, rel: f64, tau: &Vector3<f64>, failsafe: bool) {
        let q = self.phantom.q();
        self.human = self.operator.force(rel, &q, &self.phantom.qd());
        let input = PhantomInput {
            command: *tau,
            human: self.human,
        };
        if self.phantom.step(self.dt, &input).is_err() {
            self.counts.failed_steps += 1;
        }
        self.port_energy += self.human.dot(&(self.phantom.q() - q));
        self.min_port_energy = self.min_port_energy.min(self.port_energy);
        self.disturbance = self.wind.step(self.dt);
        let (thrust, rates) = if self.estop {
            (0.0, self.rates)
        } else if failsafe {
            self.failsafe.law(&self.quad)
        } else {
            (self.thrust, self.rates)
        };
        let airborne = !self.quad.on_ground();
        let input = QuadrotorInput {
            thrust,
            rates,
            disturbance: self.disturbance,
        };
        if self.quad.step(self.dt, &input).is_err() {
            self.counts.failed_steps += 1;
        }
        if failsafe && airborne && self.quad.on_ground() {
            self.counts.failsafe_landings += 1;
        }
        let v = self.quad.velocity();
        self.accel = ((v - self.prev_v) / self.dt).norm();
        self.prev_v = v;
    }

    fn sense(&mut self, rel: f64) {
        let s = self.quad.state();
        let pose = Pose {
            position: s.position,
            attitude: s.attitude,
        };
        // A refused pose is counted by the sensor; the frame is lost.
        let _ = self.mocap.sample(rel, &pose);
    }

    fn publish(&mut self, t: f64) {
        let t_ns = Nanos::from_secs(t).0;
        let q = self.phantom.encoder_position();
        let rel = t - self.t0;
        // The scripted operator presses the device's first button to
        // re-engage (`[link_cut]`, `[reengage]`), as in the simulator.
        let buttons = u32::from(self.presses.pressed(rel));
        let (zero_force_since_ns, zero_force_position) = self.amplifier.reported_zero();
        let work = self.amplifier.reported_work(self.phantom.actuator_work());
        let _ = self.haptic_out.publish(
            t_ns,
            HapticState {
                position: arr(&q),
                velocity: arr(&self.phantom.qd()),
                human_force: arr(&self.human),
                port_energy: self.port_energy,
                min_port_energy: self.min_port_energy,
                device_energy: self.phantom.kinetic_energy() + self.phantom.stop_energy(),
                applied_force_seq: self.amplifier.seq(),
                zero_force_since_ns,
                zero_force_position,
                actuator_work_reported: u32::from(work.is_some()),
                actuator_work: work.unwrap_or(0.0),
                buttons,
                ..Default::default()
            },
        );
        if let Some(f) = self.mocap.latest(rel)
            && self.last_frame != Some(f.frame)
        {
            self.last_frame = Some(f.frame);
            self.counts.frames += 1;
            let qt = UnitQuaternion::from_rotation_matrix(&f.attitude);
            let _ = self.mocap_out.publish(
                t_ns,
                MocapSample {
                    frame: f.frame,
                    t_capture_ns: Nanos::from_secs(self.t0 + f.t_capture).0,
                    position: arr(&f.position),
                    quaternion: [qt.w, qt.i, qt.j, qt.k],
                    ..Default::default()
                },
            );
        }
        let s = self.quad.state();
        let qa = UnitQuaternion::from_rotation_matrix(&s.attitude);
        let _ = self.truth_out.publish(
            t_ns,
            UavTruth {
                position: arr(&s.position),
                velocity: arr(&s.velocity),
                quaternion: [qa.w, qa.i, qa.j, qa.k],
                accel_norm: self.accel,
                disturbance: arr(&self.disturbance),
                rejected_commands: self.counts.bad_commands,
                ..Default::default()
            },
        );
    }

    /// Fault injection (`[faults] silent_amplifier`): the amplifier says
    /// neither where it stopped pushing nor the work it did.
    pub fn with_silent_amplifier(mut self, silent: bool) -> Self {
        self.amplifier = self.amplifier.with_silent(silent);
        self
    }

    /// The plant step \[s\].
    pub fn period(&self) -> f64 {
        self.dt
    }

    /// What the plant counted.
    pub fn counts(&self) -> PlantCounts {
        self.counts
    }
}
