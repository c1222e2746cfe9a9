//! The master side's haptic servo (1 kHz, §5.2): device reading, feedback
//! receptions through PSPM, the law (4.36)-(4.38), force out, `q(k)`
//! packets to the slave. The same order as the simulator's master tick:
//! receptions first, then the law, so the force held over the coming
//! period uses the set-position PSPM has just paid for.
//!
//! The tick's logic is [`MasterCore`]; this loop does the I/O around it
//! and publishes the tick's inputs on `master/inputs` so a recording can
//! replay it (`teleop replay`). Each `q(k)` packet carries this process's
//! session and the echo of the newest feedback PSPM accepted.

use teleop_control::master::{HapticMaster, HapticParams};
use teleop_control::watchdog::WatchdogParams;
use teleop_drivers::traits::HapticDevice;
use teleop_topics::{MASTER_MAX_PACKETS, MasterInputs, MasterState, Publisher, UpSample};

use super::session_energy::SessionEnergy;

use super::master_core::{Feedback, MasterCore};
use super::{arr, nanos};
use crate::link::{
    EchoSource, LinkReceiver, Received, ReceiverCounts, SESSION_ROWS, SessionLedger,
};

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
    /// Readings saying the device's amplifier had let go of the last
    /// force (booked as zero force from where it did).
    pub releases: u64,
}

/// The publishers of the master loop.
pub struct MasterOutputs {
    /// `q(k)` packets (`master/to_slave`).
    pub up: Publisher<UpSample>,
    /// The state after each tick (`master/state`).
    pub state: Publisher<MasterState>,
    /// The inputs of each tick (`master/inputs`).
    pub inputs: Publisher<MasterInputs>,
}

/// The master loop over a haptic device `D`.
pub struct MasterLoop<D: HapticDevice> {
    device: D,
    core: MasterCore,
    down: LinkReceiver,
    out: MasterOutputs,
    t0: f64,
    session: u64,
    echo: EchoSource,
    packets: [Feedback; MASTER_MAX_PACKETS],
    received: [Option<Received>; MASTER_MAX_PACKETS],
    write_errors: u64,
    sent: u64,
}

impl<D: HapticDevice> MasterLoop<D> {
    /// The loop with the law `params`, an active `device`, the feedback
    /// link `down`, and its publishers, its packets sent in this process's
    /// `session`. The force is saturated at the smaller of the law's and
    /// the device's limit.
    #[allow(clippy::too_many_arguments)] // the loop's wiring, named once
    pub fn new(
        params: HapticParams,
        watchdog: WatchdogParams,
        send_period: f64,
        device: D,
        down: LinkReceiver,
        out: MasterOutputs,
        t0: f64,
        session: u64,
    ) -> Result<Self, teleop_control::ParamError> {
        let force_limit = params.force_limit.min(device.limits().max_force);
        Ok(Self {
            core: MasterCore::new(params, watchdog, send_period, force_limit, t0)?,
            device,
            down,
            out,
            t0,
            session,
            echo: EchoSource::new(),
            packets: [Feedback::default(); MASTER_MAX_PACKETS],
            received: [None; MASTER_MAX_PACKETS],
            write_errors: 0,
            sent: 0,
        })
    }

    /// One servo tick at `t` (seconds of `CLOCK_MONOTONIC`) after `dt`
    /// seconds since the last one.
    pub fn tick(&mut self, t: f64, dt: f64) {
        let reading = self.device.read(t, dt).ok();
        let mut inputs = MasterInputs {
            t,
            dt,
            t0: self.t0,
            force_limit: self.core.force_limit(),
            ..Default::default()
        };
        let mut n = 0;
        if let Some(r) = &reading {
            inputs.reading_ok = 1;
            inputs.reading_t = r.t;
            inputs.position = arr(&r.position);
            inputs.velocity = arr(&r.velocity);
            inputs.buttons = r.buttons;
            if let Some(x) = r.released_at {
                inputs.released = 1;
                inputs.released_position = arr(&x);
            }
            // Packets are taken only when the law will use them (as
            // before the core existed); more than the slots wait a tick.
            if MasterCore::usable(r) {
                while n < MASTER_MAX_PACKETS {
                    let Some(r) = self.down.receive() else { break };
                    self.received[n] = Some(r);
                    let p = r.packet;
                    self.packets[n] = Feedback {
                        session: p.session,
                        seq: p.seq,
                        sample: p.sample,
                    };
                    inputs.packet_session[n] = p.session;
                    inputs.packet_seq[n] = p.seq;
                    inputs.packet_sample[n] = p.sample;
                    n += 1;
                }
            }
        }
        inputs.n_packets = n as u32;
        let _ = self.out.inputs.publish(nanos(t), inputs);
        let out = self.core.tick(t, dt, reading.as_ref(), &self.packets[..n]);
        if let Some(r) = out.echo.and_then(|i| self.received[i]) {
            self.echo.accepted(&r.packet, r.received_ns);
        }
        let send = UpSample {
            link: self.echo.link(self.session, nanos(t)),
            ..out.send
        };
        for _ in 0..out.sends {
            if self.out.up.publish(nanos(t), send).is_ok() {
                self.sent += 1;
            }
        }
        if self.device.write(t, dt, &out.tau).is_err() {
            self.write_errors += 1;
        }
        let _ = self.out.state.publish(nanos(t), out.state);
    }

    /// Zero force and the device deactivated (the end of a run, or a stop).
    pub fn safe_stop(&mut self, t: f64) {
        self.core.zero_force();
        let _ = self.device.write(t, 0.0, &nalgebra::Vector3::zeros());
        let _ = self.device.deactivate();
    }

    /// The law (for the report).
    pub fn law(&self) -> &HapticMaster {
        self.core.law()
    }

    /// The counts so far.
    pub fn counts(&self) -> MasterCounts {
        let c = self.core.counts();
        MasterCounts {
            bad_readings: c.bad_readings,
            write_errors: self.write_errors,
            received: c.received,
            accepted: c.accepted,
            modulated: c.modulated,
            rejected: c.rejected,
            sent: self.sent,
            releases: c.releases,
        }
    }

    /// The feedback link's counts (frames, decoder refusals by reason,
    /// round trips).
    pub fn link(&self) -> ReceiverCounts {
        self.down.counts()
    }

    /// This process's session (its `q(k)` packets').
    pub fn session(&self) -> u64 {
        self.session
    }

    /// The slave's sessions seen.
    pub fn sessions(&self) -> &SessionLedger {
        self.core.sessions()
    }

    /// Each slave session's packets and PSPM energy.
    pub fn session_energy(&self) -> [Option<SessionEnergy>; SESSION_ROWS] {
        self.core.session_energy()
    }

    /// Link-watchdog trips (silences and session switches).
    pub fn watchdog_trips(&self) -> u64 {
        self.core.watchdog().trips()
    }
}
