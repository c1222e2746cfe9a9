//! The master side's haptic servo (1 kHz, §5.2): device reading, feedback
//! receptions through PSPM, the law (4.36)-(4.38), force out, `q(k)`
//! packets to the slave: receptions first, then the law, so the force
//! held over the coming period uses the set-position PSPM has just paid
//! for.
//!
//! The tick's logic is [`Master`] (`teleop_roles`, run by the simulator
//! too); this loop does the I/O around it, converting the device reading
//! and the packets to the core's inputs and its outputs to topic samples
//! and publishes the tick's frame on `core/haptic_master` so a recording
//! can replay it through a fresh core (`teleop replay`), and its inputs on
//! `master/inputs` for viewing. Each `q(k)` packet carries this process's
//! session and the echo of the newest feedback PSPM accepted.

use teleop_control::master::HapticMaster;
use teleop_drivers::ErrorCounts;
use teleop_drivers::traits::{HapticDevice, HapticReading};
use teleop_link::wire::flags;
use teleop_roles::Nanos;
use teleop_roles::session::{SESSION_ROWS, SessionEnergy, SessionLedger};
use teleop_roles::uav::master::{
    Feedback, HapticSample, MAX_FEEDBACK, Master, MasterBooks, QPacket,
};
use teleop_sim::scenario::uav::teleop::link_state_code;
use teleop_topics::{MASTER_MAX_PACKETS, MasterInputs, MasterState, Publisher, UpSample};

use super::core_frames::CoreFrames;
use super::late_write::LateWrites;
use super::{arr, v3};
use crate::link::{EchoSource, LinkReceiver, Received, ReceiverCounts};

const _: () = assert!(MASTER_MAX_PACKETS == MAX_FEEDBACK);

/// A device reading as the core reads it (button 0 asks to re-engage).
pub fn haptic_sample(r: &HapticReading) -> HapticSample {
    HapticSample {
        t: Nanos::from_secs(r.t),
        position: r.position,
        velocity: r.velocity,
        reengage: r.buttons & 1 != 0,
        released_at: r.released_at,
        actuator_work: r.actuator_work,
    }
}

/// A received feedback packet as the core reads it.
pub fn feedback(session: u64, seq: u64, sample: &[f64; 3]) -> Feedback {
    Feedback {
        session,
        seq,
        sample: v3(sample),
    }
}

/// The core's books as the `master/state` sample (header left to the
/// publisher).
pub fn master_state(b: &MasterBooks) -> MasterState {
    MasterState {
        q: arr(&b.q),
        tau: arr(&b.tau),
        ybar: arr(&b.ybar),
        energy: b.energy,
        spring_energy: b.spring_energy,
        pending_dissipation: b.pending_dissipation,
        deficit: b.deficit,
        accepted: b.accepted,
        modulated: b.modulated,
        rejected: b.rejected,
        bad_readings: b.bad_readings,
        reading_t_ns: b.reading_t.0,
        link_state: link_state_code(b.link_state) as u32,
        ..Default::default()
    }
}

/// A `q(k)` packet of the core as the `master/to_slave` sample (header
/// and link echo left to the publisher).
pub fn up_sample(p: &QPacket) -> UpSample {
    UpSample {
        q: arr(&p.q),
        origin_t_ns: p.origin_t.0,
        flags: if p.reengage { flags::REENGAGE } else { 0 },
        ..Default::default()
    }
}

/// What the master counted: its core's counts (the feedback packets the
/// link delivered and the decoder passed; the frames the decoder refused
/// are in [`ReceiverCounts`]), the writes and the sends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct MasterCounts {
    /// The core's counts (readings, receptions, releases).
    pub core: teleop_roles::uav::master::MasterCounts,
    /// Device readings that failed, by kind (each one a tick of zero
    /// force).
    pub read_errors: ErrorCounts,
    /// Force writes the device refused.
    pub write_errors: u64,
    /// `q(k)` packets sent.
    pub sent: u64,
    /// Force writes made late by `[faults] late_write`.
    pub late_writes: u64,
}

