//! Pieces every scenario uses: the run section, the lockstep schedule, and
//! small statistics over a trace.

use serde::Deserialize;

use super::ScenarioError;
use crate::clock::{Lockstep, LoopId, MultiRate, ns_from_secs};
use crate::summary::Summary;
use crate::trace::Trace;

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
    /// Also record every tick of each role's core, inputs and outputs
    /// ([`Outcome::cores`](crate::scenario::Outcome::cores)), for a
    /// byte-for-byte replay through fresh cores (`teleop sim --mcap` sets
    /// it). Off by default: a minute of the WMR is ~40 MB.
    #[serde(default)]
    pub record_cores: bool,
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

/// The spans `(from, to)` of the trace's `t` in which any of `columns` is
/// NaN: what a check over those columns could not see (a stream that fell
/// silent in a real-time recording; the simulator sees every tick). `to`
/// is the time of the next row that has them all, or of the last row.
pub fn unseen_spans(trace: &Trace, columns: &[&str]) -> Vec<(f64, f64)> {
    let t = trace.column("t").unwrap_or_default();
    let cols: Vec<Vec<f64>> = columns.iter().filter_map(|c| trace.column(c)).collect();
    let mut spans = Vec::new();
    let mut from = None;
    for (i, ti) in t.iter().enumerate() {
        let blind = cols.iter().any(|c| c[i].is_nan());
        match (blind, from) {
            (true, None) => from = Some(*ti),
            (false, Some(f)) => {
                spans.push((f, *ti));
                from = None;
            }
            _ => {}
        }
    }
    if let (Some(f), Some(last)) = (from, t.last()) {
        spans.push((f, *last));
    }
    spans
}

/// Append to the claim of each check named in `seen_by` (check, the trace
/// columns it is computed from) the spans those columns could not see, so
/// a check that passed over part of a run says which part it missed.
pub fn note_unseen(summary: &mut Summary, trace: &Trace, seen_by: &[(&str, &[&str])]) {
    for (name, columns) in seen_by {
        let spans = unseen_spans(trace, columns);
        if spans.is_empty() {
            continue;
        }
        let Some(c) = summary.checks.iter_mut().find(|c| c.name == *name) else {
            continue;
        };
        let list: Vec<String> = spans
            .iter()
            .map(|(a, b)| format!("{a:.2}-{b:.2} s"))
            .collect();
        let total: f64 = spans.iter().map(|(a, b)| b - a).sum();
        c.claim = format!(
            "{} [not seen: {} ({total:.2} s of the run), a silent stream]",
            c.claim,
            list.join(", ")
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A NaN in any of the columns opens a span, the next complete row
    /// closes it, a span open at the end ends at the last row; a check
    /// over those columns gets them in its claim, the others do not.
    #[test]
    fn unseen_spans_are_found_and_noted() {
        let mut trace = Trace::new(&[("t", "s"), ("a", "1"), ("b", "1")]);
        let nan = f64::NAN;
        for row in [
            [0.0, 1.0, 1.0],
            [0.1, nan, 1.0],
            [0.2, 1.0, nan],
            [0.3, 1.0, 1.0],
            [0.4, 1.0, nan],
            [0.5, 1.0, nan],
        ] {
            trace.push(&row);
        }
        assert_eq!(unseen_spans(&trace, &["a", "b"]), [(0.1, 0.3), (0.4, 0.5)]);
        assert_eq!(unseen_spans(&trace, &["a"]), [(0.1, 0.2)]);
        let mut s = Summary::default();
        s.at_least("on_a", "claim a", 1.0, 0.0);
        s.at_least("on_t", "claim t", 1.0, 0.0);
        note_unseen(&mut s, &trace, &[("on_a", &["a"]), ("on_t", &["t"])]);
        assert_eq!(
            s.checks[0].claim,
            "claim a [not seen: 0.10-0.20 s (0.10 s of the run), a silent stream]"
        );
        assert_eq!(s.checks[1].claim, "claim t");
    }
}
