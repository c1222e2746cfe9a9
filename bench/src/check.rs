//! `--check`: the deadlines of the configuration applied to a report.
//!
//! Only violations that are the runtime's own fail: a step over its
//! budget, an allocation in a step, the runtime's lateness beyond the bound
//! relative to cyclictest *in the same run*, the typed topic slower than
//! raw iceoryx2 beyond a margin. Host noise that cyclictest sees too does
//! not fail: latencies under a floor count as the floor, a quantile is
//! checked only with enough samples beyond it, and the bound on the ratio
//! grows with cyclictest's own spread between its segments.

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::config::CheckConfig;
use crate::e2e::E2eReport;
use crate::ipc::{IpcReport, Pacing, Transport, Waiting};
use crate::jitter::{JitterReport, Side};
use crate::rtf::RtfReport;
use crate::stats::{Percentiles, QUANTILES};
use crate::step::StepReport;

/// The outcome of one check.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Status {
    /// Within its bound.
    Pass,
    /// A violation.
    Fail,
    /// Not decidable from this run (too few samples, no baseline); why.
    NotChecked(String),
}

/// One check.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Verdict {
    /// What is checked, e.g. `jitter idle p99 runtime/cyclictest`.
    pub name: String,
    /// The measured value, worded.
    pub value: String,
    /// The bound, worded.
    pub bound: String,
    /// The outcome.
    pub status: Status,
}

impl Verdict {
    fn new(name: String, value: String, bound: String, pass: bool) -> Self {
        Self {
            name,
            value,
            bound,
            status: if pass { Status::Pass } else { Status::Fail },
        }
    }

    fn skip(name: String, why: String) -> Self {
        Self {
            name,
            value: String::new(),
            bound: String::new(),
            status: Status::NotChecked(why),
        }
    }

    fn fail(name: String, why: String) -> Self {
        Self {
            name,
            value: why,
            bound: String::new(),
            status: Status::Fail,
        }
    }
}

impl fmt::Display for Verdict {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.status {
            Status::Pass => write!(
                f,
                "ok    {}: {} (bound {})",
                self.name, self.value, self.bound
            ),
            Status::Fail if self.bound.is_empty() => {
                write!(f, "FAIL  {}: {}", self.name, self.value)
            }
            Status::Fail => write!(
                f,
                "FAIL  {}: {} (bound {})",
                self.name, self.value, self.bound
            ),
            Status::NotChecked(why) => write!(f, "skip  {}: {why}", self.name),
        }
    }
}

/// `max(a, floor) / max(b, floor)`.
pub fn floored_ratio(a: u64, b: u64, floor: u64) -> f64 {
    let floor = floor.max(1);
    a.max(floor) as f64 / b.max(floor) as f64
}

/// The largest over the smallest of `values`, each floored (1 for fewer
/// than two values): how much a method disagrees with itself between
/// segments of the same run.
pub fn spread(values: &[u64], floor: u64) -> f64 {
    let floor = floor.max(1);
    let lo = values.iter().map(|&v| v.max(floor)).min();
    let hi = values.iter().map(|&v| v.max(floor)).max();
    match (lo, hi) {
        (Some(lo), Some(hi)) if values.len() >= 2 => hi as f64 / lo as f64,
        _ => 1.0,
    }
}

fn quantile_of(name: &str) -> Option<f64> {
    QUANTILES
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, q)| *q)
        .or((name == "max").then_some(1.0))
}

/// Samples beyond quantile `q` among `n`.
fn tail(q: f64, n: u64) -> f64 {
    (1.0 - q) * n as f64
}

