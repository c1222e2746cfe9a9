//! The periodic executor's logic on a simulated clock (deadlines on the
//! grid, overruns counted and skipped, exact lateness), the histogram
//! against a brute-force sort, and the `/proc/stat` parser.

use teleop_rt::{
    Clock, CpuTimes, Histogram, Periodic, PeriodicError, SimulatedClock, Steal, StealError,
    parse_proc_stat, read_cpu_times,
};

const T: u64 = 1_000_000; // 1 ms

#[test]
fn deadlines_are_exactly_on_the_grid() {
    let clock = SimulatedClock::new(5_000);
    let mut p = Periodic::with_start(clock.clone(), T, 10_000).unwrap();
    for k in 0..1000 {
        let tick = p.wait_next();
        assert_eq!(tick.index, k);
        assert_eq!(tick.deadline, 10_000 + k * T);
        assert_eq!(tick.woke, tick.deadline);
        assert_eq!((tick.lateness, tick.missed), (0, 0));
        clock.advance(T / 3); // compute well within the period
        assert_eq!(p.finish_cycle(), Some(T / 3));
    }
    let s = p.stats();
    assert_eq!((s.cycles, s.missed), (1000, 0));
    assert_eq!((s.compute.min(), s.compute.max()), (T / 3, T / 3));
    assert_eq!(s.lateness.max(), 0);
}

#[test]
fn new_starts_one_period_from_now() {
    let clock = SimulatedClock::new(42);
    let mut p = Periodic::new(clock, T).unwrap();
    assert_eq!(p.t0(), 42 + T);
    assert_eq!(p.wait_next().deadline, 42 + T);
    assert_eq!(
        Periodic::new(SimulatedClock::new(0), 0).unwrap_err(),
        PeriodicError::ZeroPeriod
    );
}

#[test]
fn an_overrun_of_three_and_a_half_periods_skips_three_without_drift_or_burst() {
    let clock = SimulatedClock::new(0);
    let mut p = Periodic::with_start(clock.clone(), T, T).unwrap();
    for _ in 0..5 {
        p.wait_next();
        clock.advance(100_000);
    }
    let before = p.wait_next(); // index 5, deadline 6T
    assert_eq!((before.index, before.deadline), (5, 6 * T));
    clock.advance(7 * T / 2); // the body overruns by 3.5 periods
    let after = p.wait_next();
    assert_eq!(after.missed, 3, "deadlines 7T, 8T, 9T passed");
    assert_eq!(after.index, 9);
    assert_eq!(after.deadline, T + 9 * T, "still on the grid t0 + k·T");
    assert_eq!(after.lateness, 0, "slept to the next deadline: no burst");
    // The cycle after: the grid goes on, nothing more is missed.
    clock.advance(1_000);
    let next = p.wait_next();
    assert_eq!((next.index, next.deadline, next.missed), (10, 11 * T, 0));
    let s = p.stats();
    assert_eq!((s.cycles, s.missed), (8, 3));
    assert_eq!(s.compute.max(), 7 * T / 2);
}

#[test]
fn an_overrun_ending_exactly_on_a_deadline_misses_only_those_before_it() {
    let clock = SimulatedClock::new(0);
    let mut p = Periodic::with_start(clock.clone(), T, 0).unwrap();
    p.wait_next(); // deadline 0
    clock.advance(2 * T); // ends exactly at deadline 2T
    let t = p.wait_next();
    assert_eq!(
        (t.missed, t.index, t.deadline, t.lateness),
        (1, 2, 2 * T, 0)
    );
}

