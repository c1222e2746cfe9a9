//! The plant role of a WMR run: hardware in the loop. The 2-DOF device
//! (3.5) (two axes of the Phantom, as the simulator models it) with the
//! operator's hand on it, and the robot (3.1) with (3.3) or (3.4), its
//! world, its bumper contact with the walls and its three sonars (§5.1),
//! stepped in real time and exposed on topics exactly as the devices
//! would be: `haptic/state`, `wmr/odometry`, `wmr/sonar`, `wmr/truth` out;
//! `haptic/force`, `wmr/cmd` in.
//!
//! The order within one device step is the simulator's
//! (`teleop_sim::scenario::wmr::teleop`): the hand's force from the state
//! at the step's start; on the robot's grid (every `loops.slave /
//! loops.master` steps) the sonars sample and the bumper pushes from the
//! robot's state at that instant and the robot steps one slave period
//! under the newest command; then the device steps under the newest force.

use nalgebra::{Vector2, Vector3};
use teleop_control::wmr::WmrCommand;
use teleop_sim::plant::{Joystick, JoystickInput, WallContact, WmrState};
use teleop_sim::rng::Rng;
use teleop_sim::scenario::ScenarioError;
use teleop_sim::scenario::config::invalid;
use teleop_sim::scenario::wmr::robot::Robot;
use teleop_sim::scenario::wmr::teleop::{Config, Hand, hand_for};
use teleop_sim::sensor::Rangefinders;
use teleop_sim::world::World;
use teleop_topics::{
    HapticForce, HapticState, Node, Publisher, Subscriber, WmrCommandSample, WmrOdometry,
    WmrSonarSample, WmrTruth, all_finite, streams,
};

use super::amplifier::Amplifier;
use super::plant::{MAX_CATCH_UP, PlantError};
use super::v3;
use teleop_roles::Nanos;

/// No valid `wmr/cmd` for this long after the first one and the robot's
/// own watchdog stops it (zero force and torque, or zero velocities), as
/// a Pioneer's firmware stops when its client falls silent \[s\]: 50
/// slave periods, ten times the slave's own odometry timeout.
pub const COMMAND_TIMEOUT: f64 = 0.1;

/// What the WMR plant counted (its safe reactions to bad or missing input).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct WmrPlantCounts {
    /// Force commands refused (non-finite or above the device limit).
    pub bad_forces: u64,
    /// Device steps with no force command within the amplifier's hold.
    pub stale_force_ticks: u64,
    /// Robot commands refused (non-finite, or of the other model).
    pub bad_commands: u64,
    /// Robot steps run stopped by the robot's own watchdog
    /// ([`COMMAND_TIMEOUT`]).
    pub command_timeout_steps: u64,
    /// Sonar readings published.
    pub sonar_readings: u64,
    /// Plant steps refused by a model (state kept).
    pub failed_steps: u64,
    /// Device steps not integrated after a stall longer than
    /// [`MAX_CATCH_UP`] periods.
    pub dropped_steps: u64,
}

/// The WMR plant loop.
pub struct WmrPlantLoop {
    stick: Joystick,
    hand: Hand,
    robot: Robot,
    world: World,
    sonar: Rangefinders,
    contact: WallContact,
    kinematic: bool,
    start: f64,
    force_limit: f64,
    t0: f64,
    dt: f64,
    dts: f64,
    robot_every: u64,
    step: u64,
    world_t: f64,
    amplifier: Amplifier,
    command: Vector2<f64>,
    command_at: Option<f64>,
    contact_delta: Vector2<f64>,
    human: Vector2<f64>,
    work: [f64; 2],
    max_q: [f64; 2],
    distance: f64,
    min_distance: f64,
    prev_vel: Vector2<f64>,
    accel: Vector2<f64>,
    force_in: Subscriber<HapticForce>,
    cmd_in: Subscriber<WmrCommandSample>,
    haptic_out: Publisher<HapticState>,
    odometry_out: Publisher<WmrOdometry>,
    sonar_out: Publisher<WmrSonarSample>,
    truth_out: Publisher<WmrTruth>,
    counts: WmrPlantCounts,
}

