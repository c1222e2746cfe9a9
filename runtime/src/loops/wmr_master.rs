//! The WMR master loop (1 kHz, §5.1): two axes of the haptic device
//! through [`HapticDevice`] (the Phantom's x, y: the 2-DOF joystick of
//! (3.5)), the feedback packets, [`WmrMasterCore::tick`] (the laws (3.6),
//! (3.8), (3.24), (3.30), (3.32), (3.43) with one PSPM per axis, the
//! sequence gate, the watchdog, the send timer), the force back to the
//! device, the `q(k)` packets out and the tick's frame to `core/wmr_master`
//! (what `teleop replay` feeds a fresh core). The loop is wiring only:
//! read, tick, write; it allocates, locks and logs nothing after
//! construction.

use nalgebra::{Vector2, Vector3};
use teleop_control::watchdog::LinkState;
use teleop_control::wmr::{SlaveToMaster, WmrMaster};
use teleop_drivers::traits::HapticDevice;
use teleop_link::wire::flags;
use teleop_roles::Nanos;
use teleop_roles::wmr::{MAX_PACKETS, StickReading, WmrMasterCore, WmrMasterInputs};
use teleop_topics::{Publisher, WmrMasterBooks, WmrUpSample};

use super::core_frames::CoreFrames;
use super::late_write::LateWrites;
use super::wmr_link::take;
use crate::link::{EchoSource, LinkReceiver, Received, ReceiverCounts};

/// The device's first button: the operator's deliberate re-engage after a
/// link loss (as the UAV master's).
const REENGAGE_BUTTON: u32 = 1;

/// The watchdog's state as the books' code (0 engaged, 1 holding, 2
/// landing, 3 awaiting re-engage), as `master/state` has it.
pub fn link_code(s: LinkState) -> u32 {
    match s {
        LinkState::Engaged => 0,
        LinkState::Holding => 1,
        LinkState::Landing => 2,
        LinkState::AwaitingReengage => 3,
    }
}

/// What the WMR master counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct WmrMasterCounts {
    /// Device readings refused (zero force those ticks).
    pub bad_readings: u64,
    /// Force writes the device refused.
    pub write_errors: u64,
    /// Packets whose law flags did not decode (skipped).
    pub malformed: u64,
    /// `q(k)` packets published.
    pub sent: u64,
    /// Force writes made late by `[faults] late_write`.
    pub late_writes: u64,
}

/// The publishers of the WMR master.
pub struct WmrMasterPorts {
    /// `q(k)` packets (`wmr/to_slave`).
    pub up: Publisher<WmrUpSample>,
    /// The books after each tick (`wmr/master`).
    pub books: Publisher<WmrMasterBooks>,
    /// Each tick's inputs and outputs (`core/wmr_master`).
    pub frames: CoreFrames<WmrMasterCore>,
}

/// The WMR master loop over a haptic device `D`.
pub struct WmrMasterLoop<D: HapticDevice> {
    device: D,
    core: WmrMasterCore,
    down: LinkReceiver,
    out: WmrMasterPorts,
    session: u64,
    echo: EchoSource,
    inputs: WmrMasterInputs,
    wire: [Option<Received>; MAX_PACKETS],
    counts: WmrMasterCounts,
    oldest_reading_s: f64,
    late_writes: Option<LateWrites>,
}

impl<D: HapticDevice> WmrMasterLoop<D> {
    /// The loop around `core` (built by
    /// [`master_core`](teleop_sim::scenario::wmr::teleop::master_core), as
    /// the simulator's and replay's), an active `device`, the feedback
    /// link `down` and its publishers; its packets in this process's
    /// `session`.
    pub fn new(
        core: WmrMasterCore,
        device: D,
        down: LinkReceiver,
        out: WmrMasterPorts,
        session: u64,
    ) -> Self {
        Self {
            device,
            core,
            down,
            out,
            session,
            echo: EchoSource::new(),
            inputs: WmrMasterInputs::default(),
            wire: [None; MAX_PACKETS],
            counts: WmrMasterCounts::default(),
            oldest_reading_s: 0.0,
            late_writes: None,
        }
    }

    /// Fault injection (`[faults] late_write`): some ticks' force writes
    /// come late.
    pub fn with_late_writes(mut self, late: Option<LateWrites>) -> Self {
        self.late_writes = late;
        self
    }