#[test]
fn late_wake_ups_record_exact_lateness_and_skip_whole_periods_after() {
    let clock = SimulatedClock::new(0);
    let mut p = Periodic::with_start(clock.clone(), T, T).unwrap();
    clock.inject_oversleep(123_456);
    let t = p.wait_next();
    assert_eq!(
        (t.index, t.deadline, t.lateness, t.missed),
        (0, T, 123_456, 0)
    );
    clock.advance(10_000);
    // The host steals the CPU for 2.5 periods on the next wake-up.
    clock.inject_oversleep(5 * T / 2);
    let t = p.wait_next();
    assert_eq!(
        (t.index, t.deadline, t.lateness, t.missed),
        (1, 2 * T, 5 * T / 2, 0)
    );
    clock.advance(10_000);
    let t = p.wait_next(); // now 4.5T + 10 µs: 3T and 4T passed
    assert_eq!(
        (t.index, t.deadline, t.lateness, t.missed),
        (4, 5 * T, 0, 2)
    );
    p.finish_cycle();
    let s = p.stats();
    assert_eq!(s.lateness.max(), 5 * T / 2);
    assert_eq!(s.lateness.min(), 0);
    assert_eq!(s.lateness.count(), 3);
    let mean = (123_456 + 5 * T / 2) as f64 / 3.0;
    assert!((s.lateness.mean() - mean).abs() < 1e-6);
    assert_eq!((s.cycles, s.missed), (3, 2));
}

#[test]
fn a_start_in_the_past_counts_the_passed_periods() {
    let clock = SimulatedClock::new(10 * T + 1);
    let mut p = Periodic::with_start(clock, T, 0).unwrap();
    let t = p.wait_next();
    assert_eq!((t.index, t.deadline, t.missed), (11, 11 * T, 11));
}

#[test]
fn finish_cycle_without_a_tick_records_nothing() {
    let clock = SimulatedClock::new(0);
    let mut p = Periodic::with_start(clock.clone(), T, 0).unwrap();
    assert_eq!(p.finish_cycle(), None);
    p.wait_next();
    clock.advance(7);
    p.wait_next(); // closes the open cycle itself
    assert_eq!(p.stats().compute.count(), 1);
    assert_eq!(p.stats().compute.max(), 7);
}

