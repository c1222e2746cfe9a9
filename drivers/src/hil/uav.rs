//! The simulated quadrotor of a real-time run: `uav/cmd` out, its status
//! derived from `uav/truth`.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use teleop_control::ParamError;
use teleop_sim::plant::QuadrotorParams;
use teleop_topics::{Node, Publisher, Subscriber, UavCommandSample, UavTruth, streams};

use super::{HilError, HilOpenError, active, hil_lifecycle, positive, readable, seconds, t_ns};
use crate::lifecycle::{LifecycleState, State};
use crate::traits::{Uav, UavCommand, UavLimits, UavStatus};
use crate::validate::{self, Invalid, Monotonic};

/// Settings of [`UavOverTopics`]; the limits default to the simulated
/// quadrotor's and the backstepping law's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HilUavConfig {
    /// No `uav/truth` sample newer than this before `read`'s time is an
    /// error of kind `Timeout`, s (50 ms: 50 missed 1 kHz samples, 2.5
    /// periods of the 50 Hz flight loop).
    pub timeout: f64,
    /// Largest collective thrust, N (the plant's `max_thrust`, 20 N).
    pub max_thrust: f64,
    /// Largest body rate per axis, rad/s (the backstepping `omega_max`, 3.5).
    pub max_rate: f64,
    /// The battery voltage every status reports, V: the simulation has no
    /// battery model, so this is a documented constant (11.1 V, 3 cells).
    pub battery_voltage: f64,
    /// Height of the ground in NED, m (the plant's `ground_z`, 0).
    pub ground_z: f64,
    /// Flying: more than this above the ground, m.
    pub flying_clearance: f64,
}

impl Default for HilUavConfig {
    fn default() -> Self {
        let p = QuadrotorParams::default();
        Self {
            timeout: 0.05,
            max_thrust: p.max_thrust,
            max_rate: 3.5,
            battery_voltage: 11.1,
            ground_z: p.ground_z,
            flying_clearance: 0.01,
        }
    }
}

impl HilUavConfig {
    /// Checks every field; names the first bad one.
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("timeout", self.timeout)?;
        positive("max_thrust", self.max_thrust)?;
        positive("max_rate", self.max_rate)?;
        positive("battery_voltage", self.battery_voltage)?;
        if !self.ground_z.is_finite() {
            return Err(ParamError::new("ground_z", "must be finite"));
        }
        if !(self.flying_clearance.is_finite() && self.flying_clearance >= 0.0) {
            return Err(ParamError::new(
                "flying_clearance",
                "must be finite and >= 0",
            ));
        }
        Ok(())
    }
}

/// The plant's quadrotor behind [`Uav`]: `write` publishes `uav/cmd`,
/// `read` derives the status from the newest `uav/truth`.
///
/// - armed: the device is active (the simulated vehicle has no arming
///   switch: its motors follow the commands while the driver is active,
///   as with the in-process [`crate::sim::Quadrotor`]), and the truth
///   stream is live (otherwise `read` is an error);
/// - flying: the true position is more than `flying_clearance` above
///   `ground_z` (NED: `z < ground_z − flying_clearance`);
/// - battery: the constant `battery_voltage`.
///
/// Deactivate and finalize publish **motors idle** (zero thrust, zero
/// rates, no e-stop), not a hover command: an open-loop hover thrust with
/// no feedback drifts and is no safe state, and landing before
/// deactivation is the flight loop's job (its watchdog lands the vehicle
/// on link loss). The real drivers differ here: they send no zero thrust
/// on deactivate but hand the vehicle to its own failsafe, pilot or land
/// mode (AscTec: every axis back to the R/C; MAVLink: the land mode), see
/// `drivers/README.md`; the plant's own failsafe
/// (`quadrotor.failsafe`) is the simulated counterpart.
/// [`Uav::emergency_stop`] publishes `estop = 1` with zero thrust.
#[derive(Debug)]
pub struct UavOverTopics {
    config: HilUavConfig,
    timeout_ns: u64,
    truth: Subscriber<UavTruth>,
    cmd: Publisher<UavCommandSample>,
    life: LifecycleState,
    clock: Monotonic,
    /// The last accepted truth's header time and position.
    current: Option<(u64, Vector3<f64>)>,
    refused: Option<HilError>,
    now_ns: u64,
}

