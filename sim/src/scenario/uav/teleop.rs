//! Fig. 5.18: haptic teleoperation of the UAV toward a virtual obstacle
//! over the Internet (§4.3, §5.2), and the link-loss variant.
//!
//! Master side (1 kHz): Phantom (4.34) and hand model around the haptic
//! master role (the master control (4.36) with one PSPM on the received
//! feedback `y(k)` (4.35)-(4.38)). Network: one channel per direction
//! (delay, loss, duplication, reordering). Slave side: the virtual
//! environment role at 100 Hz (the virtual point (4.25)-(4.28) fed with
//! the newest `q(k)`, and a link watchdog: hold, land, deliberate
//! re-engage), the flight role at 50 Hz (the backstepping law (4.15)
//! flying the quadrotor after the virtual point), Vicon at 100 Hz with
//! 200 ms latency. The roles are `teleop_roles`' cores, the very ticks the
//! runtime's loops run; this module is their wiring in lockstep.

use nalgebra::Vector3;
use serde::Deserialize;
use teleop_control::master::{HapticParams, predicted_contact_force, predicted_free_flight_force};
use teleop_control::virtual_point::VirtualPointParams;
use teleop_control::watchdog::{LinkState, WatchdogParams};
use teleop_link::wire::Direction;
use teleop_roles::Nanos;
use teleop_roles::tape::CoreTape;
use teleop_roles::uav::master::{Feedback, HapticSample};
use teleop_roles::uav::virtual_environment::UpPacket;
use teleop_roles::uav::{Flight, Master, MasterInputs, VeInputs, VeSettings, VirtualEnvironment};

use super::balance::{Balance, BooksSample};
use super::reengage::{Presses, Reengage};
use super::rig::{FlightConfig, FlightRig};
use super::wire::Wire;
use crate::channel::{Channel, ChannelParams, LinkStream};
use crate::figure::{Panel, Shape};
use crate::operator::{HandModel, OperatorSpec, RandomOperator};
use crate::plant::{Phantom, PhantomInput, PhantomParams};
use crate::rng::Rng;
use crate::scenario::common::{
    PSPM_DEFICIT_BOUND, RunConfig, Variant, max_after, note_unseen, schedule,
};
use crate::scenario::config::{self, invalid};
use crate::scenario::{FigureSpec, Outcome, Progress, ScenarioError};
use crate::summary::{PacketCounts, Summary};
use crate::tape::{Deck, LinkSummary, Numbered, Tape, TapedChannel};
use crate::trace::Trace;

/// The session id of every packet of a lockstep run (one process per
/// side, never restarted: each side's ledger adopts it at its first
/// packet).
pub const SESSION: u64 = 1;

impl Numbered for UpPacket {
    fn seq(&self) -> u64 {
        self.seq
    }
}

impl Numbered for Feedback {
    fn seq(&self) -> u64 {
        self.seq
    }
}

/// `[loops]`: the periods of §5.2.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Loops {
    /// Master servo period (also the plant step) \[s\].
    pub master: f64,
    /// Virtual-environment period \[s\].
    pub virtual_point: f64,
    /// Backstepping / UAV command period \[s\].
    pub backstepping: f64,
}

/// `[link]`: one channel per direction.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Link {
    /// Master → slave channel.
    pub master_to_slave: ChannelParams,
    /// Slave → master channel.
    pub slave_to_master: ChannelParams,
}

/// `[link_cut]`: both directions silent over `[start, end)`; the operator
/// presses re-engage at `reengage_at` for `reengage_for` seconds.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkCut {
    /// Cut start \[s\].
    pub start: f64,
    /// Cut end \[s\].
    pub end: f64,
    /// When the operator presses re-engage \[s\].
    pub reengage_at: f64,
    /// For how long \[s\].
    pub reengage_for: f64,
}

/// `[checks]`: the thresholds of the run's checks.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Checks {
    /// Bound on the UAV's distance to the virtual point after `settle` \[m\].
    pub max_tracking_error: f64,
    /// Time after which the tracking check applies \[s\].
    pub settle: f64,
    /// Relative error allowed between the measured and the predicted
    /// steady-state force of Th. 4.2 ii.
    pub force_tolerance: f64,
    /// Slack allowed on the storage inequality (4.39) over any interval
    /// and on the port bound of Th. 4.2 i) \[J\]: what the books' encoder
    /// positions leave unmatched (the pending term is in the books).
    pub storage_tolerance: f64,
    /// Descent speed while landing \[m/s\].
    pub landing_speed: f64,
}

