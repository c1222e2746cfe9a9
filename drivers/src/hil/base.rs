//! The simulated wheeled robot of a real-time run: `wmr/cmd` out,
//! odometry from `wmr/odometry` (the plant's robot, (3.1) with (3.3) or
//! (3.4)).

use serde::{Deserialize, Serialize};
use teleop_control::ParamError;
use teleop_topics::{Node, Publisher, Subscriber, WmrCommandSample, WmrOdometry, streams};

use super::{HilError, HilOpenError, active, hil_lifecycle, positive, readable, seconds, t_ns};
use crate::lifecycle::LifecycleState;
use crate::traits::{BaseCommand, BaseMode, MobileBase, Odometry};
use crate::validate::{self, Invalid, Monotonic};

/// Settings of [`BaseOverTopics`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HilBaseConfig {
    /// No `wmr/odometry` sample newer than this before `read`'s time is an
    /// error of kind `Timeout`, s (20 ms: 10 missed 500 Hz robot steps; a
    /// host stall of 10-20 ms is not yet a dead plant).
    pub timeout: f64,
    /// Largest force the base takes, N (5x the 30 N the slave's `b_ν`
    /// asks for 0.5 m/s: a command beyond it is a fault, not a drive).
    pub max_force: f64,
    /// Largest torque, N m.
    pub max_torque: f64,
    /// Largest linear speed command, m/s (the Pioneer 3-DX's 1.2 m/s).
    pub max_speed: f64,
    /// Largest angular speed command, rad/s (the Pioneer 3-DX's 300°/s).
    pub max_turn_rate: f64,
}

impl Default for HilBaseConfig {
    fn default() -> Self {
        Self {
            timeout: 0.02,
            max_force: 150.0,
            max_torque: 50.0,
            max_speed: 1.2,
            max_turn_rate: 5.24,
        }
    }
}

impl HilBaseConfig {
    /// Checks every field; names the first bad one.
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("timeout", self.timeout)?;
        positive("max_force", self.max_force)?;
        positive("max_torque", self.max_torque)?;
        positive("max_speed", self.max_speed)?;
        positive("max_turn_rate", self.max_turn_rate)?;
        Ok(())
    }
}

/// The plant's robot behind [`MobileBase`]: `write` publishes `wmr/cmd`,
/// `read` takes the newest `wmr/odometry`. Deactivate and finalize
/// publish a stop: zero force and torque (the dynamic base coasts to rest
/// on its friction) or zero velocities (the kinematic base stops), the
/// safe state of a silent slave.
#[derive(Debug)]
pub struct BaseOverTopics {
    config: HilBaseConfig,
    mode: BaseMode,
    timeout_ns: u64,
    odometry: Subscriber<WmrOdometry>,
    cmd: Publisher<WmrCommandSample>,
    life: LifecycleState,
    clock: Monotonic,
    current: Option<(Odometry, u64)>,
    refused: Option<HilError>,
    now_ns: u64,
}

impl BaseOverTopics {
    /// A base of `mode` on `node`'s `wmr/odometry` and `wmr/cmd`.
    pub fn new(node: &Node, mode: BaseMode, config: &HilBaseConfig) -> Result<Self, HilOpenError> {
        config.validate()?;
        Ok(Self {
            config: *config,
            mode,
            timeout_ns: t_ns(config.timeout),
            odometry: node.subscriber(&streams::WMR_ODOMETRY)?,
            cmd: node.publisher(&streams::WMR_CMD)?,
            life: LifecycleState::new(),
            clock: Monotonic::new(),
            current: None,
            refused: None,
            now_ns: 0,
        })
    }

    fn publish(&mut self, u: [f64; 2]) -> Result<(), HilError> {
        let sample = WmrCommandSample {
            u,
            kinematic: u32::from(self.mode == BaseMode::Kinematic),
            ..WmrCommandSample::default()
        };
        self.cmd
            .publish(self.now_ns, sample)
            .map(|_| ())
            .map_err(HilError::Send)
    }

    /// The stop (see the type's documentation).
    fn safe(&mut self) -> Result<(), HilError> {
        self.publish([0.0; 2])
    }

    fn accept(&self, s: &WmrOdometry) -> Result<Odometry, Invalid> {
        validate::all_finite(s.position.iter().chain(&[s.phi, s.nu, s.omega]))?;
        if self.current.is_some_and(|(_, last)| s.header.t_ns < last) {
            return Err(Invalid::NonMonotonic);
        }
        Ok(Odometry {
            t: seconds(s.header.t_ns),
            x: s.position[0],
            y: s.position[1],
            phi: s.phi,
            nu: s.nu,
            omega: s.omega,
        })
    }
}

hil_lifecycle!(BaseOverTopics);

impl MobileBase for BaseOverTopics {
    fn mode(&self) -> BaseMode {
        self.mode
    }

