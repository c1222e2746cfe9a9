//! The master loop's tick as a pure function of its state and inputs
//! (Drake style): [`MasterCore::tick`] takes the clock, the device reading
//! and the feedback packets, and returns the force, the `q(k)` sends and
//! the `master/state` sample. [`MasterLoop`](super::master::MasterLoop)
//! calls it with what its device and link gave; `teleop replay` calls it
//! with what a recording holds, so both run the very same code.
//!
//! A feedback packet of a new slave session (the slave restarted) resets
//! PSPM's sequence gate ([`HapticMaster::new_session`]; `E(k)`, `ȳ(k)`
//! carry over) and counts as a link loss on the master's watchdog; the new
//! slave's feedback is used at once (Th. 4.2 i holds for any `y(k)`); a
//! packet of a retired session is refused.

use nalgebra::Vector3;
use teleop_control::master::{HapticMaster, HapticParams};
use teleop_control::watchdog::{LinkWatchdog, WatchdogParams};
use teleop_drivers::traits::HapticReading;
use teleop_link::Admission;
use teleop_roles::SendTimer;
use teleop_sim::scenario::uav::teleop::link_state_code;
use teleop_topics::{MasterState, UpSample, all_finite, flags};

use super::session_energy::{SessionEnergy, SessionMarks};
use super::{arr, nanos, v3};
use crate::link::{SESSION_ROWS, SessionLedger};

/// A feedback packet as the law uses it: its number and sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Feedback {
    /// The slave's session (the session gate's).
    pub session: u64,
    /// Sequence number (PSPM's gate).
    pub seq: u64,
    /// The slave's position \[m\].
    pub sample: [f64; 3],
}

/// What the core counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CoreCounts {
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

/// What one tick produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MasterTick {
    /// Force to write to the device \[N\].
    pub tau: Vector3<f64>,
    /// How many `q(k)` packets to send this tick (each is `send`).
    pub sends: u64,
    /// The packet to send (header left to the publisher).
    pub send: UpSample,
    /// The state to publish (header left to the publisher).
    pub state: MasterState,
    /// The last of this tick's `packets` PSPM accepted (the one to echo
    /// back), if any.
    pub echo: Option<usize>,
}

/// The master's law, watchdog and send timer, stepped by [`tick`](Self::tick).
pub struct MasterCore {
    law: HapticMaster,
    sessions: SessionLedger,
    marks: SessionMarks,
    watchdog: LinkWatchdog,
    timer: SendTimer,
    force_limit: f64,
    tau: Vector3<f64>,
    /// The law has stepped at least once (its books have begun).
    stepped: bool,
    counts: CoreCounts,
}

impl MasterCore {
    /// The core with the law `params`, the link `watchdog`, `q(k)` sent
    /// every `send_period` seconds, the force saturated at `force_limit`,
    /// started at `t0` (seconds).
    pub fn new(
        params: HapticParams,
        watchdog: WatchdogParams,
        send_period: f64,
        force_limit: f64,
        t0: f64,
    ) -> Result<Self, teleop_control::ParamError> {
        Ok(Self {
            law: HapticMaster::new(params, Vector3::zeros())?,
            sessions: SessionLedger::new(),
            marks: SessionMarks::new(),
            watchdog: LinkWatchdog::new(watchdog, t0)?,
            timer: SendTimer::from_secs(send_period)?.with_phase(nanos(t0)),
            force_limit,
            tau: Vector3::zeros(),
            stepped: false,
            counts: CoreCounts::default(),
        })
    }

    /// True if the law can use `reading` (finite position and velocity);
    /// the loop takes feedback packets from the link only then.
    pub fn usable(reading: &HapticReading) -> bool {
        all_finite(reading.position.as_slice()) && all_finite(reading.velocity.as_slice())
    }