/// The whole configuration of `uav_teleop` / `uav_link_loss` (the
/// real-time runtime reads the same sections).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Duration and trace period.
    pub run: RunConfig,
    /// Loop periods.
    pub loops: Loops,
    /// Start position of UAV and virtual point (NED) \[m\].
    pub start: [f64; 3],
    /// Haptic master gains (4.36).
    pub master: HapticParams,
    /// The Phantom model.
    pub phantom: PhantomParams,
    /// The operator.
    pub operator: OperatorSpec<3>,
    /// The network link.
    pub link: Link,
    /// Optional link cut.
    pub link_cut: Option<LinkCut>,
    /// Optional press of the re-engage button besides the link cut's.
    pub reengage: Option<Reengage>,
    /// Optional seeded random operator.
    pub random_operator: Option<RandomOperator>,
    /// Link watchdog.
    pub watchdog: WatchdogParams,
    /// Virtual point and obstacles.
    pub virtual_point: VirtualPointParams,
    /// The vehicle.
    pub quadrotor: crate::plant::QuadrotorParams,
    /// Wind.
    pub wind: crate::plant::WindParams,
    /// Motion capture.
    pub mocap: crate::sensor::MocapParams,
    /// Delayed-mocap estimator.
    pub estimator: teleop_control::uav::EstimatorParams,
    /// Backstepping gains.
    pub backstepping: teleop_control::uav::BacksteppingParams,
    /// Thresholds of the checks.
    pub checks: Checks,
}

impl Config {
    /// When the scripted operator presses re-engage (`[link_cut]`,
    /// `[reengage]`).
    pub fn presses(&self) -> Presses {
        let cut = self.link_cut.map(|c| (c.reengage_at, c.reengage_for));
        Presses::new(cut, self.reengage)
    }

    /// The virtual environment's settings (§4.3.1), starting engaged
    /// (the run's scheduled start; set
    /// [`start_held`](VeSettings::start_held) otherwise).
    pub fn ve_settings(&self) -> VeSettings {
        VeSettings {
            virtual_point: self.virtual_point,
            watchdog: self.watchdog,
            start: Vector3::from(self.start),
            period: Nanos::from_secs(self.loops.virtual_point),
            send_period: Nanos::from_secs(self.link.slave_to_master.send_period),
            landing_speed: self.checks.landing_speed,
            ground_z: self.quadrotor.ground_z,
            start_held: false,
        }
    }

    /// The flight-stack sections as one [`FlightConfig`].
    pub fn flight(&self) -> FlightConfig {
        FlightConfig {
            quadrotor: self.quadrotor,
            wind: self.wind,
            mocap: self.mocap,
            estimator: self.estimator,
            backstepping: self.backstepping,
        }
    }
}

/// Default configuration of `uav_teleop`.
pub const TELEOP: &str = include_str!("../../../../scenarios/uav_teleop.toml");
/// Default configuration of `uav_link_loss`.
pub const LINK_LOSS: &str = include_str!("../../../../scenarios/uav_link_loss.toml");

pub(super) const UAV_TELEOP: Variant = Variant {
    name: "uav_teleop",
    description: "Fig. 5.18: UAV haptic teleoperation toward a virtual obstacle, 0.25-0.35 s RTT",
    default: TELEOP,
};

pub(super) const UAV_LINK_LOSS: Variant = Variant {
    name: "uav_link_loss",
    description: "UAV teleoperation with the link cut: hold, land, deliberate re-engage",
    default: LINK_LOSS,
};

/// Run `uav_teleop` (its inputs recorded in [`Outcome::tape`]).
pub fn run_teleop(o: Option<&str>, seed: u64, p: Progress<'_>) -> Result<Outcome, ScenarioError> {
    run(&UAV_TELEOP, o, seed, p, None)
}

/// Run `uav_link_loss` (its inputs recorded in [`Outcome::tape`]).
pub fn run_link_loss(
    o: Option<&str>,
    seed: u64,
    p: Progress<'_>,
) -> Result<Outcome, ScenarioError> {
    run(&UAV_LINK_LOSS, o, seed, p, None)
}

/// The `link_state` column's code of a watchdog state.
pub fn link_state_code(s: LinkState) -> f64 {
    match s {
        LinkState::Engaged => 0.0,
        LinkState::Holding => 1.0,
        LinkState::Landing => 2.0,
        LinkState::AwaitingReengage => 3.0,
    }
}

/// The trace columns (name, unit) of a UAV teleoperation run, in `sim`
/// and in `rt` alike.
pub const COLUMNS: &[(&str, &str)] = &[
    ("t", "s"),
    ("q1", "m"),
    ("q2", "m"),
    ("q3", "m"),
    ("f1", "N"),
    ("f2", "N"),
    ("f3", "N"),
    ("tau1", "N"),
    ("tau2", "N"),
    ("tau3", "N"),
    ("x1", "m"),
    ("x2", "m"),
    ("x3", "m"),
    ("p1", "m"),
    ("p2", "m"),
    ("p3", "m"),
    ("v1", "m/s"),
    ("v2", "m/s"),
    ("v3", "m/s"),
    ("pd1", "m/s"),
    ("pd2", "m/s"),
    ("pd3", "m/s"),
    ("grad1", "m/s"),
    ("grad2", "m/s"),
    ("grad3", "m/s"),
    ("ybar1", "m"),
    ("ybar2", "m"),
    ("ybar3", "m"),
    ("energy", "J"),
    ("port_energy", "J"),
    ("passivity_margin", "J"),
    ("storage_margin", "J"),
    ("vp_clearance", "m"),
    ("uav_clearance", "m"),
    ("tracking_error", "m"),
    ("altitude", "m"),
    ("link_state", "1"),
    ("qdot_norm", "m/s"),
    ("accel_norm", "m/s2"),
];

