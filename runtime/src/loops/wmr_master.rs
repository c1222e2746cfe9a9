//! The WMR master loop (1 kHz, §5.1): two axes of the haptic device
//! through [`HapticDevice`] (the Phantom's x, y: the 2-DOF joystick of
//! (3.5)), the feedback packets, [`WmrMasterCore::tick`] (the laws (3.6),
//! (3.8), (3.24), (3.30), (3.32), (3.43) with one PSPM per axis, the
//! sequence gate, the watchdog, the send timer), the force back to the
//! device and the `q(k)` packets out. The loop is wiring only: read,
//! tick, write; it allocates, locks and logs nothing after construction.

use nalgebra::{Vector2, Vector3};
use teleop_control::wmr::{SlaveToMaster, WmrMaster, WmrMasterParams, WmrMode, WmrScaling};
use teleop_drivers::traits::HapticDevice;
use teleop_roles::Nanos;
use teleop_roles::wmr::{MAX_PACKETS, StickReading, WmrLinkParams, WmrMasterCore, WmrMasterInputs};
use teleop_topics::{Publisher, WmrMasterBooks, WmrUpSample, flags};

use super::nanos;
use super::wmr_link::take;
use crate::link::{EchoSource, LinkReceiver, Received, ReceiverCounts};

/// The device's first button: the operator's deliberate re-engage after a
/// link loss (as the UAV master's).
const REENGAGE_BUTTON: u32 = 1;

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
}

/// The publishers of the WMR master.
pub struct WmrMasterPorts {
    /// `q(k)` packets (`wmr/to_slave`).
    pub up: Publisher<WmrUpSample>,
    /// The books after each tick (`wmr/master`).
    pub books: Publisher<WmrMasterBooks>,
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
}

impl<D: HapticDevice> WmrMasterLoop<D> {
    /// The loop in `mode` with the law `params`, an active `device`, the
    /// feedback link `down` and its publishers; its packets in this
    /// process's `session`.
    #[allow(clippy::too_many_arguments)] // the loop's wiring, named once
    pub fn new(
        mode: WmrMode,
        params: WmrMasterParams,
        scaling: &WmrScaling,
        link: WmrLinkParams,
        device: D,
        down: LinkReceiver,
        out: WmrMasterPorts,
        t0: f64,
        session: u64,
    ) -> Result<Self, teleop_control::ParamError> {
        // The device starts at rest at its centre (the plant's joystick,
        // a homed Phantom): ȳ(0) = q(0) = 0.
        let core = WmrMasterCore::new(
            mode,
            params,
            scaling,
            Vector2::zeros(),
            link,
            Nanos::from_secs(t0),
        )?;
        Ok(Self {
            device,
            core,
            down,
            out,
            session,
            echo: EchoSource::new(),
            inputs: WmrMasterInputs::default(),
            wire: [None; MAX_PACKETS],
            counts: WmrMasterCounts::default(),
        })
    }

    /// One servo tick at `t` (seconds of `CLOCK_MONOTONIC`), `dt` after
    /// the last.
    pub fn tick(&mut self, t: f64, dt: f64) {
        let reading = self.device.read(t, dt).ok();
        if reading.is_none() {
            self.counts.bad_readings += 1;
        }
        self.inputs.reading = reading.map(|r| StickReading {
            q: Vector2::new(r.position.x, r.position.y),
            q_dot: Vector2::new(r.velocity.x, r.velocity.y),
            reengage: r.buttons & REENGAGE_BUTTON != 0,
        });
        take::<SlaveToMaster>(
            &mut self.down,
            &mut self.inputs.packets,
            &mut self.wire,
            &mut self.counts.malformed,
        );
        let out = self.core.tick(Nanos::from_secs(t), &self.inputs);
        if let Some(r) = out.echo.and_then(|i| self.wire[i]) {
            self.echo.accepted(&r.packet, r.received_ns);
        }
        let now = nanos(t);
        let reengage = self.inputs.reading.is_some_and(|r| r.reengage);
        for _ in 0..out.sends {
            let sample = WmrUpSample {
                link: self.echo.link(self.session, now),
                sample: out.packet.q,
                energy: out.packet.energy,
                origin_t_ns: reading.map_or(0, |r| nanos(r.t)),
                law_flags: out.packet.flags.0,
                flags: if reengage { flags::REENGAGE } else { 0 },
                ..Default::default()
            };
            if self.out.up.publish(now, sample).is_ok() {
                self.counts.sent += 1;
            }
        }
        let f = Vector3::new(out.force[0], out.force[1], 0.0);
        if self.device.write(t, dt, &f).is_err() {
            self.counts.write_errors += 1;
        }
        let books = self.books(
            reading.map(|r| (nanos(r.t), Vector2::new(r.position.x, r.position.y))),
            &out.force,
        );
        let _ = self.out.books.publish(now, books);
    }

    /// The books the recorder's energy checks need.
    fn books(&self, reading: Option<(u64, Vector2<f64>)>, force: &Vector2<f64>) -> WmrMasterBooks {
        let law = self.core.law();
        let p = law.pspm();
        let ybar = law.set_position();
        let (reading_t_ns, q) = reading.unwrap_or((0, Vector2::zeros()));
        let st = |i: usize| p[i].stats();
        WmrMasterBooks {
            reading_t_ns,
            force: [force[0], force[1]],
            ybar: [ybar[0], ybar[1]],
            energy: law.energy(),
            spring: law.spring_energy(&q),
            energy_in: [st(0).energy_in, st(1).energy_in],
            energy_out: [st(0).energy_out, st(1).energy_out],
            pending: [p[0].pending_dissipation(), p[1].pending_dissipation()],
            deficit: [st(0).deficit, st(1).deficit],
            modulated: [st(0).modulated, st(1).modulated],
            saturations: law.stats().saturations,
            bad_readings: self.counts.bad_readings,
            reading_ok: u32::from(reading.is_some()),
            ..Default::default()
        }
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

    /// The counts so far.
    pub fn counts(&self) -> WmrMasterCounts {
        self.counts
    }

    /// The feedback link's counts.
    pub fn link(&self) -> ReceiverCounts {
        self.down.counts()
    }
}