/// The publishers of the master loop.
pub struct MasterOutputs {
    /// `q(k)` packets (`master/to_slave`).
    pub up: Publisher<UpSample>,
    /// The state after each tick (`master/state`).
    pub state: Publisher<MasterState>,
    /// The inputs of each tick (`master/inputs`, for viewing).
    pub inputs: Publisher<MasterInputs>,
    /// Each tick's core inputs and outputs (`core/haptic_master`).
    pub frames: CoreFrames<Master>,
}

/// The master loop over a haptic device `D`.
pub struct MasterLoop<D: HapticDevice> {
    device: D,
    core: Master,
    down: LinkReceiver,
    out: MasterOutputs,
    t0: f64,
    session: u64,
    echo: EchoSource,
    received: [Option<Received>; MASTER_MAX_PACKETS],
    read_errors: ErrorCounts,
    write_errors: u64,
    sent: u64,
    late_writes: Option<LateWrites>,
}

impl<D: HapticDevice> MasterLoop<D> {
    /// The loop around `core` (built by
    /// [`master_core`](teleop_sim::scenario::uav::teleop::master_core), as
    /// the simulator's and replay's, started at `t0`), an active `device`,
    /// the feedback link `down`, and its publishers, its packets sent in
    /// this process's `session`.
    pub fn new(
        core: Master,
        device: D,
        down: LinkReceiver,
        out: MasterOutputs,
        t0: f64,
        session: u64,
    ) -> Self {
        Self {
            core,
            device,
            down,
            out,
            t0,
            session,
            echo: EchoSource::new(),
            received: [None; MASTER_MAX_PACKETS],
            read_errors: ErrorCounts::default(),
            write_errors: 0,
            sent: 0,
            late_writes: None,
        }
    }

    /// Fault injection (`[faults] late_write`): some ticks' force writes
    /// come late.
    pub fn with_late_writes(mut self, late: Option<LateWrites>) -> Self {
        self.late_writes = late;
        self
    }

    /// One servo tick at `t` (seconds of `CLOCK_MONOTONIC`) after `dt`
    /// seconds since the last one.
    pub fn tick(&mut self, t: f64, dt: f64) {
        let reading = match self.device.read(t, dt) {
            Ok(r) => Some(r),
            Err(e) => {
                self.read_errors.add(&e);
                None
            }
        };
        let now = Nanos::from_secs(t);
        let mut core_in = teleop_roles::uav::MasterInputs {
            dt: Nanos::from_secs(dt),
            reading: reading.as_ref().map(haptic_sample),
            ..Default::default()
        };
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
            if let Some(w) = r.actuator_work {
                inputs.actuator_work_reported = 1;
                inputs.actuator_work = w;
            }
            // Packets are taken only when the law will use them (as
            // before the core existed); more than the slots wait a tick.
            if core_in.reading.is_some_and(|s| s.usable()) {
                while n < MASTER_MAX_PACKETS {
                    let Some(r) = self.down.receive() else { break };
                    self.received[n] = Some(r);
                    let p = r.packet;
                    core_in.feedback.push(feedback(p.session, p.seq, &p.sample));
                    inputs.packet_session[n] = p.session;
                    inputs.packet_seq[n] = p.seq;
                    inputs.packet_sample[n] = p.sample;
                    n += 1;
                }
            }
        }
        inputs.n_packets = n as u32;
        let _ = self.out.inputs.publish(now.0, inputs);
        let out = self.core.tick(now, &core_in);
        // The force goes out first: the device holds the previous one
        // until it does, and the books charge what it really applied.
        if let Some(l) = &mut self.late_writes {
            l.before_write(t);
        }
        if self.device.write(t, dt, &out.tau).is_err() {
            self.write_errors += 1;
        }
        self.out.frames.publish(now, &core_in, &out);
        if let Some(r) = out.echo.and_then(|i| self.received[i]) {
            self.echo.accepted(&r.packet, r.received_ns);
        }
        let send = UpSample {
            link: self.echo.link(self.session, now.0),
            ..up_sample(&out.send)
        };
        for _ in 0..out.sends {
            if self.out.up.publish(now.0, send).is_ok() {
                self.sent += 1;
            }
        }
        let _ = self.out.state.publish(now.0, master_state(&out.books));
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
        MasterCounts {
            core: self.core.counts(),
            read_errors: self.read_errors,
            write_errors: self.write_errors,
            sent: self.sent,
            late_writes: self.late_writes.map_or(0, |l| l.count()),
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