#[allow(clippy::too_many_lines)]
/// The lockstep run: the exogenous inputs (operator, network fates,
/// motion capture, wind) from the seeded models, recorded, or from `tape`.
pub(super) fn run(
    v: &Variant,
    overrides: Option<&str>,
    seed: u64,
    progress: Progress<'_>,
    tape: Option<&Tape>,
) -> Result<Outcome, ScenarioError> {
    let cfg = load_config(v.default, overrides)?;
    let dt = cfg.loops.master;
    let mut deck = tape.map_or_else(|| Deck::record(dt), Deck::play);
    let (mut ls, [master_id, vp_id, bs_id]) = schedule([
        ("master", cfg.loops.master),
        ("virtual_point", cfg.loops.virtual_point),
        ("backstepping", cfg.loops.backstepping),
    ])?;
    let start = Vector3::from(cfg.start);
    let mut phantom = Phantom::new(cfg.phantom).map_err(|e| invalid("phantom", e))?;
    let q0 = phantom.q();
    let mut master = master_core(&cfg, q0, cfg.master.force_limit, Nanos::ZERO)?;
    let mut ve = ve_core(&cfg, false, Nanos::ZERO)?;
    let mut tapes = cfg.run.record_cores.then(|| {
        (
            CoreTape::of::<Master>(),
            CoreTape::of::<VirtualEnvironment>(),
        )
    });
    let mut operator = operator_for(&cfg, seed)?
        .build()
        .map_err(|e| invalid("operator", e))?;
    let (m2s, s2m) = (Direction::Up, Direction::Down);
    let up: Channel<UpPacket> = Channel::new(cfg.link.master_to_slave.clone(), m2s.rng(seed))
        .map_err(|e| invalid(m2s.key(), e))?;
    let down: Channel<Feedback> = Channel::new(cfg.link.slave_to_master.clone(), s2m.rng(seed))
        .map_err(|e| invalid(s2m.key(), e))?;
    let mut up = Wire::new(TapedChannel::new(up, Direction::Up));
    let mut down = Wire::new(TapedChannel::new(down, Direction::Down));
    let mut rig = FlightRig::new(&cfg.flight(), start, seed)?;
    if cfg.run.record_cores {
        rig.record_core();
    }
    let clearance = |p: &Vector3<f64>| clearance(&cfg, p);

    let master_dt = Nanos::from_secs(dt);
    let flight_dt = Nanos::from_secs(cfg.loops.backstepping);
    let mut cut_dropped = 0u64;
    let mut ve_state = ve.state();
    // The virtual environment's newest state, not yet read by the flight
    // role (as from the runtime's `vp/state`).
    let mut desired = None;
    let mut port_energy = 0.0;
    let e0 = master.law().energy();
    let v0 = phantom.kinetic_energy() + phantom.stop_energy() + master.law().spring_energy(&q0);
    let mut balance = Balance::new(v0 + e0);
    let mut storage_margin = 0.0;
    let mut port_margin = v0 + e0;
    let mut min_vp_clearance = f64::INFINITY;
    let mut min_uav_clearance = f64::INFINITY;
    let mut human = Vector3::zeros();
    let mut tau = Vector3::zeros();
    let mut prev_v = Vector3::zeros();
    let mut accel = 0.0;
    let mut trace = Trace::new(COLUMNS);
    let record_every = (cfg.run.record_period / dt).round().max(1.0) as u64;
    let steps = (cfg.run.duration / dt).round() as u64;
    let in_cut = |t: f64| cfg.link_cut.is_some_and(|c| t >= c.start && t < c.end);
    let presses = cfg.presses();

    for i in 0..steps {
        deck.step(i)?;
        let (t_ns, due) = ls.tick();
        let now = Nanos(t_ns);
        let t = now.secs();
        // ---- master role, 1 kHz ----
        if due.is_due(master_id) {
            let qd = phantom.qd();
            let mut inputs = MasterInputs {
                dt: master_dt,
                reading: Some(HapticSample {
                    t: now,
                    position: phantom.encoder_position(),
                    velocity: qd,
                    reengage: presses.pressed(t),
                    released_at: None,
                    actuator_work: Some(phantom.actuator_work()),
                }),
                ..Default::default()
            };
            down.deliver(&mut deck, t, &mut inputs.feedback)?;
            let out = master.tick(now, &inputs);
            if let Some((m, _)) = &mut tapes {
                m.record::<Master>(now, &inputs, &out);
            }
            tau = out.tau;
            // (4.39) and Th. 4.2 i) at the tick, where PSPM's books end at
            // the reading `q` (its pending term included).
            let books = BooksSample {
                port: port_energy,
                device: phantom.kinetic_energy() + phantom.stop_energy(),
                spring: out.books.spring_energy,
                energy: out.books.energy,
                pending: out.books.pending_dissipation,
            };
            storage_margin = balance.sample(&books);
            port_margin = port_energy + v0 + e0 - books.energy - books.pending;
            human = deck.human(|| operator.force(t, &phantom.q(), &qd))?;
            let s = out.send;
            up.offer(&deck, t, out.sends, in_cut(t), &mut cut_dropped, |seq| {
                UpPacket {
                    session: SESSION,
                    seq,
                    origin_t: s.origin_t,
                    sample: s.q,
                    reengage: s.reengage,
                }
            });
        }
        // ---- slave: Vicon and the virtual environment role, 100 Hz ----
        if due.is_due(vp_id) {
            // The Vicon runs at the virtual-environment rate (100 Hz).
            rig.sense(t, &mut deck);
            let mut inputs = VeInputs {
                estimate: rig.take_estimate(),
                ..Default::default()
            };
            up.deliver(&mut deck, t, &mut inputs.packets)?;
            let out = ve.tick(now, &inputs);
            if let Some((_, v)) = &mut tapes {
                v.record::<VirtualEnvironment>(now, &inputs, &out);
            }
            ve_state = out.state;
            desired = Some(ve_state.desired_at(now));
            let y = ve_state.feedback;
            down.offer(&deck, t, out.sends, in_cut(t), &mut cut_dropped, |seq| {
                Feedback {
                    session: SESSION,
                    seq,
                    sample: y,
                }
            });
        }
        // ---- slave: the flight role, 50 Hz ----
        if due.is_due(bs_id) {
            rig.control(now, flight_dt, desired.take());
        }
        // ---- record ----
        let s = *rig.quad.state();
        let vp_out = &ve_state;
        if i % record_every == 0 {
            let ybar = master.law().set_position();
            let q = phantom.q();
            trace.push(&[
                t,
                q.x,
                q.y,
                q.z,
                human.x,
                human.y,
                human.z,
                tau.x,
                tau.y,
                tau.z,
                s.position.x,
                s.position.y,
                s.position.z,
                vp_out.p.x,
                vp_out.p.y,
                vp_out.p.z,
                s.velocity.x,
                s.velocity.y,
                s.velocity.z,
                vp_out.p_dot.x,
                vp_out.p_dot.y,
                vp_out.p_dot.z,
                vp_out.gradient.x,
                vp_out.gradient.y,
                vp_out.gradient.z,
                ybar.x,
                ybar.y,
                ybar.z,
                master.law().energy(),
                port_energy,
                port_margin,
                storage_margin,
                clearance(&vp_out.p),
                clearance(&s.position),
                (s.position - vp_out.p).norm(),
                -s.position.z,
                link_state_code(ve_state.link_state),
                phantom.qd().norm(),
                accel,
            ]);
            progress(i as f64 / steps as f64);
        }
        min_vp_clearance = min_vp_clearance.min(clearance(&vp_out.p));
        min_uav_clearance = min_uav_clearance.min(clearance(&s.position));
        // ---- plants ----
        let q_before = phantom.q();
        phantom
            .step(
                dt,
                &PhantomInput {
                    command: tau,
                    human,
                },
            )
            .map_err(|e| ScenarioError::Config(format!("phantom integration failed: {e:?}")))?;
        port_energy += human.dot(&(phantom.q() - q_before));
        rig.advance(dt, &mut deck)?;
        let v = rig.quad.velocity();
        accel = ((v - prev_v) / dt).norm();
        prev_v = v;
    }
    progress(1.0);
    let [up_link, down_link] = deck.links([
        LinkSummary::of(up.channel().channel()),
        LinkSummary::of(down.channel().channel()),
    ]);
    let law = master.law();
    let (mc, vc) = (master.counts(), ve.counts());
    let tally = Tally {
        balance,
        min_vp_clearance,
        min_uav_clearance,
        pspm_modulated: law.pspm().stats().modulated,
        pspm_accepted: law.pspm().stats().accepted,
        pspm_deficit: Some(law.pspm().stats().deficit),
        master_energy_final: law.energy(),
        master_saturations: law.stats().saturations,
        link_cut_dropped: cut_dropped,
        slave_watchdog_trips: ve.watchdog().trips(),
        mocap_rejected: rig.flight.estimator_rejected(),
        master_to_slave: PacketCounts {
            sent: up.sent(),
            lost: up_link.lost,
            received: vc.received,
            accepted: vc.accepted,
            rejected: vc.rejected,
            modulated: 0,
        },
        slave_to_master: PacketCounts {
            sent: down.sent(),
            lost: down_link.lost,
            received: mc.received,
            accepted: mc.accepted,
            rejected: mc.rejected,
            modulated: mc.modulated,
        },
    };
    let mut outcome = report(v.name, v.description, seed, &cfg, trace, &tally);
    outcome.tape = deck.finish(steps)?;
    if let Some((m, v)) = tapes {
        outcome.cores = vec![m, v];
        outcome.cores.extend(rig.take_core_tape());
    }
    Ok(outcome)
}

