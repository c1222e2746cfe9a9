//! The WMR master's tick (§3.2-3.3): the 2-DOF device's force from the
//! laws (3.6), (3.8), (3.24), (3.30), (3.32), (3.43) with one PSPM per
//! axis on the slave's feedback, and the `q(k)` packets.

use nalgebra::Vector2;
use teleop_control::ParamError;
use teleop_control::watchdog::LinkState;
use teleop_control::wmr::{
    MasterToSlave, SlaveToMaster, WmrMaster, WmrMasterParams, WmrMode, WmrScaling,
};

use super::{MAX_SENDS, Packets, Sends, WmrCounts, WmrLinkParams};
use crate::peer::{Admitted, PeerLink};
use crate::{Nanos, SendTimer};

/// The device as the master reads it: two axes of the haptic device.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StickReading {
    /// `(q₁, q₂)` \[m\].
    pub q: Vector2<f64>,
    /// `(q̇₁, q̇₂)` \[m/s\].
    pub q_dot: Vector2<f64>,
    /// The operator's re-engage button is pressed.
    pub reengage: bool,
    /// The device's amplifier let go of the last force: zero force since
    /// the stick was here \[m\] (booked as such,
    /// [`WmrMaster::release`], errata 8-9).
    pub released_at: Option<Vector2<f64>>,
}

/// One tick's inputs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WmrMasterInputs {
    /// The device reading; `None`: the read failed (zero force).
    pub reading: Option<StickReading>,
    /// The slave's packets that arrived since the last tick.
    pub packets: Packets<SlaveToMaster>,
}

/// What the master publishes each tick (the books of (3.12), (3.19) and
/// the two-port bound (3.14) need these).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WmrMasterState {
    /// The reading used (zeros after a bad one).
    pub q: Vector2<f64>,
    /// Its velocity.
    pub q_dot: Vector2<f64>,
    /// The force commanded \[N\].
    pub force: Vector2<f64>,
    /// `ȳ(k)` per axis \[m\].
    pub set_position: Vector2<f64>,
    /// `E(k)` per axis \[J\].
    pub energy: [f64; 2],
    /// `½kᵢ(qᵢ − ȳᵢ)²` per axis \[J\].
    pub spring_energy: [f64; 2],
    /// PSPM's pending dissipation per axis \[J\] (errata item 8).
    pub pending_dissipation: [f64; 2],
    /// Energy credited from the slave per axis \[J\].
    pub energy_in: [f64; 2],
    /// Energy shuffled to the slave per axis \[J\].
    pub energy_out: [f64; 2],
    /// Energy no reservoir covered, both axes \[J\] (Algorithm 1: 0).
    pub deficit: f64,
    /// Receptions each PSPM modulated.
    pub modulated: [u64; 2],
    /// Ticks whose force was saturated.
    pub saturations: u64,
    /// The link watchdog.
    pub link: LinkState,
    /// The counts.
    pub counts: WmrCounts,
}

/// One tick's outputs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WmrMasterOutputs {
    /// The force to write to the device \[N\].
    pub force: Vector2<f64>,
    /// The packets due this tick.
    pub sends: Sends<MasterToSlave>,
    /// Index in the inputs' packets of the last one accepted (the one to
    /// echo back on the wire), if any.
    pub echo: Option<usize>,
    /// The state to publish.
    pub state: WmrMasterState,
}

/// The WMR master: law, session gate, watchdog, send timer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WmrMasterCore {
    law: WmrMaster,
    peer: PeerLink,
    timer: SendTimer,
    last_tick: Option<Nanos>,
    force: Vector2<f64>,
    counts: WmrCounts,
}

impl WmrMasterCore {
    /// The master in `mode` with the device at `q0`, started at `t0`.
    pub fn new(
        mode: WmrMode,
        params: WmrMasterParams,
        scaling: &WmrScaling,
        q0: Vector2<f64>,
        link: WmrLinkParams,
        t0: Nanos,
    ) -> Result<Self, ParamError> {
        Ok(Self {
            law: WmrMaster::new(mode, params, scaling, q0)?,
            // The master follows any feedback (PSPM keeps it passive), so it
            // is never held at start.
            peer: PeerLink::new(link.watchdog, false)?,
            timer: SendTimer::new(link.send_period.0)?.with_phase(t0.0),
            last_tick: None,
            force: Vector2::zeros(),
            counts: WmrCounts::default(),
        })
    }

