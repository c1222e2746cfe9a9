//! The wiring of each loop: which topics and drivers it gets, built inside
//! its own thread (see [`super::thread`]).

use std::sync::Arc;

use teleop_drivers::lifecycle::Lifecycle;
use teleop_link::wire::{Direction, SampleKind};
use teleop_roles::session::{SESSION_ROWS, SessionEnergy, SessionLedger};
use teleop_topics::{Node, streams};

use super::thread::RtLoop;
use crate::config::RunConfig;
use crate::link::{LinkReceiver, ReceiverCounts};
use crate::loops::core_frames::CoreFrames;
use crate::loops::flight::{FlightCounts, FlightLoop, FlightPorts};
use crate::loops::master::{MasterCounts, MasterLoop, MasterOutputs};
use crate::loops::plant::{PlantCounts, PlantLoop};
use crate::loops::virtual_point::{VpCounts, VpLoop, VpPorts};
use crate::record::core_starts::CoreStart;
use nalgebra::Vector3;
use teleop_drivers::traits::HapticDevice as _;
use teleop_roles::Nanos;
use teleop_sim::scenario::uav::rig::FlightRig;
use teleop_sim::scenario::uav::teleop::{master_core, ve_core};

/// The name of the vehicle's body in the motion-capture frames.
pub const UAV_BODY: &str = "uav";

fn e<E: core::fmt::Display>(what: &'static str) -> impl Fn(E) -> String {
    move |err| format!("{what}: {err}")
}

impl RtLoop for PlantLoop {
    type Summary = PlantCounts;
    fn tick(&mut self, t: f64, _dt: f64) {
        // The plant keeps its own time: a late wake-up the executor did
        // not count as missed is integrated too.
        PlantLoop::tick(self, t);
    }
    fn safe_stop(&mut self, _t: f64) {}
    fn summary(&self) -> PlantCounts {
        self.counts()
    }
}

/// Build the plant loop.
pub fn plant(cfg: Arc<RunConfig>) -> impl FnOnce(&Node, f64) -> Result<PlantLoop, String> {
    move |node, t0| {
        PlantLoop::new(&cfg.scenario, cfg.rt.rt.seed, node, t0)
            .map(|p| p.with_silent_amplifier(cfg.rt.faults.silent_amplifier))
            .map_err(|err| err.to_string())
    }
}

/// The master side's devices: the configured haptic device, active, and
/// the feedback frames of `kind` that the link delivers, the round trips
/// measured for this process's `session`.
pub fn haptic_and_feedback(
    backend: &teleop_drivers::select::HapticBackend,
    node: &Node,
    kind: SampleKind,
    session: u64,
) -> Result<(teleop_drivers::select::AnyHaptic, LinkReceiver), String> {
    let mut device = backend.open(node).map_err(e("backends.haptic"))?;
    device.configure().map_err(e("haptic device"))?;
    device.activate().map_err(e("haptic device"))?;
    let down = LinkReceiver::new(
        node.subscriber(&streams::MASTER_FROM_SLAVE)
            .map_err(e("master"))?,
        Direction::Down,
        kind,
        session,
    );
    Ok((device, down))
}

/// What the master loop hands back.
#[derive(Debug, Clone)]
pub struct MasterSummary {
    /// Its counts.
    pub counts: MasterCounts,
    /// The feedback frames' counts (decoded, refused by reason, round
    /// trips).
    pub link: ReceiverCounts,
    /// This process's session: every `q(k)` packet it sent carried it.
    pub session: u64,
    /// The slave's sessions it saw.
    pub sessions: SessionLedger,
    /// Each slave session's packets and PSPM energy.
    pub session_energy: [Option<SessionEnergy>; SESSION_ROWS],
    /// Link-watchdog trips (silences, session switches).
    pub trips: u64,
    /// PSPM receptions accepted.
    pub pspm_accepted: u64,
    /// PSPM receptions modulated.
    pub pspm_modulated: u64,
    /// `E(N)` \[J\].
    pub energy: f64,
    /// Ticks whose force the law saturated.
    pub saturations: u64,
}

