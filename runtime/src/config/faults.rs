//! `[faults]`: fault injection for tests and drills (documented in
//! `config/rt.toml`). Off by default; refused with a real device.

use serde::Deserialize;

use super::ConfigError;
use teleop_drivers::select::{BaseBackend, HapticBackend, UavBackend};

/// The loops a stall can be injected into, in either kind of run (each
/// run takes only its own: [`UAV_LOOPS`], [`WMR_LOOPS`]).
pub const STALL_LOOPS: [&str; 5] = ["plant", "master", "slave", "virtual_point", "flight"];

/// The loops of a UAV run.
pub const UAV_LOOPS: [&str; 4] = ["plant", "master", "virtual_point", "flight"];

/// The loops of a WMR run.
pub const WMR_LOOPS: [&str; 3] = ["plant", "master", "slave"];

/// Longest stall that can be injected \[ms\]: longer than the supervisor's
/// watchdog would only test systemd.
pub const MAX_STALL_MS: f64 = 1000.0;

/// One injected stall: the loop's thread sleeps `ms` once, right after
/// its first tick at or after `at` seconds from the run's start (as if
/// the host had not scheduled it: its next tick is late and the missed
/// periods are skipped and counted).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Stall {
    /// The loop (`plant`, `master`, `virtual_point`, `flight`).
    #[serde(rename = "loop")]
    pub loop_name: String,
    /// When, seconds after the start.
    pub at: f64,
    /// How long \[ms\].
    pub ms: f64,
}

/// `[faults]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultsSection {
    /// Stalls to inject (empty: none).
    #[serde(default)]
    pub stall: Vec<Stall>,
    /// The simulated amplifier does not say where it stopped pushing (as a
    /// real one does not): the master's books then keep the last force
    /// held through a stall, and the storage check (4.39) must see it.
    #[serde(default)]
    pub silent_amplifier: bool,
}

impl FaultsSection {
    /// Every stall checked (its index in the key path). A stall is refused
    /// unless the haptic device and the vehicle are the simulated ones: a
    /// stalled servo holds or drops a real force on a person's hand.
    pub fn validate(
        &self,
        haptic: &HapticBackend,
        uav: &UavBackend,
        base: &BaseBackend,
    ) -> Result<(), ConfigError> {
        for (i, s) in self.stall.iter().enumerate() {
            let err = |k: &str, m: String| Err(ConfigError(format!("`faults.stall[{i}]{k}`: {m}")));
            if !STALL_LOOPS.contains(&s.loop_name.as_str()) {
                return err(
                    ".loop",
                    format!("{:?} is not one of {STALL_LOOPS:?}", s.loop_name),
                );
            }
            if !(s.at.is_finite() && s.at >= 0.0) {
                return err(".at", format!("{} must be finite and >= 0 s", s.at));
            }
            if !(s.ms.is_finite() && s.ms > 0.0 && s.ms <= MAX_STALL_MS) {
                return err(
                    ".ms",
                    format!("{} must be within (0, {MAX_STALL_MS}] ms", s.ms),
                );
            }
            if !matches!(haptic, HapticBackend::Sim(_))
                || !matches!(uav, UavBackend::Sim(_))
                || !matches!(base, BaseBackend::Sim(_))
            {
                return err(
                    "",
                    "stalls are injected only with the simulated devices \
                     (backends.haptic, backends.uav and backends.base kind = \"sim\")"
                        .into(),
                );
            }
        }
        Ok(())
    }

    /// Every stall names a loop of this run (`loops`, of a `kind` run):
    /// a stall of a loop the run does not have would never happen.
    pub fn of_loops(&self, loops: &[&str], kind: &str) -> Result<(), ConfigError> {
        for (i, s) in self.stall.iter().enumerate() {
            if !loops.contains(&s.loop_name.as_str()) {
                return Err(ConfigError(format!(
                    "`faults.stall[{i}].loop`: {:?} is not a loop of a {kind} run (its loops: {})",
                    s.loop_name,
                    loops.join(", ")
                )));
            }
        }
        Ok(())
    }

    /// The stall of `loop_name`, if one is configured: (seconds after the
    /// start, nanoseconds long).
    pub fn stall_of(&self, loop_name: &str) -> Option<(f64, u64)> {
        self.stall
            .iter()
            .find(|s| s.loop_name == loop_name)
            .map(|s| (s.at, (s.ms * 1e6).round() as u64))
    }
}
