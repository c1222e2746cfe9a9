//! The slave's virtual environment (100 Hz, §5.2): `q(k)` receptions
//! through the sequence gate, the link watchdog (hold, land, deliberate
//! re-engage), the virtual point (4.25)-(4.28), the feedback `y` (4.35)
//! to the master, and the desired trajectory for the flight loop.
//!
//! The tick's logic is [`VirtualEnvironment`] (`teleop_roles`, run by the
//! simulator too); this loop does the I/O around it, converting the
//! samples to the core's inputs and its outputs to samples, and
//! publishes the tick's inputs on `vp/inputs` so a recording can replay
//! it (`teleop replay`). Each feedback packet carries this process's
//! session and the echo of the newest `q(k)` the core accepted.

use teleop_control::watchdog::LinkWatchdog;
use teleop_link::wire::flags;
use teleop_roles::Nanos;
use teleop_roles::session::SessionLedger;
use teleop_roles::uav::virtual_environment::{MAX_UP, UavEstimate, UpPacket, VeState};
use teleop_roles::uav::{VeInputs, VirtualEnvironment};
use teleop_sim::scenario::uav::teleop::link_state_code;
use teleop_topics::{
    DownSample, Publisher, Subscriber, UavEstimateSample, VP_MAX_PACKETS, VpInputs, VpState,
};

use super::core_frames::CoreFrames;
use super::{arr, v3};
use crate::link::{EchoSource, LinkReceiver, Received, ReceiverCounts};

const _: () = assert!(VP_MAX_PACKETS == MAX_UP);

/// A `uav/estimate` sample as the core reads it.
pub fn uav_estimate(e: &UavEstimateSample) -> UavEstimate {
    UavEstimate {
        t: Nanos(e.header.t_ns),
        position: v3(&e.position),
        velocity: v3(&e.velocity),
        valid: e.valid != 0,
    }
}

/// A received `q(k)` packet as the core reads it (the decoder has checked
/// the sample is finite).
pub fn up_packet(session: u64, seq: u64, origin_t_ns: u64, sample: &[f64; 3], f: u32) -> UpPacket {
    UpPacket {
        session,
        seq,
        origin_t: Nanos(origin_t_ns),
        sample: v3(sample),
        reengage: f & flags::REENGAGE != 0,
    }
}

/// The core's state as the `vp/state` sample (header left to the
/// publisher).
pub fn vp_state(s: &VeState) -> VpState {
    let d = &s.desired;
    VpState {
        x: arr(&d.x),
        v: arr(&d.v),
        a: arr(&d.a),
        j: arr(&d.j),
        p: arr(&s.p),
        p_dot: arr(&s.p_dot),
        gradient: arr(&s.gradient),
        feedback: arr(&s.feedback),
        link_state: link_state_code(s.link_state) as u32,
        landed: u32::from(s.landed),
        placed: u32::from(s.placed),
        up_received: s.up_received,
        up_accepted: s.up_accepted,
        up_rejected: s.up_rejected,
        bad_inputs: s.bad_inputs,
        origin_t_ns: s.origin_t.0,
        ..Default::default()
    }
}

/// What the virtual-environment loop counted: its core's counts and the
/// feedback packets sent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct VpCounts {
    /// The core's counts (receptions, refusals, bad estimates).
    pub core: teleop_roles::uav::virtual_environment::VeCounts,
    /// Feedback packets sent.
    pub sent: u64,
}

/// The wiring of a [`VpLoop`].
pub struct VpPorts {
    /// `q(k)` from the master, through the link.
    pub up: LinkReceiver,
    /// The flight loop's estimate.
    pub estimate_in: Subscriber<UavEstimateSample>,
    /// `y(k)` to the master.
    pub down_out: Publisher<DownSample>,
    /// The desired trajectory and the slave's state.
    pub state_out: Publisher<VpState>,
    /// The inputs of each tick (`vp/inputs`, for viewing).
    pub inputs_out: Publisher<VpInputs>,
    /// Each tick's core inputs and outputs (`core/virtual_environment`).
    pub frames: CoreFrames<VirtualEnvironment>,
}