/// What a UAV teleoperation run tallied over every tick (not only the
/// recorded ones), for [`report`].
#[derive(Debug, Clone, Default)]
pub struct Tally {
    /// The master's energy balance, one sample per master tick (Th. 4.2
    /// i), (4.39)).
    pub balance: Balance,
    /// Minimum clearance of the virtual point to an obstacle's `μ` \[m\].
    pub min_vp_clearance: f64,
    /// Minimum clearance of the UAV to an obstacle's `μ` \[m\].
    pub min_uav_clearance: f64,
    /// Receptions the master's PSPM modulated.
    pub pspm_modulated: u64,
    /// Receptions the master's PSPM accepted.
    pub pspm_accepted: u64,
    /// Energy the master's PSPM reservoir could not cover \[J\]
    /// ([`PspmStats::deficit`](teleop_control::pspm::PspmStats::deficit));
    /// `None` when the run did not count it (then it is not checked).
    pub pspm_deficit: Option<f64>,
    /// `E(N)` \[J\].
    pub master_energy_final: f64,
    /// Master ticks whose force was saturated.
    pub master_saturations: u64,
    /// Packets dropped by a scripted link cut.
    pub link_cut_dropped: u64,
    /// Times the slave's watchdog tripped.
    pub slave_watchdog_trips: u64,
    /// Mocap frames the estimator refused.
    pub mocap_rejected: u64,
    /// Master → slave packets.
    pub master_to_slave: PacketCounts,
    /// Slave → master packets.
    pub slave_to_master: PacketCounts,
}

