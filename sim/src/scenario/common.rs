//! Pieces every scenario uses: the run section, the lockstep schedule, and
//! small statistics over a trace.

use serde::Deserialize;

use super::ScenarioError;
use crate::clock::{Lockstep, LoopId, MultiRate, ns_from_secs};

/// Bound of every PSPM scenario's `pspm_deficit_J` check \[J\]: Algorithm
/// 1 never leaves energy uncovered by the reservoir (`E(k) ≥ 0` in (2.4):
/// 0 J in theory), up to round-off.
pub const PSPM_DEFICIT_BOUND: f64 = 1e-12;

/// One scenario of a family that shares its run function: the name, the
/// description and the default config it runs with.
#[derive(Debug, Clone, Copy)]
pub struct Variant {
    /// Command-line name.
    pub name: &'static str,
    /// One-line description (the report's).
    pub description: &'static str,
    /// The documented default configuration (TOML).
    pub default: &'static str,
}

/// `\[run\]`: how long and how densely to record.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    /// Simulated duration \[s\].
    pub duration: f64,
    /// Period of the recorded trace \[s\] (a multiple of the base tick).
    pub record_period: f64,
}

impl RunConfig {
    /// Check the section.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        if !(self.duration.is_finite() && self.duration > 0.0) {
            return Err(ScenarioError::Invalid {
                path: "run.duration".into(),
                reason: "must be finite and > 0",
            });
        }
        if !(self.record_period.is_finite() && self.record_period > 0.0) {
            return Err(ScenarioError::Invalid {
                path: "run.record_period".into(),
                reason: "must be finite and > 0",
            });
        }
        Ok(())
    }
}

/// Build the lockstep executor for `loops` (`(name, period in s)`, in
/// execution order within a tick). Returns the executor and the loop ids in
/// the same order. The TOML path of a bad period is `loops.NAME`.
pub fn schedule<const N: usize>(
    loops: [(&'static str, f64); N],
) -> Result<(Lockstep, [LoopId; N]), ScenarioError> {
    let mut m = MultiRate::new();
    let mut ids = Vec::with_capacity(N);
    for (name, period) in loops {
        let ns = ns_from_secs(period)
            .map_err(|e| ScenarioError::Config(format!("loops.{name}: period {period} s: {e}")))?;
        let id = m
            .add(name, ns)
            .map_err(|e| ScenarioError::Config(format!("loops.{name}: {e}")))?;
        ids.push(id);
    }
    let ls = Lockstep::new(m).map_err(|e| ScenarioError::Config(format!("loops: {e}")))?;
    let ids: [LoopId; N] = ids
        .try_into()
        .map_err(|_| ScenarioError::Config("loops".into()))?;
    Ok((ls, ids))
}

/// Maximum of `values` over samples with `t >= from` (NaN if none).
pub fn max_after(t: &[f64], values: &[f64], from: f64) -> f64 {
    t.iter()
        .zip(values)
        .filter(|(t, _)| **t >= from)
        .map(|(_, v)| *v)
        .fold(f64::NAN, f64::max)
}

/// Root mean square of `values` over samples with `t >= from`.
pub fn rms_after(t: &[f64], values: &[f64], from: f64) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for (_, v) in t.iter().zip(values).filter(|(t, _)| **t >= from) {
        s += v * v;
        n += 1;
    }
    if n == 0 {
        f64::NAN
    } else {
        (s / n as f64).sqrt()
    }
}
