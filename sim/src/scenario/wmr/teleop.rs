//! The WMR tele-driving loop of §5.1 (Fig. 5.1-5.15), one engine for the
//! four modes of ch. 3.
//!
//! Master side (1 kHz): the 2-DOF joystick (3.5) with the Phantom's
//! apparent mass, the operator (scripted hand, scripted pull, the
//! waypoint [`Driver`](super::driver::Driver) or a seeded random hand), and
//! [`WmrMaster`] (laws (3.6), (3.8), (3.24), (3.30), (3.32), (3.43) with one
//! PSPM per axis). Network: one [`Channel`] per direction (delay, loss,
//! duplication, reordering, §5.1). Slave side (500 Hz): the dynamic (3.3) or
//! kinematic (3.4) WMR, three sonars ray-cast against the world, the
//! potential-field rendering `δ = (δ_ν, δ_ω)` ([`ObstacleForce`], applied to
//! the dynamic WMR and fed back through `p_ν`, `p_ω`), a stiff passive
//! bumper contact with the walls ([`WallContact`], physical, never
//! rendered), and [`WmrSlave`] (laws (3.7), (3.9), (3.25), (3.31), (3.33),
//! (3.44)). Per tick on each side: receive every packet that arrived, then
//! step, then send when the send timer fires (the tick order of
//! `teleop_control::wmr`).
//!
//! Accounting, at every instant both loops stepped (before the plants
//! move): the human work `∫fᵢq̇ᵢ` per axis, the environment work `∫δ_ω ω`
//! of the rendered torque, and
//! - the port bounds: (3.12)/(3.19)/(3.39) `∫f₁q̇₁ ≥ −(V₁(0) + E₁(0))`;
//!   rate modes the same for `q₂` (Th. 3.2 i, 3.4 i); heading modes the
//!   scaled two-port bound (3.14) `∫(ρρ_s f₂q̇₂ + δ_ω ω) ≥ −d²`, reported
//!   divided by `ρρ_s` (master joules, see `teleop_control::wmr::scaling`);
//! - the storage forms: (3.19) `∫f₁q̇₁ ≥ ΔV₁ + ΔE₁ + ΣΔE₁` per master axis
//!   ((2.5) with the discarded excess), and in the heading modes the sum of
//!   (3.40) and (3.42) (mode 3) or of the two (2.5) of Th. 3.1 (mode 1).
//!
//! Each bound holds exactly at a reception and in between up to the
//! sampled-data leak the next reception charges (`pending_dissipation`
//! when negative); the margins include that term, as the control crate's
//! passivity tests do, and a documented tolerance is allowed.

use nalgebra::Vector2;
use serde::Deserialize;
use teleop_control::ParamError;
use teleop_control::watchdog::WatchdogParams;
use teleop_control::wmr::{
    MasterToSlave, ObstacleForceParams, SlaveToMaster, WmrCommand, WmrMaster, WmrMasterParams,
    WmrMeasurement, WmrMode, WmrScaling, WmrSlave, WmrSlaveParams, predicted_cruising_force,
    predicted_hard_contact_force,
};
use teleop_link::wire::Direction;
use teleop_roles::Nanos;
use teleop_roles::tape::CoreTape;
use teleop_roles::wmr::{
    Incoming, Packets, StickReading, WmrLinkParams, WmrMasterCore, WmrMasterInputs, WmrSlaveCore,
    WmrSlaveInputs,
};

use super::driver::{Driver, DriverParams};
use super::robot::Robot;
use crate::channel::{Channel, ChannelParams, LinkStream};
use crate::figure::{Panel, Shape};
use crate::operator::{HandModel, Operator, OperatorSpec, RandomOperator};
use crate::plant::{
    Joystick, JoystickInput, JoystickParams, WallContact, WallContactParams, WmrDynamicParams,
    WmrKinematicParams, WmrState,
};
use crate::rng::Rng;
use crate::scenario::common::{PSPM_DEFICIT_BOUND, RunConfig, max_after, rms_after, schedule};
use crate::scenario::config::{self, invalid};
use crate::scenario::{FigureSpec, Outcome, Progress, ScenarioError};
use crate::sensor::{RangefinderParams, Rangefinders};
use crate::summary::{PacketCounts, Summary};
use crate::tape::{Deck, LinkSummary, Numbered, Tape, TapedChannel};
use crate::trace::Trace;
use crate::world::{Obstacle, World, WorldDesc};

impl Numbered for MasterToSlave {
    fn seq(&self) -> u64 {
        self.seq
    }
}

impl Numbered for SlaveToMaster {
    fn seq(&self) -> u64 {
        self.seq
    }
}

/// `[loops]`: servo periods \[s\] (§5.1: 1 ms haptic, 2 ms WMR).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Loops {
    /// The haptic master's (and the device plant's) period \[s\].
    pub master: f64,
    /// The WMR slave's (and the robot plant's) period \[s\].
    pub slave: f64,
}

/// `[start]`: the WMR's initial pose (at rest).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Start {
    /// \[m\]
    pub x: f64,
    /// \[m\]
    pub y: f64,
    /// \[rad\]
    pub phi: f64,
}

/// `[link]`: the channel model of each direction (§5.1).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Link {
    /// `q(k)` packets.
    pub master_to_slave: ChannelParams,
    /// Feedback packets.
    pub slave_to_master: ChannelParams,
}

/// A time window `[from, to)` \[s\].
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
struct Span {
    from: f64,
    to: f64,
}

impl Span {
    fn contains(&self, t: f64) -> bool {
        t >= self.from && t < self.to
    }
}

/// Where a check's bound comes from; the check's claim says it.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case")]
enum Basis {
    /// From the theorem's prediction (or a physical limit), worked out in
    /// the scenario's TOML.
    Theory,
    /// 2-3x the value measured at the default seed (`--seed 1`), recorded
    /// in the scenario's TOML.
    Measured,
}

impl Basis {
    fn claim(self, claim: &str) -> String {
        match self {
            Basis::Theory => format!("{claim} [bound: theory, see the scenario TOML]"),
            Basis::Measured => {
                format!("{claim} [bound: 2-3x the value measured at seed 1]")
            }
        }
    }
}

/// A steady-state force check of Th. 3.1-3.4: its window \[s\] and the
/// mean relative error allowed against the theorem's force.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
struct ForceWindow {
    from: f64,
    to: f64,
    tolerance: f64,
    basis: Basis,
}

impl ForceWindow {
    fn contains(&self, t: f64) -> bool {
        t >= self.from && t < self.to
    }
}

/// `[checks.unstable]`: the no-PSPM runs of Fig. 5.1-5.2 must diverge.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
struct Unstable {
    /// Look from here on (after the release) \[s\].
    after: f64,
    /// The device must be driven at least this far from the centre \[m\]
    /// (the Phantom Desktop's usable half-travel).
    workspace: f64,
    basis: Basis,
    /// The loop must generate at least this energy: the storage margin
    /// ends at or below `-generated` \[J\].
    generated: f64,
}

