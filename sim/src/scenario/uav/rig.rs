//! The slave-side flight stack shared by every UAV scenario: the
//! quadrotor (4.1)-(4.2), wind, the Vicon model, the delayed-mocap
//! estimator and the backstepping controller (4.15), wired as in §5.2.

use nalgebra::Vector3;
use teleop_control::uav::{
    Backstepping, BacksteppingParams, DesiredTrajectory, EstimatorParams, MocapEstimator,
    UavCommand, UavState,
};

use crate::plant::{Quadrotor, QuadrotorInput, QuadrotorParams, Wind, WindParams};
use crate::rng::Rng;
use crate::scenario::ScenarioError;
use crate::scenario::config::invalid;
use crate::sensor::{Mocap, MocapParams, Pose};
use crate::tape::{Deck, TapeFrame};

/// Configuration of the flight stack (the scenarios read it from TOML
/// sections of the same names).
#[derive(Debug, Clone, Copy)]
pub struct FlightConfig {
    /// The vehicle.
    pub quadrotor: QuadrotorParams,
    /// Wind disturbance `δ` of (4.1).
    pub wind: WindParams,
    /// Motion capture (§5.2: 100 Hz, 200 ms latency).
    pub mocap: MocapParams,
    /// Estimator with latency compensation.
    pub estimator: EstimatorParams,
    /// Backstepping gains (4.15)-(4.17).
    pub backstepping: BacksteppingParams,
}

/// The flight stack, stepped by the scenario's lockstep loop.
pub struct FlightRig {
    /// The simulated vehicle.
    pub quad: Quadrotor,
    wind: Wind,
    mocap: Mocap,
    last_frame: Option<u64>,
    /// The estimator the controller reads.
    pub estimator: MocapEstimator,
    /// The controller.
    pub controller: Backstepping,
    /// The command currently applied (held between controller ticks).
    pub command: UavCommand,
    disturbance: Vector3<f64>,
    /// Controller ticks whose command carried a saturation flag.
    pub saturated_commands: u64,
    /// Controller ticks that had no estimate yet (hover was held).
    pub blind_ticks: u64,
    /// The last prediction `(t, state)`: the forward prediction is the
    /// costliest part of a slave tick, and several consumers read it at
    /// the same instant.
    cached: Option<(f64, UavState)>,
    /// The estimate the controller used at its last tick.
    last_estimate: Option<UavState>,
}

impl FlightRig {
    /// Build the stack with the vehicle hovering at `start`.
    pub fn new(cfg: &FlightConfig, start: Vector3<f64>, seed: u64) -> Result<Self, ScenarioError> {
        let quad = Quadrotor::at(cfg.quadrotor, start).map_err(|e| invalid("quadrotor", e))?;
        let wind = Wind::new(cfg.wind, Rng::fork(seed, "wind")).map_err(|e| invalid("wind", e))?;
        let mocap =
            Mocap::new(cfg.mocap, Rng::fork(seed, "mocap")).map_err(|e| invalid("mocap", e))?;
        let estimator = MocapEstimator::new(cfg.estimator).map_err(|e| invalid("estimator", e))?;
        let hover = cfg.backstepping.hover_thrust();
        let controller =
            Backstepping::new(cfg.backstepping, hover).map_err(|e| invalid("backstepping", e))?;
        let command = UavCommand {
            thrust: hover,
            body_rates: Vector3::zeros(),
            flags: Default::default(),
        };
        Ok(Self {
            quad,
            wind,
            mocap,
            last_frame: None,
            estimator,
            controller,
            command,
            disturbance: Vector3::zeros(),
            saturated_commands: 0,
            blind_ticks: 0,
            cached: None,
            last_estimate: None,
        })
    }

    /// Sensors at time `t`: the Vicon samples the true pose and the newest
    /// frame whose latency has elapsed goes to the estimator.
    /// The frame comes from `deck`: the Vicon model's, or a tape's.
    pub fn sense(&mut self, t: f64, deck: &mut Deck<'_>) {
        let s = self.quad.state();
        let pose = Pose {
            position: s.position,
            attitude: s.attitude,
        };
        let (mocap, last_frame) = (&mut self.mocap, &mut self.last_frame);
        let frame = deck.frame(|| {
            // A refused sample (non-finite pose) is counted by the sensor
            // and the frame is lost, as when Vicon loses track.
            let _ = mocap.sample(t, &pose);
            let f = mocap.latest(t).filter(|f| *last_frame != Some(f.frame))?;
            *last_frame = Some(f.frame);
            let mut attitude = [0.0; 9];
            attitude.copy_from_slice(f.attitude.matrix().as_slice());
            Some(TapeFrame {
                t_capture: f.t_capture,
                position: [f.position.x, f.position.y, f.position.z],
                attitude,
            })
        });
        if let Some(f) = frame {
            let (position, attitude) = f.pose();
            self.estimator.frame(f.t_capture, &position, &attitude);
            self.cached = None;
        }
    }

    /// One backstepping tick at `t` toward `desired`.
    pub fn control(&mut self, t: f64, dt: f64, desired: &DesiredTrajectory) {
        match self.estimate(t) {
            Some(state) => {
                self.last_estimate = Some(state);
                self.command = self.controller.step(dt, &state, desired);
                if !self.command.flags.is_empty() {
                    self.saturated_commands += 1;
                }
            }
            None => {
                self.blind_ticks += 1;
                self.controller.hover();
                self.command.thrust = self.controller.thrust();
                self.command.body_rates = Vector3::zeros();
            }
        }
        self.estimator
            .command(t, self.command.thrust, &self.command.body_rates);
        self.cached = None;
    }

    /// The estimator's state at `t`, cached per instant (the forward
    /// prediction is the costliest part of a slave tick and several
    /// consumers read it at the same instant).
    pub fn estimate(&mut self, t: f64) -> Option<UavState> {
        if let Some((tc, s)) = self.cached
            && tc == t
        {
            return Some(s);
        }
        let s = self.estimator.estimate(t)?;
        self.cached = Some((t, s));
        Some(s)
    }

    /// Cut the motors to the controller's minimum thrust (after landing).
    pub fn idle(&mut self, t: f64) {
        self.command.thrust = self.controller.params().lambda_min;
        self.command.body_rates = Vector3::zeros();
        self.estimator
            .command(t, self.command.thrust, &self.command.body_rates);
        self.cached = None;
    }

    /// Integrate the vehicle over `dt` with the held command and the
    /// wind from `deck` (the wind model's, or a tape's).
    pub fn advance(&mut self, dt: f64, deck: &mut Deck<'_>) -> Result<(), ScenarioError> {
        let wind = &mut self.wind;
        self.disturbance = deck.wind(|| wind.step(dt))?;
        let input = QuadrotorInput {
            thrust: self.command.thrust,
            rates: self.command.body_rates,
            disturbance: self.disturbance,
        };
        self.quad
            .step(dt, &input)
            .map_err(|e| ScenarioError::Config(format!("quadrotor integration failed: {e:?}")))
    }

    /// The wind force of the last step.
    pub fn disturbance(&self) -> Vector3<f64> {
        self.disturbance
    }

    /// The velocity estimate the controller used at its last tick (zero
    /// before the first frame): the slave's feedback (4.35) reads it at the
    /// virtual-environment rate without another forward prediction.
    pub fn velocity_estimate(&self) -> Vector3<f64> {
        self.last_estimate
            .map(|s| s.velocity)
            .unwrap_or_else(Vector3::zeros)
    }
}