impl WmrPlantLoop {
    /// The plant of `cfg` starting at `t0` (seconds of `CLOCK_MONOTONIC`),
    /// the operator's script counting from the run's `start`, stepped every
    /// `cfg.loops.master` seconds; `seed` draws the sonar noise and the
    /// random operator as the simulator does for the same seed.
    pub fn new(
        cfg: &Config,
        seed: u64,
        node: &Node,
        t0: f64,
        start: f64,
    ) -> Result<Self, PlantError> {
        let c = PlantError::Config;
        let run_start = start;
        let stick = Joystick::new(cfg.joystick).map_err(|e| c(invalid("joystick", e)))?;
        let start = WmrState {
            x: cfg.start.x,
            y: cfg.start.y,
            phi: cfg.start.phi,
            nu: 0.0,
            omega: 0.0,
        };
        let robot = Robot::new(cfg.mode, cfg.wmr_dynamic, cfg.wmr_kinematic, start).map_err(c)?;
        let world = World::new(cfg.world.clone()).map_err(|e| c(invalid("world", e)))?;
        let sonar = Rangefinders::new(cfg.sonar, Rng::fork(seed, "sonar"))
            .map_err(|e| c(invalid("sonar", e)))?;
        let contact = WallContact::new(cfg.wall_contact).map_err(|e| {
            c(ScenarioError::Invalid {
                path: e.field.into(),
                reason: e.reason,
            })
        })?;
        let hand = hand_for(cfg, seed).map_err(c)?;
        let (dt, dts) = (cfg.loops.master, cfg.loops.slave);
        let distance = world.distance(start.position());
        Ok(Self {
            stick,
            hand,
            robot,
            world,
            sonar,
            contact,
            kinematic: !cfg.mode.is_dynamic(),
            start: run_start,
            force_limit: cfg.master.force_limit,
            t0,
            dt,
            dts,
            robot_every: (dts / dt).round().max(1.0) as u64,
            step: 0,
            world_t: t0 - dt,
            amplifier: Amplifier::new(dt),
            command: Vector2::zeros(),
            command_at: None,
            contact_delta: Vector2::zeros(),
            human: Vector2::zeros(),
            work: [0.0; 2],
            max_q: [0.0; 2],
            distance,
            min_distance: distance,
            prev_vel: Vector2::zeros(),
            accel: Vector2::zeros(),
            force_in: node.subscriber(&streams::HAPTIC_FORCE)?,
            cmd_in: node.subscriber(&streams::WMR_CMD)?,
            haptic_out: node.publisher(&streams::HAPTIC_STATE)?,
            odometry_out: node.publisher(&streams::WMR_ODOMETRY)?,
            sonar_out: node.publisher(&streams::WMR_SONAR)?,
            truth_out: node.publisher(&streams::WMR_TRUTH)?,
            counts: WmrPlantCounts::default(),
        })
    }

    /// One tick at `t` (seconds of `CLOCK_MONOTONIC`): the physics from
    /// where the last tick left it up to `t`, one device period per step
    /// (more after missed deadlines, at most [`MAX_CATCH_UP`]), then the
    /// samples stamped `t`.
    pub fn tick(&mut self, t: f64) {
        let steps = ((t - self.world_t) / self.dt).round().max(1.0) as u64;
        self.world_t += steps as f64 * self.dt;
        self.take_commands(t);
        let n = steps.clamp(1, MAX_CATCH_UP);
        self.counts.dropped_steps += steps.saturating_sub(n);
        for k in 0..n {
            let at = t - (n - k) as f64 * self.dt;
            let tau = self.amplifier.force_at(at, &self.device_q());
            self.step(at, &Vector2::new(tau.x, tau.y));
        }
        self.counts.stale_force_ticks = self.amplifier.stale_steps();
        self.publish(t);
    }

    /// Fault injection (`[faults] silent_amplifier`): the amplifier does
    /// not say where it stopped pushing.
    pub fn with_silent_amplifier(mut self, silent: bool) -> Self {
        self.amplifier = self.amplifier.with_silent(silent);
        self
    }

    fn device_q(&self) -> Vector3<f64> {
        let q = self.stick.q();
        Vector3::new(q[0], q[1], 0.0)
    }

    fn take_commands(&mut self, t: f64) {
        if let Ok(Some(f)) = self.force_in.latest() {
            // The device's limit (the master saturates at it).
            let limit = self.force_limit * (1.0 + 1e-9);
            let ok = all_finite(&f.force) && v3(&f.force).norm() <= limit;
            if !ok {
                self.counts.bad_forces += 1;
            }
            self.amplifier
                .take(t, f.header.seq, ok.then(|| v3(&f.force)));
        }
        if let Ok(Some(c)) = self.cmd_in.latest() {
            if all_finite(&c.u) && (c.kinematic != 0) == self.kinematic {
                self.command = Vector2::from(c.u);
                self.command_at = Some(t);
            } else {
                self.counts.bad_commands += 1;
            }
        }
    }