    /// One tick at `now`: the packets through the session gate and the
    /// law's PSPMs, the law stepped over the period since the last tick
    /// (the law's `servo_period` at the first), the sends due. A missing
    /// or non-finite reading gives zero force and refuses this tick's
    /// packets (the law needs `q` to take them). A stretch in which the
    /// device pushed nothing is booked as such ([`WmrMaster::release`])
    /// from where the reading says it began; a device that does not say
    /// leaves the books assuming the last force held. Allocation-free.
    pub fn tick(&mut self, now: Nanos, inputs: &WmrMasterInputs) -> WmrMasterOutputs {
        let stepped = self.last_tick.is_some();
        let period = self
            .last_tick
            .map_or(self.law.params().servo_period, |l| now.since(l).secs());
        self.last_tick = Some(now);
        let mut echo = None;
        let nan = StickReading {
            q: Vector2::repeat(f64::NAN),
            q_dot: Vector2::repeat(f64::NAN),
            reengage: false,
            released_at: None,
        };
        let mut reading = inputs.reading.unwrap_or(nan);
        let usable = reading
            .q
            .iter()
            .chain(reading.q_dot.iter())
            .all(|v| v.is_finite());
        if !usable {
            // The law's own safe state: zero force, the PSPMs' dissipation
            // chains broken (nothing credited for the open period), the next
            // packet flagged faulty.
            reading = nan;
        }
        // A stretch in which the device pushed nothing, booked as such from
        // where it began (before this tick's receptions move ȳ).
        if let Some(x) = reading.released_at
            && usable
            && stepped
        {
            self.counts.releases += 1;
            self.law.release(&x);
        }
        let received = inputs.packets.as_slice();
        self.counts.received += received.len() as u64 + u64::from(inputs.packets.overflow());
        self.counts.rejected += u64::from(inputs.packets.overflow());
        if usable {
            for (i, p) in received.iter().enumerate() {
                if self.receive(now, p.session, &p.packet, &reading.q) {
                    echo = Some(i);
                }
            }
        } else {
            self.counts.bad_readings += 1;
            self.counts.rejected += received.len() as u64;
        }
        self.force = self.law.step(period, &reading.q, &reading.q_dot).force;
        if !usable {
            reading = StickReading::default();
        }
        self.peer.update(now);
        let mut sends = Sends::new();
        for _ in 0..self.timer.due(now, MAX_SENDS as u64) {
            let mut p = self.law.packet();
            p.flags = p.flags.with_reengage(reading.reengage);
            sends.push(p);
            self.counts.sent += 1;
        }
        WmrMasterOutputs {
            force: self.force,
            sends,
            echo,
            state: self.state(&reading),
        }
    }

    /// One packet through the session gate and the law; true if accepted.
    fn receive(
        &mut self,
        now: Nanos,
        session: u64,
        packet: &SlaveToMaster,
        q: &Vector2<f64>,
    ) -> bool {
        match self.peer.admit(now, session) {
            None => {
                self.counts.rejected += 1;
                return false;
            }
            Some(Admitted::Switched) => self.law.new_session(),
            Some(Admitted::Current | Admitted::Adopted) => {}
        }
        match self.law.receive(packet, q) {
            Ok(r) => {
                self.counts.accepted += 1;
                self.counts.modulated += u64::from(r.modulated[0] || r.modulated[1]);
                self.peer.accepted(now, true);
                true
            }
            Err(_) => {
                self.counts.rejected += 1;
                false
            }
        }
    }

    fn state(&self, r: &StickReading) -> WmrMasterState {
        let p = self.law.pspm();
        let on = self.law.params().use_pspm;
        let per_axis = |f: &dyn Fn(usize) -> f64| [f(0), f(1)];
        WmrMasterState {
            q: r.q,
            q_dot: r.q_dot,
            force: self.force,
            set_position: self.law.set_position(),
            energy: self.law.energy(),
            spring_energy: self.law.spring_energy(&r.q),
            pending_dissipation: per_axis(&|i| if on { p[i].pending_dissipation() } else { 0.0 }),
            energy_in: per_axis(&|i| p[i].stats().energy_in),
            energy_out: per_axis(&|i| p[i].stats().energy_out),
            deficit: p[0].stats().deficit + p[1].stats().deficit,
            modulated: [p[0].stats().modulated, p[1].stats().modulated],
            saturations: self.law.stats().saturations,
            link: self.peer.state(),
            counts: self.counts,
        }
    }

    /// The law (its PSPMs, energies and stats, for the books).
    pub fn law(&self) -> &WmrMaster {
        &self.law
    }

    /// The slave's sessions and the watchdog.
    pub fn peer(&self) -> &PeerLink {
        &self.peer
    }

    /// The counts so far.
    pub fn counts(&self) -> WmrCounts {
        self.counts
    }
}
