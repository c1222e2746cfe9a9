//! The 2-DOF linear master joystick of (3.5), `h_i q̈_i = c_i + f_i`, with
//! the physical friction a real device adds and the mechanical end stops of
//! its travel (both dissipative only).

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use teleop_control::ParamError;
use teleop_control::error::{non_negative, positive};

use super::PlantError;
use super::error::{all_finite, check_dt};
use super::friction_axis::FrictionAxis;

/// Parameters of [`Joystick`]; index 0 is `q₁` (gas pedal), 1 is `q₂`
/// (steering wheel).
///
/// Defaults: the thesis drives the WMR with two axes of a Phantom Desktop
/// (ch. 5.1), so `h_i = 0.045 kg`, the Phantom Desktop's apparent tip mass
/// (SensAble spec). Viscous damping `0.01 N s/m` is an estimate of a light
/// backdrivable mechanism (not in the spec; a 4.5 s decay time). Coulomb
/// friction and stiction `0.06 N` (the Phantom Desktop's quoted backdrive
/// friction) on `q₂` only, where the thesis observed it (ch. 5.1: "`q₂` does
/// not return to zero ... due to the friction for the `q₂`-DOF"); `q₁` is
/// frictionless, as (3.5) assumes. End stops at `q₁ = ±60 mm` and `q₂ =
/// ±80 mm`: the Phantom Desktop's 120 mm depth (the gas pedal pushes
/// towards and away from the user) and 160 mm width (the steering wheel
/// moves left and right) of its 160 × 120 × 120 mm workspace.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct JoystickParams {
    /// Masses `h_i` of (3.5), kg.
    pub mass: [f64; 2],
    /// Viscous damping of the mechanism, N s/m (not the controller's `b_i`).
    pub damping: [f64; 2],
    /// Kinetic (Coulomb) friction while moving, N.
    pub coulomb: [f64; 2],
    /// Static friction to break away from rest, N (`>= coulomb`).
    pub stiction: [f64; 2],
    /// Half travel of each axis, m: rigid, inelastic end stops at
    /// `q_i = ±travel_i` (`inf`: none, the bare (3.5)).
    pub travel: [f64; 2],
}

impl Default for JoystickParams {
    fn default() -> Self {
        Self {
            mass: [0.045, 0.045],
            damping: [0.01, 0.01],
            coulomb: [0.0, 0.06],
            stiction: [0.0, 0.06],
            travel: [0.06, 0.08],
        }
    }
}

impl JoystickParams {
    /// Checks every field; names the first bad one.
    pub fn validate(&self) -> Result<(), ParamError> {
        for i in 0..2 {
            positive("joystick.mass", self.mass[i])?;
            non_negative("joystick.damping", self.damping[i])?;
            non_negative("joystick.coulomb", self.coulomb[i])?;
            non_negative("joystick.stiction", self.stiction[i])?;
            if self.travel[i].is_nan() || self.travel[i] <= 0.0 {
                return Err(ParamError::new(
                    "joystick.travel",
                    "must be > 0 (inf = no end stops)",
                ));
            }
            if self.stiction[i] < self.coulomb[i] {
                return Err(ParamError::new(
                    "joystick.stiction",
                    "must be >= joystick.coulomb",
                ));
            }
        }
        Ok(())
    }

    fn axis(&self, i: usize) -> FrictionAxis {
        FrictionAxis {
            mass: self.mass[i],
            viscous: self.damping[i],
            coulomb: self.coulomb[i],
            stiction: self.stiction[i],
        }
    }
}

/// Configuration `q` and velocity `q̇` of the joystick (3.5).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct JoystickState {
    /// `(q₁, q₂)`, m.
    pub q: Vector2<f64>,
    /// `(q̇₁, q̇₂)`, m/s.
    pub qd: Vector2<f64>,
}

/// Forces acting on the joystick during a step, held constant (ZOH).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JoystickInput {
    /// Control forces `(c₁, c₂)` of (3.5), N.
    pub control: Vector2<f64>,
    /// Human forces `(f₁, f₂)` of (3.5), N.
    pub human: Vector2<f64>,
}

/// The master joystick (3.5), integrated in closed form per axis (see
/// [`FrictionAxis`]): exact for any `dt`, so the energy balance `Δ(½hq̇²) =
/// ∫(c+f)q̇ - dissipation` holds to round-off.
///
/// The end stops are rigid and inelastic: a step that would carry `q_i`
/// past `±travel_i` ends on the stop with no outward velocity. Such a step
/// only removes energy: with the force `F` held over the step, the
/// free motion has `Δ(½hq̇²) ≤ F Δq_free`, and the stopped one has
/// `Δ(½hq̇²) ≤ 0 ≤ F Δq` (F outward) or `≤ F Δq_free ≤ F Δq` (F inward), so
/// `∫(c+f)q̇` still bounds the kinetic energy change from above.
#[derive(Debug, Clone, PartialEq)]
pub struct Joystick {
    params: JoystickParams,
    state: JoystickState,
    rejected: u64,
}

