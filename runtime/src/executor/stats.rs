//! Deadline statistics: a fixed-bucket log-scale [`Histogram`], the
//! per-loop [`LoopStats`], and the CPU steal read from `/proc/stat`.

use std::fmt;

/// Lower edge of the first log-scale bucket: 1 µs.
pub const HIST_MIN_NS: u64 = 1_000;
/// Decades covered by the log-scale buckets: 1 µs .. 100 ms.
pub const HIST_DECADES: usize = 5;
/// Buckets per decade (each bucket is 10^(1/20), about 12 %, wide).
pub const HIST_PER_DECADE: usize = 20;
/// Number of log-scale buckets between [`HIST_MIN_NS`] and [`HIST_MAX_NS`].
pub const HIST_BUCKETS: usize = HIST_DECADES * HIST_PER_DECADE;
/// Upper edge of the last log-scale bucket: 100 ms.
pub const HIST_MAX_NS: u64 = 100_000_000;

/// A histogram of nanosecond durations with fixed log-scale buckets from
/// 1 µs to 100 ms (20 per decade), plus an underflow bucket (`< 1 µs`) and
/// an overflow bucket (`>= 100 ms`); [`spanning`](Self::spanning) moves the
/// same five decades (round trips: 100 µs to 10 s).
///
/// Recording never allocates (the buckets are an inline array) and costs a
/// binary search over 101 edges. Count, min, max and mean are exact;
/// percentiles are the **upper edge of the bucket** holding the sample of
/// that rank, clamped to the exact maximum: an upper bound of the true
/// percentile that is at most one bucket (about 12 %) above it. In the
/// underflow bucket that bound is 1 µs; in the overflow bucket it is the
/// maximum.
#[derive(Clone)]
pub struct Histogram {
    /// `edges[i]` is the lower edge of bucket `i + 1` (bucket 0 is the
    /// underflow, bucket `HIST_BUCKETS + 1` the overflow).
    edges: [u64; HIST_BUCKETS + 1],
    counts: [u64; HIST_BUCKETS + 2],
    count: u64,
    sum: u128,
    min: u64,
    max: u64,
}

impl fmt::Debug for Histogram {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Histogram")
            .field("count", &self.count)
            .field("min", &self.min())
            .field("max", &self.max())
            .field("mean", &self.mean())
            .finish_non_exhaustive()
    }
}

impl Default for Histogram {
    fn default() -> Self {
        Self::new()
    }
}

impl Histogram {
    /// An empty histogram (1 µs .. 100 ms, 20 buckets per decade).
    pub fn new() -> Self {
        Self::spanning(HIST_MIN_NS)
    }

    /// An empty histogram of the same shape over `lowest_ns ..
    /// lowest_ns · 10^5` (e.g. 100 µs .. 10 s for round trips), 20 buckets
    /// per decade, with its underflow and overflow buckets.
    pub fn spanning(lowest_ns: u64) -> Self {
        let mut edges = [0u64; HIST_BUCKETS + 1];
        for (i, e) in edges.iter_mut().enumerate() {
            // Exact powers of ten at the decade boundaries, rounded
            // geometric steps in between.
            let decade = 10u64.pow((i / HIST_PER_DECADE) as u32);
            let frac = (i % HIST_PER_DECADE) as f64 / HIST_PER_DECADE as f64;
            *e = (lowest_ns.max(1) as f64 * decade as f64 * 10f64.powf(frac)).round() as u64;
        }
        Self {
            edges,
            counts: [0; HIST_BUCKETS + 2],
            count: 0,
            sum: 0,
            min: u64::MAX,
            max: 0,
        }
    }

    /// The bucket index of `ns`: 0 is the underflow, `HIST_BUCKETS + 1` the
    /// overflow.
    fn bucket(&self, ns: u64) -> usize {
        // Number of edges <= ns.
        self.edges.partition_point(|&e| e <= ns)
    }

    /// The upper edge of bucket `b` (`u64::MAX` for the overflow).
    fn upper_edge(&self, b: usize) -> u64 {
        self.edges.get(b).copied().unwrap_or(u64::MAX)
    }

    /// Records one sample, in nanoseconds. Never allocates.
    pub fn record(&mut self, ns: u64) {
        let b = self.bucket(ns);
        self.counts[b] += 1;
        self.count += 1;
        self.sum += u128::from(ns);
        self.min = self.min.min(ns);
        self.max = self.max.max(ns);
    }