impl UavOverTopics {
    /// A vehicle on `node`'s `uav/truth` and `uav/cmd`.
    pub fn new(node: &Node, config: &HilUavConfig) -> Result<Self, HilOpenError> {
        config.validate()?;
        Ok(Self {
            config: *config,
            timeout_ns: t_ns(config.timeout),
            truth: node.subscriber(&streams::UAV_TRUTH)?,
            cmd: node.publisher(&streams::UAV_CMD)?,
            life: LifecycleState::new(),
            clock: Monotonic::new(),
            current: None,
            refused: None,
            now_ns: 0,
        })
    }

    /// The settings in force.
    pub fn config(&self) -> &HilUavConfig {
        &self.config
    }

    /// What the `uav/truth` subscriber has seen (gaps, restarts).
    pub fn truth_stats(&self) -> teleop_topics::SubscriberStats {
        self.truth.stats()
    }

    fn publish(&mut self, thrust: f64, rates: [f64; 3], estop: bool) -> Result<(), HilError> {
        let sample = UavCommandSample {
            thrust,
            rates,
            estop: u32::from(estop),
            ..UavCommandSample::default()
        };
        self.cmd
            .publish(self.now_ns, sample)
            .map(|_| ())
            .map_err(HilError::Send)
    }

    /// Motors idle (see the type's documentation).
    fn safe(&mut self) -> Result<(), HilError> {
        self.publish(0.0, [0.0; 3], false)
    }

    fn accept(&self, s: &UavTruth) -> Result<Vector3<f64>, Invalid> {
        validate::all_finite(
            s.position
                .iter()
                .chain(s.velocity.iter())
                .chain(s.quaternion.iter()),
        )?;
        if self.current.is_some_and(|(last, _)| s.header.t_ns < last) {
            return Err(Invalid::NonMonotonic);
        }
        Ok(Vector3::from(s.position))
    }
}

hil_lifecycle!(UavOverTopics);

impl Uav for UavOverTopics {
    fn limits(&self) -> UavLimits {
        UavLimits {
            max_thrust: self.config.max_thrust,
            max_rate: self.config.max_rate,
        }
    }

    /// The status from the newest `uav/truth` (see the type's
    /// documentation), its `t` the sample's header time. Refused: a
    /// non-finite truth (`Malformed`), one older than the last accepted
    /// (`OutOfRange`); none yet (`Disconnected`); none newer than `timeout`
    /// before `time` (`Timeout`).
    fn read(&mut self, time: f64, period: f64) -> Result<UavStatus, HilError> {
        readable(&self.life)?;
        validate::cycle(time, period)?;
        self.clock.check(time)?;
        let now = t_ns(time);
        self.now_ns = self.now_ns.max(now);
        if let Some(s) = self.truth.latest().map_err(HilError::Receive)? {
            match self.accept(&s) {
                Ok(p) => {
                    self.current = Some((s.header.t_ns, p));
                    self.refused = None;
                }
                Err(why) => {
                    let e = HilError::BadSample {
                        topic: self.truth.name(),
                        why,
                    };
                    self.refused = Some(e);
                    return Err(e);
                }
            }
        } else if let Some(e) = self.refused {
            return Err(e);
        }
        let Some((t, position)) = self.current else {
            return Err(HilError::NoSample(self.truth.name()));
        };
        if now.saturating_sub(t) > self.timeout_ns {
            return Err(HilError::Stale(self.truth.name()));
        }
        Ok(UavStatus {
            t: seconds(t),
            armed: self.life.is_active(),
            flying: position.z < self.config.ground_z - self.config.flying_clearance,
            battery_voltage: self.config.battery_voltage,
        })
    }

    /// Publishes the command on `uav/cmd`, stamped with `time`; refused
    /// (nothing sent) unless active, finite, thrust in `[0, max_thrust]`
    /// and each rate within `±max_rate`.
    fn write(&mut self, time: f64, period: f64, command: &UavCommand) -> Result<(), HilError> {
        active(&self.life)?;
        validate::cycle(time, period)?;
        validate::in_range(command.thrust, 0.0, self.config.max_thrust)?;
        validate::all_within(command.body_rates.iter(), self.config.max_rate)?;
        self.now_ns = self.now_ns.max(t_ns(time));
        let r = command.body_rates;
        self.publish(command.thrust, [r.x, r.y, r.z], false)
    }