impl<D: teleop_drivers::traits::HapticDevice> RtLoop for MasterLoop<D> {
    type Summary = MasterSummary;
    fn tick(&mut self, t: f64, dt: f64) {
        MasterLoop::tick(self, t, dt);
    }
    fn safe_stop(&mut self, t: f64) {
        MasterLoop::safe_stop(self, t);
    }
    fn summary(&self) -> MasterSummary {
        let law = self.law();
        MasterSummary {
            counts: self.counts(),
            link: self.link(),
            session: self.session(),
            sessions: *self.sessions(),
            session_energy: self.session_energy(),
            trips: self.watchdog_trips(),
            pspm_accepted: law.pspm().stats().accepted,
            pspm_modulated: law.pspm().stats().modulated,
            energy: law.energy(),
            saturations: law.stats().saturations,
        }
    }
}

/// Build the master loop on the configured haptic backend, its packets in
/// this process's `session`.
pub fn master(
    cfg: Arc<RunConfig>,
    session: u64,
) -> impl FnOnce(&Node, f64) -> Result<MasterLoop<teleop_drivers::select::AnyHaptic>, String> {
    move |node, t0| {
        let s = &cfg.scenario;
        let (device, down) =
            haptic_and_feedback(&cfg.rt.backends.haptic, node, SampleKind::Feedback, session)?;
        // The force is saturated at the smaller of the law's and the
        // device's limit.
        let force_limit = s.master.force_limit.min(device.limits().max_force);
        let started = Nanos::from_secs(t0);
        let core = master_core(s, Vector3::zeros(), force_limit, started).map_err(e("master"))?;
        let start = CoreStart {
            started,
            force_limit: Some(force_limit),
            ..Default::default()
        };
        Ok(MasterLoop::new(
            core,
            device,
            down,
            MasterOutputs {
                up: node
                    .publisher(&streams::MASTER_TO_SLAVE)
                    .map_err(e("master"))?,
                state: node
                    .publisher(&streams::MASTER_STATE)
                    .map_err(e("master"))?,
                inputs: node
                    .publisher(&streams::MASTER_INPUTS)
                    .map_err(e("master"))?,
                frames: CoreFrames::new(
                    node.publisher(&streams::CORE_HAPTIC_MASTER)
                        .map_err(e("master"))?,
                    start,
                ),
            },
            t0,
            session,
        )
        .with_late_writes(cfg.rt.faults.late_writes(t0)))
    }
}

/// What the virtual-environment loop hands back.
#[derive(Debug, Clone)]
pub struct VpSummary {
    /// Its counts.
    pub counts: VpCounts,
    /// The `q(k)` frames' counts (decoded, refused by reason, round trips).
    pub link: ReceiverCounts,
    /// This process's session: every feedback packet it sent carried it.
    pub session: u64,
    /// The master's sessions it saw.
    pub sessions: SessionLedger,
    /// Watchdog trips.
    pub trips: u64,
    /// It started in its hold state, awaiting the operator's re-engage.
    pub start_held: bool,
}

impl RtLoop for VpLoop {
    type Summary = VpSummary;
    fn tick(&mut self, t: f64, _dt: f64) {
        VpLoop::tick(self, t);
    }
    fn safe_stop(&mut self, _t: f64) {}
    fn summary(&self) -> VpSummary {
        VpSummary {
            counts: self.counts(),
            link: self.link(),
            session: self.session(),
            sessions: *self.sessions(),
            trips: self.watchdog().trips(),
            start_held: self.start_held(),
        }
    }
}

