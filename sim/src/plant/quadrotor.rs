//! The quadrotor of (4.1)-(4.2) on SE(3), NED frame: `m ẍ = -λ R e₃ + m g e₃
//! + δ`, `Ṙ = R S(ω)`, with thrust `λ` and body rates `ω` as inputs.

use nalgebra::{Rotation3, SVector, Vector3};
use serde::{Deserialize, Serialize};
use teleop_control::ParamError;
use teleop_control::error::{finite, non_negative, positive};

use super::PlantError;
use super::error::{all_finite, check_dt};
use super::so3;
use crate::integrate::rk4;

/// Parameters of [`Quadrotor`].
///
/// Defaults: an AscTec Hummingbird with Vicon markers (ch. 5.2): 0.71 kg,
/// true mass equal to the nominal one; four motors of about 5 N: 20 N
/// total thrust; g = 9.81 m/s²; ideal rate loop (`rate_lag = 0`: (4.2)
/// with `ω` the input, as the thesis assumes); ground at NED `z = 0`, skid
/// friction coefficient 0.5.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct QuadrotorParams {
    /// The mass the controller is told, kg (read by scenarios, not used
    /// by the dynamics).
    pub nominal_mass: f64,
    /// The mass `m` the dynamics (4.1) use, kg (differs from
    /// `nominal_mass` in mass-error scenarios, ch. 4.2.2).
    pub true_mass: f64,
    /// Gravitational acceleration `g`, m/s².
    pub gravity: f64,
    /// Largest thrust `λ`, N (the thrust is clamped to `[0, max_thrust]`:
    /// fixed-pitch rotors cannot push downwards).
    pub max_thrust: f64,
    /// Time constant of the onboard body-rate loop, s (`0` = ideal).
    pub rate_lag: f64,
    /// Whether the ground plane exists.
    pub ground_contact: bool,
    /// NED `z` of the ground, m (`z >= ground_z` is on or below it).
    pub ground_z: f64,
    /// Coulomb friction coefficient between skids and ground.
    pub ground_friction: f64,
    /// What the vehicle does by itself when its commands stop
    /// (`[quadrotor.failsafe]`; used by the plant of a real-time run).
    pub failsafe: super::failsafe::FailsafeParams,
}

impl Default for QuadrotorParams {
    fn default() -> Self {
        Self {
            nominal_mass: 0.71,
            true_mass: 0.71,
            gravity: 9.81,
            max_thrust: 20.0,
            rate_lag: 0.0,
            ground_contact: true,
            ground_z: 0.0,
            ground_friction: 0.5,
            failsafe: super::failsafe::FailsafeParams::default(),
        }
    }
}

impl QuadrotorParams {
    /// Checks every field; names the first bad one.
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("quadrotor.nominal_mass", self.nominal_mass)?;
        positive("quadrotor.true_mass", self.true_mass)?;
        non_negative("quadrotor.gravity", self.gravity)?;
        positive("quadrotor.max_thrust", self.max_thrust)?;
        non_negative("quadrotor.rate_lag", self.rate_lag)?;
        finite("quadrotor.ground_z", self.ground_z)?;
        non_negative("quadrotor.ground_friction", self.ground_friction)?;
        self.failsafe.validate()
    }
}

/// State on SE(3) × rates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct QuadrotorState {
    /// Position `x` of (4.1) in the inertial NED frame, m.
    pub position: Vector3<f64>,
    /// Velocity `ẋ`, m/s.
    pub velocity: Vector3<f64>,
    /// Attitude `R` of (4.2): body NED frame w.r.t. the inertial one.
    pub attitude: Rotation3<f64>,
    /// Actual body rates `ω` (equal to the command with an ideal rate loop).
    pub rates: Vector3<f64>,
}

impl Default for QuadrotorState {
    fn default() -> Self {
        Self {
            position: Vector3::zeros(),
            velocity: Vector3::zeros(),
            attitude: Rotation3::identity(),
            rates: Vector3::zeros(),
        }
    }
}

