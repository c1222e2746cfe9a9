//! The master loop's tick as a pure function of its state and inputs
//! (Drake style): [`MasterCore::tick`] takes the clock, the device reading
//! and the feedback packets, and returns the force, the `q(k)` sends and
//! the `master/state` sample. [`MasterLoop`](super::master::MasterLoop)
//! calls it with what its device and link gave; `teleop replay` calls it
//! with what a recording holds, so both run the very same code.

use nalgebra::Vector3;
use teleop_control::master::{HapticMaster, HapticParams};
use teleop_control::watchdog::{LinkWatchdog, WatchdogParams};
use teleop_drivers::traits::HapticReading;
use teleop_sim::channel::SendTimer;
use teleop_sim::scenario::uav::teleop::link_state_code;
use teleop_topics::{MasterState, UpSample, all_finite, flags};

use super::{arr, nanos, v3};

/// A feedback packet as the law uses it: its number and sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Feedback {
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
    /// Refused by PSPM's gate (stale, duplicate).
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
}

/// The master's law, watchdog and send timer, stepped by [`tick`](Self::tick).
pub struct MasterCore {
    law: HapticMaster,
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
                self.receive(t, &q, packets);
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
        }
    }

    fn receive(&mut self, t: f64, q: &Vector3<f64>, packets: &[Feedback]) {
        for p in packets {
            self.counts.received += 1;
            match self.law.receive(p.seq, &v3(&p.sample), q) {
                Ok(a) => {
                    self.counts.accepted += 1;
                    self.counts.modulated += u64::from(a.modulated);
                    self.watchdog.packet(t, true);
                }
                Err(_) => self.counts.rejected += 1,
            }
        }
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
}

/// `f` radially saturated at `limit`.
fn saturate(f: &Vector3<f64>, limit: f64) -> Vector3<f64> {
    let n = f.norm();
    if n > limit { f * (limit / n) } else { *f }
}
