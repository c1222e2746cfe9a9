//! The haptic master of the UAV teleoperation (§4.3.2, 1 kHz): one tick
//! is the device reading, the feedback receptions through the session
//! gate and PSPM (Algorithm 1, (4.38)), the law (4.36)-(4.37), the force
//! saturated at the device limit, and the `q(k)` sends that are due.
//!
//! Receptions come first, then the law, so the force held over the coming
//! period uses the set-position PSPM has just paid for.
//!
//! A feedback packet of a new slave session (the slave restarted) resets
//! PSPM's sequence gate ([`HapticMaster::new_session`]; `E(k)`, `ȳ(k)`
//! carry over) and counts as a link loss on the master's watchdog; the new
//! slave's feedback is used at once (Th. 4.2 i holds for any `y(k)`); a
//! packet of a retired session is refused.

use nalgebra::Vector3;
use teleop_control::master::{HapticMaster, HapticParams};
use teleop_control::watchdog::{LinkState, LinkWatchdog, WatchdogParams};
use teleop_link::Admission;

use crate::received::Received;
use crate::send_timer::SendTimer;
use crate::session::{SESSION_ROWS, SessionEnergy, SessionLedger, SessionMarks};
use crate::time::Nanos;

/// The feedback packets one master tick takes at most (more wait a tick).
pub const MAX_FEEDBACK: usize = 8;

/// The `q(k)` sends one tick makes at most (a tick later than several
/// send periods sends this many, each its own packet).
pub const MAX_SENDS: u64 = 4;

/// One reading of the haptic device (the Phantom of (4.34)).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HapticSample {
    /// When the device was read.
    pub t: Nanos,
    /// Tip position `q` \[m\].
    pub position: Vector3<f64>,
    /// Tip velocity `q̇` \[m/s\].
    pub velocity: Vector3<f64>,
    /// The operator asks to re-engage after a link loss (a button).
    pub reengage: bool,
    /// The device's amplifier let go of the last force: zero force since
    /// the tip was here \[m\] (booked as such, errata 8-9).
    pub released_at: Option<Vector3<f64>>,
    /// The work the device's actuator really did since it started \[J\],
    /// if it says ([`HapticMaster::measured_work`]): the period is booked
    /// from it, and `released_at` is then already in it.
    pub actuator_work: Option<f64>,
}

impl HapticSample {
    /// True if the law can use it (finite position and velocity).
    pub fn usable(&self) -> bool {
        self.position
            .iter()
            .chain(self.velocity.iter())
            .all(|v| v.is_finite())
    }
}

/// A feedback packet `y(k)` (4.35) as the law uses it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Feedback {
    /// The slave's session (the session gate's).
    pub session: u64,
    /// Sequence number (PSPM's gate, Algorithm 1).
    pub seq: u64,
    /// `y(k)` \[m\].
    pub sample: Vector3<f64>,
}

/// The inputs of one master tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MasterInputs {
    /// Time since the last tick (the law's step of (4.36)).
    pub dt: Nanos,
    /// The device reading (`None`: the read failed).
    pub reading: Option<HapticSample>,
    /// The feedback packets delivered since the last tick, in order.
    pub feedback: Received<Feedback, MAX_FEEDBACK>,
}

/// A `q(k)` packet to send (4.35): its number and session are the
/// sender's.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct QPacket {
    /// The device position `q(k)` \[m\].
    pub q: Vector3<f64>,
    /// When the device was read (the sample's origin).
    pub origin_t: Nanos,
    /// The operator asks to re-engage.
    pub reengage: bool,
}

/// The master's books after a tick: what the energy checks of Th. 4.2 i
/// and (4.39) read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MasterBooks {
    /// `q` \[m\].
    pub q: Vector3<f64>,
    /// The force written `τ` (4.36), saturated \[N\].
    pub tau: Vector3<f64>,
    /// PSPM's set-position `ȳ(k)` (2.3) \[m\].
    pub ybar: Vector3<f64>,
    /// The reservoir `E(k)` (4.38) \[J\].
    pub energy: f64,
    /// The spring energy `P̄` at `q` \[J\].
    pub spring_energy: f64,
    /// Dissipation recorded, not yet credited (errata 8) \[J\].
    pub pending_dissipation: f64,
    /// Energy no reservoir covered \[J\].
    pub deficit: f64,
    /// Receptions PSPM accepted.
    pub accepted: u64,
    /// Of those, modulated.
    pub modulated: u64,
    /// Refused by PSPM's or the session gate.
    pub rejected: u64,
    /// Device readings refused.
    pub bad_readings: u64,
    /// The reading's time (0 if none was usable).
    pub reading_t: Nanos,
    /// The master's link watchdog.
    pub link_state: LinkState,
}

