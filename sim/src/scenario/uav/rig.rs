//! The slave-side flight stack shared by every UAV scenario: the
//! quadrotor (4.1)-(4.2), wind and the Vicon model as the plant, around
//! the flight role of `teleop_roles` (the delayed-mocap estimator and the
//! backstepping controller (4.15), the very tick the runtime's flight loop
//! runs), wired as in §5.2.

use nalgebra::Vector3;
use teleop_control::uav::{BacksteppingParams, EstimatorParams, UavCommand};
use teleop_roles::Nanos;
use teleop_roles::received::Received;
use teleop_roles::tape::CoreTape;
use teleop_roles::uav::flight::{Desired, MAX_FRAMES, MocapEnd, MocapFrame};
use teleop_roles::uav::virtual_environment::UavEstimate;
use teleop_roles::uav::{Flight, FlightInputs, FlightOutputs};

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

/// The flight stack, stepped by the scenario's lockstep loop: the plant
/// and its sensors around the flight role.
pub struct FlightRig {
    /// The simulated vehicle.
    pub quad: Quadrotor,
    wind: Wind,
    mocap: Mocap,
    last_frame: Option<u64>,
    /// The flight role (estimator and backstepping law).
    pub flight: Flight,
    /// The frames sensed since the role's last tick, oldest first.
    frames: Received<MocapFrame, MAX_FRAMES>,
    /// The command currently applied (held between the role's ticks, and
    /// kept when the role writes none: the simulated vehicle has no
    /// failsafe of its own).
    pub command: UavCommand,
    disturbance: Vector3<f64>,
    /// The role's newest estimate, not yet read by the virtual
    /// environment.
    estimate: Option<UavEstimate>,
    /// The flight core's ticks, when recorded.
    tape: Option<CoreTape>,
}

impl FlightRig {
    /// Build the stack with the vehicle hovering at `start`.
    pub fn new(cfg: &FlightConfig, start: Vector3<f64>, seed: u64) -> Result<Self, ScenarioError> {
        let quad = Quadrotor::at(cfg.quadrotor, start).map_err(|e| invalid("quadrotor", e))?;
        let wind = Wind::new(cfg.wind, Rng::fork(seed, "wind")).map_err(|e| invalid("wind", e))?;
        let mocap =
            Mocap::new(cfg.mocap, Rng::fork(seed, "mocap")).map_err(|e| invalid("mocap", e))?;
        let flight = Self::core(cfg, Nanos::ZERO)?;
        let command = UavCommand {
            thrust: cfg.backstepping.hover_thrust(),
            ..UavCommand::default()
        };
        Ok(Self {
            quad,
            wind,
            mocap,
            last_frame: None,
            flight,
            frames: Received::new(),
            command,
            disturbance: Vector3::zeros(),
            estimate: None,
            tape: None,
        })
    }

    /// The flight core of `cfg` whose first tick is at `t0`: the one
    /// construction the simulator, the runtime's flight loop and `teleop
    /// replay` use.
    pub fn core(cfg: &FlightConfig, t0: Nanos) -> Result<Flight, ScenarioError> {
        Flight::new(cfg.backstepping, cfg.estimator, t0).map_err(|e| invalid("backstepping", e))
    }

    /// Record every tick of the flight core from now on
    /// ([`take_core_tape`](Self::take_core_tape)).
    pub fn record_core(&mut self) {
        self.tape = Some(CoreTape::of::<Flight>());
    }

    /// The flight core's recorded ticks, if they were recorded.
    pub fn take_core_tape(&mut self) -> Option<CoreTape> {
        self.tape.take()
    }

    /// Sensors at time `t`: the Vicon samples the true pose and the newest
    /// frame whose latency has elapsed is kept for the flight role's next
    /// tick. The frame comes from `deck`: the Vicon model's, or a tape's.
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
            self.frames.push(MocapFrame {
                t: Nanos::from_secs(f.t_capture),
                position,
                attitude,
            });
        }
    }

    /// One tick of the flight role at `now`, `dt` after the last, on the
    /// frames sensed since and the `desired` trajectory read (`None`:
    /// nothing new). Its command is applied from now on.
    pub fn control(&mut self, now: Nanos, dt: Nanos, desired: Option<Desired>) -> FlightOutputs {
        let inputs = FlightInputs {
            dt,
            frames: self.frames,
            end: MocapEnd::Drained,
            desired,
        };
        self.frames.clear();
        let out = self.flight.tick(now, &inputs);
        if let Some(t) = &mut self.tape {
            t.record::<Flight>(now, &inputs, &out);
        }
        if let Some(c) = out.command {
            self.command = c;
        }
        self.estimate = Some(out.estimate.at(now));
        out
    }

    /// The role's newest estimate if it is new since the last call (what
    /// the virtual environment reads, as from the runtime's
    /// `uav/estimate`).
    pub fn take_estimate(&mut self) -> Option<UavEstimate> {
        self.estimate.take()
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
}
