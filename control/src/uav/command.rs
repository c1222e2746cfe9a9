//! The backstepping controller's output: thrust, body rates and flags.

use nalgebra::Vector3;

/// Conditions met while computing a [`UavCommand`]; a bit set so the runtime
/// can count them per loop and tests can assert on them.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Hash, serde::Serialize, serde::Deserialize,
)]
pub struct CommandFlags(pub u8);

impl CommandFlags {
    /// No condition.
    pub const NONE: Self = Self(0);
    /// The thrust state hit `lambda_max` and was clamped.
    pub const THRUST_MAX: Self = Self(1);
    /// The thrust state hit the floor `lambda_min = ε_λ` of Th. 4.1 and was
    /// clamped.
    pub const THRUST_MIN: Self = Self(1 << 1);
    /// At least one body rate was clamped to `omega_max`.
    pub const RATE_LIMIT: Self = Self(1 << 2);
    /// An input (dt, state, trajectory) was not finite, `dt` was negative, or
    /// the law overflowed: the safe command (hover thrust, zero rates) was
    /// returned and the thrust state was reset to it.
    pub const NON_FINITE: Self = Self(1 << 3);

    /// `true` if every bit of `other` is set.
    pub const fn contains(self, other: Self) -> bool {
        self.0 & other.0 == other.0
    }

    /// `true` if no bit is set.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// Set the bits of `other`.
    pub fn insert(&mut self, other: Self) {
        self.0 |= other.0;
    }

    /// `true` if any saturation (thrust or rate) bit is set.
    pub const fn saturated(self) -> bool {
        self.0 & (Self::THRUST_MAX.0 | Self::THRUST_MIN.0 | Self::RATE_LIMIT.0) != 0
    }
}

/// Command for the quadrotor's low-level controller: collective thrust `λ`
/// along `−R e₃` and body rates `ω`, the inputs of (4.1)-(4.2). The one
/// command type from the law through the flight core to the vehicle's
/// driver (`teleop_drivers::traits::Uav::write`, which writes thrust and
/// rates; the flags are for the loop's counts). The default is no thrust,
/// no rates, no flags.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct UavCommand {
    /// Collective thrust `λ` (N), within `[lambda_min, lambda_max]`.
    pub thrust: f64,
    /// Body rates `ω = (ω₁, ω₂, ω₃)` (rad/s), each within `omega_max`.
    pub body_rates: Vector3<f64>,
    /// What happened while computing this command.
    pub flags: CommandFlags,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flag_algebra() {
        let mut f = CommandFlags::NONE;
        assert!(f.is_empty() && !f.saturated());
        f.insert(CommandFlags::RATE_LIMIT);
        assert!(f.contains(CommandFlags::RATE_LIMIT));
        assert!(!f.contains(CommandFlags::THRUST_MAX));
        assert!(f.saturated());
        let mut g = CommandFlags::NON_FINITE;
        assert!(!g.saturated());
        g.insert(CommandFlags::THRUST_MIN);
        assert!(g.saturated() && g.contains(CommandFlags::NON_FINITE));
    }
}
