//! The tele-driving roles of ch. 3 (§5.1): the WMR master (1 kHz, the
//! 2-DOF haptic device) and the WMR slave (500 Hz, the robot).
//!
//! STAND-IN on branch `wmr-rt`: the API the lead's cores will have
//! (committed to `main`), with a minimal body so the runtime's wiring can
//! be run before they land; replaced by `main`'s on merge.

use nalgebra::Vector2;
use teleop_control::ParamError;
use teleop_control::watchdog::WatchdogParams;
use teleop_control::wmr::{
    MasterToSlave, ObstacleForce, ObstacleForceParams, SlaveToMaster, WmrCommand, WmrMaster,
    WmrMasterParams, WmrMeasurement, WmrMode, WmrScaling, WmrSlave, WmrSlaveParams,
};

use crate::{Nanos, Received, SendTimer};

/// Packets one tick takes at most.
pub const MAX_PACKETS: usize = 8;

/// A packet as it arrived, with its sender's session.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Incoming<P> {
    /// The sender's session.
    pub session: u64,
    /// The packet.
    pub packet: P,
}

/// One reading of the 2-DOF device.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StickReading {
    /// `q` \[m\].
    pub q: Vector2<f64>,
    /// `q̇` \[m/s\].
    pub q_dot: Vector2<f64>,
    /// The re-engage button.
    pub reengage: bool,
}

/// The link's timing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WmrLinkParams {
    /// Send period.
    pub send_period: Nanos,
    /// Watchdog.
    pub watchdog: WatchdogParams,
}

/// Master inputs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WmrMasterInputs {
    /// `None`: read error.
    pub reading: Option<StickReading>,
    /// Packets.
    pub packets: Received<Incoming<SlaveToMaster>, MAX_PACKETS>,
}

/// Master state (stand-in).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WmrMasterState {
    /// Engaged.
    pub engaged: bool,
}

/// Master outputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WmrMasterOutputs {
    /// Force.
    pub force: Vector2<f64>,
    /// Sends due.
    pub sends: u32,
    /// The packet.
    pub packet: MasterToSlave,
    /// Index of the last accepted packet.
    pub echo: Option<usize>,
    /// State.
    pub state: WmrMasterState,
}

/// Stand-in master core.
#[derive(Debug, Clone)]
pub struct WmrMasterCore {
    law: WmrMaster,
    timer: SendTimer,
    packet: MasterToSlave,
    last: Nanos,
}

impl WmrMasterCore {
    /// New.
    pub fn new(
        mode: WmrMode,
        params: WmrMasterParams,
        scaling: &WmrScaling,
        q0: Vector2<f64>,
        link: WmrLinkParams,
        t0: Nanos,
    ) -> Result<Self, ParamError> {
        let mut law = WmrMaster::new(mode, params, scaling, q0)?;
        let packet = law.packet();
        Ok(Self {
            law,
            timer: SendTimer::new(link.send_period.0)?,
            packet,
            last: t0,
        })
    }

    /// One tick.
    pub fn tick(&mut self, now: Nanos, i: &WmrMasterInputs) -> WmrMasterOutputs {
        let dt = now.since(self.last).secs().max(1e-6);
        self.last = now;
        let mut echo = None;
        let (force, q) = match i.reading {
            Some(r) => {
                for (k, p) in i.packets.as_slice().iter().enumerate() {
                    if self.law.receive(&p.packet, &r.q).is_ok() {
                        echo = Some(k);
                    }
                }
                (self.law.step(dt, &r.q, &r.q_dot).force, Some(r.q))
            }
            None => (Vector2::zeros(), None),
        };
        let sends = u32::from(q.is_some() && self.timer.poll(now.0));
        if sends > 0 {
            self.packet = self.law.packet();
        }
        WmrMasterOutputs {
            force,
            sends,
            packet: self.packet,
            echo,
            state: WmrMasterState { engaged: true },
        }
    }

    /// The law.
    pub fn law(&self) -> &WmrMaster {
        &self.law
    }
}

/// Slave inputs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WmrSlaveInputs {
    /// `None`: read error.
    pub measurement: Option<WmrMeasurement>,
    /// A fresh sonar sample.
    pub ranges: Option<[f64; 3]>,
    /// Packets.
    pub packets: Received<Incoming<MasterToSlave>, MAX_PACKETS>,
}

/// Slave state (stand-in).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WmrSlaveState {
    /// The obstacle force.
    pub delta: Vector2<f64>,
    /// Stopped.
    pub stopped: bool,
}

/// Slave outputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WmrSlaveOutputs {
    /// Command.
    pub command: WmrCommand,
    /// Sends due.
    pub sends: u32,
    /// Packet.
    pub packet: SlaveToMaster,
    /// Echo.
    pub echo: Option<usize>,
    /// State.
    pub state: WmrSlaveState,
}

/// Stand-in slave core.
#[derive(Debug, Clone)]
pub struct WmrSlaveCore {
    law: WmrSlave,
    field: ObstacleForce,
    timer: SendTimer,
    packet: SlaveToMaster,
    delta: Vector2<f64>,
    last: Nanos,
    dynamic: bool,
}

impl WmrSlaveCore {
    /// New.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        mode: WmrMode,
        params: WmrSlaveParams,
        scaling: &WmrScaling,
        start: &WmrMeasurement,
        field: ObstacleForceParams,
        link: WmrLinkParams,
        _sonar_timeout: Nanos,
        t0: Nanos,
    ) -> Result<Self, ParamError> {
        let mut law = WmrSlave::new(mode, params, scaling, start)?;
        let packet = law.packet();
        Ok(Self {
            law,
            field: ObstacleForce::new(field)?,
            timer: SendTimer::new(link.send_period.0)?,
            packet,
            delta: Vector2::zeros(),
            last: t0,
            dynamic: mode.is_dynamic(),
        })
    }

    /// One tick.
    pub fn tick(&mut self, now: Nanos, i: &WmrSlaveInputs) -> WmrSlaveOutputs {
        let dt = now.since(self.last).secs().max(1e-6);
        self.last = now;
        if let Some(r) = i.ranges {
            self.delta = self.field.render(&r).delta;
        }
        let mut echo = None;
        let command = match i.measurement {
            Some(m) => {
                for (k, p) in i.packets.as_slice().iter().enumerate() {
                    if self.law.receive(&p.packet, &m).is_ok() {
                        echo = Some(k);
                    }
                }
                self.law.step(dt, &m, &self.delta).command
            }
            None if self.dynamic => WmrCommand::Torque(Vector2::zeros()),
            None => WmrCommand::Velocity(Vector2::zeros()),
        };
        let sends = u32::from(i.measurement.is_some() && self.timer.poll(now.0));
        if sends > 0 {
            self.packet = self.law.packet();
        }
        WmrSlaveOutputs {
            command,
            sends,
            packet: self.packet,
            echo,
            state: WmrSlaveState {
                delta: self.delta,
                stopped: i.measurement.is_none(),
            },
        }
    }

    /// The law.
    pub fn law(&self) -> &WmrSlave {
        &self.law
    }
}
