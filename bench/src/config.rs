//! The bench configuration: what each part measures and the deadlines
//! `--check` holds it to. `bench/bench.toml` documents every default; a
//! `--config` file only needs the keys it changes.

use std::collections::BTreeMap;
use std::fmt;

use serde::{Deserialize, Serialize};

/// The documented defaults (this text parses to [`BenchConfig::default`]).
pub const DEFAULT_TOML: &str = include_str!("../bench.toml");

/// How many samples a part takes in a full run and in `--quick`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sizes<T> {
    /// Full run.
    pub full: T,
    /// `--quick`.
    pub quick: T,
}

impl<T: Copy> Sizes<T> {
    /// The size for this run.
    pub fn pick(&self, quick: bool) -> T {
        if quick { self.quick } else { self.full }
    }
}

/// Interleaved segments of the jitter part.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Segments {
    /// Pairs (runtime, cyclictest) per load condition.
    pub pairs: u32,
    /// Cycles per segment.
    pub cycles: u64,
}

/// Part 1: periodic wake-up lateness.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct JitterConfig {
    /// Loop period \[µs\].
    pub period_us: u64,
    /// `SCHED_FIFO` priority of the runtime loop and of cyclictest.
    pub priority: u8,
    /// CPU both are pinned to.
    pub cpu: usize,
    /// Latencies at or above this are histogram overflows \[µs\] (their
    /// values are lost except the maximum).
    pub histogram_limit_us: u64,
    /// The load generator of the loaded condition (run for the condition's
    /// length; empty: no loaded condition).
    pub load_command: Vec<String>,
    /// Segment counts and lengths.
    pub segments: Sizes<Segments>,
}

impl Default for JitterConfig {
    fn default() -> Self {
        Self {
            period_us: 1000,
            priority: 80,
            cpu: 1,
            histogram_limit_us: 100_000,
            load_command: ["stress-ng", "--cpu", "2", "--quiet"]
                .map(String::from)
                .to_vec(),
            segments: Sizes {
                full: Segments {
                    pairs: 10,
                    cycles: 3_000,
                },
                quick: Segments {
                    pairs: 16,
                    cycles: 500,
                },
            },
        }
    }
}

/// Samples per IPC case.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IpcSamples {
    /// Paced at 1 kHz by the runtime's executor.
    pub paced: u64,
    /// Back to back (the next sample leaves when the echo of the last one
    /// is back).
    pub back_to_back: u64,
}

/// Part 2: one-way IPC latency.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IpcConfig {
    /// CPU of the sender.
    pub tx_cpu: usize,
    /// CPU of the receiver.
    pub rx_cpu: usize,
    /// `SCHED_FIFO` priority of a sender that sleeps (paced, or waiting
    /// for its echo on an event). Busy-polling ends stay at `SCHED_OTHER`:
    /// RT throttling stops a 100 %-busy FIFO thread.
    pub tx_priority: u8,
    /// `SCHED_FIFO` priority of a receiver that waits on an event.
    pub rx_priority: u8,
    /// Pacing period \[µs\].
    pub period_us: u64,
    /// Samples sent first and not measured (connections, page faults).
    pub warmup: u64,
    /// Measured samples per case.
    pub samples: Sizes<IpcSamples>,
}

impl Default for IpcConfig {
    fn default() -> Self {
        Self {
            tx_cpu: 0,
            rx_cpu: 1,
            tx_priority: 80,
            rx_priority: 79,
            period_us: 1000,
            warmup: 200,
            samples: Sizes {
                full: IpcSamples {
                    paced: 20_000,
                    back_to_back: 100_000,
                },
                quick: IpcSamples {
                    paced: 1_000,
                    back_to_back: 3_000,
                },
            },
        }
    }
}

/// Part 3: per-step cost of the control laws.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StepConfig {
    /// CPU the measurement runs on (normal scheduler).
    pub cpu: usize,
    /// Steps per timed batch (the clock is read once per batch).
    pub batch: u64,
    /// Timed batches per law.
    pub batches: Sizes<u64>,
}

impl Default for StepConfig {
    fn default() -> Self {
        Self {
            cpu: 1,
            batch: 64,
            batches: Sizes {
                full: 5_000,
                quick: 300,
            },
        }
    }
}

/// Part 4: the simulator's real-time factor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RtfConfig {
    /// Seed of the first run (run `k` uses `seed + k`).
    pub seed: u64,
    /// Runs per scenario, each of the scenario's own duration (the best is
    /// the one the host disturbed least).
    pub runs: Sizes<u32>,
}

