//! The wiring of each WMR loop: which topics and drivers it gets, built
//! inside its own thread (see [`crate::run::thread`]).

use std::sync::Arc;

use teleop_drivers::select::{AnyBase, AnyHaptic};
use teleop_drivers::traits::{BaseMode, HapticDevice};
use teleop_link::SessionGate;
use teleop_link::wire::{Direction, SampleKind};
use teleop_roles::Nanos;
use teleop_sim::scenario::wmr::teleop::{master_core, slave_core};
use teleop_topics::{Node, streams};

use crate::config::WmrRunConfig;
use crate::link::{LinkReceiver, ReceiverCounts};
use crate::loops::core_frames::CoreFrames;
use crate::loops::wmr_master::{WmrMasterCounts, WmrMasterLoop, WmrMasterPorts};
use crate::loops::wmr_plant::{WmrPlantCounts, WmrPlantLoop};
use crate::loops::wmr_slave::{WmrSlaveCounts, WmrSlaveLoop, WmrSlavePorts};
use crate::record::core_starts::CoreStart;
use crate::run::thread::RtLoop;
use teleop_rt::{Clock, MonotonicClock};

fn e<E: core::fmt::Display>(what: &'static str) -> impl Fn(E) -> String {
    move |err| format!("{what}: {err}")
}

impl RtLoop for WmrPlantLoop {
    type Summary = WmrPlantCounts;
    fn tick(&mut self, t: f64, _dt: f64) {
        // The plant keeps its own time (late wake-ups integrated too).
        WmrPlantLoop::tick(self, t);
    }
    fn safe_stop(&mut self, _t: f64) {}
    fn summary(&self) -> WmrPlantCounts {
        self.counts()
    }
}

/// Build the WMR plant loop.
/// Build the WMR plant loop; `lead` \[s\]: how long before the run's
/// start its first step is.
pub fn plant(
    cfg: Arc<WmrRunConfig>,
    lead: f64,
) -> impl FnOnce(&Node, f64) -> Result<WmrPlantLoop, String> {
    move |node, t0| {
        WmrPlantLoop::new(&cfg.scenario, cfg.rt.rt.seed, node, t0, t0 + lead)
            .map(|p| p.with_silent_amplifier(cfg.rt.faults.silent_amplifier))
            .map_err(|err| err.to_string())
    }
}

/// What the WMR master loop hands back.
#[derive(Debug, Clone)]
pub struct WmrMasterSummary {
    /// Its counts.
    pub counts: WmrMasterCounts,
    /// The feedback frames' counts.
    pub link: ReceiverCounts,
    /// Receptions accepted / refused by the master's gate.
    pub accepted: u64,
    /// Refused.
    pub rejected: u64,
    /// Of those, modulated by a PSPM.
    pub modulated: u64,
    /// Packets given to the core (accepted + refused).
    pub received: u64,
    /// Stretches of zero force booked as such (the amplifier let go).
    pub releases: u64,
    /// The oldest reading given to the law, its age in s
    /// ([`WmrMasterLoop::oldest_reading_s`]).
    pub oldest_reading_s: f64,
    /// Ticks whose frame did not reach `core/wmr_master`.
    pub frames_lost: u64,
    /// Links lost (silences past `T_hold`, slave restarts).
    pub trips: u64,
    /// The slave's sessions: switches, retired ones refused.
    pub sessions: SessionGate,
    /// This process's session.
    pub session: u64,
}

impl<D: HapticDevice> RtLoop for WmrMasterLoop<D> {
    type Summary = WmrMasterSummary;
    fn tick(&mut self, t: f64, dt: f64) {
        WmrMasterLoop::tick(self, t, dt);
    }
    fn safe_stop(&mut self, t: f64) {
        WmrMasterLoop::safe_stop(self, t);
    }
    fn summary(&self) -> WmrMasterSummary {
        let c = self.core_counts();
        WmrMasterSummary {
            counts: self.counts(),
            link: self.link(),
            accepted: c.accepted,
            rejected: c.rejected,
            modulated: c.modulated,
            received: c.received,
            releases: c.releases,
            oldest_reading_s: self.oldest_reading_s(),
            frames_lost: self.frames_lost(),
            trips: self.peer().trips(),
            sessions: *self.peer().sessions(),
            session: self.session(),
        }
    }
}

/// Build the WMR master on the configured haptic backend (two axes of it).
pub fn master(
    cfg: Arc<WmrRunConfig>,
    session: u64,
) -> impl FnOnce(&Node, f64) -> Result<WmrMasterLoop<AnyHaptic>, String> {
    move |node, t0| {
        let s = &cfg.scenario;
        let (device, down) = crate::run::roles::haptic_and_feedback(
            &cfg.rt.backends.haptic,
            node,
            SampleKind::WmrSetPoint,
            session,
        )?;
        let started = Nanos::from_secs(t0);
        let ports = WmrMasterPorts {
            up: node
                .publisher(&streams::WMR_TO_SLAVE)
                .map_err(e("master"))?,
            books: node.publisher(&streams::WMR_MASTER).map_err(e("master"))?,
            frames: CoreFrames::new(
                node.publisher(&streams::CORE_WMR_MASTER)
                    .map_err(e("master"))?,
                CoreStart {
                    started,
                    ..Default::default()
                },
            ),
        };
        let core = master_core(s, started).map_err(e("master"))?;
        Ok(WmrMasterLoop::new(core, device, down, ports, session)
            .with_late_writes(cfg.rt.faults.late_writes(t0)))
    }
}