/// What one master tick produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MasterOutputs {
    /// Force to write to the device \[N\].
    pub tau: Vector3<f64>,
    /// How many `q(k)` packets to send this tick (each is `send`).
    pub sends: u64,
    /// The packet to send.
    pub send: QPacket,
    /// The books after the tick.
    pub books: MasterBooks,
    /// The last of this tick's feedback packets PSPM accepted (the one to
    /// echo back), if any.
    pub echo: Option<usize>,
}

/// What the master counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct MasterCounts {
    /// Device readings refused (error or non-finite).
    pub bad_readings: u64,
    /// Feedback packets given to the law.
    pub received: u64,
    /// Accepted by PSPM's sequence gate.
    pub accepted: u64,
    /// Of those, modulated by PSPM.
    pub modulated: u64,
    /// Refused by PSPM's gate (stale, duplicate) or the session gate
    /// (retired session).
    pub rejected: u64,
    /// Readings saying the device's amplifier had let go of the last
    /// force (booked as zero force from there).
    pub releases: u64,
}

/// The haptic master (4.36)-(4.38): the law, the session ledger, the link
/// watchdog and the `q(k)` send timer, stepped by [`tick`](Self::tick).
pub struct Master {
    law: HapticMaster,
    sessions: SessionLedger,
    marks: SessionMarks,
    watchdog: LinkWatchdog,
    timer: SendTimer,
    force_limit: f64,
    tau: Vector3<f64>,
    /// The law has stepped at least once (its books have begun).
    stepped: bool,
    counts: MasterCounts,
}

impl Master {
    /// The master with the law `params` (its set-position at `q0`), the
    /// link `watchdog`, `q(k)` sent every `send_period`, the force
    /// saturated at `force_limit` \[N\], started at `t0`.
    pub fn new(
        params: HapticParams,
        q0: Vector3<f64>,
        watchdog: WatchdogParams,
        send_period: Nanos,
        force_limit: f64,
        t0: Nanos,
    ) -> Result<Self, teleop_control::ParamError> {
        Ok(Self {
            law: HapticMaster::new(params, q0)?,
            sessions: SessionLedger::new(),
            marks: SessionMarks::new(),
            watchdog: LinkWatchdog::new(watchdog, t0.secs())?,
            timer: SendTimer::new(send_period.0)?.with_phase(t0.0),
            force_limit,
            tau: Vector3::zeros(),
            stepped: false,
            counts: MasterCounts::default(),
        })
    }

    /// One tick at `now`: the receptions through PSPM, the law, the sends
    /// due. A reading that is `None` (read error) or not
    /// [`usable`](HapticSample::usable) gives zero force and ignores the
    /// packets. A stretch in which the device pushed nothing is booked as
    /// such ([`HapticMaster::release`]) from where the reading says it
    /// began; a device that reports its actuator's work has each period
    /// booked from that work ([`HapticMaster::measured_work`]), whatever
    /// force it really applied; a device that says neither leaves the
    /// books assuming the last force held. Allocation-free.
    pub fn tick(&mut self, now: Nanos, inputs: &MasterInputs) -> MasterOutputs {
        let t = now.secs();
        let mut reading_t = Nanos::ZERO;
        let mut q = Vector3::zeros();
        let mut sends = 0;
        let mut send = QPacket::default();
        let mut echo = None;
        match &inputs.reading {
            Some(r) if r.usable() => {
                reading_t = r.t;
                q = r.position;
                if let Some(x) = r.released_at
                    && self.stepped
                {
                    self.counts.releases += 1;
                    if r.actuator_work.is_none() {
                        self.law.release(&x);
                    }
                }
                self.stepped = true;
                echo = self.receive(now, &q, inputs.feedback.as_slice());
                if let Some(w) = r.actuator_work {
                    self.law.measured_work(&q, w);
                }
                let out = self.law.step(inputs.dt.secs(), &q, &r.velocity);
                self.tau = saturate(&out.force, self.force_limit);
                if !out.valid {
                    self.counts.bad_readings += 1;
                }
                self.watchdog.update(t);
                sends = self.timer.due(now, MAX_SENDS);
                send = QPacket {
                    q,
                    origin_t: r.t,
                    reengage: r.reengage,
                };
            }
            _ => {
                // Safe state: zero force; the set-position holds. Where the
                // device began to push nothing, its next reading says.
                self.counts.bad_readings += 1;
                self.tau = Vector3::zeros();
            }
        }
        let stats = self.law.stats();
        let books = MasterBooks {
            q,
            tau: self.tau,
            ybar: self.law.set_position(),
            energy: self.law.energy(),
            spring_energy: self.law.spring_energy(&q),
            pending_dissipation: self.law.pending_dissipation(),
            deficit: self.law.pspm().stats().deficit,
            accepted: stats.accepted,
            modulated: self.counts.modulated,
            rejected: self.counts.rejected,
            bad_readings: self.counts.bad_readings,
            reading_t,
            link_state: self.watchdog.state(),
        };
        MasterOutputs {
            tau: self.tau,
            sends,
            send,
            books,
            echo,
        }
    }

