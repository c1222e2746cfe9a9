//! The scripted operator's re-engage button (device button 1): when the
//! simulated operator presses it, in the simulator and on the real-time
//! plant alike. The press reaches the slave as the packets' re-engage flag
//! and is what a held slave waits for after a link loss, or after a start
//! in its hold state (a restarted slave).

use serde::Deserialize;

use crate::scenario::ScenarioError;

/// `[reengage]`: the operator presses re-engage at `at` for `for` seconds,
/// besides the press of a `[link_cut]` (e.g. after a slave restarted in
/// its hold state).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Reengage {
    /// When the operator presses \[s\].
    pub at: f64,
    /// For how long \[s\] (TOML key `for`).
    #[serde(rename = "for")]
    pub duration: f64,
}

impl Reengage {
    /// Check the section; the error names the key.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let bad = |path: &str, reason| ScenarioError::Invalid {
            path: path.into(),
            reason,
        };
        if !(self.at.is_finite() && self.at >= 0.0) {
            return Err(bad("reengage.at", "must be finite and >= 0"));
        }
        if !(self.duration.is_finite() && self.duration > 0.0) {
            return Err(bad("reengage.for", "must be finite and > 0"));
        }
        Ok(())
    }
}

/// Every window `[from, to)` in which the scripted operator holds the
/// re-engage button down \[s of the scenario's time\].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Presses([Option<(f64, f64)>; 2]);

impl Presses {
    /// The presses of a `[link_cut]` (`reengage_at`, `reengage_for`) and of
    /// a `[reengage]` section.
    pub fn new(link_cut: Option<(f64, f64)>, reengage: Option<Reengage>) -> Self {
        let window = |(at, d): (f64, f64)| (at, at + d);
        Self([
            link_cut.map(window),
            reengage.map(|r| window((r.at, r.duration))),
        ])
    }

    /// Whether the button is down at `t`.
    pub fn pressed(&self, t: f64) -> bool {
        self.0.iter().flatten().any(|(a, b)| (*a..*b).contains(&t))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_presses_count_and_bad_values_are_named() {
        let r = Reengage {
            at: 9.0,
            duration: 0.5,
        };
        let p = Presses::new(Some((3.0, 1.0)), Some(r));
        let down: Vec<bool> = [2.9, 3.0, 3.9, 4.0, 8.9, 9.2, 9.5]
            .map(|t| p.pressed(t))
            .into();
        assert_eq!(down, [false, true, true, false, false, true, false]);
        assert!(!Presses::default().pressed(0.0));
        let e = Reengage { at: -1.0, ..r }.validate().unwrap_err();
        assert!(e.to_string().contains("reengage.at"), "{e}");
        let e = Reengage { duration: 0.0, ..r }.validate().unwrap_err();
        assert!(e.to_string().contains("reengage.for"), "{e}");
    }
}
