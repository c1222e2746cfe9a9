//! The vehicle's own failsafe when its command stream stops: what a real
//! quadrotor does without anyone on the ground station, so that a dead
//! flight loop never leaves the simulated UAV flying the last command it
//! was given.
//!
//! Modelled on the vehicles the drivers speak to: the AscTec low-level
//! processor's emergency mode when serial commands stop (level, descend
//! slowly, motors off on the ground) and PX4's offboard-loss failsafe
//! (`COM_OF_LOSS_T` seconds without a setpoint, then the action of
//! `COM_OBL_RC_ACT`, here *Land*). After [`FailsafeParams::timeout`]
//! without a valid command the vehicle levels its attitude (body rates
//! toward `b₃ = e₃`, yaw rate zero) and descends at
//! [`FailsafeParams::descent_rate`] with a vertical-velocity thrust law on
//! the quadrotor model (4.1); on the ground its motors stop. A command
//! that arrives again ends the failsafe at once: deciding whether the
//! flight loop may command again (after the operator's re-engage) is the
//! flight loop's job, not the vehicle's.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use teleop_control::ParamError;
use teleop_control::error::positive;

use super::quadrotor::Quadrotor;

/// Parameters of [`Failsafe`].
///
/// Defaults: 0.5 s of silence (PX4's `COM_OF_LOSS_T` is 1 s by default;
/// the AscTec LL reacts within a fraction of a second; 0.5 s is 50 flight
/// periods at 100 Hz, far beyond any jitter of a healthy loop), descent at
/// 0.5 m/s (PX4's `MPC_LAND_SPEED` default 0.7 m/s, slower for a small
/// indoor vehicle), attitude levelled with a 4 1/s rate gain (a 0.25 s
/// time constant) and the vertical speed held with a 2 1/s gain.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FailsafeParams {
    /// Silence after which the vehicle takes over, s.
    pub timeout: f64,
    /// Descent speed while in failsafe, m/s (NED `ż`, positive down).
    pub descent_rate: f64,
    /// Gain from tilt to levelling body rate, 1/s.
    pub level_gain: f64,
    /// Gain from vertical-speed error to acceleration, 1/s.
    pub climb_gain: f64,
}

impl Default for FailsafeParams {
    fn default() -> Self {
        Self {
            timeout: 0.5,
            descent_rate: 0.5,
            level_gain: 4.0,
            climb_gain: 2.0,
        }
    }
}

impl FailsafeParams {
    /// Checks every field; names the first bad one.
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("quadrotor.failsafe.timeout", self.timeout)?;
        positive("quadrotor.failsafe.descent_rate", self.descent_rate)?;
        positive("quadrotor.failsafe.level_gain", self.level_gain)?;
        positive("quadrotor.failsafe.climb_gain", self.climb_gain)
    }
}

/// The failsafe's watch over the command stream and its law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Failsafe {
    params: FailsafeParams,
    /// Time of the newest valid command, s (`None`: none yet).
    last_command: Option<f64>,
    engaged: bool,
    trips: u64,
}