    /// Publishes `estop = 1` (zero thrust) in any state, stamped with the
    /// latest time the caller gave; an active device becomes inactive.
    fn emergency_stop(&mut self) -> Result<(), HilError> {
        if self.life.is_active() {
            self.life.go(State::Inactive)?;
        }
        self.publish(0.0, [0.0; 3], true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hil::testutil::nodes;
    use crate::{Error, ErrorKind, Lifecycle};

    const T0: f64 = 2000.0;
    const DT: f64 = 0.02;

    fn truth(z: f64) -> UavTruth {
        UavTruth {
            position: [0.1, 0.2, z],
            quaternion: [1.0, 0.0, 0.0, 0.0],
            ..UavTruth::default()
        }
    }

    #[test]
    fn commands_reach_the_plant_and_status_follows_the_truth() {
        let (dev_node, plant) = nodes("uav-round-trip");
        let mut uav = UavOverTopics::new(&dev_node, &HilUavConfig::default()).unwrap();
        let mut pub_truth = plant.publisher(&streams::UAV_TRUTH).unwrap();
        let mut sub_cmd = plant.subscriber(&streams::UAV_CMD).unwrap();
        uav.configure().unwrap();
        let e = uav.read(T0, DT).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Disconnected);
        assert!(e.to_string().contains("uav/truth"), "{e}");

        pub_truth.publish(t_ns(T0), truth(0.0)).unwrap();
        let s = uav.read(T0, DT).unwrap();
        assert!(!s.armed && !s.flying && s.battery_voltage == 11.1, "{s:?}");
        let cmd = UavCommand {
            thrust: 7.0,
            body_rates: Vector3::new(0.1, -0.2, 0.3),
            ..UavCommand::default()
        };
        assert_eq!(
            uav.write(T0, DT, &cmd).unwrap_err().kind(),
            ErrorKind::NotActive
        );
        uav.activate().unwrap();
        pub_truth.publish(t_ns(T0 + DT), truth(-1.0)).unwrap();
        let s = uav.read(T0 + DT, DT).unwrap();
        assert!(s.armed && s.flying, "{s:?}");
        uav.write(T0 + DT, DT, &cmd).unwrap();
        let got = sub_cmd.receive().unwrap().unwrap();
        assert_eq!(
            (got.thrust, got.rates, got.estop),
            (7.0, [0.1, -0.2, 0.3], 0)
        );
        assert_eq!(got.header.t_ns, t_ns(T0 + DT));
        for bad in [
            UavCommand {
                thrust: f64::NAN,
                ..cmd
            },
            UavCommand {
                thrust: -0.1,
                ..cmd
            },
            UavCommand {
                thrust: 21.0,
                ..cmd
            },
            UavCommand {
                body_rates: Vector3::new(0.0, 4.0, 0.0),
                ..cmd
            },
        ] {
            assert!(uav.write(T0 + DT, DT, &bad).is_err());
        }
        assert_eq!(sub_cmd.receive().unwrap(), None, "refused: nothing sent");

        uav.deactivate().unwrap();
        let idle = sub_cmd.receive().unwrap().unwrap();
        assert_eq!((idle.thrust, idle.rates, idle.estop), (0.0, [0.0; 3], 0));
        uav.activate().unwrap();
        uav.emergency_stop().unwrap();
        assert_eq!(uav.state(), State::Inactive);
        let stop = sub_cmd.receive().unwrap().unwrap();
        assert_eq!((stop.thrust, stop.estop), (0.0, 1));
        assert_eq!(
            uav.write(T0 + 2.0 * DT, DT, &cmd).unwrap_err().kind(),
            ErrorKind::NotActive
        );
    }

    #[test]
    fn stale_and_bad_truth_are_refused() {
        let (dev_node, plant) = nodes("uav-stale");
        let mut uav = UavOverTopics::new(&dev_node, &HilUavConfig::default()).unwrap();
        let mut pub_truth = plant.publisher(&streams::UAV_TRUTH).unwrap();
        uav.configure().unwrap();
        pub_truth.publish(t_ns(T0), truth(-1.0)).unwrap();
        uav.read(T0 + 0.04, DT).unwrap();
        let e = uav.read(T0 + 0.06, DT).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Timeout);
        assert!(e.to_string().contains("uav/truth"), "{e}");
        pub_truth.publish(t_ns(T0 + 0.07), truth(f64::NAN)).unwrap();
        assert_eq!(
            uav.read(T0 + 0.07, DT).unwrap_err().kind(),
            ErrorKind::Malformed
        );
        pub_truth.publish(t_ns(T0 + 0.08), truth(-1.0)).unwrap();
        uav.read(T0 + 0.08, DT).unwrap();
        pub_truth.publish(t_ns(T0 + 0.075), truth(-1.0)).unwrap();
        assert_eq!(
            uav.read(T0 + 0.08, DT).unwrap_err().kind(),
            ErrorKind::OutOfRange
        );
    }
}
