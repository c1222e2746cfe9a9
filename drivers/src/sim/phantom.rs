//! Simulated haptic device: [`teleop_sim::plant::Phantom`].

use nalgebra::Vector3;
use teleop_control::ParamError;
use teleop_sim::plant::{self, PhantomInput, PhantomParams};

use super::{SimError, active, readable, sim_lifecycle};
use crate::lifecycle::LifecycleState;
use crate::traits::{HapticDevice, HapticLimits, HapticReading};
use crate::validate::{self, Invalid, Monotonic};

/// The Phantom model behind the [`HapticDevice`] trait. The operator's
/// hand force is an extra input ([`Phantom::set_human_force`]).
#[derive(Debug, Clone)]
pub struct Phantom {
    plant: plant::Phantom,
    life: LifecycleState,
    human: Vector3<f64>,
    buttons: u32,
    clock: Monotonic,
}

impl Phantom {
    /// A device at rest at the workspace centre.
    pub fn new(params: PhantomParams) -> Result<Self, ParamError> {
        Ok(Self {
            plant: plant::Phantom::new(params)?,
            life: LifecycleState::new(),
            human: Vector3::zeros(),
            buttons: 0,
            clock: Monotonic::new(),
        })
    }

    /// The hand force for the following steps, N; a non-finite force is refused.
    pub fn set_human_force(&mut self, f: Vector3<f64>) -> Result<(), SimError> {
        validate::all_finite(f.iter())?;
        self.human = f;
        Ok(())
    }

    /// The button mask the next readings report.
    pub fn set_buttons(&mut self, buttons: u32) {
        self.buttons = buttons;
    }

    /// The wrapped plant.
    pub fn plant(&self) -> &plant::Phantom {
        &self.plant
    }

    fn safe(&mut self) {}
}

sim_lifecycle!(Phantom);

impl HapticDevice for Phantom {
    fn limits(&self) -> HapticLimits {
        let p = self.plant.params();
        HapticLimits {
            max_force: p.max_force,
            workspace_center: Vector3::from(p.workspace_center),
            workspace_half_extent: Vector3::from(p.workspace_half_extent),
        }
    }

    /// A reading outside twice the workspace half extent (the stops are
    /// soft, so the tip may penetrate them) is refused as out of range.
    fn read(&mut self, time: f64, period: f64) -> Result<HapticReading, SimError> {
        readable(&self.life)?;
        validate::cycle(time, period)?;
        let s = self.plant.state();
        validate::all_finite(s.q.iter().chain(s.qd.iter()))?;
        let lim = self.limits();
        let off = s.q - lim.workspace_center;
        for i in 0..3 {
            if off[i].abs() > 2.0 * lim.workspace_half_extent[i] {
                return Err(Invalid::OutOfRange.into());
            }
        }
        self.clock.check(time)?;
        Ok(HapticReading {
            t: time,
            position: self.plant.encoder_position(),
            velocity: s.qd,
            buttons: self.buttons,
            // The force is applied in `write`, step by step: never stale.
            released_at: None,
            actuator_work: Some(self.plant.actuator_work()),
        })
    }

    /// Each force component must be within `±max_force`.
    fn write(&mut self, time: f64, period: f64, force: &Vector3<f64>) -> Result<(), SimError> {
        active(&self.life)?;
        validate::cycle(time, period)?;
        validate::all_within(force.iter(), self.plant.params().max_force)?;
        let input = PhantomInput {
            command: *force,
            human: self.human,
        };
        Ok(self.plant.step(period, &input)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Error, ErrorKind, Lifecycle, State};

    #[test]
    fn phantom_lifecycle_and_refused_commands_leave_the_plant_alone() {
        let mut d = Phantom::new(PhantomParams::default()).unwrap();
        let f = Vector3::new(0.5, 0.0, 0.0);
        assert_eq!(d.read(0.0, 0.001).unwrap_err().kind(), ErrorKind::NotActive);
        d.configure().unwrap();
        assert_eq!(
            d.write(0.0, 0.001, &f).unwrap_err().kind(),
            ErrorKind::NotActive
        );
        d.read(0.0, 0.001).unwrap();
        d.activate().unwrap();
        assert_eq!(d.state(), State::Active);
        let before = *d.plant().state();
        for bad in [f64::NAN, f64::INFINITY, 1e9] {
            let e = d
                .write(0.0, 0.001, &Vector3::new(bad, 0.0, 0.0))
                .unwrap_err();
            assert_ne!(e.kind(), ErrorKind::NotActive);
        }
        assert_eq!(*d.plant().state(), before);
        assert_eq!(d.plant().rejected_steps(), 0);
        for k in 0..100 {
            let t = f64::from(k) * 0.001;
            d.read(t, 0.001).unwrap();
            d.write(t, 0.001, &f).unwrap();
        }
        let r = d.read(0.1, 0.001).unwrap();
        assert!(r.velocity.x > 0.0, "force moved the tip: {r:?}");
        assert_eq!(
            d.read(0.05, 0.001).unwrap_err().kind(),
            ErrorKind::OutOfRange
        );
        d.deactivate().unwrap();
        assert_eq!(
            d.write(0.2, 0.001, &f).unwrap_err().kind(),
            ErrorKind::NotActive
        );
        d.finalize().unwrap();
        assert!(d.activate().is_err());
        let mut by_ref = &mut d;
        assert_eq!(
            HapticDevice::read(&mut by_ref, 0.3, 0.001)
                .unwrap_err()
                .kind(),
            ErrorKind::NotActive
        );
    }
}
