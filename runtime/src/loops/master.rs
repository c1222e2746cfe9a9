//! The master side's haptic servo (1 kHz, §5.2): device reading, feedback
//! receptions through PSPM, the law (4.36)-(4.38), force out, `q(k)`
//! packets to the slave. The same order as the simulator's master tick:
//! receptions first, then the law, so the force held over the coming
//! period uses the set-position PSPM has just paid for.

use nalgebra::Vector3;
use teleop_control::master::{HapticMaster, HapticParams};
use teleop_control::watchdog::{LinkWatchdog, WatchdogParams};
use teleop_drivers::traits::HapticDevice;
use teleop_sim::channel::SendTimer;
use teleop_sim::scenario::uav::teleop::link_state_code;
use teleop_topics::{MasterState, Publisher, UpSample, all_finite, flags};

use super::{arr, nanos, v3};
use crate::link::{LinkReceiver, ReceiverCounts};

/// What the master counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct MasterCounts {
    /// Device readings refused (error or non-finite): zero force that tick.
    pub bad_readings: u64,
    /// Force writes the device refused.
    pub write_errors: u64,
    /// Feedback packets delivered by the link and decoded (the frames
    /// the decoder refused are in [`ReceiverCounts`]).
    pub received: u64,
    /// Accepted by PSPM's sequence gate.
    pub accepted: u64,
    /// Of those, modulated by PSPM.
    pub modulated: u64,
    /// Refused by PSPM's gate (stale, duplicate).
    pub rejected: u64,
    /// `q(k)` packets sent.
    pub sent: u64,
}

/// The master loop over a haptic device `D`.
pub struct MasterLoop<D: HapticDevice> {
    device: D,
    law: HapticMaster,
    watchdog: LinkWatchdog,
    timer: SendTimer,
    down: LinkReceiver,
    up_out: Publisher<UpSample>,
    state_out: Publisher<MasterState>,
    force_limit: f64,
    tau: Vector3<f64>,
    counts: MasterCounts,
}

impl<D: HapticDevice> MasterLoop<D> {
    /// The loop with the law `params`, an active `device`, the feedback
    /// link `down`, and the publishers of `q(k)` and of its state. The
    /// force is saturated at the smaller of the law's and the device's
    /// limit.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        params: HapticParams,
        watchdog: WatchdogParams,
        send_period: f64,
        device: D,
        down: LinkReceiver,
        up_out: Publisher<UpSample>,
        state_out: Publisher<MasterState>,
        t0: f64,
    ) -> Result<Self, teleop_control::ParamError> {
        let force_limit = params.force_limit.min(device.limits().max_force);
        Ok(Self {
            law: HapticMaster::new(params, Vector3::zeros())?,
            watchdog: LinkWatchdog::new(watchdog, t0)?,
            timer: SendTimer::from_secs(send_period)?.with_phase(nanos(t0)),
            device,
            down,
            up_out,
            state_out,
            force_limit,
            tau: Vector3::zeros(),
            counts: MasterCounts::default(),
        })
    }

    /// One servo tick at `t` (seconds of `CLOCK_MONOTONIC`) after `dt`
    /// seconds since the last one.
    pub fn tick(&mut self, t: f64, dt: f64) {
        let mut reading_t_ns = 0;
        let mut q = Vector3::zeros();
        match self.device.read(t, dt) {
            Ok(r) if all_finite(r.position.as_slice()) && all_finite(r.velocity.as_slice()) => {
                reading_t_ns = nanos(r.t);
                q = r.position;
                self.receive(t, &q);
                let out = self.law.step(dt, &q, &r.velocity);
                self.tau = saturate(&out.force, self.force_limit);
                if !out.valid {
                    self.counts.bad_readings += 1;
                }
                self.watchdog.update(t);
                self.send(t, &q, r.buttons, reading_t_ns);
            }
            _ => {
                // Safe state: zero force; the set-position holds.
                self.counts.bad_readings += 1;
                self.tau = Vector3::zeros();
            }
        }
        if self.device.write(t, dt, &self.tau).is_err() {
            self.counts.write_errors += 1;
        }
        let stats = self.law.stats();
        let ybar = self.law.set_position();
        let _ = self.state_out.publish(
            nanos(t),
            MasterState {
                q: arr(&q),
                tau: arr(&self.tau),
                ybar: arr(&ybar),
                energy: self.law.energy(),
                spring_energy: self.law.spring_energy(&q),
                accepted: stats.accepted,
                modulated: self.counts.modulated,
                rejected: self.counts.rejected,
                bad_readings: self.counts.bad_readings,
                reading_t_ns,
                link_state: link_state_code(self.watchdog.state()) as u32,
                ..Default::default()
            },
        );
    }

    fn receive(&mut self, t: f64, q: &Vector3<f64>) {
        while let Some(p) = self.down.receive() {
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

    fn send(&mut self, t: f64, q: &Vector3<f64>, buttons: u32, origin_t_ns: u64) {
        for _ in 0..super::due_sends(&mut self.timer, t, 4) {
            let flags = if buttons & 1 != 0 { flags::REENGAGE } else { 0 };
            if self
                .up_out
                .publish(
                    nanos(t),
                    UpSample {
                        q: arr(q),
                        origin_t_ns,
                        flags,
                        ..Default::default()
                    },
                )
                .is_ok()
            {
                self.counts.sent += 1;
            }
        }
    }

    /// Zero force and the device deactivated (the end of a run, or a stop).
    pub fn safe_stop(&mut self, t: f64) {
        self.tau = Vector3::zeros();
        let _ = self.device.write(t, 0.0, &self.tau);
        let _ = self.device.deactivate();
    }

    /// The law (for the report).
    pub fn law(&self) -> &HapticMaster {
        &self.law
    }

    /// The counts so far.
    pub fn counts(&self) -> MasterCounts {
        self.counts
    }

    /// The feedback link's counts (frames, decoder refusals by reason).
    pub fn link(&self) -> ReceiverCounts {
        self.down.counts()
    }
}

/// `f` radially saturated at `limit`.
fn saturate(f: &Vector3<f64>, limit: f64) -> Vector3<f64> {
    let n = f.norm();
    if n > limit { f * (limit / n) } else { *f }
}