/// The runtime-vs-cyclictest check of quantile `qname` in one condition.
///
/// A violation needs both: the pooled ratio (the runtime's samples of all
/// segments together against cyclictest's, latencies floored) beyond
/// `bound`, and the 95 % interval of the per-pair ratios (Student's t on
/// their logarithms) entirely above 1. The segments alternate in
/// counterbalanced pairs, each pair an independent repetition: a slower
/// executor is slower in every pair (a narrow interval above 1), while a
/// burst of host noise that hit a few runtime segments inflates the pooled
/// tail and widens the interval across 1.
pub fn jitter_ratio(
    condition: &str,
    qname: &str,
    bound: f64,
    runtime: &Side,
    cyclictest: &Side,
    cfg: &CheckConfig,
) -> Verdict {
    let name = format!("jitter {condition} {qname} runtime/cyclictest");
    let Some(q) = quantile_of(qname) else {
        return Verdict::skip(name, format!("unknown quantile {qname}"));
    };
    let (nr, nc) = (runtime.pooled.count, cyclictest.pooled.count);
    if nc == 0 {
        return Verdict::skip(name, "no cyclictest samples".into());
    }
    if nr == 0 {
        return Verdict::fail(name, "the runtime's loop produced no samples".into());
    }
    let need = cfg.min_tail_samples as f64;
    if tail(q, nr) < need || tail(q, nc) < need {
        return Verdict::skip(
            name,
            format!(
                "too few samples beyond {qname} ({:.0} and {:.0} < {})",
                tail(q, nr),
                tail(q, nc),
                cfg.min_tail_samples
            ),
        );
    }
    let get = |p: &Percentiles| p.get(qname).unwrap_or(0);
    let floor = cfg.jitter_floor_us * 1000;
    let ratio = floored_ratio(get(&runtime.pooled), get(&cyclictest.pooled), floor);
    // Segment i of the runtime and segment i of cyclictest ran next to each
    // other (one pair).
    let pairs: Vec<f64> = runtime
        .segments
        .iter()
        .zip(&cyclictest.segments)
        .map(|(r, c)| floored_ratio(get(&r.lateness), get(&c.lateness), floor))
        .collect();
    let ci = ratio_ci(&pairs).filter(|ci| ci.n >= 2);
    // Without two pairs there is no interval: the pooled ratio decides.
    let consistent = ci.is_none_or(|ci| ci.lo > 1.0);
    let ci = match ci {
        Some(ci) => format!(
            "; {} pairs: geometric mean {:.2}, 95 % [{:.2}, {:.2}]",
            ci.n, ci.mean, ci.lo, ci.hi
        ),
        None => String::new(),
    };
    let segs: Vec<u64> = cyclictest
        .segments
        .iter()
        .map(|s| get(&s.lateness))
        .collect();
    Verdict::new(
        name,
        format!(
            "{ratio:.2} ({:.1} µs vs {:.1} µs{ci}; cyclictest's own spread {:.2})",
            get(&runtime.pooled) as f64 / 1e3,
            get(&cyclictest.pooled) as f64 / 1e3,
            spread(&segs, floor)
        ),
        format!(
            "{bound:.2} with the pairs' interval above 1; latencies floored at {} µs",
            cfg.jitter_floor_us
        ),
        ratio <= bound || !consistent,
    )
}

/// Two-sided 95 % quantiles of Student's t for 1 to 30 degrees of
/// freedom (beyond: the normal's 1.96).
const T_975: [f64; 30] = [
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
    2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
    2.052, 2.048, 2.045, 2.042,
];

/// The 0.975 quantile of Student's t with `df` degrees of freedom
/// (infinite for 0).
pub fn t_975(df: usize) -> f64 {
    match df {
        0 => f64::INFINITY,
        1..=30 => T_975[df - 1],
        _ => 1.96,
    }
}

/// The geometric mean of per-pair ratios and its 95 % confidence interval
/// (Student's t on the logarithms: the pairs are the independent
/// repetitions of the run).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RatioCi {
    /// Pairs.
    pub n: usize,
    /// `exp(mean(ln r))`.
    pub mean: f64,
    /// Lower end of the interval.
    pub lo: f64,
    /// Upper end of the interval.
    pub hi: f64,
}

/// The [`RatioCi`] of `ratios` (None when empty or not all positive and
/// finite).
pub fn ratio_ci(ratios: &[f64]) -> Option<RatioCi> {
    if ratios.is_empty() || ratios.iter().any(|r| !r.is_finite() || *r <= 0.0) {
        return None;
    }
    let n = ratios.len();
    let logs: Vec<f64> = ratios.iter().map(|r| r.ln()).collect();
    let m = logs.iter().sum::<f64>() / n as f64;
    let half = if n < 2 {
        f64::INFINITY
    } else {
        let var = logs.iter().map(|l| (l - m).powi(2)).sum::<f64>() / (n - 1) as f64;
        t_975(n - 1) * (var / n as f64).sqrt()
    };
    Some(RatioCi {
        n,
        mean: m.exp(),
        lo: (m - half).exp(),
        hi: (m + half).exp(),
    })
}

