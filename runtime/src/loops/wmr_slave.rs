//! The WMR slave loop (500 Hz, §5.1): odometry through [`MobileBase`],
//! the three sonars through [`RangeFinder`] (a fresh reading only at the
//! sensors' own rate), both of one device (the base and its ring:
//! [`AnyBase`](teleop_drivers::select::AnyBase) in `teleop run`, whose
//! Pioneer reads both from one serial port, so the loop owns the one
//! driver and needs no lock), the `q(k)` packets, [`WmrSlaveCore::tick`] (the
//! laws (3.7), (3.9), (3.25), (3.31), (3.33), (3.44), the obstacle force
//! δ from the ranges, the heading PSPM, the watchdog and the stops on
//! silence), the command back to the base, the feedback out and the
//! tick's frame to `core/wmr_slave` (what `teleop replay` feeds a fresh
//! core). Wiring only: read, tick, write; no allocation, lock or log
//! after construction.

use teleop_control::wmr::{MasterToSlave, WmrCommand, WmrMeasurement, WmrSlave};
use teleop_drivers::traits::{BaseCommand, MobileBase, RangeFinder};
use teleop_roles::Nanos;
use teleop_roles::wmr::{MAX_PACKETS, WmrSlaveCore, WmrSlaveInputs};
use teleop_topics::{Publisher, WmrDownSample, WmrSlaveBooks};

use super::core_frames::CoreFrames;
use super::wmr_link::take;
use crate::link::{EchoSource, LinkReceiver, Received, ReceiverCounts};

/// What the WMR slave counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct WmrSlaveCounts {
    /// Odometry readings refused (the core stops the robot).
    pub bad_readings: u64,
    /// Sonar reads that failed (refused or silent ring).
    pub sonar_errors: u64,
    /// Fresh sonar readings taken.
    pub sonar_readings: u64,
    /// Commands the base refused.
    pub write_errors: u64,
    /// Packets whose law flags did not decode (skipped).
    pub malformed: u64,
    /// Feedback packets published.
    pub sent: u64,
}

/// The publishers of the WMR slave.
pub struct WmrSlavePorts {
    /// Feedback packets (`wmr/to_master`).
    pub down: Publisher<WmrDownSample>,
    /// The books after each tick (`wmr/slave`).
    pub books: Publisher<WmrSlaveBooks>,
    /// Each tick's inputs and outputs (`core/wmr_slave`).
    pub frames: CoreFrames<WmrSlaveCore>,
}

/// The WMR slave loop over a base `D` that is also its sonar ring.
pub struct WmrSlaveLoop<D: MobileBase + RangeFinder> {
    device: D,
    core: WmrSlaveCore,
    up: LinkReceiver,
    out: WmrSlavePorts,
    inertia: f64,
    session: u64,
    echo: EchoSource,
    inputs: WmrSlaveInputs,
    wire: [Option<Received>; MAX_PACKETS],
    env_work: f64,
    last: Option<(f64, f64)>,
    counts: WmrSlaveCounts,
}

impl<D: MobileBase + RangeFinder> WmrSlaveLoop<D> {
    /// The loop around `core` (built by
    /// [`slave_core`](teleop_sim::scenario::wmr::teleop::slave_core), as
    /// the simulator's and replay's) on an active `device` (the base and
    /// its sonar ring), the
    /// `q(k)` link `up` and its publishers; `inertia`: the robot's yaw
    /// inertia (its `½Iω²` is part of `V_ω` in (3.14); 0 for the kinematic
    /// robot) \[kg m²\]; its packets in this process's `session`.
    #[allow(clippy::too_many_arguments)] // the loop's wiring, named once
    pub fn new(
        core: WmrSlaveCore,
        inertia: f64,
        device: D,
        up: LinkReceiver,
        out: WmrSlavePorts,
        session: u64,
    ) -> Self {
        Self {
            device,
            core,
            up,
            out,
            inertia,
            session,
            echo: EchoSource::new(),
            inputs: WmrSlaveInputs::default(),
            wire: [None; MAX_PACKETS],
            env_work: 0.0,
            last: None,
            counts: WmrSlaveCounts::default(),
        }
    }