/// `[checks.stable]`: the PSPM runs settle.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
struct Stable {
    /// Bound on the peak-to-peak of each `qᵢ` over `[after, end]` \[m\].
    after: f64,
    max_amplitude: f64,
    basis: Basis,
}

/// `[checks.decay]`: the disturbance dies out (Fig. 5.3-5.4: "after the
/// disturbance ... the systems are stabilized"): the amplitude (the larger
/// of `max |q₁|` and the peak-to-peak of `q₂`) from `from + window` to the
/// end, divided by the same over `[from, from + window)` (`from`: the
/// release).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
struct Decay {
    from: f64,
    window: f64,
    max_ratio: f64,
    basis: Basis,
}

/// `[checks.coordination]`: RMS coordination errors over `[after, end]`,
/// in device metres: `q₁ − ν/η₁` and `q₂ − φ/η₂` (heading modes) or
/// `q₂ − ω/η₂` (rate modes).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
struct Coordination {
    after: f64,
    max_forward: f64,
    max_steer: f64,
    forward_basis: Basis,
    steer_basis: Basis,
}

/// `[checks.corner]`: Fig. 5.11, the WMR steers clear of a corner by the
/// sonar torque while `q₂` is held.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
struct Corner {
    window: Span,
    /// Sign of the turn away from the corner (`-1`: clockwise).
    direction: f64,
    /// Least heading change in that direction over the window \[rad\].
    min_turn: f64,
    /// Largest `|q₂|` over the window \[m\] ("q₂ kept still").
    max_q2: f64,
    basis: Basis,
}

/// `[checks]`.
/// `[checks]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Checks {
    /// Slack on every passivity and storage inequality \[J\].
    pub passivity_tolerance: f64,
    /// Quasi-static sample: `|q̇ᵢ|` below this \[m/s\].
    max_qdot: f64,
    /// Quasi-static sample: `|ν̇|` \[m/s²\], `|ω̇|` \[rad/s²\] below this.
    max_accel: f64,
    /// Cruising sample: `|ν|` above this \[m/s\].
    min_speed: f64,
    /// Turning sample: `|ω|` above this \[rad/s\] (so `k₀'ω/η₂` stands
    /// clear of the device's friction on `q₂`).
    min_turn_rate: f64,
    /// Cruising/turning sample: the master's set-position within this
    /// fraction of the present feedback (steady over the round trip).
    steady_tolerance: f64,
    /// Hard-contact sample: `|ν|` below this \[m/s\], `|δ_ν|` above
    /// `min_contact_force` \[N\].
    max_contact_speed: f64,
    min_contact_force: f64,
    /// Check the cruising force of Th. 3.1 ii i)/3.3 ii) (`f₁ → k₀ν`).
    cruise: Option<ForceWindow>,
    /// Check the turning-rate force of Th. 3.2 ii i)/3.4 ii) (`f₂ → k₀'ω`).
    steer_cruise: Option<ForceWindow>,
    /// Check the hard-contact force of Th. 3.1 ii ii).
    hard_contact: Option<ForceWindow>,
    unstable: Option<Unstable>,
    stable: Option<Stable>,
    decay: Option<Decay>,
    coordination: Option<Coordination>,
    corner: Option<Corner>,
    /// Half travel of the device per axis \[m\] (the Phantom Desktop's):
    /// `|qᵢ|` must stay within it at every tick.
    workspace: Option<[f64; 2]>,
    /// Least number of modulated receptions (all PSPMs).
    min_modulated: Option<f64>,
    /// The driver must finish its route.
    #[serde(default)]
    route: bool,
}

/// A WMR scenario's configuration (`scenarios/wmr_*.toml`): the same
/// file runs in `teleop sim` and `teleop run`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// `[run]`: duration and trace period.
    pub run: RunConfig,
    /// The tele-driving mode (ch. 3: dynamic/kinematic, heading/rate).
    pub mode: WmrMode,
    /// `[loops]`: the servo periods.
    pub loops: Loops,
    /// `[start]`: the robot's initial pose.
    pub start: Start,
    /// `[scaling]`: η₁, η₂, ρ, ρ_s.
    pub scaling: WmrScaling,
    /// `[master]`: the master law and its PSPMs.
    pub master: WmrMasterParams,
    /// `[slave]`: the slave law and its PSPM.
    pub slave: WmrSlaveParams,
    /// `[joystick]`: the 2-DOF device (3.5).
    pub joystick: JoystickParams,
    #[serde(default)]
    /// `[wmr_dynamic]`: the dynamic robot (3.3).
    pub wmr_dynamic: WmrDynamicParams,
    #[serde(default)]
    /// `[wmr_kinematic]`: the kinematic robot (3.4).
    pub wmr_kinematic: WmrKinematicParams,
    /// `[operator]`: the scripted hand.
    pub operator: OperatorSpec<2>,
    /// `[driver]`: the waypoint driver (takes precedence over `[operator]`).
    pub driver: Option<DriverParams>,
    /// `[random_operator]`: a seeded random hand (takes precedence).
    pub random_operator: Option<RandomOperator>,
    /// `[link]`: the channel model.
    pub link: Link,
    #[serde(default)]
    /// `[world]`: walls, boxes, pillars.
    pub world: WorldDesc,
    #[serde(default)]
    /// `[sonar]`: the three forward sonars.
    pub sonar: RangefinderParams,
    #[serde(default)]
    /// `[obstacle_force]`: the potential field δ from the ranges.
    pub obstacle_force: ObstacleForceParams,
    #[serde(default)]
    /// `[wall_contact]`: the physical bumper.
    pub wall_contact: WallContactParams,
    /// The link watchdog of both sides (`T_hold`: the slave stops the
    /// robot after this much silence from the master).
    #[serde(default)]
    pub watchdog: WatchdogParams,
    /// `[checks]`: what the run must show.
    pub checks: Checks,
}

/// The session of each side in the simulator: one process run each.
const SIM_SESSION: u64 = 1;

/// The sonars count as silent after this many of their periods without a
/// sample (then the dynamic WMR stops, [`WmrSlaveCore`]).
pub const SONAR_SILENT_PERIODS: f64 = 5.0;

impl Config {
    /// `default` (a scenario's TOML) with `overrides` merged over it,
    /// checked as `teleop sim` checks it.
    pub fn load(default: &str, overrides: Option<&str>) -> Result<Self, ScenarioError> {
        let cfg: Config = config::load(default, overrides)?;
        cfg.run.validate()?;
        Ok(cfg)
    }
}

/// The operator of a run.
pub enum Hand {
    /// A scripted or seeded random hand.
    Scripted(Operator<2>),
    /// The waypoint driver, closed on the robot's pose.
    Driver(Driver),
}