    /// One device period starting at `at` (seconds of `CLOCK_MONOTONIC`)
    /// under the force `tau`, with a robot step on the robot's grid.
    fn step(&mut self, at: f64, tau: &Vector2<f64>) {
        let rel = at - self.t0;
        let (q, qd) = (self.stick.q(), self.stick.qd());
        // The operator's script counts from the run's start, when the
        // master first pushes back: before it the hand rests.
        let script = at - self.start;
        self.human = if script >= 0.0 {
            self.hand.force(script, self.robot.state(), &q, &qd)
        } else {
            Vector2::zeros()
        };
        if self.step.is_multiple_of(self.robot_every) {
            self.robot_step(at, rel);
        }
        self.step += 1;
        let input = JoystickInput {
            control: *tau,
            human: self.human,
        };
        if self.stick.step(self.dt, &input).is_err() {
            self.counts.failed_steps += 1;
        }
        let dq = self.stick.q() - q;
        for i in 0..2 {
            self.work[i] += self.human[i] * dq[i];
            self.max_q[i] = self.max_q[i].max(self.stick.q()[i].abs());
        }
    }

    fn robot_step(&mut self, at: f64, rel: f64) {
        let s = *self.robot.state();
        if let Ok(Some(r)) = self.sonar.sample(rel, s.position(), s.phi, &self.world) {
            self.counts.sonar_readings += 1;
            let echoes = r
                .valid
                .iter()
                .enumerate()
                .fold(0u32, |m, (i, &v)| m | (u32::from(v) << i));
            let _ = self.sonar_out.publish(
                Nanos::from_secs(at).0,
                WmrSonarSample {
                    reading: r.seq,
                    t_measured_ns: Nanos::from_secs(at).0,
                    ranges: r.ranges,
                    echoes,
                    ..Default::default()
                },
            );
        }
        self.contact_delta = self.contact.delta(&self.world, &s);
        // The robot's own watchdog: a silent client stops it.
        let silent = self.command_at.is_some_and(|c| at - c > COMMAND_TIMEOUT);
        let u = if silent {
            self.counts.command_timeout_steps += 1;
            Vector2::zeros()
        } else {
            self.command
        };
        let command = if self.kinematic {
            WmrCommand::Velocity(u)
        } else {
            WmrCommand::Torque(u)
        };
        if self
            .robot
            .step(self.dts, &command, self.contact_delta)
            .is_err()
        {
            self.counts.failed_steps += 1;
        }
        let vel = self.robot.state().velocity();
        self.accel = (vel - self.prev_vel) / self.dts;
        self.prev_vel = vel;
        self.distance = self.world.distance(self.robot.state().position());
        self.min_distance = self.min_distance.min(self.distance);
    }

    fn publish(&mut self, t: f64) {
        let t_ns = Nanos::from_secs(t).0;
        let (q, qd) = (self.stick.q(), self.stick.qd());
        let h = self.stick.params().mass;
        let kinetic = [0.5 * h[0] * qd[0] * qd[0], 0.5 * h[1] * qd[1] * qd[1]];
        let (zero_force_since_ns, zero_force_position) = self.amplifier.reported_zero();
        let _ = self.haptic_out.publish(
            t_ns,
            HapticState {
                position: [q[0], q[1], 0.0],
                velocity: [qd[0], qd[1], 0.0],
                human_force: [self.human[0], self.human[1], 0.0],
                port_energy: self.work[0] + self.work[1],
                device_energy: kinetic[0] + kinetic[1],
                applied_force_seq: self.amplifier.seq(),
                zero_force_since_ns,
                zero_force_position,
                ..Default::default()
            },
        );
        let s = *self.robot.state();
        let _ = self.odometry_out.publish(
            t_ns,
            WmrOdometry {
                position: [s.x, s.y],
                phi: s.phi,
                nu: s.nu,
                omega: s.omega,
                ..Default::default()
            },
        );
        let finished = self.hand.route_finished_at().flatten();
        let _ = self.truth_out.publish(
            t_ns,
            WmrTruth {
                q: [q[0], q[1]],
                q_dot: [qd[0], qd[1]],
                human: [self.human[0], self.human[1]],
                work: self.work,
                kinetic,
                max_abs_q: self.max_q,
                pose: [s.x, s.y, s.phi, s.nu, s.omega],
                accel: [self.accel[0], self.accel[1]],
                distance: self.distance,
                min_distance: self.min_distance,
                route_finished_ns: finished
                    .map_or(0, |f| Nanos::from_secs(self.start + f).0.max(1)),
                engaged: u32::from(self.human != Vector2::zeros()),
                refused_steps: self.counts.failed_steps.min(u64::from(u32::MAX)) as u32,
                ..Default::default()
            },
        );
    }

    /// What the plant counted.
    pub fn counts(&self) -> WmrPlantCounts {
        self.counts
    }
}