    /// One servo tick at `t` (seconds of `CLOCK_MONOTONIC`), `dt` after
    /// the last.
    pub fn tick(&mut self, t: f64, dt: f64) {
        let reading = self.device.read(t, dt).ok();
        match reading {
            Some(r) => self.oldest_reading_s = self.oldest_reading_s.max(t - r.t),
            None => self.counts.bad_readings += 1,
        }
        self.inputs.reading = reading.map(|r| StickReading {
            q: Vector2::new(r.position.x, r.position.y),
            q_dot: Vector2::new(r.velocity.x, r.velocity.y),
            reengage: r.buttons & REENGAGE_BUTTON != 0,
            // The plant's amplifier let go (the stick's two axes).
            released_at: r.released_at.map(|x| Vector2::new(x.x, x.y)),
        });
        take::<SlaveToMaster>(
            &mut self.down,
            &mut self.inputs.packets,
            &mut self.wire,
            &mut self.counts.malformed,
        );
        let now = Nanos::from_secs(t);
        let out = self.core.tick(now, &self.inputs);
        // The force goes out first: the device holds the previous one
        // until it does.
        if let Some(l) = &mut self.late_writes {
            l.before_write(t);
            self.counts.late_writes = l.count();
        }
        let f = Vector3::new(out.force[0], out.force[1], 0.0);
        if self.device.write(t, dt, &f).is_err() {
            self.counts.write_errors += 1;
        }
        self.out.frames.publish(now, &self.inputs, &out);
        if let Some(r) = out.echo.and_then(|i| self.wire[i]) {
            self.echo.accepted(&r.packet, r.received_ns);
        }
        let now = now.0;
        for p in out.sends.as_slice() {
            let sample = WmrUpSample {
                link: self.echo.link(self.session, now),
                sample: p.q,
                energy: p.energy,
                origin_t_ns: reading.map_or(0, |r| Nanos::from_secs(r.t).0),
                law_flags: p.flags.0,
                // The operator's re-engage also as the wire's own flag.
                flags: if p.flags.reengage() {
                    flags::REENGAGE
                } else {
                    0
                },
                ..Default::default()
            };
            if self.out.up.publish(now, sample).is_ok() {
                self.counts.sent += 1;
            }
        }
        let st = &out.state;
        let books = WmrMasterBooks {
            reading_t_ns: reading.map_or(0, |r| Nanos::from_secs(r.t).0),
            force: [st.force[0], st.force[1]],
            ybar: [st.set_position[0], st.set_position[1]],
            energy: st.energy,
            spring: st.spring_energy,
            energy_in: st.energy_in,
            energy_out: st.energy_out,
            pending: st.pending_dissipation,
            deficit: [st.deficit, 0.0],
            modulated: st.modulated,
            saturations: st.saturations,
            bad_readings: st.counts.bad_readings,
            link_state: link_code(st.link),
            reading_ok: u32::from(reading.is_some()),
            ..Default::default()
        };
        let _ = self.out.books.publish(now, books);
    }

    /// Zero force and the device deactivated (the end of a run, or a stop).
    pub fn safe_stop(&mut self, t: f64) {
        let _ = self.device.write(t, 0.0, &Vector3::zeros());
        let _ = self.device.deactivate();
    }

    /// The law (for the report).
    pub fn law(&self) -> &WmrMaster {
        self.core.law()
    }

    /// The core's counts (packets received, accepted, refused).
    pub fn core_counts(&self) -> teleop_roles::wmr::WmrCounts {
        self.core.counts()
    }

    /// The slave's sessions and the watchdog.
    pub fn peer(&self) -> &teleop_roles::peer::PeerLink {
        self.core.peer()
    }

    /// This process's session (its packets carry it).
    pub fn session(&self) -> u64 {
        self.session
    }

    /// The counts so far.
    pub fn counts(&self) -> WmrMasterCounts {
        self.counts
    }

    /// The age (`t` of the tick less the reading's own `t`) of the oldest
    /// reading the device gave the law, in s: never above the driver's
    /// staleness timeout (20 ms over `haptic/state`), whatever the
    /// loop's own scheduling did.
    pub fn oldest_reading_s(&self) -> f64 {
        self.oldest_reading_s
    }

    /// Ticks whose frame did not reach `core/wmr_master`.
    pub fn frames_lost(&self) -> u64 {
        self.out.frames.lost()
    }

    /// The feedback link's counts.
    pub fn link(&self) -> ReceiverCounts {
        self.down.counts()
    }
}