    /// Number of samples recorded.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// Smallest sample (0 when empty).
    pub fn min(&self) -> u64 {
        if self.count == 0 { 0 } else { self.min }
    }

    /// Largest sample (0 when empty).
    pub fn max(&self) -> u64 {
        self.max
    }

    /// Exact mean in nanoseconds (0 when empty).
    pub fn mean(&self) -> f64 {
        if self.count == 0 {
            0.0
        } else {
            self.sum as f64 / self.count as f64
        }
    }

    /// Samples at or above the top edge (100 ms for [`new`](Self::new)):
    /// the overflow bucket.
    pub fn overflow(&self) -> u64 {
        self.counts[HIST_BUCKETS + 1]
    }

    /// The `q`-quantile (`0 < q <= 1`, e.g. 0.99) as an upper bound: the
    /// upper edge of the bucket that holds the sample of rank
    /// `ceil(q · count)`, clamped to the exact maximum (0 when empty).
    pub fn quantile(&self, q: f64) -> u64 {
        if self.count == 0 {
            return 0;
        }
        let rank = ((q.clamp(0.0, 1.0) * self.count as f64).ceil() as u64).clamp(1, self.count);
        let mut seen = 0u64;
        for (b, &c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= rank {
                return self.upper_edge(b).min(self.max);
            }
        }
        self.max
    }

    /// Median upper bound (see [`quantile`](Self::quantile)).
    pub fn p50(&self) -> u64 {
        self.quantile(0.5)
    }

    /// 99th percentile upper bound.
    pub fn p99(&self) -> u64 {
        self.quantile(0.99)
    }

    /// 99.9th percentile upper bound.
    pub fn p99_9(&self) -> u64 {
        self.quantile(0.999)
    }

    /// 99.99th percentile upper bound.
    pub fn p99_99(&self) -> u64 {
        self.quantile(0.9999)
    }

    /// The bucket upper edge that [`quantile`](Self::quantile) would report
    /// for a sample equal to `ns` (used to check it against exact values).
    pub fn bucket_upper_edge_of(&self, ns: u64) -> u64 {
        self.upper_edge(self.bucket(ns))
    }
}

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

#[cfg(test)]
mod tests {
    #[test]
    fn a_spanning_histogram_moves_the_five_decades() {
        let mut h = Histogram::spanning(100_000);
        assert_eq!(h.edges[0], 100_000);
        assert_eq!(h.edges[HIST_PER_DECADE], 1_000_000);
        assert_eq!(h.edges[HIST_BUCKETS], 10_000_000_000);
        for ns in [250_000_000u64, 300_000_000, 350_000_000] {
            h.record(ns);
        }
        h.record(20_000_000_000);
        assert_eq!(
            (h.min(), h.max(), h.overflow()),
            (250_000_000, 20_000_000_000, 1)
        );
        // The median's bucket upper edge, at most one bucket (12 %) above.
        let p50 = h.p50();
        assert!((300_000_000..=336_000_000).contains(&p50), "{p50}");
    }

    use super::*;

    #[test]
    fn edges_are_increasing_and_span_1us_to_100ms() {
        let h = Histogram::new();
        assert_eq!(h.edges[0], HIST_MIN_NS);
        assert_eq!(h.edges[HIST_BUCKETS], HIST_MAX_NS);
        assert!(h.edges.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(h.edges[20], 10_000);
    }

    #[test]
    fn buckets_at_the_edges() {
        let h = Histogram::new();
        assert_eq!(h.bucket(0), 0);
        assert_eq!(h.bucket(999), 0);
        assert_eq!(h.bucket(1_000), 1);
        assert_eq!(h.bucket(HIST_MAX_NS - 1), HIST_BUCKETS);
        assert_eq!(h.bucket(HIST_MAX_NS), HIST_BUCKETS + 1);
        assert_eq!(h.bucket(u64::MAX), HIST_BUCKETS + 1);
    }

    #[test]
    fn empty_histogram_reads_zero() {
        let h = Histogram::new();
        assert_eq!((h.count(), h.min(), h.max(), h.p99()), (0, 0, 0, 0));
        assert_eq!(h.mean(), 0.0);
    }
}