/// `P(X >= k)` for `X ~ Binomial(n, p)` (computed in logarithms, exact for
/// any `n`).
pub fn binomial_tail(k: u64, n: u64, p: f64) -> f64 {
    if k == 0 {
        return 1.0;
    }
    if k > n || p <= 0.0 {
        return 0.0;
    }
    if p >= 1.0 {
        return 1.0;
    }
    let (lp, lq) = (p.ln(), (1.0 - p).ln());
    // ln pmf(i), from ln pmf(0) = n ln(1 - p) upwards.
    let mut l = n as f64 * lq;
    let mut terms = Vec::new();
    for i in 0..n {
        if i >= k {
            terms.push(l);
        }
        l += ((n - i) as f64).ln() - ((i + 1) as f64).ln() + lp - lq;
    }
    terms.push(l); // i = n
    let top = terms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (top + terms.iter().map(|t| (t - top).exp()).sum::<f64>().ln())
        .exp()
        .min(1.0)
}

/// The overrun check of one condition: the runtime's overruns (ticks
/// after one or more skipped periods) against cyclictest's (wake-ups a
/// period or more late) in the same run.
///
/// Theory: with the same rate of overruns per cycle, the `M` overruns of
/// both sides together fall on the runtime's side each with probability
/// `p = n_runtime / (n_runtime + n_cyclictest)` (two Poisson counts,
/// conditioned on their sum), so the runtime's count is Binomial(M, p).
///
/// Overruns are not independent, though: a host disturbance of a fraction
/// of a second gives one segment a burst (CI on 2026-12-25: 29 of the
/// runtime's 33 load overruns in one 0.5 s segment, none stolen, against
/// cyclictest's 4 spread over four), and falls on whichever side was
/// running. So the segments, which the two sides run interleaved in pairs,
/// are compared too: with equal rates a pair whose counts differ is the
/// runtime's worse one with probability 1/2 (a sign test). The check fails
/// when both are improbable below `missed_alpha`: more overruns in all,
/// and in more of the pairs. An overrun every tenth cycle
/// (`--inject stall=1500/10`) is worse in every pair; one burst is worse
/// in one.
pub fn missed_overruns(
    condition: &str,
    runtime: &Side,
    cyclictest: &Side,
    cfg: &CheckConfig,
) -> Verdict {
    let name = format!("deadline {condition} overruns runtime vs cyclictest");
    let (nr, nc) = (runtime.pooled.count, cyclictest.pooled.count);
    if nc == 0 {
        return Verdict::skip(name, "no cyclictest samples".into());
    }
    if nr == 0 {
        return Verdict::fail(name, "the runtime's loop produced no samples".into());
    }
    let (kr, kc) = (runtime.skips, cyclictest.skips);
    let p = nr as f64 / (nr + nc) as f64;
    let pval = binomial_tail(kr, kr + kc, p);
    let (worse, better) =
        runtime
            .segments
            .iter()
            .zip(&cyclictest.segments)
            .fold((0, 0), |(w, b), (r, c)| match r.skips.cmp(&c.skips) {
                std::cmp::Ordering::Greater => (w + 1, b),
                std::cmp::Ordering::Less => (w, b + 1),
                std::cmp::Ordering::Equal => (w, b),
            });
    let pairs = binomial_tail(worse, worse + better, 0.5);
    Verdict::new(
        name,
        format!(
            "{kr} overruns in {nr} cycles ({} periods missed) vs {kc} in {nc} ({} missed); \
             P(>= {kr} of {} | same rate) = {pval:.2e}; more in {worse} of the {} pairs \
             that differ: P = {pairs:.2e}",
            runtime.missed,
            cyclictest.missed,
            kr + kc,
            worse + better
        ),
        format!(
            "P >= {} for either (binomial: two equal Poisson rates; sign test of the \
             interleaved pairs; a theory's prediction)",
            cfg.missed_alpha
        ),
        pval >= cfg.missed_alpha || pairs >= cfg.missed_alpha,
    )
}