impl Hand {
    /// Let the operator see the robot at `t`: the driver advances along its
    /// route. Called every master tick, also when the force itself is
    /// played from a tape (a replay), so the route's progress (and the
    /// `route_finished` check) is the recorded run's.
    pub fn observe(&mut self, t: f64, robot: &WmrState) {
        if let Hand::Driver(d) = self {
            d.target(t, robot);
        }
    }

    /// The hand's force on the device at `t` \[s of the run\].
    pub fn force(
        &mut self,
        t: f64,
        robot: &WmrState,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
    ) -> Vector2<f64> {
        match self {
            Hand::Scripted(o) => o.force(t, q, qd),
            Hand::Driver(d) => d.force(t, robot, q, qd),
        }
    }
}

impl Hand {
    /// When the driver finished its route: `None` for a scripted hand,
    /// `Some(None)` while the driver is on its way.
    pub fn route_finished_at(&self) -> Option<Option<f64>> {
        match self {
            Hand::Scripted(_) => None,
            Hand::Driver(d) => Some(d.finished_at()),
        }
    }
}

/// The trace's columns (name, unit), the same in sim and rt.
pub const COLUMNS: &[(&str, &str)] = &[
    ("t", "s"),
    ("q1", "m"),
    ("q2", "m"),
    ("q1dot", "m/s"),
    ("q2dot", "m/s"),
    ("f1", "N"),
    ("f2", "N"),
    ("c1", "N"),
    ("c2", "N"),
    ("ybar1", "m"),
    ("ybar2", "m"),
    ("nu_scaled", "m"),
    ("steer_scaled", "m"),
    ("nu", "m/s"),
    ("omega", "rad/s"),
    ("phi", "rad"),
    ("x", "m"),
    ("y", "m"),
    ("delta_nu", "N"),
    ("delta_omega", "N m"),
    ("e1", "J"),
    ("e2", "J"),
    ("e_slave", "J"),
    ("port1_margin", "J"),
    ("port2_margin", "J"),
    ("storage_margin", "J"),
    ("distance", "m"),
    ("nu_dot", "m/s2"),
    ("omega_dot", "rad/s2"),
    ("engaged", "1"),
    ("nu_set", "m/s"),
];

/// Worst margins of a run \[master J\].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Margins {
    /// The `q₁` port bound.
    pub port1: f64,
    /// The `q₂` port bound or the scaled two-port bound.
    pub port2: f64,
    /// The storage form, first axis.
    pub storage1: f64,
    /// The storage form, second axis (heading modes: with the slave's).
    pub storage2: f64,
}

impl Margins {
    /// Nothing seen yet.
    pub const NONE: Margins = Margins {
        port1: f64::INFINITY,
        port2: f64::INFINITY,
        storage1: f64::INFINITY,
        storage2: f64::INFINITY,
    };
}

/// What a run's books and tallies add up to, for [`checks`]: the same
/// figures whether the lockstep loop or the real-time recorder kept them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Books {
    /// The worst margins.
    pub margins: Margins,
    /// Receptions modulated by the `c₁`, `c₂` and `u_ω` PSPMs.
    pub modulated: [u64; 3],
    /// Ticks whose master force the law saturated.
    pub saturations: u64,
    /// Energy no reservoir covered \[master J\].
    pub deficit: f64,
    /// Plant steps refused.
    pub refused_steps: u64,
    /// Closest approach of the footprint centre to an obstacle \[m\].
    pub min_distance: f64,
    /// The driver's route ([`Hand::route_finished_at`]).
    pub route_finished_at: Option<Option<f64>>,
    /// Largest `|qᵢ|` per axis \[m\].
    pub max_q: [f64; 2],
}