impl Joystick {
    /// A joystick at rest at `q = 0`.
    pub fn new(params: JoystickParams) -> Result<Self, ParamError> {
        Self::with_state(params, JoystickState::default())
    }

    /// A joystick in the given initial state (must be finite).
    pub fn with_state(params: JoystickParams, state: JoystickState) -> Result<Self, ParamError> {
        params.validate()?;
        if !all_finite(state.q.iter().chain(state.qd.iter())) {
            return Err(ParamError::new("joystick.state", "must be finite"));
        }
        Ok(Self {
            params,
            state,
            rejected: 0,
        })
    }

    /// Advance by `dt` under `input` (3.5). A non-finite input or bad `dt`
    /// is refused: state unchanged, counted, error returned.
    pub fn step(&mut self, dt: f64, input: &JoystickInput) -> Result<(), PlantError> {
        let r = self.try_step(dt, input);
        if r.is_err() {
            self.rejected += 1;
        }
        r
    }

    fn try_step(&mut self, dt: f64, input: &JoystickInput) -> Result<(), PlantError> {
        check_dt(dt)?;
        if !all_finite(input.control.iter().chain(input.human.iter())) {
            return Err(PlantError::NonFiniteInput);
        }
        let mut next = self.state;
        for i in 0..2 {
            let force = input.control[i] + input.human[i];
            let m = self.params.axis(i).advance(self.state.qd[i], force, dt);
            // Before the stops clamp it: an overflowing motion is refused.
            if !(m.displacement.is_finite() && m.velocity.is_finite()) {
                return Err(PlantError::NonFiniteState);
            }
            next.q[i] += m.displacement;
            next.qd[i] = m.velocity;
            let limit = self.params.travel[i];
            if next.q[i] > limit {
                next.q[i] = limit;
                next.qd[i] = next.qd[i].min(0.0);
            } else if next.q[i] < -limit {
                next.q[i] = -limit;
                next.qd[i] = next.qd[i].max(0.0);
            }
        }
        if !all_finite(next.q.iter().chain(next.qd.iter())) {
            return Err(PlantError::NonFiniteState);
        }
        self.state = next;
        Ok(())
    }

    /// The current state.
    pub fn state(&self) -> &JoystickState {
        &self.state
    }

    /// Configuration `q`.
    pub fn q(&self) -> Vector2<f64> {
        self.state.q
    }

    /// Velocity `q̇`.
    pub fn qd(&self) -> Vector2<f64> {
        self.state.qd
    }

    /// Kinetic energy `½ Σ h_i q̇_i²`, J (the master storage of Th. 3.1).
    pub fn kinetic_energy(&self) -> f64 {
        (0..2)
            .map(|i| 0.5 * self.params.mass[i] * self.state.qd[i] * self.state.qd[i])
            .sum()
    }

    /// The parameters.
    pub fn params(&self) -> &JoystickParams {
        &self.params
    }

    /// Replace the state (scenario resets). A non-finite state is refused.
    pub fn set_state(&mut self, state: JoystickState) -> Result<(), PlantError> {
        if !all_finite(state.q.iter().chain(state.qd.iter())) {
            self.rejected += 1;
            return Err(PlantError::NonFiniteInput);
        }
        self.state = state;
        Ok(())
    }

    /// How many steps were refused so far.
    pub fn rejected_steps(&self) -> u64 {
        self.rejected
    }
}

super::impl_plant!(Joystick, JoystickInput, JoystickState);

#[cfg(test)]
mod tests {
    use super::*;

    fn frictionless(damping: f64) -> JoystickParams {
        JoystickParams {
            damping: [damping; 2],
            coulomb: [0.0; 2],
            stiction: [0.0; 2],
            travel: [f64::INFINITY; 2],
            ..JoystickParams::default()
        }
    }

    #[test]
    fn end_stops_hold_the_travel_and_only_dissipate() {
        // Pushed outward by a constant force, each axis ends on its stop,
        // at rest; without stops it keeps going.
        let push = JoystickInput {
            control: Vector2::new(0.5, -0.5),
            human: Vector2::zeros(),
        };
        let mut j = Joystick::new(JoystickParams::default()).unwrap();
        let mut free = Joystick::new(frictionless(0.01)).unwrap();
        let mut work = 0.0;
        for _ in 0..2000 {
            let q0 = j.q();
            j.step(0.001, &push).unwrap();
            free.step(0.001, &push).unwrap();
            work += push.control.dot(&(j.q() - q0));
            assert!(j.q()[0] <= 0.06 && j.q()[1] >= -0.08);
            // Passive: the kinetic energy never exceeds the work put in.
            assert!(j.kinetic_energy() <= work + 1e-15);
        }
        assert_eq!(j.q(), Vector2::new(0.06, -0.08));
        assert_eq!(j.qd(), Vector2::zeros());
        assert!(free.q()[0] > 0.5, "{:?}", free.q());
        // Pulled back inward, it leaves the stop at once.
        let pull = JoystickInput {
            control: -push.control,
            human: Vector2::zeros(),
        };
        j.step(0.001, &pull).unwrap();
        assert!(j.q()[0] < 0.06 && j.qd()[0] < 0.0);
        assert!(j.q()[1] > -0.08 && j.qd()[1] > 0.0);
        let mut p = JoystickParams::default();
        p.travel[0] = 0.0;
        assert_eq!(p.validate().unwrap_err().field, "joystick.travel");
    }