    /// The receptions through the session gate and PSPM; the index of the
    /// last one accepted.
    fn receive(&mut self, now: Nanos, q: &Vector3<f64>, packets: &[Feedback]) -> Option<usize> {
        let t = now.secs();
        let mut echo = None;
        for (i, p) in packets.iter().enumerate() {
            self.counts.received += 1;
            let opened = match self.sessions.admit(now, p.session) {
                Ok(Admission::Current) => false,
                Ok(a) => {
                    if matches!(a, Admission::Switched { .. }) {
                        self.law.new_session();
                        self.watchdog.peer_restarted(t);
                    }
                    if let Some(row) = self.sessions.current_row() {
                        self.marks.open(row, &self.law);
                    }
                    true
                }
                Err(_) => {
                    self.counts.rejected += 1;
                    continue;
                }
            };
            match self.law.receive(p.seq, &p.sample, q) {
                Ok(a) => {
                    self.counts.accepted += 1;
                    self.counts.modulated += u64::from(a.modulated);
                    self.sessions.accepted();
                    echo = Some(i);
                    // The master re-engages on any accepted feedback (it
                    // moves nothing: PSPM keeps it passive); the packet
                    // that opened a session is the one exception.
                    self.watchdog.packet(t, !opened);
                }
                Err(_) => {
                    self.counts.rejected += 1;
                    self.sessions.rejected();
                }
            }
        }
        echo
    }

    /// Zero force from now on (a stop).
    pub fn zero_force(&mut self) {
        self.tau = Vector3::zeros();
    }

    /// The force limit \[N\].
    pub fn force_limit(&self) -> f64 {
        self.force_limit
    }

    /// The law (for the report).
    pub fn law(&self) -> &HapticMaster {
        &self.law
    }

    /// The counts so far.
    pub fn counts(&self) -> MasterCounts {
        self.counts
    }

    /// The slave's sessions seen (switches, refusals, per-session counts).
    pub fn sessions(&self) -> &SessionLedger {
        &self.sessions
    }

    /// Each slave session's packets and PSPM energy, oldest first.
    pub fn session_energy(&self) -> [Option<SessionEnergy>; SESSION_ROWS] {
        self.marks.sessions(&self.sessions, &self.law)
    }

    /// The link watchdog (trips, state).
    pub fn watchdog(&self) -> &LinkWatchdog {
        &self.watchdog
    }
}

/// `f` radially saturated at `limit`.
fn saturate(f: &Vector3<f64>, limit: f64) -> Vector3<f64> {
    let n = f.norm();
    if n > limit { f * (limit / n) } else { *f }
}

#[cfg(test)]
mod tests {
    use super::*;
    use teleop_control::pspm::Rejection;

    const OLD: u64 = 0x0A;
    const NEW: u64 = 0x0B;
    const MS: Nanos = Nanos(1_000_000);

    fn reading(k: u64) -> HapticSample {
        let t = Nanos(k * MS.0).secs();
        let w = 2.0 * std::f64::consts::PI;
        HapticSample {
            t: Nanos(k * MS.0),
            position: Vector3::new(0.02 * (w * t).sin(), 0.01, 0.0),
            velocity: Vector3::new(0.02 * w * (w * t).cos(), 0.0, 0.0),
            reengage: false,
            released_at: None,
            actuator_work: None,
        }
    }