impl QuadrotorState {
    fn is_finite(&self) -> bool {
        all_finite(
            self.position
                .iter()
                .chain(self.velocity.iter())
                .chain(self.attitude.matrix().iter())
                .chain(self.rates.iter()),
        )
    }
}

/// Inputs of (4.1)-(4.2) held over a step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct QuadrotorInput {
    /// Commanded thrust `λ`, N (along the body down axis, so it lifts).
    pub thrust: f64,
    /// Commanded body rates `ω`, rad/s.
    pub rates: Vector3<f64>,
    /// Cartesian disturbance `δ` of (4.1) (wind), N, inertial frame.
    pub disturbance: Vector3<f64>,
}

/// The quadrotor (4.1)-(4.2).
///
/// Attitude: `R(t) = R₀ exp(S(θ(t)))` with `θ(t) = ∫₀ᵗ ω`; exact for an
/// ideal rate loop (constant `ω` over the step), the first Magnus term
/// (error `O(dt³)`) with the lag. Translation: RK4 with `R(t)` evaluated at
/// each RK4 node, not frozen at the step start. `R` is re-orthonormalised
/// after every step. Ground: a post-step projection: below the ground the
/// position is clamped to it and the downward velocity removed (a perfectly
/// inelastic, passive contact); while pressed onto the ground the skids
/// stick if the horizontal force is within `μ N`, else slide with kinetic
/// friction. The contact acts on translation only.
#[derive(Debug, Clone, PartialEq)]
pub struct Quadrotor {
    params: QuadrotorParams,
    state: QuadrotorState,
    applied_thrust: f64,
    on_ground: bool,
    rejected: u64,
}

impl Quadrotor {
    /// A quadrotor in the given (finite) state.
    pub fn new(params: QuadrotorParams, state: QuadrotorState) -> Result<Self, ParamError> {
        params.validate()?;
        if !state.is_finite() {
            return Err(ParamError::new("quadrotor.state", "must be finite"));
        }
        let mut q = Self {
            params,
            state,
            applied_thrust: 0.0,
            on_ground: false,
            rejected: 0,
        };
        q.state.attitude = so3::orthonormalize(q.state.attitude.matrix());
        if params.ground_contact && q.state.position.z >= params.ground_z {
            q.state.position.z = params.ground_z;
            q.state.velocity.z = q.state.velocity.z.min(0.0);
            q.on_ground = true;
        }
        Ok(q)
    }

    /// At rest, level, at NED position `position`.
    pub fn at(params: QuadrotorParams, position: Vector3<f64>) -> Result<Self, ParamError> {
        Self::new(
            params,
            QuadrotorState {
                position,
                ..QuadrotorState::default()
            },
        )
    }

    /// Rate at time `t` into the step and its integral `θ(t)`.
    fn rate_profile(&self, w_cmd: &Vector3<f64>, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        let tau = self.params.rate_lag;
        if tau == 0.0 {
            (*w_cmd, w_cmd * t)
        } else {
            let w0 = self.state.rates;
            let decay = (-t / tau).exp();
            let w = w_cmd + (w0 - w_cmd) * decay;
            let theta = w_cmd * t + (w0 - w_cmd) * (tau * -(-t / tau).exp_m1());
            (w, theta)
        }
    }

    /// Advance by `dt` under `input`. A non-finite input or bad `dt` is
    /// refused: state unchanged, counted, error returned.
    pub fn step(&mut self, dt: f64, input: &QuadrotorInput) -> Result<(), PlantError> {
        let r = self.try_step(dt, input);
        if r.is_err() {
            self.rejected += 1;
        }
        r
    }