/// The haptic master core of a run of `cfg` whose first tick is at `t0`:
/// the device at `q0` (ȳ(0) = q(0), Algorithm 1 step 1), its force
/// saturated at `force_limit` (the simulator's the law's own; the
/// runtime's the smaller of the law's and the device's). The one
/// construction the simulator, the runtime's master loop and `teleop
/// replay` use.
pub fn master_core(
    cfg: &Config,
    q0: Vector3<f64>,
    force_limit: f64,
    t0: Nanos,
) -> Result<Master, ScenarioError> {
    Master::new(
        cfg.master,
        q0,
        cfg.watchdog,
        Nanos::from_secs(cfg.link.master_to_slave.send_period),
        force_limit,
        t0,
    )
    .map_err(|e| invalid("master", e))
}

/// The virtual-environment core of a run of `cfg` whose first tick is at
/// `t0`; `start_held`: it waits for the operator's re-engage before it
/// moves (a slave process started into a running link). The one
/// construction the simulator, the runtime's virtual-point loop and
/// `teleop replay` use.
pub fn ve_core(
    cfg: &Config,
    start_held: bool,
    t0: Nanos,
) -> Result<VirtualEnvironment, ScenarioError> {
    let s = VeSettings {
        start_held,
        ..cfg.ve_settings()
    };
    VirtualEnvironment::new(&s, t0).map_err(|e| invalid("virtual_point", e))
}

/// Fresh master, virtual-environment and flight cores for the simulated
/// run whose whole configuration is `config` (a recording's), as [`run`]
/// builds them: what a replay of the run's core recordings feeds.
pub fn cores(config: &str) -> Result<(Master, VirtualEnvironment, Flight), ScenarioError> {
    let cfg = load_config(config, None)?;
    let q0 = Phantom::new(cfg.phantom)
        .map_err(|e| invalid("phantom", e))?
        .q();
    Ok((
        master_core(&cfg, q0, cfg.master.force_limit, Nanos::ZERO)?,
        ve_core(&cfg, false, Nanos::ZERO)?,
        FlightRig::core(&cfg.flight(), Nanos::ZERO)?,
    ))
}

/// Load the scenario's `default` TOML with the user's `overrides` merged
/// over it, and check its `[run]` section.
pub fn load_config(default: &str, overrides: Option<&str>) -> Result<Config, ScenarioError> {
    let cfg: Config = config::load(default, overrides)?;
    cfg.run.validate()?;
    if let Some(r) = &cfg.reengage {
        r.validate()?;
    }
    Ok(cfg)
}

/// Distance from `p` to the nearest obstacle's `μ` sphere (infinite
/// without obstacles) \[m\].
pub fn clearance(cfg: &Config, p: &Vector3<f64>) -> f64 {
    cfg.virtual_point
        .obstacles
        .as_slice()
        .iter()
        .map(|o| (p - Vector3::from(o.center)).norm() - o.mu)
        .fold(f64::INFINITY, f64::min)
}

/// The trace columns each check is computed from (over the rows or over
/// the samples behind them): the spans where they are NaN, a stream the
/// real-time recorder found silent, are named in the check's claim.
const SEEN_BY: &[(&str, &[&str])] = &[
    ("passivity_margin_J", &["passivity_margin"]),
    ("storage_margin_J", &["storage_margin"]),
    ("vp_min_clearance_m", &["vp_clearance"]),
    ("uav_min_clearance_m", &["uav_clearance"]),
    ("uav_tracking_error_m", &["tracking_error", "link_state"]),
    ("free_flight_force_rel_error", FORCE_COLUMNS),
    ("contact_force_rel_error", FORCE_COLUMNS),
    ("watchdog_trip_delay_s", &["link_state"]),
    ("vp_speed_while_holding_mps", &["link_state", "pd1"]),
    ("landed_after_t_land", &["altitude"]),
    ("vp_speed_before_reengage_mps", &["pd1"]),
    ("reengaged_after_button", &["link_state"]),
];