/// A deterministic generator (SplitMix64).
fn splitmix(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[test]
fn percentiles_match_a_brute_force_sort_to_the_bucket_edge() {
    for seed in 0..8u64 {
        let mut s = seed;
        let n = 2_000 + (seed as usize) * 1_537;
        let mut h = Histogram::new();
        let mut samples = Vec::with_capacity(n);
        for _ in 0..n {
            // Log-uniform from 100 ns to 1 s: the exact buckets below 256 ns
            // and the log-linear ones above.
            let u = (splitmix(&mut s) >> 11) as f64 / (1u64 << 53) as f64;
            let v = (100.0 * 10f64.powf(7.0 * u)) as u64;
            samples.push(v);
            h.record(v);
        }
        samples.sort_unstable();
        assert_eq!(h.count(), n as u64);
        assert_eq!(h.min(), samples[0]);
        assert_eq!(h.max(), samples[n - 1]);
        let mean = samples.iter().map(|&v| v as f64).sum::<f64>() / n as f64;
        assert!((h.mean() - mean).abs() <= 1e-9 * mean);
        for q in [0.01, 0.25, 0.5, 0.9, 0.99, 0.999, 0.9999, 1.0] {
            let rank = ((q * n as f64).ceil() as usize).clamp(1, n);
            let exact = samples[rank - 1];
            let reported = h.quantile(q);
            assert_eq!(
                reported,
                h.bucket_upper_edge_of(exact).min(h.max()),
                "seed {seed} q {q}"
            );
            assert!(reported >= exact, "an upper bound");
            // Within 1 % (the bucket layout's 1/128 = 0.78 %).
            assert!(
                reported as f64 <= exact as f64 * 1.01,
                "within 1 %: {reported} for {exact}"
            );
        }
        assert_eq!(h.p50(), h.quantile(0.5));
        assert_eq!(h.p99(), h.quantile(0.99));
        assert_eq!(h.p99_9(), h.quantile(0.999));
        assert_eq!(h.p99_99(), h.quantile(0.9999));
        assert_eq!(h.overflow(), 0);
    }
}

const PROC_STAT: &str = "cpu  4705 356 584 3699176 23060 11 277 1234 0 0
cpu0 1393280 32966 572056 13343292 6130 0 17875 600 0 0
cpu1 1393280 32966 572056 13343292 6130 0 17875 634 0 0
intr 1462898 0 0
ctxt 115315
btime 769041601
";

#[test]
fn proc_stat_steal_is_the_eighth_field_of_the_cpu_line() {
    let t = parse_proc_stat(PROC_STAT).unwrap();
    assert_eq!(t.steal, 1234);
    assert_eq!(
        t.total,
        4705 + 356 + 584 + 3699176 + 23060 + 11 + 277 + 1234
    );
}

#[test]
fn proc_stat_errors_are_errors_not_panics() {
    assert_eq!(parse_proc_stat(""), Err(StealError::NoCpuLine));
    assert_eq!(
        parse_proc_stat("cpu0 1 2 3 4 5 6 7 8\n"),
        Err(StealError::NoCpuLine)
    );
    assert_eq!(
        parse_proc_stat("cpu  1 2 3 4 5 6 7\n"),
        Err(StealError::MissingSteal)
    );
    assert_eq!(
        parse_proc_stat("cpu  1 2 x 4 5 6 7 8\n"),
        Err(StealError::BadField(3))
    );
    assert_eq!(
        parse_proc_stat("cpu  1 2 3 4 5 6 7 -8\n"),
        Err(StealError::BadField(8))
    );
    assert!(!StealError::MissingSteal.to_string().is_empty());
}

#[test]
fn steal_between_two_readings() {
    let a = CpuTimes {
        total: 1000,
        steal: 100,
    };
    let b = CpuTimes {
        total: 1400,
        steal: 200,
    };
    let s = Steal::between(a, b);
    assert_eq!((s.steal_ticks, s.total_ticks), (100, 400));
    assert!((s.fraction() - 0.25).abs() < 1e-12);
    assert_eq!(Steal::between(b, b).fraction(), 0.0);
}

#[test]
fn the_live_proc_stat_parses() {
    let a = read_cpu_times().expect("/proc/stat parses");
    let b = read_cpu_times().unwrap();
    assert!(b.total >= a.total && b.steal >= a.steal);
    println!("live /proc/stat: {a:?}");
}

#[test]
fn the_simulated_clock_is_shared_between_clones() {
    let c = SimulatedClock::new(1);
    let d = c.clone();
    d.advance(9);
    assert_eq!(c.now(), 10);
}

/// A simulated clock that remembers where it was asked to sleep to.
#[derive(Clone)]
struct RecordingClock {
    inner: SimulatedClock,
    slept_to: std::rc::Rc<std::cell::Cell<u64>>,
}

impl Clock for RecordingClock {
    fn now(&self) -> u64 {
        self.inner.now()
    }
    fn sleep_until(&self, deadline_ns: u64) {
        self.slept_to.set(deadline_ns);
        self.inner.sleep_until(deadline_ns);
    }
    fn spin_until(&self, deadline_ns: u64) {
        self.inner.spin_until(deadline_ns);
    }
}

#[test]
fn the_spin_tail_sleeps_short_of_the_deadline_and_wakes_on_it() {
    let clock = RecordingClock {
        inner: SimulatedClock::new(0),
        slept_to: Default::default(),
    };
    let mut p = Periodic::new(clock.clone(), 1_000_000)
        .unwrap()
        .with_spin_tail(200_000);
    let t = p.wait_next();
    assert_eq!(clock.slept_to.get(), t.deadline - 200_000);
    assert_eq!(t.woke, t.deadline);
    assert_eq!(t.lateness, 0);
    // The tail is capped at half the period.
    let mut q = Periodic::new(clock.clone(), 1_000_000)
        .unwrap()
        .with_spin_tail(5_000_000);
    let t = q.wait_next();
    assert_eq!(clock.slept_to.get(), t.deadline - 500_000);
    // Without a tail the sleep goes to the deadline itself.
    let mut r = Periodic::new(clock.clone(), 1_000_000).unwrap();
    let t = r.wait_next();
    assert_eq!(clock.slept_to.get(), t.deadline);
}
