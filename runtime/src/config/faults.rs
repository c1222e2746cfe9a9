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

/// Longest late write that can be injected \[ms\]: beyond the device's
/// 20 ms reading timeout it is a stall, not a preempted tick.
pub const MAX_LATE_WRITE_MS: f64 = 20.0;

/// Late force writes of the master loop: from `at` seconds after the
/// start, every `every` seconds, one tick's force write comes `ms` after
/// its device read (the host preempted the servo thread inside its tick;
/// the device applies its previous force, or none, meanwhile).
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LateWrite {
    /// The first, seconds after the start.
    pub at: f64,
    /// Then one every this many seconds.
    pub every: f64,
    /// How late \[ms\].
    pub ms: f64,
}

/// `[faults]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultsSection {
    /// Stalls to inject (empty: none).
    #[serde(default)]
    pub stall: Vec<Stall>,
    /// The simulated amplifier says neither where it stopped pushing nor
    /// the work it did (as a real one does not): the master's books then
    /// keep the last force held through a stall, and the storage check
    /// (4.39) must see it.
    #[serde(default)]
    pub silent_amplifier: bool,
    /// The master's force writes made late (none by default).
    #[serde(default)]
    pub late_write: Option<LateWrite>,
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
            when_and_how_long(&format!("faults.stall[{i}]."), s.at, s.ms, MAX_STALL_MS)?;
            simulated_only(haptic, uav, base)
                .map_err(|m| ConfigError(format!("`faults.stall[{i}]`: {m}")))?;
        }
        if let Some(l) = &self.late_write {
            when_and_how_long("faults.late_write.", l.at, l.ms, MAX_LATE_WRITE_MS)?;
            if !(l.every.is_finite() && l.every > l.ms * 1e-3) {
                return Err(ConfigError(format!(
                    "`faults.late_write.every`: {} must be finite and longer than `ms` ({} ms)",
                    l.every, l.ms
                )));
            }
            simulated_only(haptic, uav, base)
                .map_err(|m| ConfigError(format!("`faults.late_write`: {m}")))?;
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

    /// The late writes of a master loop started at `t0`, if configured.
    pub fn late_writes(&self, t0: f64) -> Option<crate::loops::late_write::LateWrites> {
        self.late_write
            .as_ref()
            .map(|l| crate::loops::late_write::LateWrites::new(t0, l))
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

/// A fault's `at` (seconds after the start, finite, >= 0) and `ms`
/// (within `(0, max_ms]`), their keys after `key`.
fn when_and_how_long(key: &str, at: f64, ms: f64, max_ms: f64) -> Result<(), ConfigError> {
    if !(at.is_finite() && at >= 0.0) {
        return Err(ConfigError(format!(
            "`{key}at`: {at} must be finite and >= 0 s"
        )));
    }
    if !(ms.is_finite() && ms > 0.0 && ms <= max_ms) {
        return Err(ConfigError(format!(
            "`{key}ms`: {ms} must be within (0, {max_ms}] ms"
        )));
    }
    Ok(())
}

/// Faults are injected only with the simulated devices: a stalled or late
/// servo holds or drops a real force on a person's hand.
fn simulated_only(
    haptic: &HapticBackend,
    uav: &UavBackend,
    base: &BaseBackend,
) -> Result<(), String> {
    if matches!(haptic, HapticBackend::Sim(_))
        && matches!(uav, UavBackend::Sim(_))
        && matches!(base, BaseBackend::Sim(_))
    {
        Ok(())
    } else {
        Err("faults are injected only with the simulated devices \
             (backends.haptic, backends.uav and backends.base kind = \"sim\")"
            .into())
    }
}