/// What the force checks of Th. 4.2 ii read.
const FORCE_COLUMNS: &[&str] = &[
    "f1",
    "v1",
    "pd1",
    "grad1",
    "qdot_norm",
    "accel_norm",
    "link_state",
];

/// The checks, key figures and figures of a UAV teleoperation run from
/// its trace (columns [`COLUMNS`]) and [`Tally`]: the same report for the
/// lockstep simulator and for the real-time runtime.
pub fn report(
    name: &str,
    description: &str,
    seed: u64,
    cfg: &Config,
    trace: Trace,
    tally: &Tally,
) -> Outcome {
    let eta = cfg.virtual_point.eta;
    let obstacles = cfg.virtual_point.obstacles;
    let mut summary = Summary {
        scenario: name.into(),
        description: description.into(),
        seed,
        duration: cfg.run.duration,
        ..Default::default()
    };
    let tol = cfg.checks.storage_tolerance;
    summary.at_least(
        "passivity_margin_J",
        "Th. 4.2 i) with the energy the reservoir released: ∫₀ᵗfᵀq̇ ≥ −(V_m(0) + \
         E(0) − E(t) − P(t)) at every master tick ((4.39) with V_m(t) ≥ 0; \
         E(t) + P(t) above the theorem's −(V_m(0) + E(0)), which no leak under \
         E(0) could fail) [bound: theory 0, less storage_tolerance]",
        tally.balance.port_margin(),
        -tol,
    );
    summary.at_least(
        "storage_margin_J",
        "(4.39) on every interval [t₁, t₂] of the run: ∫fᵀq̇ ≥ ΔV_m + ΔE + ΔP, \
         P the dissipation PSPM recorded and has not yet credited (the \
         sampled springs' pending term, errata item 8); the value is the \
         largest shortfall over any interval, so early dissipation cannot \
         hide a later leak [bound: theory 0, less storage_tolerance: the \
         books use encoder positions]",
        tally.balance.worst_interval(),
        -tol,
    );
    summary.figure(
        "storage_margin_from_start_J",
        tally.balance.min_from_start(),
    );
    if tally.balance.segments() > 1 {
        // A restarted master or device process (rt): each of its books
        // was checked from its own start.
        summary.figure("energy_books", tally.balance.segments() as f64);
    }
    match tally.pspm_deficit {
        Some(d) if cfg.master.use_pspm => summary.at_most(
            "pspm_deficit_J",
            "Algorithm 1 (4.38): E(k) ≥ 0 at every reception, no energy left \
             uncovered (theory: 0 J; bound 1e-12 J, round-off)",
            d,
            PSPM_DEFICIT_BOUND,
        ),
        Some(d) => summary.figure("pspm_deficit_J", d),
        None => {}
    }
    let mu_min = obstacles
        .as_slice()
        .iter()
        .map(|o| o.mu)
        .fold(f64::INFINITY, f64::min);
    if !obstacles.as_slice().is_empty() {
        summary.at_least(
            "vp_min_clearance_m",
            "Prop. 1: the virtual point never within μ [bound: theory]",
            tally.min_vp_clearance,
            0.0,
        );
        summary.at_least(
            "uav_min_clearance_m",
            "Prop. 1 with Th. 4.1: the UAV, within the tracking bound of a virtual \
             point that never enters μ, is never deeper inside μ than that bound \
             [bound: −checks.max_tracking_error]",
            tally.min_uav_clearance,
            -cfg.checks.max_tracking_error,
        );
        summary.figure("obstacle_mu_m", mu_min);
    }
    let t = trace.column("t").unwrap_or_default();
    let err = trace.column("tracking_error").unwrap_or_default();
    let link = trace.column("link_state").unwrap_or_default();
    let engaged_err: Vec<f64> = err
        .iter()
        .zip(&link)
        .map(|(e, l)| if *l == 0.0 { *e } else { 0.0 })
        .collect();
    summary.at_most(
        "uav_tracking_error_m",
        "Th. 4.1: the UAV follows the virtual point [bound: 2-3x the value measured at \
         seed 1]",
        max_after(&t, &engaged_err, cfg.checks.settle),
        cfg.checks.max_tracking_error,
    );
    force_checks(&mut summary, &trace, cfg, eta);
    summary.figure("pspm_modulated_receptions", tally.pspm_modulated as f64);
    summary.figure("pspm_accepted_receptions", tally.pspm_accepted as f64);
    summary.figure("master_energy_final_J", tally.master_energy_final);
    summary.figure("master_saturations", tally.master_saturations as f64);
    summary.figure("link_cut_dropped", tally.link_cut_dropped as f64);
    summary.figure("slave_watchdog_trips", tally.slave_watchdog_trips as f64);
    summary.figure("mocap_rejected", tally.mocap_rejected as f64);
    summary
        .packets
        .insert("master_to_slave".into(), tally.master_to_slave);
    summary
        .packets
        .insert("slave_to_master".into(), tally.slave_to_master);
    if let Some(c) = cfg.link_cut {
        link_loss_checks(&mut summary, &trace, cfg, c);
    }
    note_unseen(&mut summary, &trace, SEEN_BY);

    let shapes: Vec<Shape> = obstacles
        .as_slice()
        .iter()
        .flat_map(|o| {
            [
                Shape::Circle {
                    x: o.center[0],
                    y: o.center[1],
                    r: o.mu,
                },
                Shape::Circle {
                    x: o.center[0],
                    y: o.center[1],
                    r: o.d,
                },
            ]
        })
        .collect();
    let figures = vec![
        FigureSpec::TimeSeries {
            file: "teleop.png".into(),
            title: format!("{name}: UAV haptic teleoperation (cf. Fig. 5.18)"),
            panels: vec![
                Panel::new("q [m]", &[("q1", "q1"), ("q2", "q2"), ("q3", "q3")]),
                Panel::new(
                    "human force f [N]",
                    &[("f1", "f1"), ("f2", "f2"), ("f3", "f3")],
                ),
                Panel::new(
                    "UAV velocity [m/s]",
                    &[("v1", "x1'"), ("v2", "x2'"), ("v3", "x3'")],
                ),
                Panel::new("x2 [m]", &[("x2", "UAV x2"), ("p2", "VP p2")]),
                Panel::new(
                    "energy [J]",
                    &[("energy", "E(k)"), ("passivity_margin", "∫fᵀq̇ + E(0)")],
                ),
                Panel::new(
                    "clearance [m]",
                    &[("vp_clearance", "VP"), ("uav_clearance", "UAV")],
                ),
            ],
        },
        FigureSpec::Plane {
            file: "path.png".into(),
            title: format!("{name}: paths seen from above (obstacle: μ and d)"),
            axes: ("x1 (north) [m]".into(), "x2 (east) [m]".into()),
            paths: vec![
                ("virtual point".into(), "p1".into(), "p2".into()),
                ("UAV".into(), "x1".into(), "x2".into()),
            ],
            shapes,
        },
    ];
    Outcome {
        trace,
        summary,
        figures,
        tape: None,
        cores: Vec::new(),
    }
}