/// The lockstep run: the exogenous inputs (operator, network fates, sonar
/// readings) from the seeded models, recorded, or from `tape`.
#[allow(clippy::too_many_lines, clippy::too_many_arguments)]
pub(super) fn run(
    name: &str,
    description: &str,
    default: &str,
    overrides: Option<&str>,
    seed: u64,
    progress: Progress<'_>,
    tape: Option<&Tape>,
) -> Result<Outcome, ScenarioError> {
    let cfg = Config::load(default, overrides)?;
    let mode = cfg.mode;
    let dt = cfg.loops.master;
    let mut deck = tape.map_or_else(|| Deck::record(dt), Deck::play);
    let dts = cfg.loops.slave;
    let (mut ls, [master_id, slave_id]) =
        schedule([("master", cfg.loops.master), ("slave", cfg.loops.slave)])?;
    let sc = cfg.scaling;
    sc.validate().map_err(|e| invalid("scaling", e))?;
    let mut stick = Joystick::new(cfg.joystick).map_err(|e| invalid("joystick", e))?;
    let mut robot = Robot::new(mode, cfg.wmr_dynamic, cfg.wmr_kinematic, start(&cfg))?;
    let mut master = master_core(&cfg, Nanos::ZERO)?;
    let mut slave = slave_core(&cfg, false, Nanos::ZERO)?;
    let mut tapes = cfg.run.record_cores.then(|| {
        (
            CoreTape::of::<WmrMasterCore>(),
            CoreTape::of::<WmrSlaveCore>(),
        )
    });
    let world = World::new(cfg.world.clone()).map_err(|e| invalid("world", e))?;
    let mut sonar =
        Rangefinders::new(cfg.sonar, Rng::fork(seed, "sonar")).map_err(|e| invalid("sonar", e))?;
    let contact = WallContact::new(cfg.wall_contact).map_err(|e| ScenarioError::Invalid {
        path: e.field.into(),
        reason: e.reason,
    })?;
    let mut hand = hand_for(&cfg, seed)?;
    let (m2s, s2m) = (Direction::Up, Direction::Down);
    let up: Channel<MasterToSlave> = Channel::new(cfg.link.master_to_slave.clone(), m2s.rng(seed))
        .map_err(|e| invalid(m2s.key(), e))?;
    let down: Channel<SlaveToMaster> =
        Channel::new(cfg.link.slave_to_master.clone(), s2m.rng(seed))
            .map_err(|e| invalid(s2m.key(), e))?;
    let mut up = TapedChannel::new(up, Direction::Up);
    let mut down = TapedChannel::new(down, Direction::Down);

    let pspm_on = cfg.master.use_pspm;
    let w = sc.two_port_weight();
    let storage = |stick: &Joystick, master: &WmrMaster| {
        let s = master.spring_energy(&stick.q());
        let (h, v) = (stick.params().mass, stick.qd());
        [
            0.5 * h[0] * v[0] * v[0] + s[0],
            0.5 * h[1] * v[1] * v[1] + s[1],
        ]
    };
    let slave_storage = |slave: &WmrSlave, robot: &Robot| {
        slave.heading_storage(robot.state().phi) + robot.rotational_energy()
    };
    let v0 = storage(&stick, master.law());
    let e0 = master.law().energy();
    let vs0 = slave_storage(slave.law(), &robot);
    let es0 = slave.law().energy();
    let d2 = w * (v0[1] + e0[1]) + vs0 + es0;

    let mut work = [0.0; 2];
    let mut env_work = 0.0;
    let mut m = Margins::NONE;
    let (mut port1, mut port2, mut storage_now) = (0.0, 0.0, 0.0);
    let mut min_distance = f64::INFINITY;
    let mut force = Vector2::zeros();
    let mut human = Vector2::zeros();
    let mut delta = Vector2::zeros();
    let mut command = if mode.is_dynamic() {
        WmrCommand::Torque(Vector2::zeros())
    } else {
        WmrCommand::Velocity(Vector2::zeros())
    };
    let mut contact_delta = Vector2::zeros();
    let mut prev_vel = Vector2::zeros();
    let mut accel = Vector2::zeros();
    let mut invalid_plant = 0u64;
    let mut stopped_ticks = 0u64;
    let mut applied_nu_set = 0.0;
    let mut max_q = [0.0f64; 2];
    let mut trace = Trace::new(COLUMNS);
    let record_every = (cfg.run.record_period / dt).round().max(1.0) as u64;
    let steps = (cfg.run.duration / dt).round() as u64;

    for i in 0..steps {
        deck.step(i)?;
        let (t_ns, due) = ls.tick();
        let t = t_ns as f64 * 1e-9;
        let master_due = due.is_due(master_id);
        let slave_due = due.is_due(slave_id);
        // ---- master, 1 kHz ----
        if master_due {
            let q = stick.q();
            let qd = stick.qd();
            let mut packets = Packets::new();
            while let Some(packet) = down.deliver(&mut deck, t)? {
                packets.push(Incoming {
                    session: SIM_SESSION,
                    packet,
                });
            }
            let reading = StickReading {
                q,
                q_dot: qd,
                reengage: false,
                // The joystick model always pushes what it was told.
                released_at: None,
            };
            let inputs = WmrMasterInputs {
                reading: Some(reading),
                packets,
            };
            let out = master.tick(Nanos(t_ns), &inputs);
            if let Some((m, _)) = &mut tapes {
                m.record::<WmrMasterCore>(Nanos(t_ns), &inputs, &out);
            }
            force = out.force;
            hand.observe(t, robot.state());
            human = deck.human2(|| hand.force(t, robot.state(), &q, &qd))?;
            for p in out.sends.as_slice() {
                up.send(&deck, t, *p);
            }
        }
        // ---- slave, 500 Hz ----
        if slave_due {
            let s = *robot.state();
            let mut refused = None;
            let ranges = deck.ranges(|| match sonar.sample(t, s.position(), s.phi, &world) {
                Ok(r) => r.map(|r| r.ranges),
                Err(e) => {
                    refused = Some(e);
                    None
                }
            });
            if let Some(e) = refused {
                return Err(ScenarioError::Config(format!("sonar: {e:?}")));
            }
            contact_delta = contact.delta(&world, &s);
            let mut packets = Packets::new();
            while let Some(packet) = up.deliver(&mut deck, t)? {
                packets.push(Incoming {
                    session: SIM_SESSION,
                    packet,
                });
            }
            let inputs = WmrSlaveInputs {
                measurement: Some(robot.measurement()),
                ranges,
                packets,
            };
            let out = slave.tick(Nanos(t_ns), &inputs);
            if let Some((_, s)) = &mut tapes {
                s.record::<WmrSlaveCore>(Nanos(t_ns), &inputs, &out);
            }
            delta = out.state.delta;
            command = out.command;
            stopped_ticks += u64::from(out.state.stopped);
            for p in out.sends.as_slice() {
                down.send(&deck, t, *p);
            }
        }
        // ---- accounting, where both loops just stepped ----
        if master_due && slave_due {
            let (master, slave) = (master.law(), slave.law());
            let v = storage(&stick, master);
            let e = master.energy();
            let p = master.pspm();
            // No term for PSPM's deficit: energy no reservoir covered is a
            // violation of (2.4), and shows here as a negative margin (and
            // in the `pspm_deficit_J` check of its own).
            let (pend, out, inn) = if pspm_on {
                (
                    [
                        p[0].pending_dissipation().min(0.0),
                        p[1].pending_dissipation().min(0.0),
                    ],
                    [p[0].stats().energy_out, p[1].stats().energy_out],
                    [p[0].stats().energy_in, p[1].stats().energy_in],
                )
            } else {
                ([0.0; 2], [0.0; 2], [0.0; 2])
            };
            let side = |i: usize| v[i] - v0[i] + e[i] - e0[i] + out[i] - inn[i];
            port1 = work[0] + v0[0] + e0[0] - pend[0];
            let s1 = work[0] - side(0) - pend[0];
            let s2;
            if mode.shuffles_energy() {
                let ps = if cfg.slave.use_pspm {
                    slave.pending_dissipation(robot.state().phi).min(0.0)
                } else {
                    0.0
                };
                let vs = slave_storage(slave, &robot);
                let es = slave.energy();
                let lhs = w * work[1] + env_work;
                let rhs = w * (v[1] - v0[1] + e[1] - e0[1]) + vs - vs0 + es - es0;
                s2 = (lhs - rhs) / w - pend[1] - ps / w;
                port2 = (lhs + d2) / w - pend[1] - ps / w;
            } else {
                s2 = work[1] - side(1) - pend[1];
                port2 = work[1] + v0[1] + e0[1] - pend[1];
            }
            storage_now = s1.min(s2);
            m.port1 = m.port1.min(port1);
            m.port2 = m.port2.min(port2);
            m.storage1 = m.storage1.min(s1);
            m.storage2 = m.storage2.min(s2);
        }
        let s = *robot.state();
        min_distance = min_distance.min(world.distance(s.position()));
        // ---- record ----
        if i % record_every == 0 {
            let q = stick.q();
            let qd = stick.qd();
            let ybar = master.law().set_position();
            let e = master.law().energy();
            let steer = if mode.steers_heading() {
                s.phi
            } else {
                s.omega
            };
            trace.push(&[
                t,
                q[0],
                q[1],
                qd[0],
                qd[1],
                human[0],
                human[1],
                force[0],
                force[1],
                ybar[0],
                ybar[1],
                s.nu / sc.eta1,
                steer / sc.eta2,
                s.nu,
                s.omega,
                s.phi,
                s.x,
                s.y,
                delta[0],
                delta[1],
                e[0],
                e[1],
                sc.slave_energy_to_wire(slave.law().energy()),
                port1,
                port2,
                storage_now,
                world.distance(s.position()),
                accel[0],
                accel[1],
                f64::from(u8::from(human != Vector2::zeros())),
                applied_nu_set,
            ]);
            progress(i as f64 / steps as f64);
        }
        // ---- plants ----
        let q_before = stick.q();
        if stick
            .step(
                dt,
                &JoystickInput {
                    control: force,
                    human,
                },
            )
            .is_err()
        {
            invalid_plant += 1;
        }
        let dq = stick.q() - q_before;
        for (m, q) in max_q.iter_mut().zip(stick.q().iter()) {
            *m = m.max(q.abs());
        }
        work[0] += human[0] * dq[0];
        work[1] += human[1] * dq[1];
        if slave_due {
            let phi_before = robot.state().phi;
            applied_nu_set = slave.law().set_position()[0];
            if robot.step(dts, &command, contact_delta).is_err() {
                invalid_plant += 1;
            }
            if mode.is_dynamic() {
                env_work += delta[1] * (robot.state().phi - phi_before);
            }
            let vel = robot.state().velocity();
            accel = (vel - prev_vel) / dts;
            prev_vel = vel;
        }
    }
    progress(1.0);

    // ---- summary ----
    let mut summary = Summary {
        scenario: name.into(),
        description: description.into(),
        seed,
        duration: cfg.run.duration,
        ..Default::default()
    };
    let (master_counts, slave_counts) = (master.counts(), slave.counts());
    let slave_link_trips = slave.peer().trips();
    let (master, slave) = (master.law(), slave.law());
    let ps = master.pspm();
    let books = Books {
        margins: m,
        modulated: [
            ps[0].stats().modulated,
            ps[1].stats().modulated,
            slave.heading_pspm_stats().map_or(0, |s| s.modulated),
        ],
        saturations: master.stats().saturations,
        // Energy no reservoir covered, in master joules (the slave's `u_ω`
        // PSPM counts in its own units: `/ρρ_s` as in the two-port margin).
        deficit: ps[0].stats().deficit
            + ps[1].stats().deficit
            + slave.heading_pspm_stats().map_or(0.0, |s| s.deficit) / w,
        refused_steps: invalid_plant,
        min_distance,
        route_finished_at: hand.route_finished_at(),
        max_q,
    };
    checks(&mut summary, &cfg, &books, &trace);
    let [up_link, down_link] = deck.links([
        LinkSummary::of(up.channel()),
        LinkSummary::of(down.channel()),
    ]);
    // Each direction's packets: sent by one core, judged by the other.
    let up_counts = PacketCounts {
        sent: master_counts.sent,
        received: slave_counts.received,
        accepted: slave_counts.accepted,
        modulated: slave_counts.modulated,
        rejected: slave_counts.rejected,
        lost: up_link.lost,
    };
    let down_counts = PacketCounts {
        sent: slave_counts.sent,
        received: master_counts.received,
        accepted: master_counts.accepted,
        modulated: master_counts.modulated,
        rejected: master_counts.rejected,
        lost: down_link.lost,
    };
    summary.figure("wmr_stopped_ticks", stopped_ticks as f64);
    summary.figure("slave_link_trips", slave_link_trips as f64);
    let ms = |s: LinkSummary| s.fresh_separation.unwrap_or(f64::NAN) * 1e3;
    summary.figure("packet_interval_at_wmr_ms", ms(up_link));
    summary.figure("packet_interval_at_master_ms", ms(down_link));
    summary.packets.insert("master_to_slave".into(), up_counts);
    summary
        .packets
        .insert("slave_to_master".into(), down_counts);

    let figures = figures(name, &cfg, mode);
    Ok(Outcome {
        trace,
        summary,
        figures,
        tape: deck.finish(steps)?,
        cores: tapes.map_or_else(Vec::new, |(m, s)| vec![m, s]),
    })
}