impl Default for RtfConfig {
    fn default() -> Self {
        Self {
            seed: 1,
            runs: Sizes { full: 3, quick: 1 },
        }
    }
}

/// The deadlines `--check` holds the runtime to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CheckConfig {
    /// Runtime lateness over cyclictest's, pooled over the interleaved
    /// segments of a condition, at most this at each quantile named (the
    /// quantiles checked: p50, p99, p99.9, p99.99 or max).
    pub jitter_ratio_max: BTreeMap<String, f64>,
    /// Latencies below this count as this in a ratio \[µs\]: well under the
    /// medians measured, so a ratio of medians is a real one, but above the
    /// 1 µs resolution, so two latencies of 1 and 2 µs are not a 2x.
    pub jitter_floor_us: u64,
    /// A quantile `q` is checked only when both sides have at least this
    /// many samples above it (`(1 − q)·n`).
    pub min_tail_samples: u64,
    /// SCHED_FIFO, pinning and mlockall must have been applied to the
    /// runtime's loop (otherwise the comparison measures nothing).
    pub require_rt: bool,
    /// A law's step cost at `step_quantile` over its loop period, at most.
    pub step_budget_fraction: f64,
    /// The quantile of the batch-averaged step cost that is checked
    /// (`p50`: the code's cost; host preemption shows in p99, reported).
    pub step_quantile: String,
    /// Typed topic p50 ≤ raw iceoryx2 p50 × this + the margin.
    pub typed_vs_raw_ratio: f64,
    /// See `typed_vs_raw_ratio` \[µs\].
    pub typed_vs_raw_margin_us: f64,
    /// Every scenario runs at least this many times faster than real time.
    pub rtf_min: f64,
    /// The overrun check fails when the runtime's count of overruns is
    /// this improbable under equal rates (binomial tail).
    pub missed_alpha: f64,
    /// The quantile of the end-to-end latency held to the structural bound
    /// (one period of each loop on the path).
    pub e2e_quantile: String,
}

impl Default for CheckConfig {
    fn default() -> Self {
        Self {
            jitter_ratio_max: [("p50", 1.5), ("p99", 1.9), ("p99.9", 3.0)]
                .map(|(q, b)| (q.to_string(), b))
                .into(),
            jitter_floor_us: 3,
            min_tail_samples: 8,
            require_rt: true,
            step_budget_fraction: 0.05,
            step_quantile: "p50".into(),
            typed_vs_raw_ratio: 1.25,
            typed_vs_raw_margin_us: 1.0,
            rtf_min: 1.0,
            missed_alpha: 0.001,
            e2e_quantile: "p99".into(),
        }
    }
}

/// The whole configuration.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BenchConfig {
    /// Part 1.
    pub jitter: JitterConfig,
    /// Part 2.
    pub ipc: IpcConfig,
    /// Part 3.
    pub step: StepConfig,
    /// Part 4.
    pub rtf: RtfConfig,
    /// `--check` deadlines.
    pub check: CheckConfig,
}

/// Why a configuration was refused.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConfigError {
    /// The TOML path of the bad key (empty for a syntax error).
    pub path: String,
    /// What is wrong.
    pub reason: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.path.is_empty() {
            write!(f, "bad bench configuration: {}", self.reason)
        } else {
            write!(
                f,
                "bad bench configuration value '{}': {}",
                self.path, self.reason
            )
        }
    }
}

impl std::error::Error for ConfigError {}

/// Merges `over` into `base`, table by table.
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