    #[test]
    fn defaults_validate_and_bad_fields_are_named() {
        JoystickParams::default().validate().unwrap();
        let mut p = JoystickParams::default();
        p.mass[1] = 0.0;
        assert_eq!(p.validate().unwrap_err().field, "joystick.mass");
        let mut p = JoystickParams::default();
        p.stiction[1] = 0.01;
        assert_eq!(p.validate().unwrap_err().field, "joystick.stiction");
        let mut p = JoystickParams::default();
        p.damping[0] = f64::NAN;
        assert_eq!(p.validate().unwrap_err().field, "joystick.damping");
    }

    #[test]
    fn free_motion_conserves_energy_and_damping_dissipates_it() {
        let s0 = JoystickState {
            q: Vector2::zeros(),
            qd: Vector2::new(0.2, -0.1),
        };
        let mut free = Joystick::with_state(frictionless(0.0), s0).unwrap();
        let mut damped = Joystick::with_state(frictionless(0.01), s0).unwrap();
        let e0 = free.kinetic_energy();
        let zero = JoystickInput::default();
        let mut last = e0;
        for _ in 0..5000 {
            free.step(0.001, &zero).unwrap();
            damped.step(0.001, &zero).unwrap();
            assert!(damped.kinetic_energy() < last);
            last = damped.kinetic_energy();
        }
        assert!((free.kinetic_energy() - e0).abs() < 1e-15);
        assert!((free.q() - Vector2::new(1.0, -0.5)).norm() < 1e-12);
        // Exact decay: E(t) = E0 e^{-2 b t / h} at t = 5 s.
        let expected = e0 * (-2.0 * 0.01 * 5.0 / 0.045f64).exp();
        assert!((damped.kinetic_energy() - expected).abs() < 1e-12 * e0);
    }

    #[test]
    fn constant_force_gives_the_parabola() {
        // h q̈ = c + f: q = (c+f) t²/(2h) with no damping.
        let mut j = Joystick::new(frictionless(0.0)).unwrap();
        let u = JoystickInput {
            control: Vector2::new(0.1, -0.3),
            human: Vector2::new(0.05, 0.1),
        };
        for _ in 0..1000 {
            j.step(0.001, &u).unwrap();
        }
        let expect = (u.control + u.human) / (2.0 * 0.045);
        assert!((j.q() - expect).norm() < 1e-12, "{:?}", j.q());
    }

    #[test]
    fn q2_friction_holds_against_a_weak_centring_force() {
        // The thesis's observation: q₂ stays off zero under a spring whose
        // force is below the stiction; q₁ (frictionless) returns.
        let s0 = JoystickState {
            q: Vector2::new(0.01, 0.01),
            qd: Vector2::zeros(),
        };
        let mut j = Joystick::with_state(JoystickParams::default(), s0).unwrap();
        let k = 5.0; // N/m: 0.05 N at 1 cm, below the 0.06 N stiction
        let b = 0.5;
        for _ in 0..20000 {
            let c = -j.q() * k - j.qd() * b;
            j.step(
                0.001,
                &JoystickInput {
                    control: c,
                    human: Vector2::zeros(),
                },
            )
            .unwrap();
        }
        assert!(j.q()[0].abs() < 1e-6);
        assert_eq!(j.q()[1], 0.01);
    }

    #[test]
    fn non_finite_input_is_rejected_without_state_change() {
        let mut j = Joystick::new(JoystickParams::default()).unwrap();
        j.step(
            0.001,
            &JoystickInput {
                control: Vector2::new(0.1, 0.0),
                human: Vector2::zeros(),
            },
        )
        .unwrap();
        let before = *j.state();
        let bad = JoystickInput {
            control: Vector2::new(f64::NAN, 0.0),
            human: Vector2::zeros(),
        };
        assert_eq!(j.step(0.001, &bad), Err(PlantError::NonFiniteInput));
        let inf = JoystickInput {
            control: Vector2::zeros(),
            human: Vector2::new(0.0, f64::INFINITY),
        };
        assert_eq!(j.step(0.001, &inf), Err(PlantError::NonFiniteInput));
        assert_eq!(
            j.step(f64::NAN, &JoystickInput::default()),
            Err(PlantError::InvalidDt)
        );
        assert_eq!(
            j.step(-1e-3, &JoystickInput::default()),
            Err(PlantError::InvalidDt)
        );
        assert_eq!(*j.state(), before);
        assert_eq!(j.rejected_steps(), 4);
        // Huge but finite force overflowing to infinity is caught too.
        let huge = JoystickInput {
            control: Vector2::new(f64::MAX, 0.0),
            human: Vector2::new(f64::MAX, 0.0),
        };
        assert!(j.step(1.0, &huge).is_err());
        assert_eq!(*j.state(), before);
    }
}