/// The WMR's start state, at rest (`[start]`).
fn start(cfg: &Config) -> WmrState {
    WmrState {
        x: cfg.start.x,
        y: cfg.start.y,
        phi: cfg.start.phi,
        nu: 0.0,
        omega: 0.0,
    }
}

/// The master core of a run of `cfg` whose first tick is at `t0`: the
/// device at rest at its centre, ȳ(0) = q(0) = 0 (the joystick model's
/// start, a homed Phantom). The one construction the simulator, the
/// runtime's WMR master loop and `teleop replay` use.
pub fn master_core(cfg: &Config, t0: Nanos) -> Result<WmrMasterCore, ScenarioError> {
    WmrMasterCore::new(
        cfg.mode,
        cfg.master,
        &cfg.scaling,
        Vector2::zeros(),
        link_params(cfg, &cfg.link.master_to_slave, false),
        t0,
    )
    .map_err(|e| invalid("master", e))
}

/// The slave core of a run of `cfg` whose first tick is at `t0`: the robot
/// at rest at `[start]` (the heading law's set-point starts from its φ),
/// silent sonars after [`SONAR_SILENT_PERIODS`] of the ring's periods;
/// `held_at_start`: it waits for the operator's re-engage before it
/// moves (a slave process started into a running link). The one
/// construction the simulator, the runtime's WMR slave loop and `teleop
/// replay` use.
pub fn slave_core(
    cfg: &Config,
    held_at_start: bool,
    t0: Nanos,
) -> Result<WmrSlaveCore, ScenarioError> {
    let at_rest = WmrMeasurement {
        nu: 0.0,
        omega: 0.0,
        phi: cfg.start.phi,
    };
    WmrSlaveCore::new(
        cfg.mode,
        cfg.slave,
        &cfg.scaling,
        &at_rest,
        cfg.obstacle_force,
        link_params(cfg, &cfg.link.slave_to_master, held_at_start),
        Nanos::from_secs(SONAR_SILENT_PERIODS / cfg.sonar.rate),
        t0,
    )
    .map_err(|e| invalid("slave", e))
}

/// One side's link parameters: its channel's send period, the scenario's
/// watchdog.
fn link_params(cfg: &Config, c: &ChannelParams, held_at_start: bool) -> WmrLinkParams {
    WmrLinkParams {
        send_period: Nanos::from_secs(c.send_period),
        watchdog: cfg.watchdog,
        held_at_start,
    }
}

/// Fresh master and slave cores for the simulated run whose whole
/// configuration is `config` (a recording's), as [`run`] builds them: what
/// a replay of the run's core recordings feeds.
pub fn cores(config: &str) -> Result<(WmrMasterCore, WmrSlaveCore), ScenarioError> {
    let cfg: Config = config::load(config, None)?;
    Ok((
        master_core(&cfg, Nanos::ZERO)?,
        slave_core(&cfg, false, Nanos::ZERO)?,
    ))
}

