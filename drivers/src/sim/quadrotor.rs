//! Simulated UAV: [`teleop_sim::plant::Quadrotor`].

use nalgebra::Vector3;
use teleop_control::ParamError;
use teleop_sim::plant::{self, QuadrotorInput, QuadrotorParams, QuadrotorState};

use super::{SimError, active, readable};
use crate::lifecycle::{Lifecycle, LifecycleState, State};
use crate::traits::{Uav, UavCommand, UavLimits, UavStatus};
use crate::validate::{self, Monotonic};

/// The quadrotor model behind [`Uav`]. Armed while active; flying when
/// off the ground; the battery is a constant voltage given at creation.
#[derive(Debug, Clone)]
pub struct Quadrotor {
    plant: plant::Quadrotor,
    life: LifecycleState,
    max_rate: f64,
    battery_voltage: f64,
    disturbance: Vector3<f64>,
    clock: Monotonic,
}

impl Quadrotor {
    /// A vehicle in `state`, refusing body rates above `max_rate` (rad/s),
    /// reporting `battery_voltage` (V).
    pub fn new(
        params: QuadrotorParams,
        state: QuadrotorState,
        max_rate: f64,
        battery_voltage: f64,
    ) -> Result<Self, ParamError> {
        if !(max_rate.is_finite() && max_rate > 0.0) {
            return Err(ParamError::new("max_rate", "must be finite and > 0"));
        }
        if !(battery_voltage.is_finite() && battery_voltage > 0.0) {
            return Err(ParamError::new("battery_voltage", "must be finite and > 0"));
        }
        Ok(Self {
            plant: plant::Quadrotor::new(params, state)?,
            life: LifecycleState::new(),
            max_rate,
            battery_voltage,
            disturbance: Vector3::zeros(),
            clock: Monotonic::new(),
        })
    }

    /// The external force (wind, contact) for the following steps, N.
    pub fn set_disturbance(&mut self, f: Vector3<f64>) -> Result<(), SimError> {
        validate::all_finite(f.iter())?;
        self.disturbance = f;
        Ok(())
    }

    /// The wrapped plant (the truth a simulated mocap observes).
    pub fn plant(&self) -> &plant::Quadrotor {
        &self.plant
    }
}

impl crate::error::ErrorType for Quadrotor {
    type Error = SimError;
}

impl Lifecycle for Quadrotor {
    fn state(&self) -> State {
        self.life.state()
    }
    fn configure(&mut self) -> Result<(), SimError> {
        Ok(self.life.go(State::Inactive)?)
    }
    fn activate(&mut self) -> Result<(), SimError> {
        Ok(self.life.go(State::Active)?)
    }
    fn deactivate(&mut self) -> Result<(), SimError> {
        Ok(self.life.go(State::Inactive)?)
    }
    fn finalize(&mut self) -> Result<(), SimError> {
        Ok(self.life.go(State::Finalized)?)
    }
}

impl Uav for Quadrotor {
    fn limits(&self) -> UavLimits {
        UavLimits {
            max_thrust: self.plant.params().max_thrust,
            max_rate: self.max_rate,
        }
    }

    fn read(&mut self, time: f64, period: f64) -> Result<UavStatus, SimError> {
        readable(&self.life)?;
        validate::cycle(time, period)?;
        let s = self.plant.state();
        validate::all_finite(
            s.position
                .iter()
                .chain(s.velocity.iter())
                .chain(s.rates.iter()),
        )?;
        self.clock.check(time)?;
        Ok(UavStatus {
            t: time,
            armed: self.life.is_active(),
            flying: !self.plant.on_ground(),
            battery_voltage: self.battery_voltage,
        })
    }

    fn write(&mut self, time: f64, period: f64, command: &UavCommand) -> Result<(), SimError> {
        active(&self.life)?;
        validate::cycle(time, period)?;
        let lim = self.limits();
        validate::in_range(command.thrust, 0.0, lim.max_thrust)?;
        validate::all_within(command.body_rates.iter(), lim.max_rate)?;
        let input = QuadrotorInput {
            thrust: command.thrust,
            rates: command.body_rates,
            disturbance: self.disturbance,
        };
        Ok(self.plant.step(period, &input)?)
    }

    /// Leaves the vehicle inactive (unarmed); the model keeps falling
    /// under gravity on later steps only if the caller steps it, which an
    /// inactive device refuses.
    fn emergency_stop(&mut self) -> Result<(), SimError> {
        if self.life.is_active() {
            self.life.go(State::Inactive)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Error, ErrorKind};

    #[test]
    fn quadrotor_lifecycle_hover_and_refusals() {
        let params = QuadrotorParams::default();
        let hover = params.true_mass * params.gravity;
        let state = QuadrotorState {
            position: Vector3::new(0.0, 0.0, -1.0),
            ..QuadrotorState::default()
        };
        let mut u = Quadrotor::new(params, state, 3.0, 11.1).unwrap();
        let cmd = UavCommand {
            thrust: hover,
            body_rates: Vector3::zeros(),
            ..UavCommand::default()
        };
        assert_eq!(
            u.write(0.0, 0.02, &cmd).unwrap_err().kind(),
            ErrorKind::NotActive
        );
        u.configure().unwrap();
        assert!(!u.read(0.0, 0.02).unwrap().armed);
        u.activate().unwrap();
        let before = *u.plant().state();
        for bad in [
            UavCommand {
                thrust: f64::NAN,
                ..cmd
            },
            UavCommand {
                thrust: -1.0,
                ..cmd
            },
            UavCommand {
                body_rates: Vector3::new(0.0, f64::INFINITY, 0.0),
                ..cmd
            },
            UavCommand {
                body_rates: Vector3::new(0.0, 10.0, 0.0),
                ..cmd
            },
        ] {
            assert!(u.write(0.0, 0.02, &bad).is_err());
        }
        assert_eq!(*u.plant().state(), before);
        for k in 0..50 {
            let t = f64::from(k) * 0.02;
            let s = u.read(t, 0.02).unwrap();
            assert!(s.armed && s.battery_voltage > 0.0);
            u.write(t, 0.02, &cmd).unwrap();
        }
        assert!((u.plant().position().z + 1.0).abs() < 1e-6, "hover holds");
        u.emergency_stop().unwrap();
        assert_eq!(
            u.write(1.0, 0.02, &cmd).unwrap_err().kind(),
            ErrorKind::NotActive
        );
        assert!(!u.read(1.0, 0.02).unwrap().armed);
    }
}