/// The operator of the run: the scripted one, or a seeded random intent
/// with random release windows when `[random_operator]` is given.
pub fn operator_for(cfg: &Config, seed: u64) -> Result<OperatorSpec<3>, ScenarioError> {
    let Some(r) = cfg.random_operator else {
        return Ok(cfg.operator.clone());
    };
    let hand = match &cfg.operator {
        OperatorSpec::Hand { hand, .. } => *hand,
        _ => HandModel::default(),
    };
    r.build(&mut Rng::fork(seed, "operator"), cfg.run.duration, hand)
        .map_err(|e| invalid("random_operator", e))
}

/// Th. 4.2 ii: compare the human force with the predictions in the
/// quasi-static samples of free flight and of contact.
fn force_checks(summary: &mut Summary, trace: &Trace, cfg: &Config, eta: f64) {
    let col = |n: &str| trace.column(n).unwrap_or_default();
    let (t, qd, acc, link) = (
        col("t"),
        col("qdot_norm"),
        col("accel_norm"),
        col("link_state"),
    );
    // Th. 4.2 ii is a statement about the engaged teleoperation: leave out
    // everything from the first link loss on.
    let until = cfg.link_cut.map_or(f64::INFINITY, |c| c.start);
    let v3 = |a: &str, b: &str, c: &str| {
        let (x, y, z) = (col(a), col(b), col(c));
        x.into_iter()
            .zip(y)
            .zip(z)
            .map(|((x, y), z)| Vector3::new(x, y, z))
            .collect::<Vec<_>>()
    };
    let (f, v, pd, g) = (
        v3("f1", "f2", "f3"),
        v3("v1", "v2", "v3"),
        v3("pd1", "pd2", "pd3"),
        v3("grad1", "grad2", "grad3"),
    );
    let k1 = cfg.master.centring_vector();
    let k = cfg.master.coupling_vector();
    let (mut free_err, mut free_n, mut contact_err, mut contact_n) = (0.0, 0usize, 0.0, 0usize);
    for i in 0..t.len() {
        let quasi_static = t[i] > cfg.checks.settle
            && t[i] < until
            && link[i] == 0.0
            && qd[i] < 2e-3
            && acc[i] < 0.05;
        if !quasi_static {
            continue;
        }
        if g[i].norm() < 1e-9 && v[i].norm() > 0.1 && (v[i] - pd[i]).norm() < 0.02 {
            let pred = predicted_free_flight_force(&k1, eta, &v[i]);
            free_err += (f[i] - pred).norm() / pred.norm();
            free_n += 1;
        }
        if pd[i].norm() < 0.01 && v[i].norm() < 0.01 && g[i].norm() > 0.05 {
            let pred = predicted_contact_force(&k1, &k, eta, &g[i]);
            contact_err += (f[i] - pred).norm() / pred.norm();
            contact_n += 1;
        }
    }
    let tol = cfg.checks.force_tolerance;
    // Th. 4.2 ii is a limit (f → …): the first quasi-static samples of a
    // push still carry the transient (seen: a 3 s run's 20 free-flight
    // samples average 0.21 against the full run's 0.065 over 437), so a
    // mean over fewer samples than these is reported, not checked. Full
    // runs have 402-484 free-flight and 33-60 contact samples at seeds
    // 1-10, uav_link_loss about 235 free-flight.
    const MIN_FREE_SAMPLES: usize = 100;
    const MIN_CONTACT_SAMPLES: usize = 25;
    if free_n > 0 && free_n < MIN_FREE_SAMPLES {
        summary.figure("free_flight_force_rel_error", free_err / free_n as f64);
    }
    if contact_n > 0 && contact_n < MIN_CONTACT_SAMPLES {
        summary.figure("contact_force_rel_error", contact_err / contact_n as f64);
    }
    if free_n >= MIN_FREE_SAMPLES {
        summary.at_most(
            "free_flight_force_rel_error",
            "Th. 4.2 ii a): f → K₁ẋ/η [bound: 2-3x the value measured at seed 1]",
            free_err / free_n as f64,
            tol,
        );
    }
    summary.figure("free_flight_samples", free_n as f64);
    if contact_n >= MIN_CONTACT_SAMPLES {
        summary.at_most(
            "contact_force_rel_error",
            "Th. 4.2 ii b): f → (K₁+2K)/η ∂φ/∂p [bound: 2-3x the free-flight value \
             measured at seed 1]",
            contact_err / contact_n as f64,
            tol,
        );
    }
    summary.figure("contact_samples", contact_n as f64);
}