/// The checks of a WMR run from its books and its trace: the port and
/// storage bounds of Th. 3.1-3.4 ((3.12), (3.14), (3.19), (3.39)-(3.42)),
/// Algorithm 1's deficit (2.4), PSPM's modulations, the clearance, the
/// route, the device travel, and the trace's checks. `teleop sim` and
/// `teleop run` call this one function.
#[allow(clippy::too_many_lines)]
pub fn checks(summary: &mut Summary, cfg: &Config, books: &Books, trace: &Trace) {
    let mode = cfg.mode;
    let pspm_on = cfg.master.use_pspm;
    let tol = cfg.checks.passivity_tolerance;
    let heading = mode.steers_heading();
    let (claim1, claim2, claim_s) = match mode {
        WmrMode::DynamicHeading => (
            "Th. 3.1 i) (3.12): ∫f₁q̇₁ ≥ −(V₁(0)+E₁(0))",
            "Th. 3.1 i) (3.14), scaled: ∫(ρρ_s f₂q̇₂ + δ_ω ω)/ρρ_s ≥ −d²/ρρ_s",
            "(3.19) and the sum of the two (2.5) of Th. 3.1 (storage form)",
        ),
        WmrMode::DynamicRate => (
            "Th. 3.1 i) (3.12): ∫f₁q̇₁ ≥ −(V₁(0)+E₁(0))",
            "Th. 3.2 i): ∫f₂q̇₂ ≥ −(V₂(0)+E₂(0))",
            "(3.19) per master axis (storage form)",
        ),
        WmrMode::KinematicHeading => (
            "Th. 3.3 i) (3.39): ∫f₁q̇₁ ≥ −d₁²",
            "Th. 3.3 i), scaled (3.40)+(3.42): ρρ_s∫f₂q̇₂ ≥ −d₂²",
            "(3.39) and (3.40)+(3.42) (storage form)",
        ),
        WmrMode::KinematicRate => (
            "Th. 3.3 i) (3.39): ∫f₁q̇₁ ≥ −d₁²",
            "Th. 3.4 i): ∫f₂q̇₂ ≥ −d₂²",
            "(3.39) per master axis (storage form)",
        ),
    };
    let m = &books.margins;
    let storage_min = m.storage1.min(m.storage2);
    if pspm_on {
        let theory = |c: &str| format!("{c} [bound: theory ≥ 0, less the round-off slack]");
        summary.at_least("port1_margin_J", &theory(claim1), m.port1, -tol);
        summary.at_least("port2_margin_J", &theory(claim2), m.port2, -tol);
        summary.at_least("storage_margin_J", &theory(claim_s), storage_min, -tol);
    } else {
        // The failing counterpart: without PSPM the storage inequality
        // breaks (the loop generates energy, Fig. 5.1-5.2).
        summary.figure("port1_margin_J", m.port1);
        summary.figure("port2_margin_J", m.port2);
        let generated = cfg.checks.unstable.map_or(tol, |u| u.generated);
        summary.at_most(
            "storage_margin_J",
            "no PSPM: the storage inequality is violated, the loop generates \
             energy (bound ≈ 1/3 of the measured margin)",
            storage_min,
            -generated,
        );
    }
    summary.figure("storage1_margin_J", m.storage1);
    summary.figure("storage2_margin_J", m.storage2);
    summary.figure("passivity_margin_J", m.port1.min(m.port2));
    let [c1, c2, u_omega] = books.modulated;
    let modulated_master = c1 + c2;
    let modulated_slave = u_omega;
    summary.figure("pspm_modulated_c1", c1 as f64);
    summary.figure("pspm_modulated_c2", c2 as f64);
    summary.figure("pspm_modulated_u_omega", modulated_slave as f64);
    summary.figure("master_saturations", books.saturations as f64);
    let deficit = books.deficit;
    if pspm_on {
        summary.at_most(
            "pspm_deficit_J",
            "Algorithm 1 (2.4): E(k) ≥ 0 at every reception, no energy left \
             uncovered (theory: 0 J; bound 1e-12 J, round-off)",
            deficit,
            PSPM_DEFICIT_BOUND,
        );
    } else {
        summary.figure("pspm_deficit_J", deficit);
    }
    summary.figure("plant_refused_steps", books.refused_steps as f64);
    if let Some(min) = cfg.checks.min_modulated {
        summary.at_least(
            "pspm_modulated_receptions",
            "PSPM modulates (Algorithm 1: ȳ ≠ y when the reservoir runs low) \
             [bound: see the scenario TOML]",
            (modulated_master + modulated_slave) as f64,
            min,
        );
    } else {
        summary.figure(
            "pspm_modulated_receptions",
            (modulated_master + modulated_slave) as f64,
        );
    }
    if !cfg.world.obstacles.is_empty() {
        summary.at_least(
            "min_distance_to_obstacles_m",
            "no contact: the WMR footprint never touches an obstacle \
             [bound: physical, the footprint radius]",
            books.min_distance,
            cfg.wall_contact.radius,
        );
    }
    if let Some(finished) = books.route_finished_at {
        summary.figure("route_finished_at_s", finished.unwrap_or(f64::NAN));
        if cfg.checks.route {
            summary.at_least(
                "route_finished",
                "the operator drives the whole route",
                f64::from(u8::from(finished.is_some())),
                1.0,
            );
        }
    }
    if let Some(w) = cfg.checks.workspace {
        summary.at_most(
            "device_travel_used",
            "the device stays in its workspace (the joystick's end stops hold): \
             max over ticks and axes of |qᵢ|/half-travelᵢ (physical bound 1)",
            (books.max_q[0] / w[0]).max(books.max_q[1] / w[1]),
            1.0,
        );
    }
    trace_checks(summary, trace, cfg, heading);
}

