//! A 3-DOF Phantom-like haptic device (4.34) in Cartesian coordinates:
//! `M q̈ = sat(τ) + f + f_stop - B_dev q̇` with a constant diagonal apparent
//! mass (so `C(q, q̇) = 0`), actuator saturation, and passive workspace stops.

use nalgebra::{SVector, Vector3};
use serde::{Deserialize, Serialize};
use teleop_control::ParamError;
use teleop_control::error::{all_positive, finite, non_negative, positive};

use super::PlantError;
use super::error::{all_finite, check_dt};
use crate::integrate::rk4;

/// How the commanded force is limited to `max_force`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ForceSaturation {
    /// Scale the whole vector so that `‖τ‖ ≤ max_force`: keeps the direction
    /// the controller asked for (default; what a haptic API's force clamp
    /// does).
    #[default]
    Norm,
    /// Clamp each Cartesian component to `±max_force` independently.
    PerAxis,
}

/// Parameters of [`Phantom`]. Device frame as in OpenHaptics: `x` right,
/// `y` up, `z` towards the user; origin at the workspace centre.
///
/// Defaults from the SensAble Phantom Desktop spec sheet: apparent tip mass
/// 0.045 kg, peak force 7.9 N (continuous 1.75 N is a thermal rating, not
/// modelled), nominal position resolution 0.023 mm, workspace 160 × 120 ×
/// 120 mm. Device damping 0.01 N s/m is an estimate (not in the spec).
/// Stops: 5000 N/m (stiffer than the 1.5-2.4 N/mm the device can render) and
/// 20 N s/m (damping ratio about 0.67 against the tip mass). Substeps of
/// 0.25 ms (four per 1 kHz servo tick): the stop force has a kink at
/// contact that drops RK4 to second order there, and at 1 ms a lossless
/// bounce gains or loses about 1 % of its energy, at 0.25 ms under 0.1 %.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PhantomParams {
    /// Diagonal of the apparent mass `M` of (4.34), kg.
    pub mass: [f64; 3],
    /// Device viscous damping per axis, N s/m (not the controller's `B`).
    pub damping: [f64; 3],
    /// Peak actuator force, N.
    pub max_force: f64,
    /// How the actuator force is saturated.
    pub saturation: ForceSaturation,
    /// Centre of the workspace box, m.
    pub workspace_center: [f64; 3],
    /// Half sizes of the workspace box, m.
    pub workspace_half_extent: [f64; 3],
    /// Stiffness of the mechanical stops, N/m.
    pub stop_stiffness: f64,
    /// Damping of the mechanical stops while penetrated, N s/m.
    pub stop_damping: f64,
    /// Encoder resolution for [`Phantom::encoder_position`], m (`0` = none).
    pub resolution: f64,
    /// Longest internal RK4 substep, s (the stops are stiff).
    pub max_substep: f64,
    /// Most substeps one `step` may take; a longer `dt` is refused.
    pub max_substeps: u32,
}

impl Default for PhantomParams {
    fn default() -> Self {
        Self {
            mass: [0.045; 3],
            damping: [0.01; 3],
            max_force: 7.9,
            saturation: ForceSaturation::Norm,
            workspace_center: [0.0; 3],
            workspace_half_extent: [0.08, 0.06, 0.06],
            stop_stiffness: 5000.0,
            stop_damping: 20.0,
            resolution: 0.023e-3,
            max_substep: 2.5e-4,
            max_substeps: 1000,
        }
    }
}

impl PhantomParams {
    /// Checks every field; names the first bad one.
    pub fn validate(&self) -> Result<(), ParamError> {
        all_positive("phantom.mass", &self.mass)?;
        for d in self.damping {
            non_negative("phantom.damping", d)?;
        }
        positive("phantom.max_force", self.max_force)?;
        for c in self.workspace_center {
            finite("phantom.workspace_center", c)?;
        }
        all_positive("phantom.workspace_half_extent", &self.workspace_half_extent)?;
        non_negative("phantom.stop_stiffness", self.stop_stiffness)?;
        non_negative("phantom.stop_damping", self.stop_damping)?;
        non_negative("phantom.resolution", self.resolution)?;
        positive("phantom.max_substep", self.max_substep)?;
        if self.max_substeps == 0 {
            return Err(ParamError::new("phantom.max_substeps", "must be >= 1"));
        }
        Ok(())
    }
}