    /// One tick at `t` after `dt` seconds: the receptions `packets`
    /// through PSPM, the law, the sends due. A `reading` that is `None`
    /// (read error) or not [`usable`](Self::usable) gives zero force and
    /// ignores `packets`. A stretch in which the device pushed nothing is
    /// booked as such ([`HapticMaster::release`]) from where the reading
    /// says it began (`released_at`: the amplifier let go of a stale
    /// force, or applied this loop's safe zero); a device that does not
    /// say leaves the books assuming the last force held. Allocation-free.
    pub fn tick(
        &mut self,
        t: f64,
        dt: f64,
        reading: Option<&HapticReading>,
        packets: &[Feedback],
    ) -> MasterTick {
        let mut reading_t_ns = 0;
        let mut q = Vector3::zeros();
        let mut sends = 0;
        let mut send = UpSample::default();
        let mut echo = None;
        match reading {
            Some(r) if Self::usable(r) => {
                reading_t_ns = nanos(r.t);
                q = r.position;
                if let Some(x) = r.released_at
                    && self.stepped
                {
                    self.counts.releases += 1;
                    self.law.release(&x);
                }
                self.stepped = true;
                echo = self.receive(t, &q, packets);
                let out = self.law.step(dt, &q, &r.velocity);
                self.tau = saturate(&out.force, self.force_limit);
                if !out.valid {
                    self.counts.bad_readings += 1;
                }
                self.watchdog.update(t);
                sends = super::due_sends(&mut self.timer, t, 4);
                send = UpSample {
                    q: arr(&q),
                    origin_t_ns: reading_t_ns,
                    flags: if r.buttons & 1 != 0 {
                        flags::REENGAGE
                    } else {
                        0
                    },
                    ..Default::default()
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
        let ybar = self.law.set_position();
        let state = MasterState {
            q: arr(&q),
            tau: arr(&self.tau),
            ybar: arr(&ybar),
            energy: self.law.energy(),
            spring_energy: self.law.spring_energy(&q),
            pending_dissipation: self.law.pending_dissipation(),
            deficit: self.law.pspm().stats().deficit,
            accepted: stats.accepted,
            modulated: self.counts.modulated,
            rejected: self.counts.rejected,
            bad_readings: self.counts.bad_readings,
            reading_t_ns,
            link_state: link_state_code(self.watchdog.state()) as u32,
            ..Default::default()
        };
        MasterTick {
            tau: self.tau,
            sends,
            send,
            state,
            echo,
        }
    }

    /// The receptions through the session gate and PSPM; the index of the
    /// last one accepted.
    fn receive(&mut self, t: f64, q: &Vector3<f64>, packets: &[Feedback]) -> Option<usize> {
        let mut echo = None;
        for (i, p) in packets.iter().enumerate() {
            self.counts.received += 1;
            let opened = match self.sessions.admit(t, p.session) {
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
            match self.law.receive(p.seq, &v3(&p.sample), q) {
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
    pub fn counts(&self) -> CoreCounts {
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

    fn reading(t: f64) -> HapticReading {
        let w = 2.0 * std::f64::consts::PI;
        HapticReading {
            t,
            position: Vector3::new(0.02 * (w * t).sin(), 0.01, 0.0),
            velocity: Vector3::new(0.02 * w * (w * t).cos(), 0.0, 0.0),
            buttons: 0,
            released_at: None,
        }
    }

    /// The slave's feedback every 5 ms: the old slave (numbers from 1000)
    /// until 1 s, then a new slave (numbers from 1), and at 1.5 s a replay
    /// of the old slave's with a number above them all.
    fn feedback(k: u64) -> Option<Feedback> {
        if !k.is_multiple_of(5) {
            return None;
        }
        let y = [0.01 * (k as f64 * 1e-3).cos(), -0.005, 0.0];
        Some(match k {
            0..1000 => Feedback {
                session: OLD,
                seq: 1000 + k,
                sample: y,
            },
            1500 => Feedback {
                session: OLD,
                seq: 9000,
                sample: [0.05, 0.05, 0.05],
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
        let mut core = MasterCore::new(params, WatchdogParams::default(), 0.005, 7.9, 0.0).unwrap();
        let mut twin = HapticMaster::new(params, Vector3::zeros()).unwrap();
        let mut paid = [0.0f64; 2];
        let mut energy_before_switch = f64::NAN;
        for k in 1..=2000u64 {
            let t = k as f64 * 1e-3;
            let r = reading(t);
            let packets: Vec<Feedback> = feedback(k).into_iter().collect();
            if k == 1000 {
                energy_before_switch = core.law().energy();
                twin.new_session();
            }
            for p in &packets {
                if p.session == OLD && k >= 1000 {
                    continue; // the replay: refused by the session gate
                }
                let a = twin.receive(p.seq, &v3(&p.sample), &r.position).unwrap();
                paid[usize::from(p.session == NEW)] += a.energy_jump;
            }
            twin.step(1e-3, &r.position, &r.velocity);
            core.tick(t, 1e-3, Some(&r), &packets);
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