/// The checks computed from the recorded trace: stability, coordination,
/// steady-state forces of Th. 3.1-3.4, the corner.
#[allow(clippy::too_many_lines)]
fn trace_checks(summary: &mut Summary, trace: &Trace, cfg: &Config, heading: bool) {
    let col = |n: &str| trace.column(n).unwrap_or_default();
    let t = col("t");
    let (q1, q2, q1d, q2d) = (col("q1"), col("q2"), col("q1dot"), col("q2dot"));
    let (f1, f2) = (col("f1"), col("f2"));
    let (nu, omega, phi) = (col("nu"), col("omega"), col("phi"));
    let (nus, steers) = (col("nu_scaled"), col("steer_scaled"));
    let (dnu, domega) = (col("delta_nu"), col("delta_omega"));
    let (nud, omd) = (col("nu_dot"), col("omega_dot"));
    let engaged = col("engaged");
    let (yb1, yb2) = (col("ybar1"), col("ybar2"));
    let c = &cfg.checks;
    let sc = &cfg.scaling;
    let qmax: Vec<f64> = q1
        .iter()
        .zip(&q2)
        .map(|(a, b)| a.abs().max(b.abs()))
        .collect();
    if let Some(u) = c.unstable {
        summary.at_least(
            "max_q_after_release_m",
            &u.basis.claim(
                "no PSPM: the loop diverges and throws the device to the edge of its workspace",
            ),
            max_after(&t, &qmax, u.after),
            u.workspace,
        );
        let nu_abs: Vec<f64> = nu.iter().map(|v| v.abs()).collect();
        summary.figure("max_abs_nu_after_release", max_after(&t, &nu_abs, u.after));
    }
    if let Some(s) = c.stable {
        // Peak-to-peak per axis: the oscillation, not the offset the
        // friction of q₂ leaves (§5.1: "q₂ does not return to zero").
        let pp = |v: &[f64]| {
            let neg: Vec<f64> = v.iter().map(|x| -x).collect();
            max_after(&t, v, s.after) + max_after(&t, &neg, s.after)
        };
        summary.at_most(
            "oscillation_after_settle_m",
            &s.basis.claim(
                "with PSPM the loop is stable after the disturbance (peak-to-peak of q₁, q₂)",
            ),
            pp(&q1).max(pp(&q2)),
            s.max_amplitude,
        );
    }
    if let Some(d) = c.decay {
        // The amplitude of a window: the larger of max |q₁| (the frictionless
        // axis returns to 0, so a device pinned at an end stop while the WMR
        // runs away does not pass as settled) and the peak-to-peak of q₂
        // (its friction may leave an offset, §5.1).
        let amplitude = |from: f64, to: f64| {
            let (mut a1, mut hi, mut lo) = (f64::NAN, f64::NAN, f64::NAN);
            for i in (0..t.len()).filter(|&i| t[i] >= from && t[i] < to) {
                a1 = a1.max(q1[i].abs());
                hi = hi.max(q2[i]);
                lo = lo.min(q2[i]);
            }
            a1.max(hi - lo)
        };
        let early = amplitude(d.from, d.from + d.window);
        let late = amplitude(d.from + d.window, f64::INFINITY);
        summary.figure("amplitude_after_release_m", early);
        summary.figure("amplitude_later_m", late);
        summary.at_most(
            "disturbance_decay_ratio",
            &d.basis.claim(
                "Fig. 5.3-5.4: the disturbance decays and never grows back (amplitude \
                 max(|q₁|, p-p q₂) from one window after the release to the end / over \
                 that first window)",
            ),
            late / early,
            d.max_ratio,
        );
    }
    let e_fwd: Vec<f64> = q1.iter().zip(&nus).map(|(a, b)| a - b).collect();
    let e_steer: Vec<f64> = q2.iter().zip(&steers).map(|(a, b)| a - b).collect();
    let from = c.coordination.map_or(0.0, |k| k.after);
    let rf = rms_after(&t, &e_fwd, from);
    let rs = rms_after(&t, &e_steer, from);
    let steer_what = if heading {
        "(q₂, φ) coordination: RMS of q₂ − φ/η₂"
    } else {
        "(q₂, φ̇) coordination: RMS of q₂ − ω/η₂"
    };
    if let Some(k) = c.coordination {
        summary.at_most(
            "forward_coordination_rms_m",
            &k.forward_basis
                .claim("(q₁, ν) coordination: RMS of q₁ − ν/η₁"),
            rf,
            k.max_forward,
        );
        summary.at_most(
            "steer_coordination_rms_m",
            &k.steer_basis.claim(steer_what),
            rs,
            k.max_steer,
        );
    } else {
        summary.figure("forward_coordination_rms_m", rf);
        summary.figure("steer_coordination_rms_m", rs);
    }
    let quasi = |i: usize, qd: &[f64]| {
        engaged[i] > 0.5
            && qd[i].abs() < c.max_qdot
            && nud[i].abs() < c.max_accel
            && omd[i].abs() < c.max_accel
    };
    let p = &cfg.master;
    let dynamic = cfg.mode.is_dynamic();
    let fr = &cfg.wmr_dynamic;
    // Cruising, Th. 3.1 ii i) / 3.3 ii): f₁ → k₀ν/η₁. The dynamic WMR's
    // drive friction δ_f is not rendered (not in p_ν), so the algebra of
    // (3.22) gives f₁ → k₀ν/η₁ − (k₀+k₁)δ_f/(b_ν η₁) with δ_f = −(b ν +
    // c sgn ν) from the plant's friction parameters.
    let sgn = |v: f64| if v > 0.0 { 1.0 } else { -1.0 };
    let cruise =
        |span: Option<ForceWindow>, axis: usize, name: &str, claim: &str, summary: &mut Summary| {
            let Some(span) = span else { return };
            let (mut err, mut n) = (0.0, 0usize);
            for i in 0..t.len() {
                let (v, qd, f, d) = if axis == 0 {
                    (nu[i], &q1d, f1[i], dnu[i])
                } else {
                    (omega[i], &q2d, f2[i], domega[i])
                };
                let least = if axis == 0 {
                    c.min_speed
                } else {
                    c.min_turn_rate
                };
                // Steady over the round trip: the feedback in force at the
                // master (sent one delay ago) equals the present one.
                let (ybar, now) = if axis == 0 {
                    (yb1[i], nus[i])
                } else {
                    (yb2[i], steers[i])
                };
                let steady = (ybar - now).abs() <= c.steady_tolerance * now.abs();
                if !(span.contains(t[i]) && quasi(i, qd) && steady && v.abs() > least && d == 0.0) {
                    continue;
                }
                let (k0, k, eta, b, bf, cf) = if axis == 0 {
                    (
                        p.centring[0],
                        p.coupling[0],
                        sc.eta1,
                        cfg.slave.b_nu,
                        fr.linear_viscous,
                        fr.linear_coulomb,
                    )
                } else {
                    (
                        p.centring[1],
                        p.coupling[1],
                        sc.eta2,
                        cfg.slave.b_omega,
                        fr.angular_viscous,
                        fr.angular_coulomb,
                    )
                };
                let mut pred = predicted_cruising_force(k0, eta, v);
                if dynamic {
                    let friction = -(bf * v + cf * sgn(v));
                    pred -= (k0 + k) * friction / (b * eta);
                }
                // The device's own Coulomb friction on this axis holds part of
                // the force at rest (3.5 has none): errors within it are not
                // charged.
                let band = cfg.joystick.coulomb[axis];
                err += ((f - pred).abs() - band).max(0.0) / pred.abs();
                n += 1;
            }
            summary.figure(&format!("{name}_samples"), n as f64);
            if n > 0 {
                summary.at_most(
                    &format!("{name}_force_rel_error"),
                    &span.basis.claim(claim),
                    err / n as f64,
                    span.tolerance,
                );
            } else {
                summary.at_least(&format!("{name}_samples"), claim, 0.0, 1.0);
            }
        };
    cruise(
        c.cruise,
        0,
        "cruise",
        "Th. 3.1 ii i) / Th. 3.3 ii): f₁ → k₀ν/η₁ (cruising)",
        summary,
    );
    cruise(
        c.steer_cruise,
        1,
        "turn_rate",
        "Th. 3.2 ii i) / Th. 3.4 ii): f₂ → k₀'ω/η₂ (turning-rate perception)",
        summary,
    );
    if let Some(span) = c.hard_contact {
        let (mut err, mut n) = (0.0, 0usize);
        for i in 0..t.len() {
            if !(span.contains(t[i])
                && quasi(i, &q1d)
                && nu[i].abs() < c.max_contact_speed
                && dnu[i].abs() > c.min_contact_force)
            {
                continue;
            }
            let pred = predicted_hard_contact_force(
                p.centring[0],
                p.coupling[0],
                cfg.slave.b_nu,
                sc.eta1,
                dnu[i],
            );
            err += (f1[i] - pred).abs() / pred.abs();
            n += 1;
        }
        summary.figure("hard_contact_samples", n as f64);
        let claim = "Th. 3.1 ii ii): f₁ → −(k₀+2k₁)δ_ν/(b_ν η₁) (hard contact)";
        if n > 0 {
            summary.at_most(
                "hard_contact_force_rel_error",
                &span.basis.claim(claim),
                err / n as f64,
                span.tolerance,
            );
        } else {
            summary.at_least("hard_contact_samples", claim, 0.0, 1.0);
        }
    }
    if let Some(k) = c.corner {
        let idx: Vec<usize> = (0..t.len()).filter(|&i| k.window.contains(t[i])).collect();
        let (turn, q2max) = match (idx.first(), idx.last()) {
            (Some(&a), Some(&b)) => (
                k.direction * (phi[b] - phi[a]),
                idx.iter().map(|&i| q2[i].abs()).fold(0.0, f64::max),
            ),
            _ => (f64::NAN, f64::NAN),
        };
        summary.at_least(
            "corner_turn_away_rad",
            &k.basis
                .claim("Fig. 5.11: the sonar torque δ_ω turns the WMR away from the corner"),
            turn,
            k.min_turn,
        );
        summary.at_most(
            "corner_max_abs_q2_m",
            &k.basis.claim("Fig. 5.11: q₂ kept still meanwhile"),
            q2max,
            k.max_q2,
        );
    }
}