/// Position and velocity of the device tip.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PhantomState {
    /// Tip position `q`, m.
    pub q: Vector3<f64>,
    /// Tip velocity `q̇`, m/s.
    pub qd: Vector3<f64>,
}

/// Forces on the device over a step (ZOH).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PhantomInput {
    /// Commanded actuator force `τ` of (4.34), N (saturated by the device).
    pub command: Vector3<f64>,
    /// Human force `f` of (4.34), N.
    pub human: Vector3<f64>,
}

/// The haptic device (4.34). The stops are unilateral spring-dampers
/// `max(0, k e + c ė)` on the penetration `e`: they can push the tip back
/// but never pull it, and they are passive (the stored `½ k e²` plus the
/// kinetic energy can only decrease through them).
#[derive(Debug, Clone, PartialEq)]
pub struct Phantom {
    params: PhantomParams,
    state: PhantomState,
    applied: Vector3<f64>,
    actuator_work: f64,
    rejected: u64,
}

impl Phantom {
    /// A device at rest at the workspace centre.
    pub fn new(params: PhantomParams) -> Result<Self, ParamError> {
        let c = Vector3::from(params.workspace_center);
        Self::with_state(
            params,
            PhantomState {
                q: c,
                qd: Vector3::zeros(),
            },
        )
    }

    /// A device in the given (finite) state.
    pub fn with_state(params: PhantomParams, state: PhantomState) -> Result<Self, ParamError> {
        params.validate()?;
        if !all_finite(state.q.iter().chain(state.qd.iter())) {
            return Err(ParamError::new("phantom.state", "must be finite"));
        }
        Ok(Self {
            params,
            state,
            applied: Vector3::zeros(),
            actuator_work: 0.0,
            rejected: 0,
        })
    }

    /// The actuator force the device can produce for the command `tau`.
    pub fn saturate(&self, tau: &Vector3<f64>) -> Vector3<f64> {
        let fmax = self.params.max_force;
        match self.params.saturation {
            ForceSaturation::Norm => {
                let n = tau.norm();
                if n > fmax { tau * (fmax / n) } else { *tau }
            }
            ForceSaturation::PerAxis => tau.map(|v| v.clamp(-fmax, fmax)),
        }
    }

    /// The stop force on the tip at `(q, q̇)`.
    pub fn stop_force(&self, q: &Vector3<f64>, qd: &Vector3<f64>) -> Vector3<f64> {
        let p = &self.params;
        let mut f = Vector3::zeros();
        for i in 0..3 {
            let hi = p.workspace_center[i] + p.workspace_half_extent[i];
            let lo = p.workspace_center[i] - p.workspace_half_extent[i];
            if q[i] > hi {
                f[i] = -(p.stop_stiffness * (q[i] - hi) + p.stop_damping * qd[i]).max(0.0);
            } else if q[i] < lo {
                f[i] = (p.stop_stiffness * (lo - q[i]) - p.stop_damping * qd[i]).max(0.0);
            }
        }
        f
    }

    /// Advance by `dt` under `input`. A non-finite input, bad `dt`, or a
    /// `dt` needing more than `max_substeps` substeps is refused: state
    /// unchanged, counted, error returned.
    pub fn step(&mut self, dt: f64, input: &PhantomInput) -> Result<(), PlantError> {
        let r = self.try_step(dt, input);
        if r.is_err() {
            self.rejected += 1;
        }
        r
    }