    /// One servo tick at `t` (seconds of `CLOCK_MONOTONIC`), `dt` after
    /// the last.
    pub fn tick(&mut self, t: f64, dt: f64) {
        let odometry = MobileBase::read(&mut self.device, t, dt).ok();
        if odometry.is_none() {
            self.counts.bad_readings += 1;
        }
        self.inputs.measurement = odometry.map(|o| WmrMeasurement {
            nu: o.nu,
            omega: o.omega,
            phi: o.phi,
        });
        self.inputs.ranges = match RangeFinder::read(&mut self.device, t, dt) {
            Ok(true) => {
                let r = self.device.ranges();
                match (r.first(), r.get(1), r.get(2)) {
                    (Some(Some(a)), Some(Some(b)), Some(Some(c))) => {
                        self.counts.sonar_readings += 1;
                        Some([a.range, b.range, c.range])
                    }
                    _ => None,
                }
            }
            Ok(false) => None,
            Err(_) => {
                self.counts.sonar_errors += 1;
                None
            }
        };
        take::<MasterToSlave>(
            &mut self.up,
            &mut self.inputs.packets,
            &mut self.wire,
            &mut self.counts.malformed,
        );
        let now = Nanos::from_secs(t);
        let out = self.core.tick(now, &self.inputs);
        self.out.frames.publish(now, &self.inputs, &out);
        if let Some(r) = out.echo.and_then(|i| self.wire[i]) {
            self.echo.accepted(&r.packet, r.received_ns);
        }
        let now = now.0;
        for p in out.sends.as_slice() {
            let sample = WmrDownSample {
                link: self.echo.link(self.session, now),
                sample: p.signal,
                energy: p.energy,
                origin_t_ns: odometry.map_or(0, |o| Nanos::from_secs(o.t).0),
                law_flags: p.flags.0,
                ..Default::default()
            };
            if self.out.down.publish(now, sample).is_ok() {
                self.counts.sent += 1;
            }
        }
        if self
            .device
            .write(t, dt, &base_command(&out.command))
            .is_err()
        {
            self.counts.write_errors += 1;
        }
        let st = &out.state;
        if let Some(o) = odometry {
            // The rendered torque's work over the last step: δ_ω held from
            // the previous tick (the environment work of (3.14)).
            if let Some((phi, d_omega)) = self.last {
                self.env_work += d_omega * (o.phi - phi);
            }
            self.last = Some((o.phi, st.delta[1]));
        }
        let omega = odometry.map_or(0.0, |o| o.omega);
        let _ = self.out.books.publish(
            now,
            WmrSlaveBooks {
                reading_t_ns: odometry.map_or(0, |o| Nanos::from_secs(o.t).0),
                delta: [st.delta[0], st.delta[1]],
                command: [st.command[0], st.command[1]],
                set_position: [st.set_position[0], st.set_position[1]],
                storage: st.heading_storage + 0.5 * self.inertia * omega * omega,
                energy: st.energy,
                pending: st.pending_dissipation,
                deficit: st.deficit,
                env_work: self.env_work,
                modulated: st.modulated,
                bad_readings: st.counts.bad_readings,
                link_state: super::wmr_master::link_code(st.link),
                stopped: u32::from(st.stopped),
                ..Default::default()
            },
        );
    }

    /// The robot stopped, the device deactivated and finalized.
    pub fn safe_stop(&mut self, t: f64) {
        let stop = match self.device.mode() {
            teleop_drivers::traits::BaseMode::Dynamic => BaseCommand::Dynamic {
                force: 0.0,
                torque: 0.0,
            },
            teleop_drivers::traits::BaseMode::Kinematic => BaseCommand::Kinematic {
                nu: 0.0,
                omega: 0.0,
            },
        };
        let _ = self.device.write(t, 1e-3, &stop);
        let _ = self.device.deactivate();
        // A Pioneer: motors off, then `CLOSE` and the port closed.
        let _ = self.device.finalize();
    }

    /// The law (for the report).
    pub fn law(&self) -> &WmrSlave {
        self.core.law()
    }

    /// The core's counts (packets received, accepted, refused).
    pub fn core_counts(&self) -> teleop_roles::wmr::WmrCounts {
        self.core.counts()
    }

    /// The master's sessions and the watchdog.
    pub fn peer(&self) -> &teleop_roles::peer::PeerLink {
        self.core.peer()
    }

    /// This process's session (its packets carry it).
    pub fn session(&self) -> u64 {
        self.session
    }

    /// The counts so far.
    pub fn counts(&self) -> WmrSlaveCounts {
        self.counts
    }

    /// Ticks whose frame did not reach `core/wmr_slave`.
    pub fn frames_lost(&self) -> u64 {
        self.out.frames.lost()
    }

    /// The `q(k)` link's counts.
    pub fn link(&self) -> ReceiverCounts {
        self.up.counts()
    }
}

/// The core's command as the base's.
fn base_command(c: &WmrCommand) -> BaseCommand {
    match *c {
        WmrCommand::Torque(u) => BaseCommand::Dynamic {
            force: u[0],
            torque: u[1],
        },
        WmrCommand::Velocity(u) => BaseCommand::Kinematic {
            nu: u[0],
            omega: u[1],
        },
    }
}