/// The end-to-end check: a haptic sample reaches the UAV command it
/// causes within one period of each loop on its path (the structural
/// bound: a sample waits at most one period at each loop's grid, while the
/// loops meet their deadlines), at the configured quantile. The missed
/// periods of the run's loops are shown with it: each one a command met
/// adds a period to its latency.
pub fn check_e2e(r: &E2eReport, cfg: &CheckConfig) -> Vec<Verdict> {
    let name = format!("e2e haptic sample to UAV command {}", cfg.e2e_quantile);
    if let Some(e) = &r.error {
        return vec![Verdict::fail(name, e.clone())];
    }
    let v = r.latency.get(&cfg.e2e_quantile).unwrap_or(r.latency.max);
    let path: Vec<String> = r
        .path
        .iter()
        .map(|l| format!("{} {:.0}", l.name, l.period_ns as f64 / 1e6))
        .collect();
    vec![Verdict::new(
        name,
        format!(
            "{:.1} ms over {} commands (p50 {:.1} ms, max {:.1} ms; {} missed periods in the run)",
            v as f64 / 1e6,
            r.latency.count,
            r.latency.p50 as f64 / 1e6,
            r.latency.max as f64 / 1e6,
            r.missed
        ),
        format!(
            "{:.0} ms = one period of each loop on the path ({} ms; theory)",
            r.bound_ns as f64 / 1e6,
            path.join(" + ")
        ),
        v <= r.bound_ns,
    )]
}

/// The jitter part's checks.
pub fn check_jitter(r: &JitterReport, cfg: &CheckConfig) -> Vec<Verdict> {
    let mut v = Vec::new();
    if let Err(e) = &r.cyclictest {
        v.push(Verdict::fail("jitter baseline".into(), e.clone()));
    }
    for c in &r.conditions {
        if cfg.require_rt && !c.rt.applied {
            v.push(Verdict::fail(
                format!("jitter {} real-time settings", c.name),
                c.rt.refusals.join("; "),
            ));
        }
        if let Some(e) = &c.runtime.error {
            v.push(Verdict::fail(
                format!("jitter {} runtime loop", c.name),
                e.clone(),
            ));
        }
        if let Some(e) = &c.error {
            v.push(Verdict::fail(format!("jitter {}", c.name), e.clone()));
            continue;
        }
        for (q, &bound) in &cfg.jitter_ratio_max {
            v.push(jitter_ratio(
                &c.name,
                q,
                bound,
                &c.runtime,
                &c.cyclictest,
                cfg,
            ));
        }
        v.push(missed_overruns(&c.name, &c.runtime, &c.cyclictest, cfg));
    }
    v
}

/// The step part's checks: cost within budget, no allocation.
pub fn check_steps(r: &StepReport, cfg: &CheckConfig) -> Vec<Verdict> {
    let mut v = Vec::new();
    if r.laws.is_empty() {
        v.push(Verdict::fail("step".into(), "no law was measured".into()));
    }
    for law in &r.laws {
        let cost = law.cost.get(&cfg.step_quantile).unwrap_or(law.cost.max);
        let fraction = cost as f64 / (law.period_us as f64 * 1e3);
        v.push(Verdict::new(
            format!("step {} {} / period", law.name, cfg.step_quantile),
            format!(
                "{:.3} % ({} ns of {} µs)",
                100.0 * fraction,
                cost,
                law.period_us
            ),
            format!("{:.1} %", 100.0 * cfg.step_budget_fraction),
            fraction <= cfg.step_budget_fraction,
        ));
        let name = format!("step {} allocations", law.name);
        v.push(match law.allocations {
            Some(n) => Verdict::new(
                name,
                format!("{n} in {} steps", law.steps),
                "0".into(),
                n == 0,
            ),
            None => Verdict::skip(name, "the counting allocator is not installed".into()),
        });
    }
    v
}