    fn try_step(&mut self, dt: f64, input: &QuadrotorInput) -> Result<(), PlantError> {
        check_dt(dt)?;
        let inputs = [input.thrust];
        if !all_finite(
            inputs
                .iter()
                .chain(input.rates.iter())
                .chain(input.disturbance.iter()),
        ) {
            return Err(PlantError::NonFiniteInput);
        }
        let p = self.params;
        let lambda = input.thrust.clamp(0.0, p.max_thrust);
        let r0 = self.state.attitude;
        let (_, th_half) = self.rate_profile(&input.rates, 0.5 * dt);
        let (w_end, th_end) = self.rate_profile(&input.rates, dt);
        let r_half = r0 * so3::exp(&th_half);
        let r_end = r0 * so3::exp(&th_end);
        let e3 = Vector3::z();
        let thrust_dir = [-(r0 * e3), -(r_half * e3), -(r_end * e3)];
        let m = p.true_mass;
        let gravity_and_wind = e3 * p.gravity + input.disturbance / m;
        let (quarter, three_quarters) = (0.25 * dt, 0.75 * dt);
        let x0 = SVector::<f64, 6>::new(
            self.state.position.x,
            self.state.position.y,
            self.state.position.z,
            self.state.velocity.x,
            self.state.velocity.y,
            self.state.velocity.z,
        );
        let x1 = rk4(0.0, &x0, dt, |t, s| {
            // rk4 evaluates exactly at 0, dt/2 and dt.
            let d = if t < quarter {
                thrust_dir[0]
            } else if t < three_quarters {
                thrust_dir[1]
            } else {
                thrust_dir[2]
            };
            let a = d * (lambda / m) + gravity_and_wind;
            SVector::<f64, 6>::new(s[3], s[4], s[5], a.x, a.y, a.z)
        });
        let mut next = QuadrotorState {
            position: x1.fixed_rows::<3>(0).into_owned(),
            velocity: x1.fixed_rows::<3>(3).into_owned(),
            attitude: so3::orthonormalize(r_end.matrix()),
            rates: w_end,
        };
        let mut on_ground = false;
        if p.ground_contact && next.position.z >= p.ground_z {
            on_ground = true;
            next.position.z = p.ground_z;
            next.velocity.z = next.velocity.z.min(0.0);
            // Net force along +z (down) at the end of the step: the normal
            // load if positive.
            let f = thrust_dir[2] * lambda + e3 * (m * p.gravity) + input.disturbance;
            let normal = f.z.max(0.0);
            let limit = p.ground_friction * normal;
            let f_h = Vector3::new(f.x, f.y, 0.0);
            let v_h = Vector3::new(next.velocity.x, next.velocity.y, 0.0);
            let v_h0 = Vector3::new(self.state.velocity.x, self.state.velocity.y, 0.0);
            if v_h0.norm() == 0.0 && f_h.norm() <= limit {
                // Stuck: the skids do not move.
                next.position.x = self.state.position.x;
                next.position.y = self.state.position.y;
                next.velocity.x = 0.0;
                next.velocity.y = 0.0;
            } else {
                // Sliding: kinetic friction removes up to μ N dt / m of speed.
                let speed = v_h.norm();
                let loss = limit * dt / m;
                let scale = if speed > loss {
                    (speed - loss) / speed
                } else {
                    0.0
                };
                next.velocity.x *= scale;
                next.velocity.y *= scale;
            }
        }
        if !next.is_finite() {
            return Err(PlantError::NonFiniteState);
        }
        self.state = next;
        self.applied_thrust = lambda;
        self.on_ground = on_ground;
        Ok(())
    }

    /// The current state.
    pub fn state(&self) -> &QuadrotorState {
        &self.state
    }

    /// Position `x` (NED), m.
    pub fn position(&self) -> Vector3<f64> {
        self.state.position
    }

    /// Velocity `ẋ` (NED), m/s.
    pub fn velocity(&self) -> Vector3<f64> {
        self.state.velocity
    }

    /// Attitude `R`.
    pub fn attitude(&self) -> Rotation3<f64> {
        self.state.attitude
    }

    /// The thrust actually applied in the last accepted step (clamped), N.
    pub fn applied_thrust(&self) -> f64 {
        self.applied_thrust
    }