impl Failsafe {
    /// A failsafe that has seen no command yet. Until the first command
    /// the vehicle is as it was handed over (hovering under its pilot's
    /// control); the watch starts with the first command.
    pub fn new(params: FailsafeParams) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(Self {
            params,
            last_command: None,
            engaged: false,
            trips: 0,
        })
    }

    /// A valid command arrived at `t` (s).
    pub fn command(&mut self, t: f64) {
        self.last_command = Some(t);
    }

    /// Whether the vehicle is in its failsafe at `t` (s); counts each
    /// entry into it.
    pub fn update(&mut self, t: f64) -> bool {
        let silent = self
            .last_command
            .is_some_and(|c| t - c > self.params.timeout);
        if silent && !self.engaged {
            self.trips += 1;
        }
        self.engaged = silent;
        silent
    }

    /// Whether the failsafe was engaged at the last [`update`](Self::update).
    pub fn engaged(&self) -> bool {
        self.engaged
    }

    /// How many times the failsafe took over.
    pub fn trips(&self) -> u64 {
        self.trips
    }

    /// Thrust (N) and body rates (rad/s) that level `quad` and bring it
    /// down at the descent rate; zero (motors off) once it is on the
    /// ground. Uses the nominal mass, as the vehicle's own controller does.
    pub fn law(&self, quad: &Quadrotor) -> (f64, Vector3<f64>) {
        if quad.on_ground() {
            return (0.0, Vector3::zeros());
        }
        let p = quad.params();
        let e3 = Vector3::z();
        // World down expressed in the body frame; rates about e₃ × it turn
        // the body's down axis b₃ = R e₃ toward e₃ (level), yaw untouched.
        let down_in_body = quad.attitude().inverse() * e3;
        let rates = e3.cross(&down_in_body) * self.params.level_gain;
        // NED: z̈ = g − λ cos θ / m with cos θ = b₃·e₃; hold ż at the
        // descent rate. cos θ is floored so a steep tilt does not ask for
        // a huge thrust while it levels.
        let cos_tilt = (quad.attitude() * e3).dot(&e3).max(0.5);
        let vz = quad.velocity().z;
        let accel = self.params.climb_gain * (self.params.descent_rate - vz);
        let thrust = p.nominal_mass * (p.gravity - accel) / cos_tilt;
        (thrust.clamp(0.0, p.max_thrust), rates)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::{QuadrotorInput, QuadrotorParams};
    use nalgebra::Rotation3;

    /// A tilted vehicle flying sideways at 3 m/s, 2 m up, whose commands
    /// stopped at t = 0: the failsafe takes over after its timeout, levels
    /// it, brings it down at the descent rate and stops the motors on the
    /// ground.
    #[test]
    fn a_silent_command_link_levels_the_vehicle_and_lands_it() {
        let params = QuadrotorParams::default();
        let mut quad = Quadrotor::at(params, Vector3::new(0.0, 0.0, -2.0)).unwrap();
        let mut s = *quad.state();
        s.velocity = Vector3::new(3.0, 0.0, 0.0);
        s.attitude = Rotation3::from_euler_angles(0.3, -0.2, 0.0);
        quad.set_state(s).unwrap();
        let mut fs = Failsafe::new(FailsafeParams::default()).unwrap();
        fs.command(0.0);
        let dt = 0.001;
        let (mut t, mut landed_at, mut max_descent) = (0.0, None, 0.0f64);
        let mut last_command = (params.true_mass * params.gravity, Vector3::zeros());
        while t < 12.0 {
            t += dt;
            let (thrust, rates) = if fs.update(t) {
                fs.law(&quad)
            } else {
                last_command
            };
            last_command = (thrust, rates);
            quad.step(
                dt,
                &QuadrotorInput {
                    thrust,
                    rates,
                    disturbance: Vector3::zeros(),
                },
            )
            .unwrap();
            if t > 2.0 && !quad.on_ground() {
                max_descent = max_descent.max(quad.velocity().z);
            }
            if landed_at.is_none() && quad.on_ground() {
                landed_at = Some(t);
            }
        }
        assert!(!fs.update(0.4) || fs.trips() == 1);
        assert_eq!(fs.trips(), 1);
        let landed_at = landed_at.expect("the failsafe never landed the vehicle");
        // 2 m at 0.5 m/s once levelled: about 4-5 s after the timeout.
        assert!((3.0..8.0).contains(&landed_at), "landed at {landed_at} s");
        assert!(
            max_descent < 1.5 * FailsafeParams::default().descent_rate,
            "descended at {max_descent} m/s"
        );
        let level = (quad.attitude() * Vector3::z()).dot(&Vector3::z());
        assert!(level > 0.99, "not level on the ground: cos tilt {level}");
        assert_eq!(fs.law(&quad), (0.0, Vector3::zeros()), "motors not off");
        assert!(quad.velocity().norm() < 0.05, "{:?}", quad.velocity());
    }

    /// Without the failsafe (the last command held) the same vehicle keeps
    /// its tilt and flies away: the test above fails on a vehicle that
    /// does nothing on silence.
    #[test]
    fn without_the_failsafe_the_last_command_flies_on() {
        let params = QuadrotorParams::default();
        let mut quad = Quadrotor::at(params, Vector3::new(0.0, 0.0, -2.0)).unwrap();
        let mut s = *quad.state();
        s.attitude = Rotation3::from_euler_angles(0.3, -0.2, 0.0);
        quad.set_state(s).unwrap();
        let held = QuadrotorInput {
            thrust: params.true_mass * params.gravity,
            rates: Vector3::zeros(),
            disturbance: Vector3::zeros(),
        };
        for _ in 0..3000 {
            quad.step(0.001, &held).unwrap();
        }
        let drift = (quad.position() - Vector3::new(0.0, 0.0, -2.0)).norm();
        assert!(drift > 2.0, "drifted only {drift} m in 3 s");
    }

    #[test]
    fn no_command_yet_means_no_failsafe_and_a_new_command_ends_it() {
        let mut fs = Failsafe::new(FailsafeParams::default()).unwrap();
        assert!(!fs.update(100.0), "armed before the first command");
        fs.command(100.0);
        assert!(!fs.update(100.5));
        assert!(fs.update(100.6));
        fs.command(100.7);
        assert!(!fs.update(100.7));
        assert!(fs.update(101.3));
        assert_eq!(fs.trips(), 2);
    }

    #[test]
    fn bad_parameters_are_named() {
        let p = FailsafeParams {
            timeout: 0.0,
            ..Default::default()
        };
        let e = Failsafe::new(p).unwrap_err();
        assert!(
            format!("{e:?}").contains("quadrotor.failsafe.timeout"),
            "{e:?}"
        );
    }
}
