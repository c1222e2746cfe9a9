//! Deadline statistics: the per-loop [`LoopStats`] (two
//! [`Histogram`]s) and the CPU steal read from `/proc/stat`.

use std::fmt;

use crate::histogram::Histogram;

/// The statistics of one periodic loop.
#[derive(Debug, Clone, Default)]
pub struct LoopStats {
    /// Wake-up lateness per executed cycle: woke − deadline, in ns.
    pub lateness: Histogram,
    /// Compute time per cycle: end of body − wake-up, in ns.
    pub compute: Histogram,
    /// Periods skipped because their deadline had passed.
    pub missed: u64,
    /// Cycles executed.
    pub cycles: u64,
}

/// Formats nanoseconds as microseconds with one decimal.
fn us(ns: u64) -> String {
    format!("{:.1}", ns as f64 / 1e3)
}

impl LoopStats {
    /// The header line matching [`LoopStats::table_row`].
    pub fn table_header() -> &'static str {
        "loop             what      cycles  missed   p50_us   p99_us p99.9_us p99.99_us   max_us  mean_us"
    }

    /// Two table lines (lateness and compute) for a loop called `name`.
    pub fn table_row(&self, name: &str) -> String {
        let line = |what: &str, h: &Histogram| {
            format!(
                "{name:<16} {what:<9} {:>7} {:>7} {:>8} {:>8} {:>8} {:>9} {:>8} {:>8.1}",
                self.cycles,
                self.missed,
                us(h.p50()),
                us(h.p99()),
                us(h.p99_9()),
                us(h.p99_99()),
                us(h.max()),
                h.mean() / 1e3
            )
        };
        format!(
            "{}\n{}",
            line("lateness", &self.lateness),
            line("compute", &self.compute)
        )
    }
}

/// Cumulative CPU times of the aggregate `cpu` line of `/proc/stat`, in
/// `USER_HZ` ticks (usually 1/100 s).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CpuTimes {
    /// Sum of all fields of the line (user … steal; guest time is already
    /// included in user and nice, so it is not added twice).
    pub total: u64,
    /// Time stolen by the hypervisor (the 8th field).
    pub steal: u64,
}

/// Why `/proc/stat` could not be read or parsed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StealError {
    /// The file could not be read.
    Io(std::io::ErrorKind),
    /// No line starting with `cpu ` (the aggregate line).
    NoCpuLine,
    /// The `cpu` line has fewer than 8 fields, so no steal field (kernels
    /// before 2.6.11).
    MissingSteal,
    /// A field of the `cpu` line (1-based index) is not an unsigned integer.
    BadField(usize),
}

impl fmt::Display for StealError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StealError::Io(k) => write!(f, "cannot read /proc/stat: {k}"),
            StealError::NoCpuLine => write!(f, "/proc/stat has no aggregate `cpu` line"),
            StealError::MissingSteal => {
                write!(
                    f,
                    "/proc/stat `cpu` line has no steal field (fewer than 8 fields)"
                )
            }
            StealError::BadField(i) => {
                write!(
                    f,
                    "/proc/stat `cpu` line: field {i} is not an unsigned integer"
                )
            }
        }
    }
}

impl std::error::Error for StealError {}

/// Parses the aggregate `cpu` line of a `/proc/stat` text.
pub fn parse_proc_stat(text: &str) -> Result<CpuTimes, StealError> {
    let line = text
        .lines()
        .find(|l| l.split_whitespace().next() == Some("cpu"))
        .ok_or(StealError::NoCpuLine)?;
    let mut total = 0u64;
    let mut steal = None;
    // Fields: user nice system idle iowait irq softirq steal guest guest_nice.
    for (i, field) in line.split_whitespace().skip(1).enumerate() {
        let v: u64 = field.parse().map_err(|_| StealError::BadField(i + 1))?;
        if i < 8 {
            total += v;
        }
        if i == 7 {
            steal = Some(v);
        }
    }
    let steal = steal.ok_or(StealError::MissingSteal)?;
    Ok(CpuTimes { total, steal })
}

/// Reads and parses `/proc/stat` (allocates and does I/O: call it outside
/// a loop, at its start and end).
pub fn read_cpu_times() -> Result<CpuTimes, StealError> {
    let text = std::fs::read_to_string("/proc/stat").map_err(|e| StealError::Io(e.kind()))?;
    parse_proc_stat(&text)
}

/// The CPU steal seen between two readings of `/proc/stat` (all CPUs of
/// the machine, not only the loop's).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Steal {
    /// Steal ticks over the interval (`USER_HZ`).
    pub steal_ticks: u64,
    /// All ticks over the interval (`USER_HZ`, summed over CPUs).
    pub total_ticks: u64,
}

impl Steal {
    /// The steal between two readings (`end` taken after `start`).
    pub fn between(start: CpuTimes, end: CpuTimes) -> Self {
        Self {
            steal_ticks: end.steal.saturating_sub(start.steal),
            total_ticks: end.total.saturating_sub(start.total),
        }
    }

    /// The fraction of CPU time stolen by the host (0 when no ticks passed).
    pub fn fraction(&self) -> f64 {
        if self.total_ticks == 0 {
            0.0
        } else {
            self.steal_ticks as f64 / self.total_ticks as f64
        }
    }
}

impl fmt::Display for Steal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "steal {:.1} % ({} of {} ticks, all CPUs)",
            100.0 * self.fraction(),
            self.steal_ticks,
            self.total_ticks
        )
    }
}