    /// The slave's feedback every 5 ms: the old slave (numbers from 1000)
    /// until 1 s, then a new slave (numbers from 1), and at 1.5 s a replay
    /// of the old slave's with a number above them all.
    fn feedback(k: u64) -> Option<Feedback> {
        if !k.is_multiple_of(5) {
            return None;
        }
        let y = Vector3::new(0.01 * (k as f64 * 1e-3).cos(), -0.005, 0.0);
        Some(match k {
            0..1000 => Feedback {
                session: OLD,
                seq: 1000 + k,
                sample: y,
            },
            1500 => Feedback {
                session: OLD,
                seq: 9000,
                sample: Vector3::new(0.05, 0.05, 0.05),
            },
            _ => Feedback {
                session: NEW,
                seq: k / 5,
                sample: y,
            },
        })
    }

    /// A restarted slave: its feedback is taken by PSPM from its first
    /// packet, the switch is one watchdog trip, the replay of the old
    /// session is refused, `E(k)` runs on across the switch, and the
    /// per-session books balance against the energy jumps the PSPM itself
    /// reported for each reception (a law stepped beside the core). Fails
    /// if the switch does not reset PSPM's gate (the new slave is refused
    /// until its numbers pass 1995) or the session's books are mis-cut.
    #[test]
    fn a_new_slave_session_is_taken_at_once_and_accounted_apart() {
        let params = HapticParams::default();
        let mut core = Master::new(
            params,
            Vector3::zeros(),
            WatchdogParams::default(),
            Nanos(5 * MS.0),
            7.9,
            Nanos::ZERO,
        )
        .unwrap();
        let mut twin = HapticMaster::new(params, Vector3::zeros()).unwrap();
        let mut paid = [0.0f64; 2];
        let mut energy_before_switch = f64::NAN;
        for k in 1..=2000u64 {
            let r = reading(k);
            let packets: Received<Feedback, MAX_FEEDBACK> = feedback(k).into_iter().collect();
            if k == 1000 {
                energy_before_switch = core.law().energy();
                twin.new_session();
            }
            for p in packets.as_slice() {
                if p.session == OLD && k >= 1000 {
                    continue; // the replay: refused by the session gate
                }
                let a = twin.receive(p.seq, &p.sample, &r.position).unwrap();
                paid[usize::from(p.session == NEW)] += a.energy_jump;
            }
            twin.step(MS.secs(), &r.position, &r.velocity);
            let inputs = MasterInputs {
                dt: MS,
                reading: Some(r),
                feedback: packets,
            };
            core.tick(r.t, &inputs);
            if k == 1000 {
                assert_eq!(core.law().energy(), twin.energy(), "the same law");
                assert_eq!(core.counts().rejected, 0, "the new slave's first packet");
            }
        }
        let c = core.counts();
        assert_eq!(c.received, 400);
        assert_eq!((c.accepted, c.rejected), (399, 1), "{c:?}");
        assert_eq!(core.watchdog().trips(), 1);
        assert_eq!(core.law().energy(), twin.energy());
        let l = core.sessions();
        assert_eq!(
            (l.sessions(), l.gate().switches(), l.gate().refused()),
            (2, 1, 1)
        );
        let books = core.session_energy();
        let (a, b) = (books[0].unwrap(), books[1].unwrap());
        assert!(books[2].is_none());
        assert_eq!((a.session.id, b.session.id), (OLD, NEW));
        assert_eq!((a.session.accepted, b.session.accepted), (199, 200));
        assert_eq!(b.session.before_first_accept, 0);
        // E(k) runs on: the new session starts where the old one ended.
        assert_eq!(a.end, b.start);
        assert!((b.start.energy - energy_before_switch).abs() < 1e-9);
        for (s, want) in [(a, paid[0]), (b, paid[1])] {
            assert!(
                (s.paid() - want).abs() < 1e-12,
                "session {:#x}: books {} vs jumps {want}",
                s.session.id,
                s.paid()
            );
        }
        // What the twin refuses without the switch: the new slave's
        // numbers are below the old slave's.
        let mut stale = HapticMaster::new(params, Vector3::zeros()).unwrap();
        let q = Vector3::zeros();
        stale.receive(1995, &Vector3::zeros(), &q).unwrap();
        assert_eq!(
            stale.receive(200, &Vector3::zeros(), &q),
            Err(Rejection::OutOfOrder)
        );
    }
}