    fn try_step(&mut self, dt: f64, input: &PhantomInput) -> Result<(), PlantError> {
        check_dt(dt)?;
        if !all_finite(input.command.iter().chain(input.human.iter())) {
            return Err(PlantError::NonFiniteInput);
        }
        let n = (dt / self.params.max_substep).ceil();
        if n > f64::from(self.params.max_substeps) {
            return Err(PlantError::StepTooLong);
        }
        let applied = self.saturate(&input.command);
        let external = applied + input.human;
        let encoder_before = self.encoder_position();
        let mut x = SVector::<f64, 6>::new(
            self.state.q.x,
            self.state.q.y,
            self.state.q.z,
            self.state.qd.x,
            self.state.qd.y,
            self.state.qd.z,
        );
        // Far from every stop the motion is a damped mass under a constant
        // force, smooth and non-stiff: one RK4 step over dt is accurate to
        // ~((b/m) dt)⁵. Substeps are only needed where a stiff stop can be
        // reached within the step (twice the worst-case travel as margin).
        let mut clear = true;
        for i in 0..3 {
            let gap = self.params.workspace_half_extent[i]
                - (self.state.q[i] - self.params.workspace_center[i]).abs();
            let reach = self.state.qd[i].abs() * dt
                + 0.5 * external[i].abs() / self.params.mass[i] * dt * dt;
            clear &= gap > 2.0 * reach;
        }
        let n = if clear { 1 } else { n as u32 };
        if n > 0 {
            let h = dt / f64::from(n);
            for _ in 0..n {
                x = rk4(0.0, &x, h, |_, s| self.rhs(s, &external));
            }
        }
        if !all_finite(x.iter()) {
            return Err(PlantError::NonFiniteState);
        }
        self.state = PhantomState {
            q: x.fixed_rows::<3>(0).into_owned(),
            qd: x.fixed_rows::<3>(3).into_owned(),
        };
        self.applied = applied;
        self.actuator_work += applied.dot(&(self.encoder_position() - encoder_before));
        Ok(())
    }

    fn rhs(&self, s: &SVector<f64, 6>, external: &Vector3<f64>) -> SVector<f64, 6> {
        let q = s.fixed_rows::<3>(0).into_owned();
        let qd = s.fixed_rows::<3>(3).into_owned();
        let f = external + self.stop_force(&q, &qd);
        let mut out = SVector::<f64, 6>::zeros();
        for i in 0..3 {
            out[i] = qd[i];
            out[3 + i] = (f[i] - self.params.damping[i] * qd[i]) / self.params.mass[i];
        }
        out
    }

    /// The current state.
    pub fn state(&self) -> &PhantomState {
        &self.state
    }

    /// Tip position `q`.
    pub fn q(&self) -> Vector3<f64> {
        self.state.q
    }

    /// Tip velocity `q̇`.
    pub fn qd(&self) -> Vector3<f64> {
        self.state.qd
    }

    /// The actuator force actually applied during the last accepted step
    /// (the saturated command).
    pub fn applied_force(&self) -> Vector3<f64> {
        self.applied
    }

    /// `∫τᵀdq` of the applied (saturated) actuator force since the start,
    /// summed per step over the encoder positions \[J\]: the work the
    /// device's driver books from what it applied, which the master's
    /// books take instead of assuming its own force held
    /// ([`HapticMaster::measured_work`](teleop_control::master::HapticMaster::measured_work)).
    pub fn actuator_work(&self) -> f64 {
        self.actuator_work
    }

    /// `q` as the encoders report it: rounded to `resolution` per axis.
    pub fn encoder_position(&self) -> Vector3<f64> {
        let r = self.params.resolution;
        if r == 0.0 {
            self.state.q
        } else {
            self.state.q.map(|v| (v / r).round() * r)
        }
    }

    /// Kinetic energy `½ ‖q̇‖²_M`, J.
    pub fn kinetic_energy(&self) -> f64 {
        (0..3)
            .map(|i| 0.5 * self.params.mass[i] * self.state.qd[i] * self.state.qd[i])
            .sum()
    }