/// What the WMR slave loop hands back.
#[derive(Debug, Clone)]
pub struct WmrSlaveSummary {
    /// Its counts.
    pub counts: WmrSlaveCounts,
    /// The `q(k)` frames' counts.
    pub link: ReceiverCounts,
    /// Receptions accepted by the slave's gate.
    pub accepted: u64,
    /// Refused.
    pub rejected: u64,
    /// Of those accepted, modulated by the heading PSPM.
    pub modulated: u64,
    /// Packets given to the core (accepted + refused).
    pub received: u64,
    /// Ticks whose frame did not reach `core/wmr_slave`.
    pub frames_lost: u64,
    /// Links lost (silences past `T_hold`, master restarts).
    pub trips: u64,
    /// The master's sessions: switches, retired ones refused.
    pub sessions: SessionGate,
    /// This process's session.
    pub session: u64,
    /// It started held, awaiting the operator's re-engage.
    pub start_held: bool,
}

impl RtLoop for WmrSlaveLoop<AnyBase> {
    type Summary = WmrSlaveSummary;
    fn tick(&mut self, t: f64, dt: f64) {
        WmrSlaveLoop::tick(self, t, dt);
    }
    fn safe_stop(&mut self, t: f64) {
        WmrSlaveLoop::safe_stop(self, t);
    }
    fn summary(&self) -> WmrSlaveSummary {
        let c = self.core_counts();
        WmrSlaveSummary {
            counts: self.counts(),
            link: self.link(),
            accepted: c.accepted,
            rejected: c.rejected,
            modulated: c.modulated,
            received: c.received,
            frames_lost: self.frames_lost(),
            trips: self.peer().trips(),
            sessions: *self.peer().sessions(),
            session: self.session(),
            start_held: self.peer().held_at_start(),
        }
    }
}

/// The WMR slave loop on the configured base and its sonar ring.
pub type Slave = WmrSlaveLoop<AnyBase>;

/// Build the WMR slave on the configured base and sonar ring
/// (`[backends.base]`, `[backends.sonar]`), configured and activated: the
/// plant's over topics at once, a Pioneer after its handshake on the
/// serial port (driven here on `CLOCK_MONOTONIC`, before the first tick;
/// no answer within its `connect_timeout` is an error naming the port,
/// which ends the run). `held`: it starts in its hold state, awaiting the
/// operator's re-engage.
pub fn slave(
    cfg: Arc<WmrRunConfig>,
    held: bool,
    session: u64,
) -> impl FnOnce(&Node, f64) -> Result<Slave, String> {
    move |node, t0| {
        let s = &cfg.scenario;
        let b = &cfg.rt.backends;
        let mode = if s.mode.is_dynamic() {
            BaseMode::Dynamic
        } else {
            BaseMode::Kinematic
        };
        let mut device = b
            .base
            .open(&b.sonar, node, mode)
            .map_err(e("backends.base"))?;
        let up = LinkReceiver::new(
            node.subscriber(&streams::SLAVE_FROM_MASTER)
                .map_err(e("slave"))?,
            Direction::Up,
            SampleKind::WmrSetPoint,
            session,
        );
        let started = Nanos::from_secs(t0);
        let ports = WmrSlavePorts {
            down: node
                .publisher(&streams::WMR_TO_MASTER)
                .map_err(e("slave"))?,
            books: node.publisher(&streams::WMR_SLAVE).map_err(e("slave"))?,
            frames: CoreFrames::new(
                node.publisher(&streams::CORE_WMR_SLAVE)
                    .map_err(e("slave"))?,
                CoreStart {
                    started,
                    held_at_start: held,
                    ..Default::default()
                },
            ),
        };
        let core = slave_core(s, held, started).map_err(e("slave"))?;
        // The robot's `½Iω²` is part of `V_ω` in (3.14), for the dynamic
        // robot only.
        let inertia = if s.mode.is_dynamic() {
            s.wmr_dynamic.inertia
        } else {
            0.0
        };
        // Last: once started, a Pioneer's motors are on (at zero velocity).
        let clock = MonotonicClock::new();
        device
            .start(|_| {
                // Between the handshake's reads: its answers take a few ms
                // on the wire (9600 baud).
                std::thread::sleep(std::time::Duration::from_millis(2));
                Nanos(clock.now()).secs()
            })
            .map_err(e("base"))?;
        Ok(WmrSlaveLoop::new(core, inertia, device, up, ports, session))
    }
}
