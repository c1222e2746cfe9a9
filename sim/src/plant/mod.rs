//! Plant models: what the control laws of `teleop-control` are tested
//! against, and what runs as simulated hardware in the loop.
//!
//! | file | model | thesis |
//! | --- | --- | --- |
//! | [`joystick`] | 2-DOF linear master joystick | (3.5) |
//! | [`phantom`] | 3-DOF Phantom-like haptic device, Cartesian | (4.34) |
//! | [`wmr_dynamic`] | torque-driven differential WMR | (3.1) + (3.3) |
//! | [`wmr_kinematic`] | velocity-driven differential WMR | (3.1) + (3.4) |
//! | [`wall_contact`] | stiff passive WMR/wall contact force `δ` | (3.3) |
//! | [`quadrotor`] | thrust + body-rate quadrotor on SE(3), NED | (4.1)-(4.2) |
//! | [`failsafe`] | the vehicle's own level-and-descend when its commands stop | (4.1) |
//! | [`wind`] | wind disturbance `δ(t)` | (4.1) |
//! | [`wmr_state`] | WMR state and pose kinematics | (3.1) |
//! | [`friction_axis`] | exact 1-DOF viscous + Coulomb/stiction motion | (3.3), (3.5) |
//! | [`so3`] | exponential map, re-orthonormalisation | (4.2) |
//!
//! Every plant has `step(&mut self, dt, &input)` with the input held over
//! `dt` (zero-order hold), accessors for its state, no allocation in
//! `step`, and rejects a non-finite input or `dt` with a [`PlantError`]
//! while keeping its state and counting the refusal.

pub mod error;
pub mod failsafe;
pub mod friction_axis;
pub mod joystick;
pub mod phantom;
pub mod quadrotor;
pub mod so3;
pub mod wall_contact;
pub mod wind;
pub mod wmr_dynamic;
pub mod wmr_kinematic;
pub mod wmr_state;

pub use error::PlantError;
pub use failsafe::{Failsafe, FailsafeParams};
pub use joystick::{Joystick, JoystickInput, JoystickParams, JoystickState};
pub use phantom::{ForceSaturation, Phantom, PhantomInput, PhantomParams, PhantomState};
pub use quadrotor::{Quadrotor, QuadrotorInput, QuadrotorParams, QuadrotorState};
pub use wall_contact::{WallContact, WallContactParams};
pub use wind::{DiscreteGust, Wind, WindParams};
pub use wmr_dynamic::{WmrDynamic, WmrDynamicInput, WmrDynamicParams};
pub use wmr_kinematic::{WmrKinematic, WmrKinematicInput, WmrKinematicParams};
pub use wmr_state::WmrState;

/// The common shape of every plant, for generic schedulers and drivers.
/// Each plant also offers the same `step` as an inherent method.
pub trait Plant {
    /// What is held constant over a step (commands and external forces).
    type Input;
    /// The plant's state.
    type State;
    /// Advance by `dt` seconds under `input` (zero-order hold). On error the
    /// state is unchanged.
    fn step(&mut self, dt: f64, input: &Self::Input) -> Result<(), PlantError>;
    /// The current state.
    fn state(&self) -> &Self::State;
}

/// `impl Plant for $plant` forwarding to its inherent `step` and its
/// `state` field (every plant of this module has both).
macro_rules! impl_plant {
    ($plant:ty, $input:ty, $state:ty) => {
        impl $crate::plant::Plant for $plant {
            type Input = $input;
            type State = $state;
            fn step(&mut self, dt: f64, input: &$input) -> Result<(), $crate::plant::PlantError> {
                <$plant>::step(self, dt, input)
            }
            fn state(&self) -> &$state {
                &self.state
            }
        }
    };
}
pub(crate) use impl_plant;