    /// Energy stored in the stops, `½ k e²` summed over penetrated axes, J.
    pub fn stop_energy(&self) -> f64 {
        let p = &self.params;
        (0..3)
            .map(|i| {
                let hi = p.workspace_center[i] + p.workspace_half_extent[i];
                let lo = p.workspace_center[i] - p.workspace_half_extent[i];
                let e = (self.state.q[i] - hi).max(lo - self.state.q[i]).max(0.0);
                0.5 * p.stop_stiffness * e * e
            })
            .sum()
    }

    /// The parameters.
    pub fn params(&self) -> &PhantomParams {
        &self.params
    }

    /// Replace the state (scenario resets). A non-finite state is refused.
    pub fn set_state(&mut self, state: PhantomState) -> Result<(), PlantError> {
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

super::impl_plant!(Phantom, PhantomInput, PhantomState);

#[cfg(test)]
mod tests {
    use super::*;

    fn lossless() -> PhantomParams {
        PhantomParams {
            damping: [0.0; 3],
            stop_damping: 0.0,
            ..PhantomParams::default()
        }
    }

    fn energy(p: &Phantom) -> f64 {
        p.kinetic_energy() + p.stop_energy()
    }

    #[test]
    fn defaults_validate_and_bad_fields_are_named() {
        PhantomParams::default().validate().unwrap();
        let p = PhantomParams {
            max_force: 0.0,
            ..PhantomParams::default()
        };
        assert_eq!(p.validate().unwrap_err().field, "phantom.max_force");
        let p = PhantomParams {
            workspace_half_extent: [0.08, -0.06, 0.06],
            ..PhantomParams::default()
        };
        assert_eq!(
            p.validate().unwrap_err().field,
            "phantom.workspace_half_extent"
        );
    }

    #[test]
    fn lossless_motion_bouncing_on_the_stops_conserves_energy() {
        let s0 = PhantomState {
            q: Vector3::zeros(),
            qd: Vector3::new(0.3, -0.2, 0.1),
        };
        let mut p = Phantom::with_state(lossless(), s0).unwrap();
        let e0 = energy(&p);
        let mut max_dev: f64 = 0.0;
        let mut hits = 0;
        for _ in 0..5000 {
            p.step(0.001, &PhantomInput::default()).unwrap();
            max_dev = max_dev.max((energy(&p) - e0).abs());
            if p.stop_energy() > 0.0 {
                hits += 1;
            }
        }
        assert!(hits > 0, "the test must exercise the stops");
        // RK4 error across the stop switches stays small.
        assert!(max_dev < 1e-3 * e0, "{max_dev} of {e0}");
    }

    #[test]
    fn damping_dissipates_energy_monotonically() {
        let s0 = PhantomState {
            q: Vector3::zeros(),
            qd: Vector3::new(0.3, -0.2, 0.1),
        };
        let mut p = Phantom::with_state(PhantomParams::default(), s0).unwrap();
        let e0 = energy(&p);
        let mut last = e0;
        for _ in 0..5000 {
            p.step(0.001, &PhantomInput::default()).unwrap();
            let e = energy(&p);
            assert!(e <= last * (1.0 + 1e-9), "{e} > {last}");
            last = e;
        }
        assert!(last < 0.5 * e0);
        // Everything remains inside the workspace up to a small penetration.
        assert!(p.q().x.abs() < 0.09 && p.q().y.abs() < 0.07);
    }

    #[test]
    fn free_space_with_damping_decays_exactly_like_the_exponential() {
        let s0 = PhantomState {
            q: Vector3::zeros(),
            qd: Vector3::new(0.01, 0.0, 0.0),
        };
        let mut p = Phantom::with_state(PhantomParams::default(), s0).unwrap();
        for _ in 0..1000 {
            p.step(0.001, &PhantomInput::default()).unwrap();
        }
        let v = 0.01 * (-0.01 / 0.045f64).exp();
        assert!((p.qd().x - v).abs() < 1e-14);
    }

    #[test]
    fn the_actuator_saturates_at_the_peak_force() {
        let mut p = Phantom::new(PhantomParams::default()).unwrap();
        let big = PhantomInput {
            command: Vector3::new(30.0, 40.0, 0.0),
            human: Vector3::zeros(),
        };
        p.step(0.001, &big).unwrap();
        let a = p.applied_force();
        assert!((a.norm() - 7.9).abs() < 1e-12);
        assert!((a.normalize() - Vector3::new(0.6, 0.8, 0.0)).norm() < 1e-12);
        // The motion is the saturated one: q̇ = F t / m.
        assert!((p.qd() - a * (0.001 / 0.045)).norm() < 1e-4 * a.norm());
        // Per-axis mode clamps components.
        let q = PhantomParams {
            saturation: ForceSaturation::PerAxis,
            ..PhantomParams::default()
        };
        let p = Phantom::new(q).unwrap();
        assert_eq!(
            p.saturate(&Vector3::new(30.0, -40.0, 1.0)),
            Vector3::new(7.9, -7.9, 1.0)
        );
        // Below the limit the command passes unchanged.
        let small = Vector3::new(1.0, -2.0, 0.5);
        assert_eq!(p.saturate(&small), small);
    }

    #[test]
    fn stops_push_but_never_pull() {
        let p = Phantom::new(PhantomParams::default()).unwrap();
        // Penetrating the +x stop by 1 mm, withdrawing fast: zero force.
        let f = p.stop_force(
            &Vector3::new(0.081, 0.0, 0.0),
            &Vector3::new(-1.0, 0.0, 0.0),
        );
        assert_eq!(f, Vector3::zeros());
        // At rest: the spring pushes back with k e.
        let f = p.stop_force(&Vector3::new(0.081, 0.0, -0.062), &Vector3::zeros());
        assert!((f - Vector3::new(-5.0, 0.0, 10.0)).norm() < 1e-9);
        // A human pushing 2 N into the stop settles at e = 2/k.
        let mut p = Phantom::new(PhantomParams::default()).unwrap();
        let push = PhantomInput {
            command: Vector3::zeros(),
            human: Vector3::new(0.0, 2.0, 0.0),
        };
        for _ in 0..3000 {
            p.step(0.001, &push).unwrap();
        }
        assert!((p.q().y - (0.06 + 2.0 / 5000.0)).abs() < 1e-6);
    }

    #[test]
    fn encoder_quantises_to_the_resolution() {
        let s = PhantomState {
            q: Vector3::new(0.001_01, -0.000_034, 0.0),
            qd: Vector3::zeros(),
        };
        let p = Phantom::with_state(PhantomParams::default(), s).unwrap();
        let e = p.encoder_position();
        let r = 0.023e-3;
        assert!((e.x - 44.0 * r).abs() < 1e-15);
        assert!((e.y + 1.0 * r).abs() < 1e-15);
    }

    #[test]
    fn non_finite_or_too_long_steps_are_rejected_without_state_change() {
        let mut p = Phantom::new(PhantomParams::default()).unwrap();
        p.step(
            0.001,
            &PhantomInput {
                command: Vector3::new(1.0, 0.0, 0.0),
                human: Vector3::zeros(),
            },
        )
        .unwrap();
        let before = *p.state();
        let applied = p.applied_force();
        let bad = PhantomInput {
            command: Vector3::new(0.0, f64::NAN, 0.0),
            human: Vector3::zeros(),
        };
        assert_eq!(p.step(0.001, &bad), Err(PlantError::NonFiniteInput));
        assert_eq!(
            p.step(5.0, &PhantomInput::default()),
            Err(PlantError::StepTooLong)
        );
        assert_eq!(
            p.step(-0.001, &PhantomInput::default()),
            Err(PlantError::InvalidDt)
        );
        assert_eq!(*p.state(), before);
        assert_eq!(p.applied_force(), applied);
        assert_eq!(p.rejected_steps(), 3);
    }
}