/// The IPC part's checks: typed topic vs raw iceoryx2 at p50, each the
/// mean of its two ABBA halves' medians.
pub fn check_ipc(r: &IpcReport, cfg: &CheckConfig) -> Vec<Verdict> {
    let mut v = Vec::new();
    for pacing in [Pacing::Paced, Pacing::BackToBack] {
        for waiting in [Waiting::BusyPoll, Waiting::Event] {
            let name = format!("ipc {pacing:?} {waiting:?} typed topic p50 vs raw iceoryx2");
            let typed: Vec<_> = r.runs(Transport::Topic, waiting, pacing).collect();
            if typed.is_empty()
                || r.runs(Transport::RawIceoryx2, waiting, pacing)
                    .next()
                    .is_none()
            {
                v.push(Verdict::skip(name, "not measured".into()));
                continue;
            }
            let Some(t) = r.p50(Transport::Topic, waiting, pacing) else {
                let why = typed
                    .iter()
                    .find_map(|c| c.error.clone())
                    .unwrap_or_else(|| "no samples".into());
                v.push(Verdict::fail(name, format!("typed topic: {why}")));
                continue;
            };
            let Some(b) = r.p50(Transport::RawIceoryx2, waiting, pacing) else {
                v.push(Verdict::skip(name, "no raw iceoryx2 samples".into()));
                continue;
            };
            let bound = b * cfg.typed_vs_raw_ratio + cfg.typed_vs_raw_margin_us * 1e3;
            v.push(Verdict::new(
                name,
                format!("{:.2} µs vs {:.2} µs (ABBA means)", t / 1e3, b / 1e3),
                format!(
                    "{:.2} µs = raw x {} + {} µs",
                    bound / 1e3,
                    cfg.typed_vs_raw_ratio,
                    cfg.typed_vs_raw_margin_us
                ),
                t <= bound,
            ));
        }
    }
    v
}

/// The simulator part's checks: every scenario ran, at least real time.
pub fn check_rtf(r: &RtfReport, cfg: &CheckConfig) -> Vec<Verdict> {
    r.scenarios
        .iter()
        .map(|s| {
            let name = format!("rtf {}", s.scenario);
            match &s.error {
                Some(e) => Verdict::fail(name, e.clone()),
                None => Verdict::new(
                    name,
                    format!("{:.1}x", s.factor),
                    format!(">= {}x", cfg.rtf_min),
                    s.factor >= cfg.rtf_min,
                ),
            }
        })
        .collect()
}