    /// Whether the vehicle rests on (was clamped to) the ground.
    pub fn on_ground(&self) -> bool {
        self.on_ground
    }

    /// The parameters (scenarios read `nominal_mass` from here).
    pub fn params(&self) -> &QuadrotorParams {
        &self.params
    }

    /// Replace the state (scenario resets). A non-finite state is refused.
    pub fn set_state(&mut self, state: QuadrotorState) -> Result<(), PlantError> {
        if !state.is_finite() {
            self.rejected += 1;
            return Err(PlantError::NonFiniteInput);
        }
        self.state = state;
        self.state.attitude = so3::orthonormalize(state.attitude.matrix());
        Ok(())
    }

    /// How many steps were refused so far.
    pub fn rejected_steps(&self) -> u64 {
        self.rejected
    }
}

super::impl_plant!(Quadrotor, QuadrotorInput, QuadrotorState);

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix3;

    fn hover_input(p: &QuadrotorParams) -> QuadrotorInput {
        QuadrotorInput {
            thrust: p.true_mass * p.gravity,
            rates: Vector3::zeros(),
            disturbance: Vector3::zeros(),
        }
    }

    /// Independent Rodrigues formula for the closed-form check.
    fn rodrigues(axis: Vector3<f64>, angle: f64) -> Matrix3<f64> {
        let k = axis.normalize();
        let kx = Matrix3::new(0.0, -k.z, k.y, k.z, 0.0, -k.x, -k.y, k.x, 0.0);
        Matrix3::identity() + kx * angle.sin() + kx * kx * (1.0 - angle.cos())
    }

    #[test]
    fn defaults_validate_and_bad_fields_are_named() {
        QuadrotorParams::default().validate().unwrap();
        let p = QuadrotorParams {
            true_mass: 0.0,
            ..QuadrotorParams::default()
        };
        assert_eq!(p.validate().unwrap_err().field, "quadrotor.true_mass");
    }

    #[test]
    fn hover_at_mg_stays_put() {
        let p = QuadrotorParams::default();
        let mut q = Quadrotor::at(p, Vector3::new(0.5, -0.3, -1.2)).unwrap();
        for _ in 0..5000 {
            q.step(0.02, &hover_input(&p)).unwrap();
        }
        assert!((q.position() - Vector3::new(0.5, -0.3, -1.2)).norm() < 1e-9);
        assert!(q.velocity().norm() < 1e-10);
        assert!(!q.on_ground());
    }

    #[test]
    fn free_fall_matches_half_g_t_squared_then_lands() {
        let p = QuadrotorParams::default();
        let mut q = Quadrotor::at(p, Vector3::new(0.0, 0.0, -10.0)).unwrap();
        let off = QuadrotorInput::default();
        for _ in 0..100 {
            q.step(0.01, &off).unwrap();
        }
        // After 1 s: fell g/2 (down is +z in NED).
        assert!((q.position().z - (-10.0 + 0.5 * 9.81)).abs() < 1e-12);
        assert!((q.velocity().z - 9.81).abs() < 1e-12);
        for _ in 0..200 {
            q.step(0.01, &off).unwrap();
            assert!(q.position().z <= 0.0, "fell through the ground");
        }
        assert!(q.on_ground());
        assert_eq!(q.position().z, 0.0);
        assert_eq!(q.velocity().z, 0.0);
        // And it can take off again.
        let up = QuadrotorInput {
            thrust: 1.2 * 0.71 * 9.81,
            ..off
        };
        for _ in 0..50 {
            q.step(0.01, &up).unwrap();
        }
        assert!(q.position().z < -0.01 && !q.on_ground());
    }

    #[test]
    fn constant_body_rate_gives_the_exact_rotation() {
        let p = QuadrotorParams::default();
        let r0 = Rotation3::new(Vector3::new(0.1, -0.2, 0.3));
        let s = QuadrotorState {
            position: Vector3::new(0.0, 0.0, -5.0),
            attitude: r0,
            ..QuadrotorState::default()
        };
        let mut q = Quadrotor::new(p, s).unwrap();
        let w = Vector3::new(0.4, -1.1, 0.7);
        let input = QuadrotorInput {
            thrust: 7.0,
            rates: w,
            disturbance: Vector3::zeros(),
        };
        for _ in 0..1000 {
            q.step(0.002, &input).unwrap();
        }
        let expected = r0.matrix() * rodrigues(w, w.norm() * 2.0);
        assert!((q.attitude().matrix() - expected).norm() < 1e-12);
        assert_eq!(q.state().rates, w);
    }

    #[test]
    fn translation_uses_the_rotating_attitude_inside_the_step() {
        // Roll at constant rate a with thrust λ: R e₃ = (0, -sin at, cos at),
        // so ÿ = (λ/m) sin at, z̈ = g - (λ/m) cos at from rest:
        // v_y = (λ/(m a))(1 - cos at), v_z = g t - (λ/(m a)) sin at.
        let p = QuadrotorParams {
            ground_contact: false,
            ..QuadrotorParams::default()
        };
        let run = |dt: f64| {
            let mut q = Quadrotor::at(p, Vector3::zeros()).unwrap();
            let input = QuadrotorInput {
                thrust: 10.0,
                rates: Vector3::new(2.0, 0.0, 0.0),
                disturbance: Vector3::zeros(),
            };
            let n = (1.0 / dt).round() as usize;
            for _ in 0..n {
                q.step(dt, &input).unwrap();
            }
            q.velocity()
        };
        let (lam, m, a, t): (f64, f64, f64, f64) = (10.0, 0.71, 2.0, 1.0);
        let c = lam / (m * a);
        let vy = c * (1.0 - (a * t).cos());
        let vz = 9.81 * t - c * (a * t).sin();
        let v = run(0.02);
        assert!((v.y - vy).abs() < 1e-6 && (v.z - vz).abs() < 1e-6, "{v:?}");
        // Fourth order: halving dt cuts the error about 16x.
        let e1 = (run(0.05) - Vector3::new(0.0, vy, vz)).norm();
        let e2 = (run(0.025) - Vector3::new(0.0, vy, vz)).norm();
        assert!(e1 / e2 > 12.0, "ratio {}", e1 / e2);
    }

    #[test]
    fn attitude_stays_orthonormal_over_1e5_steps() {
        let p = QuadrotorParams {
            ground_contact: false,
            ..QuadrotorParams::default()
        };
        let mut q = Quadrotor::at(p, Vector3::zeros()).unwrap();
        for k in 0..100_000 {
            let t = k as f64 * 0.001;
            let input = QuadrotorInput {
                thrust: 7.0,
                rates: Vector3::new(3.0 * t.sin(), 2.0 * (1.3 * t).cos(), 1.0),
                disturbance: Vector3::zeros(),
            };
            q.step(0.001, &input).unwrap();
        }
        let r = q.attitude();
        let err = (r.matrix().transpose() * r.matrix() - Matrix3::identity()).norm();
        assert!(err < 1e-13, "{err}");
        assert!((r.matrix().determinant() - 1.0).abs() < 1e-13);
    }

    #[test]
    fn thrust_is_clamped_and_rate_lag_is_first_order() {
        let p = QuadrotorParams {
            rate_lag: 0.05,
            ground_contact: false,
            ..QuadrotorParams::default()
        };
        let mut q = Quadrotor::at(p, Vector3::zeros()).unwrap();
        let input = QuadrotorInput {
            thrust: 100.0,
            rates: Vector3::new(0.0, 0.0, 1.0),
            disturbance: Vector3::zeros(),
        };
        for _ in 0..50 {
            q.step(0.001, &input).unwrap();
        }
        assert_eq!(q.applied_thrust(), 20.0);
        let w = 1.0 - (-1.0f64).exp();
        assert!((q.state().rates.z - w).abs() < 1e-12);
        // Yaw angle = ∫ω = t - τ(1 - e^{-t/τ}) at t = τ.
        let yaw = 0.05 - 0.05 * (1.0 - (-1.0f64).exp());
        let expected = Rotation3::from_axis_angle(&Vector3::z_axis(), yaw);
        assert!((q.attitude().matrix() - expected.matrix()).norm() < 1e-12);
        let mut q = Quadrotor::at(p, Vector3::zeros()).unwrap();
        q.step(
            0.01,
            &QuadrotorInput {
                thrust: -3.0,
                ..input
            },
        )
        .unwrap();
        assert_eq!(q.applied_thrust(), 0.0);
    }

    #[test]
    fn wind_and_mass_error_enter_4_1() {
        // Hover thrust computed with the nominal mass, true mass 10 % larger:
        // sinks with g (1 - m_nom/m_true); a lateral δ accelerates δ/m.
        let p = QuadrotorParams {
            true_mass: 0.781,
            ground_contact: false,
            ..QuadrotorParams::default()
        };
        let mut q = Quadrotor::at(p, Vector3::zeros()).unwrap();
        let input = QuadrotorInput {
            thrust: p.nominal_mass * p.gravity,
            rates: Vector3::zeros(),
            disturbance: Vector3::new(0.2, 0.0, 0.0),
        };
        for _ in 0..100 {
            q.step(0.01, &input).unwrap();
        }
        let az = 9.81 * (1.0 - 0.71 / 0.781);
        assert!((q.velocity().z - az).abs() < 1e-12);
        assert!((q.velocity().x - 0.2 / 0.781).abs() < 1e-12);
    }

    #[test]
    fn skids_stick_on_the_ground_under_a_small_push() {
        let p = QuadrotorParams::default();
        let mut q = Quadrotor::at(p, Vector3::new(1.0, 2.0, 0.0)).unwrap();
        assert!(q.on_ground());
        let input = QuadrotorInput {
            thrust: 2.0,
            rates: Vector3::zeros(),
            disturbance: Vector3::new(0.5, 0.0, 0.0), // < 0.5 (m g - λ) ≈ 2.5 N
        };
        for _ in 0..100 {
            q.step(0.01, &input).unwrap();
        }
        assert_eq!(q.position(), Vector3::new(1.0, 2.0, 0.0));
        // A strong push slides it, and friction slows it when removed.
        let push = QuadrotorInput {
            disturbance: Vector3::new(5.0, 0.0, 0.0),
            ..input
        };
        for _ in 0..50 {
            q.step(0.01, &push).unwrap();
        }
        assert!(q.velocity().x > 0.0);
        for _ in 0..200 {
            q.step(
                0.01,
                &QuadrotorInput {
                    disturbance: Vector3::zeros(),
                    ..input
                },
            )
            .unwrap();
        }
        assert_eq!(q.velocity().x, 0.0);
    }

    #[test]
    fn non_finite_input_is_rejected_without_state_change() {
        let p = QuadrotorParams::default();
        let mut q = Quadrotor::at(p, Vector3::new(0.0, 0.0, -1.0)).unwrap();
        q.step(0.01, &hover_input(&p)).unwrap();
        let before = *q.state();
        for bad in [
            QuadrotorInput {
                thrust: f64::NAN,
                ..hover_input(&p)
            },
            QuadrotorInput {
                rates: Vector3::new(0.0, f64::INFINITY, 0.0),
                ..hover_input(&p)
            },
            QuadrotorInput {
                disturbance: Vector3::new(f64::NAN, 0.0, 0.0),
                ..hover_input(&p)
            },
        ] {
            assert_eq!(q.step(0.01, &bad), Err(PlantError::NonFiniteInput));
        }
        assert_eq!(
            q.step(f64::NAN, &hover_input(&p)),
            Err(PlantError::InvalidDt)
        );
        assert_eq!(*q.state(), before);
        assert_eq!(q.rejected_steps(), 4);
    }
}
