//! The one time type of the cores: integer nanoseconds on the loop's clock
//! (`CLOCK_MONOTONIC` in the runtime, the lockstep clock in the simulator).
//! Conversions to and from seconds live here and nowhere else.

use core::ops::{Add, Sub};

/// Nanoseconds per second.
pub const NANOS_PER_SEC: u64 = 1_000_000_000;

/// A time (or a duration) in integer nanoseconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct Nanos(pub u64);

impl Nanos {
    /// Zero.
    pub const ZERO: Nanos = Nanos(0);

    /// `t` seconds, rounded to the nearest nanosecond (negative and NaN
    /// map to 0, beyond `u64::MAX` ns saturates).
    pub fn from_secs(t: f64) -> Self {
        Nanos((t * NANOS_PER_SEC as f64).round().max(0.0) as u64)
    }

    /// In seconds (for the laws, which are written in SI units); correctly
    /// rounded, so a period of `1_000_000` ns is exactly the `0.001` a
    /// config file says.
    pub fn secs(self) -> f64 {
        self.0 as f64 / NANOS_PER_SEC as f64
    }

    /// `self − earlier`, or 0 if `earlier` is later.
    pub fn since(self, earlier: Nanos) -> Nanos {
        Nanos(self.0.saturating_sub(earlier.0))
    }
}

impl Add for Nanos {
    type Output = Nanos;
    fn add(self, rhs: Nanos) -> Nanos {
        Nanos(self.0.saturating_add(rhs.0))
    }
}

impl Sub for Nanos {
    type Output = Nanos;
    /// Saturating: a time before `rhs` gives 0.
    fn sub(self, rhs: Nanos) -> Nanos {
        self.since(rhs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seconds_round_trip_on_the_nanosecond_grid() {
        for ns in [
            0u64,
            1,
            999,
            1_000_000,
            2_500_000_000,
            86_400 * NANOS_PER_SEC,
        ] {
            assert_eq!(Nanos::from_secs(Nanos(ns).secs()), Nanos(ns));
        }
        assert_eq!(Nanos::from_secs(-1.0), Nanos::ZERO);
        assert_eq!(Nanos::from_secs(f64::NAN), Nanos::ZERO);
        assert_eq!(Nanos(5) - Nanos(7), Nanos::ZERO);
    }
}