    /// The newest `wmr/odometry`, its `t` the sample's header time.
    /// Refused: non-finite (`Malformed`), older than the last accepted
    /// (`OutOfRange`), none yet (`Disconnected`), none newer than
    /// `timeout` before `time` (`Timeout`); a refused sample stays refused
    /// until a newer one comes.
    fn read(&mut self, time: f64, period: f64) -> Result<Odometry, HilError> {
        readable(&self.life)?;
        validate::cycle(time, period)?;
        self.clock.check(time)?;
        let now = t_ns(time);
        self.now_ns = self.now_ns.max(now);
        if let Some(s) = self.odometry.latest().map_err(HilError::Receive)? {
            match self.accept(&s) {
                Ok(o) => {
                    self.current = Some((o, s.header.t_ns));
                    self.refused = None;
                }
                Err(why) => {
                    let e = HilError::BadSample {
                        topic: self.odometry.name(),
                        why,
                    };
                    self.refused = Some(e);
                    return Err(e);
                }
            }
        } else if let Some(e) = self.refused {
            return Err(e);
        }
        let Some((o, t)) = self.current else {
            return Err(HilError::NoSample(self.odometry.name()));
        };
        if now.saturating_sub(t) > self.timeout_ns {
            return Err(HilError::Stale(self.odometry.name()));
        }
        Ok(o)
    }

    /// Publishes the command on `wmr/cmd`: only when active, finite, of
    /// the base's mode and within the configured limits.
    fn write(&mut self, time: f64, period: f64, command: &BaseCommand) -> Result<(), HilError> {
        active(&self.life)?;
        validate::cycle(time, period)?;
        self.now_ns = self.now_ns.max(t_ns(time));
        let c = &self.config;
        let u = match (*command, self.mode) {
            (BaseCommand::Dynamic { force, torque }, BaseMode::Dynamic) => [
                validate::in_range(force, -c.max_force, c.max_force)?,
                validate::in_range(torque, -c.max_torque, c.max_torque)?,
            ],
            (BaseCommand::Kinematic { nu, omega }, BaseMode::Kinematic) => [
                validate::in_range(nu, -c.max_speed, c.max_speed)?,
                validate::in_range(omega, -c.max_turn_rate, c.max_turn_rate)?,
            ],
            // A command of the other model is a wiring fault: refused.
            _ => return Err(HilError::Invalid(Invalid::OutOfRange)),
        };
        self.publish(u)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hil::testutil::nodes;
    use crate::{Error, ErrorKind, Lifecycle};

    const T0: f64 = 3000.0;
    const DT: f64 = 0.002;

    fn odometry(x: f64) -> WmrOdometry {
        WmrOdometry {
            position: [x, 0.5],
            phi: 0.1,
            nu: 0.2,
            omega: -0.1,
            ..WmrOdometry::default()
        }
    }

    #[test]
    fn odometry_is_read_commands_reach_the_plant_and_silence_is_an_error() {
        let (dev, plant) = nodes("wmr-base");
        let mut base =
            BaseOverTopics::new(&dev, BaseMode::Dynamic, &HilBaseConfig::default()).unwrap();
        let mut odo = plant.publisher(&streams::WMR_ODOMETRY).unwrap();
        let mut cmd = plant.subscriber(&streams::WMR_CMD).unwrap();
        base.configure().unwrap();
        let e = base.read(T0, DT).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Disconnected);
        assert!(e.to_string().contains("wmr/odometry"), "{e}");
        odo.publish(t_ns(T0), odometry(1.0)).unwrap();
        let o = base.read(T0, DT).unwrap();
        assert_eq!((o.x, o.y, o.phi, o.nu, o.omega), (1.0, 0.5, 0.1, 0.2, -0.1));
        let push = BaseCommand::Dynamic {
            force: 20.0,
            torque: -1.0,
        };
        assert_eq!(
            base.write(T0, DT, &push).unwrap_err().kind(),
            ErrorKind::NotActive
        );
        base.activate().unwrap();
        base.write(T0, DT, &push).unwrap();
        let c = cmd.latest().unwrap().unwrap();
        assert_eq!((c.u, c.kinematic), ([20.0, -1.0], 0));
        // The other model's command, a non-finite one and one beyond the
        // limits are refused and never published.
        let wrong = BaseCommand::Kinematic {
            nu: 0.1,
            omega: 0.0,
        };
        assert!(base.write(T0, DT, &wrong).is_err());
        let nan = BaseCommand::Dynamic {
            force: f64::NAN,
            torque: 0.0,
        };
        assert_eq!(
            base.write(T0, DT, &nan).unwrap_err().kind(),
            ErrorKind::Malformed
        );
        let big = BaseCommand::Dynamic {
            force: 1e3,
            torque: 0.0,
        };
        assert_eq!(
            base.write(T0, DT, &big).unwrap_err().kind(),
            ErrorKind::OutOfRange
        );
        assert!(cmd.latest().unwrap().is_none());
        // Silence: no newer odometry within the timeout is an error.
        let e = base.read(T0 + 0.05, DT).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Timeout);
        // A bad sample is refused and stays refused until a good one.
        odo.publish(t_ns(T0 + 0.06), odometry(f64::NAN)).unwrap();
        assert_eq!(
            base.read(T0 + 0.06, DT).unwrap_err().kind(),
            ErrorKind::Malformed
        );
        assert_eq!(
            base.read(T0 + 0.061, DT).unwrap_err().kind(),
            ErrorKind::Malformed
        );
        odo.publish(t_ns(T0 + 0.062), odometry(2.0)).unwrap();
        assert_eq!(base.read(T0 + 0.062, DT).unwrap().x, 2.0);
        // Deactivating publishes the stop.
        base.deactivate().unwrap();
        assert_eq!(cmd.latest().unwrap().unwrap().u, [0.0, 0.0]);
    }
}
