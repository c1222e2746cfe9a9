//! A histogram of nanosecond durations with HDR-style log-linear buckets
//! (as HdrHistogram lays them out, with 3 significant bits more than a
//! decimal digit): every value below 256 ns has a bucket of its own, and
//! each octave `[2^m, 2^(m+1))` above is cut into 128 equal buckets, so a
//! bucket is at most 1/128 (0.78 %) of its values wide, up to 2^40 ns
//! (18 minutes). One layout for every duration the product measures
//! (wake-up lateness, compute time, round trips from 100 µs to seconds),
//! pre-sized, inline, never allocating.
//!
//! Count, min, max and mean are exact. A percentile is the **largest value
//! of the bucket** that holds the sample of its rank (nearest rank),
//! clamped to the exact maximum: an upper bound of the true percentile, at
//! most 0.78 % above it (exact below 256 ns).

use std::fmt;

/// Bits of the linear part: 2^SUB_BITS buckets per octave.
const SUB_BITS: u32 = 7;
/// Buckets per octave (128).
const SUB: u64 = 1 << SUB_BITS;
/// Values below this have a bucket each (256).
const EXACT: u64 = 2 * SUB;
/// The octaves above [`EXACT`]: `[2^8, 2^40)`.
const OCTAVES: u64 = 32;
/// Values at or above this (2^40 ns, about 18 minutes) are overflow.
pub const HIST_MAX_NS: u64 = EXACT << OCTAVES;
/// Buckets below [`HIST_MAX_NS`].
pub const HIST_BUCKETS: usize = (EXACT + OCTAVES * SUB) as usize;

/// The largest relative width of a bucket, `1/128`: the bound on how far a
/// reported percentile lies above the true one.
pub const HIST_RESOLUTION: f64 = 1.0 / SUB as f64;

/// HDR-style histogram of nanosecond durations (module docs).
#[derive(Clone)]
pub struct Histogram {
    counts: [u64; HIST_BUCKETS],
    overflow: u64,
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

/// The bucket of `ns` (< [`HIST_MAX_NS`]).
fn bucket(ns: u64) -> usize {
    if ns < EXACT {
        return ns as usize;
    }
    let msb = 63 - u64::from(ns.leading_zeros());
    let shift = msb - u64::from(SUB_BITS);
    let top = ns >> shift; // in [SUB, 2·SUB)
    (EXACT + (msb - u64::from(SUB_BITS) - 1) * SUB + (top - SUB)) as usize
}

/// The largest value that falls in bucket `b`.
fn bucket_max(b: usize) -> u64 {
    let b = b as u64;
    if b < EXACT {
        return b;
    }
    let octave = (b - EXACT) / SUB;
    let top = SUB + (b - EXACT) % SUB;
    let shift = octave + 1;
    ((top + 1) << shift) - 1
}

impl Histogram {
    /// An empty histogram.
    pub fn new() -> Self {
        Self {
            counts: [0; HIST_BUCKETS],
            overflow: 0,
            count: 0,
            sum: 0,
            min: u64::MAX,
            max: 0,
        }
    }

    /// Records one sample, in nanoseconds. Never allocates.
    pub fn record(&mut self, ns: u64) {
        if ns < HIST_MAX_NS {
            self.counts[bucket(ns)] += 1;
        } else {
            self.overflow += 1;
        }
        self.count += 1;
        self.sum += u128::from(ns);
        self.min = self.min.min(ns);
        self.max = self.max.max(ns);
    }

    /// Adds every sample of `other`.
    pub fn merge(&mut self, other: &Histogram) {
        for (a, b) in self.counts.iter_mut().zip(other.counts.iter()) {
            *a += b;
        }
        self.overflow += other.overflow;
        self.count += other.count;
        self.sum += other.sum;
        self.min = self.min.min(other.min);
        self.max = self.max.max(other.max);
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

    /// Samples at or above [`HIST_MAX_NS`].
    pub fn overflow(&self) -> u64 {
        self.overflow
    }

    /// The `q`-quantile (`0 < q <= 1`, e.g. 0.99) as an upper bound: the
    /// largest value of the bucket that holds the sample of rank
    /// `ceil(q · count)`, clamped to the exact maximum (0 when empty; the
    /// maximum for a rank among the overflow).
    pub fn quantile(&self, q: f64) -> u64 {
        if self.count == 0 {
            return 0;
        }
        let rank = ((q.clamp(0.0, 1.0) * self.count as f64).ceil() as u64).clamp(1, self.count);
        let mut seen = 0u64;
        for (b, &c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= rank {
                return bucket_max(b).min(self.max);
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

    /// What [`quantile`](Self::quantile) would report for a sample equal
    /// to `ns` (before the clamp to the maximum): the largest value of its
    /// bucket (used to check it against exact values).
    pub fn bucket_upper_edge_of(&self, ns: u64) -> u64 {
        if ns < HIST_MAX_NS {
            bucket_max(bucket(ns))
        } else {
            u64::MAX
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every bucket holds exactly the values from the previous bucket's
    /// largest + 1 to its own largest, and is at most 1/128 of them wide.
    #[test]
    fn buckets_tile_the_range_within_the_resolution() {
        let mut lo = 0u64;
        for b in 0..HIST_BUCKETS {
            let hi = bucket_max(b);
            assert_eq!(bucket(lo), b, "first value of bucket {b}");
            assert_eq!(bucket(hi), b, "last value of bucket {b}");
            assert!(
                ((hi - lo) as f64) < lo.max(1) as f64 * HIST_RESOLUTION + 1.0,
                "{b}"
            );
            lo = hi + 1;
        }
        assert_eq!(lo, HIST_MAX_NS);
        assert_eq!(bucket(255), 255);
        assert_eq!((bucket(256), bucket(257), bucket(258)), (256, 256, 257));
    }

    #[test]
    fn percentiles_are_upper_bounds_within_the_resolution() {
        let mut h = Histogram::new();
        for ns in [250_000_000u64, 300_000_000, 350_000_000] {
            h.record(ns);
        }
        h.record(HIST_MAX_NS + 5);
        assert_eq!(
            (h.min(), h.max(), h.overflow()),
            (250_000_000, HIST_MAX_NS + 5, 1)
        );
        let p50 = h.p50();
        assert!((300_000_000..=(300_000_000.0 * (1.0 + HIST_RESOLUTION)) as u64).contains(&p50));
        assert_eq!(h.quantile(1.0), HIST_MAX_NS + 5);
        let mut e = Histogram::new();
        assert_eq!((e.count(), e.min(), e.max(), e.p99()), (0, 0, 0, 0));
        e.record(17);
        assert_eq!(e.p50(), 17, "exact below 256 ns");
        e.merge(&h);
        assert_eq!((e.count(), e.min(), e.max()), (5, 17, HIST_MAX_NS + 5));
    }
}