/// The link-loss steps: the virtual point stops within `T_hold` plus its
/// filter's settling, the UAV holds, lands after `T_land`, and nothing
/// moves again before the operator re-engages.
fn link_loss_checks(summary: &mut Summary, trace: &Trace, cfg: &Config, c: LinkCut) {
    let col = |n: &str| trace.column(n).unwrap_or_default();
    let t = col("t");
    let link = col("link_state");
    let alt = col("altitude");
    let (pd1, pd2, pd3) = (col("pd1"), col("pd2"), col("pd3"));
    let hold = cfg.watchdog.hold_after;
    let land = cfg.watchdog.land_after;
    let settle = 4.0 / cfg.virtual_point.filter_a;
    let mut vp_speed_in_hold: f64 = 0.0;
    let mut tripped_at = f64::NAN;
    let mut landed = false;
    let mut moved_before_reengage: f64 = 0.0;
    for i in 0..t.len() {
        // A NaN link state is a row the slave's state was not seen.
        if tripped_at.is_nan() && link[i].is_finite() && link[i] != 0.0 && t[i] >= c.start {
            tripped_at = t[i];
        }
        let speed = Vector3::new(pd1[i], pd2[i], pd3[i]).norm();
        if t[i] >= tripped_at + settle && t[i] < (c.start + land).min(c.end) {
            vp_speed_in_hold = vp_speed_in_hold.max(speed);
        }
        if t[i] >= c.start + land && alt[i] < 0.05 {
            landed = true;
        }
        if t[i] >= c.end && t[i] < c.reengage_at {
            moved_before_reengage = moved_before_reengage.max(speed);
        }
    }
    // The last packet sent before the cut may still arrive up to the largest
    // one-way delay later; the watchdog trips T_hold after that arrival.
    let late = cfg.link.master_to_slave.delay.bounds().1;
    summary.at_most(
        "watchdog_trip_delay_s",
        "link loss detected T_hold after the last packet",
        tripped_at - c.start,
        hold + late + cfg.loops.virtual_point,
    );
    summary.at_most(
        "vp_speed_while_holding_mps",
        "hold: the virtual point stops",
        vp_speed_in_hold,
        0.02,
    );
    if c.end - c.start > land {
        summary.at_least(
            "landed_after_t_land",
            "land after T_land",
            f64::from(u8::from(landed)),
            1.0,
        );
    }
    summary.at_most(
        "vp_speed_before_reengage_mps",
        "no automatic re-engagement",
        moved_before_reengage,
        0.02,
    );
    // The operator's deliberate action brings the link back (the press
    // reaches the slave within the largest one-way delay, give or take
    // the losses: allow the rest of the run).
    if c.reengage_at + c.reengage_for < cfg.run.duration {
        let reengaged = (0..t.len()).any(|i| t[i] >= c.reengage_at && link[i] == 0.0);
        summary.at_least(
            "reengaged_after_button",
            "the operator's re-engage brings the link back",
            f64::from(u8::from(reengaged)),
            1.0,
        );
    }
}