impl BenchConfig {
    /// Parses a TOML text over the documented defaults (tables merge key by
    /// key) and validates it.
    pub fn from_toml(text: &str) -> Result<Self, ConfigError> {
        let syntax = |e: toml::de::Error| ConfigError {
            path: String::new(),
            reason: e.message().trim().to_string(),
        };
        let mut base: toml::Table = toml::from_str(DEFAULT_TOML).map_err(syntax)?;
        let over: toml::Table = toml::from_str(text).map_err(syntax)?;
        merge(&mut base, over);
        let cfg: Self =
            serde_path_to_error::deserialize(toml::Value::Table(base)).map_err(|e| {
                ConfigError {
                    path: e.path().to_string(),
                    reason: e.inner().message().trim().to_string(),
                }
            })?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Checks the values that would make a part meaningless.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let bad = |path: &str, reason: &str| {
            Err(ConfigError {
                path: path.into(),
                reason: reason.into(),
            })
        };
        let j = &self.jitter;
        if j.period_us == 0 {
            return bad("jitter.period_us", "must be > 0");
        }
        if !(1..=99).contains(&j.priority) {
            return bad("jitter.priority", "must be in 1..=99 (SCHED_FIFO)");
        }
        if j.histogram_limit_us <= j.period_us {
            return bad("jitter.histogram_limit_us", "must exceed the period");
        }
        for (name, s) in [
            ("jitter.segments.full", j.segments.full),
            ("jitter.segments.quick", j.segments.quick),
        ] {
            if s.pairs == 0 || s.cycles == 0 {
                return bad(name, "pairs and cycles must be > 0");
            }
        }
        let i = &self.ipc;
        if !(1..=99).contains(&i.tx_priority) || !(1..=99).contains(&i.rx_priority) {
            return bad("ipc.tx_priority", "priorities must be in 1..=99");
        }
        if i.period_us == 0 {
            return bad("ipc.period_us", "must be > 0");
        }
        if self.step.batch == 0 {
            return bad("step.batch", "must be > 0");
        }
        if self.rtf.runs.full == 0 || self.rtf.runs.quick == 0 {
            return bad("rtf.runs", "must be > 0");
        }
        let c = &self.check;
        for (q, b) in &c.jitter_ratio_max {
            if crate::stats::Percentiles::default().get(q).is_none() {
                return bad(
                    "check.jitter_ratio_max",
                    "each key must be one of p50, p99, p99.9, p99.99, max",
                );
            }
            if b.is_nan() || *b < 1.0 {
                return bad("check.jitter_ratio_max", "each bound must be >= 1");
            }
        }
        if crate::stats::Percentiles::default()
            .get(&c.step_quantile)
            .is_none()
        {
            return bad(
                "check.step_quantile",
                "must be one of p50, p99, p99.9, p99.99, max",
            );
        }
        if !(c.missed_alpha > 0.0 && c.missed_alpha < 1.0) {
            return bad("check.missed_alpha", "must be in (0, 1)");
        }
        if crate::stats::Percentiles::default()
            .get(&c.e2e_quantile)
            .is_none()
        {
            return bad(
                "check.e2e_quantile",
                "must be one of p50, p99, p99.9, p99.99, max",
            );
        }
        if c.step_budget_fraction.is_nan() || c.step_budget_fraction <= 0.0 {
            return bad("check.step_budget_fraction", "must be > 0");
        }
        if c.typed_vs_raw_ratio.is_nan()
            || c.typed_vs_raw_ratio < 1.0
            || c.typed_vs_raw_margin_us.is_nan()
            || c.typed_vs_raw_margin_us < 0.0
        {
            return bad(
                "check.typed_vs_raw_ratio",
                "ratio must be >= 1 and margin >= 0",
            );
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_documented_file_is_the_default() {
        assert_eq!(
            BenchConfig::from_toml(DEFAULT_TOML).unwrap(),
            BenchConfig::default()
        );
        assert_eq!(BenchConfig::from_toml("").unwrap(), BenchConfig::default());
    }

    #[test]
    fn a_partial_file_changes_only_its_keys() {
        let c = BenchConfig::from_toml("[check.jitter_ratio_max]\np50 = 2.0\n").unwrap();
        assert_eq!(c.check.jitter_ratio_max["p50"], 2.0);
        assert_eq!(
            c.check.jitter_ratio_max["p99"],
            CheckConfig::default().jitter_ratio_max["p99"]
        );
        assert_eq!(c.jitter, JitterConfig::default());
        let c = BenchConfig::from_toml("[jitter.segments.quick]\npairs = 5\n").unwrap();
        assert_eq!(c.jitter.segments.quick.pairs, 5);
        assert_eq!(c.jitter.segments.quick.cycles, 500);
    }

    #[test]
    fn unknown_keys_and_bad_values_name_their_path() {
        let e = BenchConfig::from_toml("[jitter]\nperiod = 5\n").unwrap_err();
        assert_eq!(e.path, "jitter.period");
        let e = BenchConfig::from_toml("[jitter]\npriority = 0\n").unwrap_err();
        assert_eq!(e.path, "jitter.priority");
        assert!(e.to_string().contains("'jitter.priority'"), "{e}");
        let e = BenchConfig::from_toml("[check.jitter_ratio_max]\np42 = 1.5\n").unwrap_err();
        assert_eq!(e.path, "check.jitter_ratio_max");
        let e = BenchConfig::from_toml("[check.jitter_ratio_max]\np50 = 0.5\n").unwrap_err();
        assert_eq!(e.path, "check.jitter_ratio_max");
        let e = BenchConfig::from_toml("[check]\nmissed_alpha = 0.0\n").unwrap_err();
        assert_eq!(e.path, "check.missed_alpha");
    }
}