/// The virtual-environment loop.
pub struct VpLoop {
    ports: VpPorts,
    core: VirtualEnvironment,
    t0: f64,
    start_held: bool,
    session: u64,
    echo: EchoSource,
    received: [Option<Received>; VP_MAX_PACKETS],
    sent: u64,
}

impl VpLoop {
    /// The loop around `core` (built by
    /// [`ve_core`](teleop_sim::scenario::uav::teleop::ve_core), as the
    /// simulator's and replay's) starting at `t0` (seconds of
    /// `CLOCK_MONOTONIC`), held at its start if `start_held`, its packets
    /// sent in this process's `session`.
    pub fn new(
        core: VirtualEnvironment,
        start_held: bool,
        ports: VpPorts,
        t0: f64,
        session: u64,
    ) -> Self {
        Self {
            core,
            ports,
            t0,
            start_held,
            session,
            echo: EchoSource::new(),
            received: [None; VP_MAX_PACKETS],
            sent: 0,
        }
    }

    /// One tick at `t` (seconds of `CLOCK_MONOTONIC`).
    pub fn tick(&mut self, t: f64) {
        let estimate = self.ports.estimate_in.latest().ok().flatten();
        let now = Nanos::from_secs(t);
        let mut core_in = VeInputs {
            estimate: estimate.as_ref().map(uav_estimate),
            ..Default::default()
        };
        let mut inputs = VpInputs {
            t,
            t0: self.t0,
            start_held: u32::from(self.start_held),
            ..Default::default()
        };
        if let Some(e) = &estimate {
            inputs.estimate_read = 1;
            inputs.estimate_t_ns = e.header.t_ns;
            inputs.estimate_position = e.position;
            inputs.estimate_velocity = e.velocity;
            inputs.estimate_valid = e.valid;
        }
        // More packets than the slots wait for the next tick.
        let mut n = 0;
        while n < VP_MAX_PACKETS {
            let Some(r) = self.ports.up.receive() else {
                break;
            };
            self.received[n] = Some(r);
            let p = r.packet;
            core_in.packets.push(up_packet(
                p.session,
                p.seq,
                p.origin_t_ns,
                &p.sample,
                p.flags,
            ));
            inputs.packet_session[n] = p.session;
            inputs.packet_seq[n] = p.seq;
            inputs.packet_origin_t_ns[n] = p.origin_t_ns;
            inputs.packet_sample[n] = p.sample;
            inputs.packet_flags[n] = p.flags;
            n += 1;
        }
        inputs.n_packets = n as u32;
        let _ = self.ports.inputs_out.publish(now.0, inputs);
        let out = self.core.tick(now, &core_in);
        self.ports.frames.publish(now, &core_in, &out);
        if let Some(r) = out.echo.and_then(|i| self.received[i]) {
            self.echo.accepted(&r.packet, r.received_ns);
        }
        let down = DownSample {
            link: self.echo.link(self.session, now.0),
            y: arr(&out.state.feedback),
            ..Default::default()
        };
        for _ in 0..out.sends {
            if self.ports.down_out.publish(now.0, down).is_ok() {
                self.sent += 1;
            }
        }
        let _ = self.ports.state_out.publish(now.0, vp_state(&out.state));
    }

    /// It started in its hold state, awaiting the operator's re-engage.
    pub fn start_held(&self) -> bool {
        self.start_held
    }

    /// The counts so far.
    pub fn counts(&self) -> VpCounts {
        VpCounts {
            core: self.core.counts(),
            sent: self.sent,
        }
    }

    /// The watchdog (trips, state).
    pub fn watchdog(&self) -> &LinkWatchdog {
        self.core.watchdog()
    }

    /// The `q(k)` link's counts.
    pub fn link(&self) -> ReceiverCounts {
        self.ports.up.counts()
    }

    /// This process's session (its feedback packets').
    pub fn session(&self) -> u64 {
        self.session
    }

    /// The master's sessions seen.
    pub fn sessions(&self) -> &SessionLedger {
        self.core.sessions()
    }
}