/// Build the virtual-environment loop; `start_held`: it starts in its
/// hold state, awaiting the operator's re-engage (see [`super::slave_starts_held`]); its packets in this
/// process's `session`.
pub fn virtual_point(
    cfg: Arc<RunConfig>,
    start_held: bool,
    session: u64,
) -> impl FnOnce(&Node, f64) -> Result<VpLoop, String> {
    move |node, t0| {
        let started = Nanos::from_secs(t0);
        let ports = VpPorts {
            up: LinkReceiver::new(
                node.subscriber(&streams::SLAVE_FROM_MASTER)
                    .map_err(e("virtual point"))?,
                Direction::Up,
                SampleKind::Position,
                session,
            ),
            estimate_in: node
                .subscriber(&streams::UAV_ESTIMATE)
                .map_err(e("virtual point"))?,
            down_out: node
                .publisher(&streams::SLAVE_TO_MASTER)
                .map_err(e("virtual point"))?,
            state_out: node
                .publisher(&streams::VP_STATE)
                .map_err(e("virtual point"))?,
            inputs_out: node
                .publisher(&streams::VP_INPUTS)
                .map_err(e("virtual point"))?,
            frames: CoreFrames::new(
                node.publisher(&streams::CORE_VIRTUAL_ENVIRONMENT)
                    .map_err(e("virtual point"))?,
                CoreStart {
                    started,
                    held_at_start: start_held,
                    ..Default::default()
                },
            ),
        };
        let core = ve_core(&cfg.scenario, start_held, started).map_err(e("virtual point"))?;
        Ok(VpLoop::new(core, start_held, ports, t0, session))
    }
}

/// What the flight loop hands back.
#[derive(Debug, Clone, Copy)]
pub struct FlightSummary {
    /// Its counts.
    pub counts: FlightCounts,
    /// Frames the estimator refused.
    pub estimator_rejected: u64,
}

impl<U: teleop_drivers::traits::Uav, M: teleop_drivers::traits::MotionCapture> RtLoop
    for FlightLoop<U, M>
{
    type Summary = FlightSummary;
    fn tick(&mut self, t: f64, dt: f64) {
        FlightLoop::tick(self, t, dt);
    }
    fn safe_stop(&mut self, _t: f64) {
        FlightLoop::safe_stop(self);
    }
    fn summary(&self) -> FlightSummary {
        FlightSummary {
            counts: self.counts(),
            estimator_rejected: self.estimator_rejected(),
        }
    }
}

/// The flight loop on the configured backends.
pub type Flight = FlightLoop<teleop_drivers::select::AnyUav, teleop_drivers::select::AnyMocap>;

/// Build the flight loop on the configured vehicle and motion capture.
pub fn flight(cfg: Arc<RunConfig>) -> impl FnOnce(&Node, f64) -> Result<Flight, String> {
    move |node, t0| {
        let s = &cfg.scenario;
        let mut uav = cfg.rt.backends.uav.open(node).map_err(e("backends.uav"))?;
        uav.configure().map_err(e("UAV"))?;
        uav.activate().map_err(e("UAV"))?;
        let mut mocap = cfg
            .rt
            .backends
            .mocap
            .open(node)
            .map_err(e("backends.mocap"))?;
        mocap.configure().map_err(e("motion capture"))?;
        mocap.activate().map_err(e("motion capture"))?;
        let started = Nanos::from_secs(t0);
        let core = FlightRig::core(&s.flight(), started).map_err(e("flight"))?;
        Ok(FlightLoop::new(
            core,
            uav,
            mocap,
            UAV_BODY,
            FlightPorts {
                vp_in: node.subscriber(&streams::VP_STATE).map_err(e("flight"))?,
                estimate_out: node
                    .publisher(&streams::UAV_ESTIMATE)
                    .map_err(e("flight"))?,
                inputs_out: node
                    .publisher(&streams::FLIGHT_INPUTS)
                    .map_err(e("flight"))?,
                frames: CoreFrames::new(
                    node.publisher(&streams::CORE_FLIGHT).map_err(e("flight"))?,
                    CoreStart {
                        started,
                        ..Default::default()
                    },
                ),
            },
            t0,
        ))
    }
}