/// True when no verdict failed.
pub fn all_passed(v: &[Verdict]) -> bool {
    !v.iter().any(|x| x.status == Status::Fail)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::e2e::PathLoop;
    use crate::jitter::Condition;
    use crate::stats::UsHistogram;

    /// A side of segments of `n` samples each: `base` µs except a tail of
    /// `tail_fraction` at `tail_us` µs, every sample `scale` times as late.
    fn side_scaled(segments: &[(u64, u64, f64, u64)], scale: u64) -> Side {
        let mut s = Side::default();
        for &(n, base, tail_fraction, tail_us) in segments {
            let mut h = UsHistogram::default();
            let k = (n as f64 * tail_fraction).round() as u64;
            for i in 0..n {
                // A spread of a few µs around the base, as measured.
                let v = if i < k { tail_us } else { base + i % 5 };
                h.record_us(v * scale, 100_000);
            }
            s.add(&h, 0, 0, 0.0);
        }
        s
    }

    fn side(segments: &[(u64, u64, f64, u64)]) -> Side {
        side_scaled(segments, 1)
    }

    fn cfg() -> CheckConfig {
        CheckConfig::default()
    }

    fn check(q: &str, rt: &Side, ct: &Side) -> Verdict {
        let c = cfg();
        jitter_ratio("idle", q, c.jitter_ratio_max[q], rt, ct, &c)
    }

    /// Ten pairs of 1000 samples: 20 µs medians, 2 % at 90 µs, 0.2 % at
    /// 400 µs (the shape measured idle here).
    fn measured_like(scale: u64) -> Side {
        let mut s = Side::default();
        for seg in 0..10u64 {
            let mut h = UsHistogram::default();
            for i in 0..1000u64 {
                let v = match i {
                    0..2 => 400 + seg,
                    2..20 => 90 + i % 7,
                    _ => 18 + i % 5,
                };
                h.record_us(v * scale, 100_000);
            }
            s.add(&h, 0, 0, 0.0);
        }
        s
    }

    #[test]
    fn ratios_are_floored() {
        assert_eq!(floored_ratio(12_000, 4_000, 50_000), 1.0);
        assert_eq!(floored_ratio(150_000, 4_000, 50_000), 3.0);
        assert_eq!(floored_ratio(0, 0, 0), 1.0);
        // 1 µs against 2 µs is not a 2x (the default floor is 3 µs).
        assert_eq!(floored_ratio(2_000, 1_000, 3_000), 1.0);
        assert_eq!(spread(&[100, 400], 50), 4.0);
        assert_eq!(spread(&[10, 40], 50), 1.0);
        assert_eq!(spread(&[400], 50), 1.0);
    }

    #[test]
    fn a_runtime_twice_as_late_fails() {
        let ct = measured_like(1);
        let rt = measured_like(2);
        for q in ["p50", "p99", "p99.9"] {
            let v = check(q, &rt, &ct);
            assert!(v.value.starts_with("2.00"), "{v}");
            // Every pair says so: the interval is narrow around 2.
            assert!(v.value.contains("[2.00, 2.00]"), "{v}");
            // The median's bound is under 2; the tails' are wider (their
            // normal spread is), p99 still under 2.
            let fails = cfg().jitter_ratio_max[q] < 2.0;
            assert_eq!(v.status == Status::Fail, fails, "{v}");
        }
        assert_eq!(check("p50", &rt, &ct).status, Status::Fail);
    }

    #[test]
    fn the_same_loop_passes_and_a_quarter_slower_one_too() {
        let ct = measured_like(1);
        for q in ["p50", "p99", "p99.9"] {
            let v = check(q, &ct, &ct);
            assert_eq!(v.status, Status::Pass, "{v}");
            assert!(v.value.starts_with("1.00"), "{v}");
        }
        // 25 % later than cyclictest at every quantile: within 1.5.
        let rt = side(&[(10_000, 25, 0.02, 112), (10_000, 25, 0.002, 500)]);
        let ct = side(&[(10_000, 20, 0.02, 90), (10_000, 20, 0.002, 400)]);
        let v = check("p99", &rt, &ct);
        assert_eq!(v.status, Status::Pass, "{v}");
    }

    #[test]
    fn a_stalled_tenth_of_cycles_fails_the_tails_not_the_median() {
        // 10 % of the runtime's wake-ups 500 µs late (stall=500/10).
        let ct = side(&[(10_000, 20, 0.02, 90), (10_000, 20, 0.02, 95)]);
        let rt = side(&[(10_000, 20, 0.10, 520), (10_000, 20, 0.10, 520)]);
        assert_eq!(check("p50", &rt, &ct).status, Status::Pass);
        assert_eq!(check("p99", &rt, &ct).status, Status::Fail);
        assert_eq!(check("p99.9", &rt, &ct).status, Status::Fail);
    }

    #[test]
    fn a_burst_in_a_few_runtime_segments_is_not_a_regression() {
        // Ten pairs alike, except that a burst of host noise hit two of the
        // runtime's segments: 5 % of their wake-ups 300 µs late. Pooled,
        // the runtime's p99 is 2.5x cyclictest's; the pairs disagree.
        let quiet = (1000, 20, 0.01, 60);
        let mut rt_segs = vec![quiet; 10];
        rt_segs[3] = (1000, 20, 0.05, 300);
        rt_segs[7] = (1000, 20, 0.05, 300);
        let rt = side(&rt_segs);
        let ct = side(&[quiet; 10]);
        let v = check("p99", &rt, &ct);
        assert!(v.value.starts_with("2.50"), "{v}");
        assert_eq!(v.status, Status::Pass, "{v}");
        // The same excess in every pair is a regression.
        let rt = side(&[(1000, 20, 0.05, 300); 10]);
        assert_eq!(check("p99", &rt, &ct).status, Status::Fail);
    }

    #[test]
    fn a_quantile_without_enough_tail_samples_is_not_checked() {
        let ct = side(&[(1000, 10, 0.002, 2000)]);
        let rt = side(&[(1000, 10, 0.002, 50_000)]);
        let v = check("p99.9", &rt, &ct);
        assert!(matches!(v.status, Status::NotChecked(_)), "{v}");
        let v = check("p99", &rt, &ct);
        assert_eq!(v.status, Status::Pass, "{v}");
    }

    #[test]
    fn a_runtime_without_samples_fails() {
        let ct = side(&[(1000, 10, 0.0, 0)]);
        let none = Side::default();
        assert_eq!(check("p50", &none, &ct).status, Status::Fail);
        assert!(matches!(
            check("p50", &ct, &none).status,
            Status::NotChecked(_)
        ));
    }

    #[test]
    fn the_interval_of_pair_ratios() {
        let ci = ratio_ci(&[2.0, 2.0, 2.0]).unwrap();
        assert_eq!((ci.n, ci.mean, ci.lo, ci.hi), (3, 2.0, 2.0, 2.0));
        // ln 1 and ln 4: mean ln 2, sd ln 4 / sqrt 2, t(1) = 12.706.
        let ci = ratio_ci(&[1.0, 4.0]).unwrap();
        assert!((ci.mean - 2.0).abs() < 1e-12);
        let half = 12.706 * (4f64.ln() / 2f64.sqrt()) / 2f64.sqrt();
        assert!((ci.hi - (2f64.ln() + half).exp()).abs() < 1e-9, "{ci:?}");
        assert!((ci.lo * ci.hi - 4.0).abs() < 1e-9, "{ci:?}");
        assert!(ratio_ci(&[]).is_none());
        assert!(ratio_ci(&[1.0, 0.0]).is_none());
        assert_eq!(t_975(9), 2.262);
        assert_eq!(t_975(100), 1.96);
    }

    #[test]
    fn binomial_tails() {
        assert_eq!(binomial_tail(0, 5, 0.5), 1.0);
        assert!((binomial_tail(3, 3, 0.5) - 0.125).abs() < 1e-12);
        assert!((binomial_tail(6, 10, 0.5) - 0.376_953_125).abs() < 1e-12);
        assert!((binomial_tail(1, 4, 0.25) - (1.0 - 0.75f64.powi(4))).abs() < 1e-12);
        assert_eq!(binomial_tail(6, 5, 0.5), 0.0);
        // 1000 of 1000: 2^-1000, no underflow to 0 nor overflow.
        let t = binomial_tail(1000, 1000, 0.5);
        assert!((t.log2() + 1000.0).abs() < 1e-6, "{t}");
    }

    /// Ten segments of 1000 cycles, the overruns spread evenly over them.
    fn with_overruns(skips: u64, missed: u64) -> Side {
        with_segment_overruns(
            &[skips / 10 + u64::from(!skips.is_multiple_of(10)); 10][..],
            skips,
            missed,
        )
    }

    /// Ten segments with these overruns each (the totals given apart).
    fn with_segment_overruns(per: &[u64], skips: u64, missed: u64) -> Side {
        let mut s = side(&[(1_000, 20, 0.0, 0); 10]);
        for (seg, &k) in s.segments.iter_mut().zip(per) {
            seg.skips = k;
        }
        s.skips = skips;
        s.missed = missed;
        s
    }

    #[test]
    fn overruns_fail_only_when_improbable_under_equal_rates() {
        let c = cfg();
        let v = missed_overruns("idle", &with_overruns(3, 5), &with_overruns(2, 4), &c);
        assert_eq!(v.status, Status::Pass, "{v}");
        let v = missed_overruns("idle", &with_overruns(0, 0), &with_overruns(0, 0), &c);
        assert_eq!(v.status, Status::Pass, "{v}");
        // stall=1500/10: an overrun every tenth cycle.
        let v = missed_overruns("idle", &with_overruns(1000, 1000), &with_overruns(3, 3), &c);
        assert_eq!(v.status, Status::Fail, "{v}");
        // 10 against 0: P = 2^-10 < 0.001.
        let v = missed_overruns("idle", &with_overruns(10, 10), &with_overruns(0, 0), &c);
        assert_eq!(v.status, Status::Fail, "{v}");
        let v = missed_overruns("idle", &with_overruns(9, 9), &with_overruns(0, 0), &c);
        assert_eq!(v.status, Status::Pass, "{v}");
    }

    #[test]
    fn a_burst_in_one_segment_is_one_pair_not_many_overruns() {
        let c = cfg();
        // CI 2026-12-25, load: 29 of 33 in one segment; cyclictest's 4 in
        // four others. The pooled counts alone would fail (P = 5e-7).
        let rt = with_segment_overruns(&[0, 0, 29, 0, 1, 2, 0, 0, 1, 0], 33, 47);
        let ct = with_segment_overruns(&[0, 1, 0, 1, 0, 0, 1, 0, 0, 1], 4, 19);
        let v = missed_overruns("load", &rt, &ct, &c);
        assert_eq!(v.status, Status::Pass, "{v}");
        // The same total spread over every pair is the runtime's fault.
        let rt = with_segment_overruns(&[4, 3, 3, 3, 4, 3, 3, 3, 4, 3], 33, 47);
        let ct = with_segment_overruns(&[0; 10], 0, 0);
        let v = missed_overruns("load", &rt, &ct, &c);
        assert_eq!(v.status, Status::Fail, "{v}");
    }

    fn e2e(max_ms: f64) -> E2eReport {
        let mut v: Vec<u64> = (0..150).map(|i| 1_000_000 + i * 10_000).collect();
        v.push((max_ms * 1e6) as u64);
        let path = [
            ("master", 1),
            ("link relay", 1),
            ("virtual point", 10),
            ("flight", 20),
        ]
        .map(|(n, ms)| PathLoop {
            name: n.into(),
            period_ns: ms * 1_000_000,
        })
        .to_vec();
        E2eReport {
            seconds: 3.0,
            latency: Percentiles::of(&mut v),
            bound_ns: path.iter().map(|l| l.period_ns).sum(),
            path,
            ..E2eReport::default()
        }
    }

    #[test]
    fn every_command_within_one_period_of_each_loop() {
        let v = check_e2e(&e2e(6.1), &cfg());
        assert_eq!(v[0].status, Status::Pass, "{}", v[0]);
        assert!(v[0].bound.starts_with("32 ms"), "{}", v[0]);
        // One command a flight period late (a host stall: 41 ms seen at
        // load 7, 8 % steal) is the max, not the p99 of 151.
        let v = check_e2e(&e2e(41.0), &cfg());
        assert_eq!(v[0].status, Status::Pass, "{}", v[0]);
        // Every command 40 ms later (--inject link=40).
        let mut late = e2e(6.1);
        late.latency.p99 += 40_000_000;
        let v = check_e2e(&late, &cfg());
        assert_eq!(v[0].status, Status::Fail, "{}", v[0]);
        let strict = CheckConfig {
            e2e_quantile: "max".into(),
            ..cfg()
        };
        assert_eq!(check_e2e(&e2e(41.0), &strict)[0].status, Status::Fail);
        let broken = E2eReport {
            error: Some("no command carried a haptic origin".into()),
            ..E2eReport::default()
        };
        assert_eq!(check_e2e(&broken, &cfg())[0].status, Status::Fail);
    }

    fn report(conditions: Vec<Condition>, cyclictest: Result<String, String>) -> JitterReport {
        JitterReport {
            period_us: 1000,
            priority: 80,
            cpu: 1,
            cyclictest,
            conditions,
            notes: Vec::new(),
        }
    }

    #[test]
    fn a_missing_cyclictest_fails_the_check() {
        let r = report(Vec::new(), Err("cyclictest not found".into()));
        let v = check_jitter(&r, &cfg());
        assert!(!all_passed(&v));
        assert!(
            v[0].to_string().contains("cyclictest not found"),
            "{}",
            v[0]
        );
    }

    #[test]
    fn a_missing_load_generator_fails_the_loaded_condition() {
        let idle = Condition {
            name: "idle".into(),
            load: String::new(),
            runtime: measured_like(1),
            cyclictest: measured_like(1),
            naive: None,
            rt: crate::jitter::RtOutcome {
                applied: true,
                refusals: Vec::new(),
            },
            error: None,
        };
        let ok = check_jitter(&report(vec![idle.clone()], Ok("2.5".into())), &cfg());
        assert!(all_passed(&ok), "{ok:?}");
        let load = Condition {
            name: "load".into(),
            error: Some("load generator `stress-ng` could not be started".into()),
            ..idle.clone()
        };
        let v = check_jitter(&report(vec![idle, load], Ok("2.5".into())), &cfg());
        assert!(!all_passed(&v));
        assert!(
            v.iter()
                .any(|x| x.status == Status::Fail && x.to_string().contains("stress-ng")),
            "{v:?}"
        );
    }
}