/// The operator of the run: the seeded random hand, the driver or the
/// scripted operator, in that order of precedence.
pub fn hand_for(cfg: &Config, seed: u64) -> Result<Hand, ScenarioError> {
    if let Some(r) = cfg.random_operator {
        let hand = match &cfg.operator {
            OperatorSpec::Hand { hand, .. } => *hand,
            _ => cfg
                .driver
                .as_ref()
                .map_or_else(HandModel::default, |d| d.hand),
        };
        let op = r
            .build::<2>(&mut Rng::fork(seed, "operator"), cfg.run.duration, hand)
            .map_err(|e| invalid("random_operator", e))?
            .build()
            .map_err(|e| invalid("random_operator", e))?;
        return Ok(Hand::Scripted(op));
    }
    if let Some(d) = &cfg.driver {
        let drv =
            Driver::new(d.clone(), cfg.mode, cfg.scaling).map_err(|e| invalid("driver", e))?;
        return Ok(Hand::Driver(drv));
    }
    let op = cfg
        .operator
        .clone()
        .build()
        .map_err(|e: ParamError| invalid("operator", e))?;
    Ok(Hand::Scripted(op))
}

/// The world's obstacles as figure shapes.
fn shapes(world: &WorldDesc) -> Vec<Shape> {
    let mut out = Vec::new();
    for o in &world.obstacles {
        match *o {
            Obstacle::Wall { a, b } => out.push(Shape::Segment {
                a: (a[0], a[1]),
                b: (b[0], b[1]),
            }),
            Obstacle::Pillar { center, radius } => out.push(Shape::Circle {
                x: center[0],
                y: center[1],
                r: radius,
            }),
            Obstacle::Box {
                center,
                half_extents,
                angle,
            } => {
                let (c, s) = (angle.cos(), angle.sin());
                let corner = |sx: f64, sy: f64| {
                    let (x, y) = (sx * half_extents[0], sy * half_extents[1]);
                    (center[0] + c * x - s * y, center[1] + s * x + c * y)
                };
                let k = [
                    corner(-1.0, -1.0),
                    corner(1.0, -1.0),
                    corner(1.0, 1.0),
                    corner(-1.0, 1.0),
                ];
                for j in 0..4 {
                    out.push(Shape::Segment {
                        a: k[j],
                        b: k[(j + 1) % 4],
                    });
                }
            }
        }
    }
    out
}

/// The figures, laid out like the thesis's: the forward axis (q₁ with
/// ν/η₁, f₁, E₁), the steering axis (q₂ with φ/η₂ or ω/η₂, f₂, E₂ and
/// E_ω), the passivity margins, and the path in the plane.
pub fn figures(name: &str, cfg: &Config, mode: WmrMode) -> Vec<FigureSpec> {
    let steer = if mode.steers_heading() {
        ("steer_scaled", "φ/η₂")
    } else {
        ("steer_scaled", "ω/η₂")
    };
    let mut steer_energy = vec![("e2", "E₂")];
    if mode.shuffles_energy() {
        steer_energy.push(("e_slave", "E_ω/ρ"));
    }
    vec![
        FigureSpec::TimeSeries {
            file: "forward.png".into(),
            title: format!("{name}: (q₁, ν) tele-accelerating"),
            panels: vec![
                Panel::new("[m]", &[("q1", "q₁"), ("nu_scaled", "ν/η₁")]),
                Panel::new("f₁ [N]", &[("f1", "f₁ (human)")]),
                Panel::new("δ_ν [N]", &[("delta_nu", "δ_ν (sonar)")]),
                Panel::new("E₁ [J]", &[("e1", "E₁")]),
            ],
        },
        FigureSpec::TimeSeries {
            file: "steering.png".into(),
            title: format!(
                "{name}: (q₂, {}) tele-steering",
                if mode.steers_heading() { "φ" } else { "ω" }
            ),
            panels: vec![
                Panel::new("[m]", &[("q2", "q₂"), steer]),
                Panel::new("f₂ [N]", &[("f2", "f₂ (human)")]),
                Panel::new("δ_ω [N m]", &[("delta_omega", "δ_ω (sonar)")]),
                Panel::new("E₂ [J]", &steer_energy),
            ],
        },
        FigureSpec::TimeSeries {
            file: "passivity.png".into(),
            title: format!("{name}: port and storage margins (≥ 0 is passive)"),
            panels: vec![
                Panel::new(
                    "[J]",
                    &[
                        ("port1_margin", "q₁ port"),
                        ("port2_margin", "q₂ port / two-port"),
                    ],
                ),
                Panel::new("[J]", &[("storage_margin", "storage form")]),
            ],
        },
        FigureSpec::Plane {
            file: "path.png".into(),
            title: format!("{name}: WMR path (obstacles, walls)"),
            axes: ("x [m]".into(), "y [m]".into()),
            paths: vec![("WMR".into(), "x".into(), "y".into())],
            shapes: shapes(&cfg.world),
        },
    ]
}
