//! The device lifecycle: `Unconfigured → Inactive → Active → Finalized`.
//!
//! `configure` takes an unconfigured device to inactive (open ports,
//! check the peer answers), `activate` an inactive one to active (the only
//! state that accepts commands), `deactivate` back to inactive (a safe
//! state: zero force for a haptic device, a base stopped; a flying vehicle
//! handed to its own failsafe or pilot, never motors off in the air, see
//! [`crate::Uav`]), `finalize` from any state to finalized (closed for
//! good).

use core::fmt;

use crate::error::{ErrorKind, ErrorType};

/// A lifecycle state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum State {
    /// Created; nothing opened.
    #[default]
    Unconfigured,
    /// Configured, readable, not commandable.
    Inactive,
    /// Readable and commandable.
    Active,
    /// Closed for good.
    Finalized,
}

/// A transition asked from a state that does not allow it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TransitionError {
    /// The state the device was in.
    pub from: State,
    /// The state that was asked for.
    pub to: State,
}

impl fmt::Display for TransitionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "no lifecycle transition from {:?} to {:?}",
            self.from, self.to
        )
    }
}

impl crate::error::Error for TransitionError {
    fn kind(&self) -> ErrorKind {
        ErrorKind::NotActive
    }
}

/// The bookkeeping of a lifecycle, shared by every backend.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LifecycleState {
    state: State,
}

impl LifecycleState {
    /// A new, unconfigured lifecycle.
    pub fn new() -> Self {
        Self::default()
    }

    /// The current state.
    pub fn state(&self) -> State {
        self.state
    }

    /// Whether commands are accepted.
    pub fn is_active(&self) -> bool {
        self.state == State::Active
    }

    /// Whether readings may be taken (inactive or active).
    pub fn is_readable(&self) -> bool {
        matches!(self.state, State::Inactive | State::Active)
    }

    /// Check that `to` is reachable from the current state without changing it.
    pub fn check(&self, to: State) -> Result<(), TransitionError> {
        let ok = matches!(
            (self.state, to),
            (State::Unconfigured, State::Inactive)
                | (State::Inactive, State::Active)
                | (State::Active, State::Inactive)
                | (
                    State::Unconfigured | State::Inactive | State::Active,
                    State::Finalized
                )
        );
        if ok {
            Ok(())
        } else {
            Err(TransitionError {
                from: self.state,
                to,
            })
        }
    }

    /// Move to `to` if the transition is allowed.
    pub fn go(&mut self, to: State) -> Result<(), TransitionError> {
        self.check(to)?;
        self.state = to;
        Ok(())
    }
}

/// A device with a lifecycle.
pub trait Lifecycle: ErrorType {
    /// The current state.
    fn state(&self) -> State;
    /// `Unconfigured → Inactive`.
    fn configure(&mut self) -> Result<(), Self::Error>;
    /// `Inactive → Active`.
    fn activate(&mut self) -> Result<(), Self::Error>;
    /// `Active → Inactive`, leaving the device in its safe state.
    fn deactivate(&mut self) -> Result<(), Self::Error>;
    /// Any state `→ Finalized`, leaving the device in its safe state.
    fn finalize(&mut self) -> Result<(), Self::Error>;
}

impl<T: Lifecycle + ?Sized> Lifecycle for &mut T {
    fn state(&self) -> State {
        T::state(self)
    }
    fn configure(&mut self) -> Result<(), Self::Error> {
        T::configure(self)
    }
    fn activate(&mut self) -> Result<(), Self::Error> {
        T::activate(self)
    }
    fn deactivate(&mut self) -> Result<(), Self::Error> {
        T::deactivate(self)
    }
    fn finalize(&mut self) -> Result<(), Self::Error> {
        T::finalize(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lifecycle_allows_only_the_documented_transitions() {
        let mut l = LifecycleState::new();
        assert_eq!(l.go(State::Active).unwrap_err().from, State::Unconfigured);
        l.go(State::Inactive).unwrap();
        assert!(!l.is_active() && l.is_readable());
        l.go(State::Active).unwrap();
        assert!(l.is_active());
        assert!(l.go(State::Active).is_err());
        l.go(State::Inactive).unwrap();
        l.go(State::Finalized).unwrap();
        for to in [
            State::Unconfigured,
            State::Inactive,
            State::Active,
            State::Finalized,
        ] {
            assert!(l.go(to).is_err());
        }
    }
}
