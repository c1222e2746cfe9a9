//! `Periodic::wait_next` and `finish_cycle` allocate nothing: a counting
//! global allocator sees zero allocations across hundreds of iterations,
//! on the simulated clock (with overruns and late wake-ups) and on the real
//! monotonic clock.

use teleop_alloc_count::{Counting, counted, thread_allocations};

use std::ops::ControlFlow;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

use teleop_rt::{Histogram, MonotonicClock, Periodic, RtSettings, SimulatedClock, spawn_periodic};

#[global_allocator]
static GLOBAL: Counting = Counting::SYSTEM;

/// Allocations made by `f` on this thread.
fn allocations(f: impl FnOnce()) -> u64 {
    counted(f).1
}

#[test]
fn the_counter_sees_an_allocation() {
    assert!(allocations(|| drop(std::hint::black_box(vec![1u8; 16]))) >= 1);
}

#[test]
fn simulated_loop_with_overruns_allocates_nothing() {
    let clock = SimulatedClock::new(0);
    let mut p = Periodic::with_start(clock.clone(), 1_000_000, 1_000_000).unwrap();
    let n = allocations(|| {
        for i in 0..500u64 {
            let tick = p.wait_next();
            std::hint::black_box(tick);
            clock.advance(if i % 50 == 7 { 3_500_000 } else { 200_000 });
            if i % 31 == 3 {
                clock.inject_oversleep(1_700_000);
            }
            p.finish_cycle();
        }
    });
    assert_eq!(n, 0, "the simulated loop allocated {n} times");
    assert_eq!(p.stats().cycles, 500);
    assert!(p.stats().missed > 0);
}

#[test]
fn real_clock_loop_allocates_nothing() {
    // 300 cycles of 200 µs: about 60 ms of real sleeping.
    let mut p = Periodic::new(MonotonicClock::new(), 200_000).unwrap();
    let n = allocations(|| {
        for _ in 0..300 {
            let tick = p.wait_next();
            std::hint::black_box(tick);
            p.finish_cycle();
        }
    });
    assert_eq!(n, 0, "the real-clock loop allocated {n} times");
    assert_eq!(p.stats().cycles, 300);
}

#[test]
fn histogram_record_and_quantiles_allocate_nothing() {
    let mut h = Histogram::new();
    let n = allocations(|| {
        for i in 0..1000u64 {
            h.record(i * i * 37);
        }
        std::hint::black_box((h.p50(), h.p99(), h.p99_9(), h.p99_99(), h.mean()));
    });
    assert_eq!(n, 0, "the histogram allocated {n} times");
}

#[test]
fn the_spawned_loop_allocates_nothing_after_start_up() {
    // The body reads its thread's counter at its 10th and 310th cycle: the
    // whole loop (stop flag, wait, body, finish) lies in between.
    let seen = Arc::new(AtomicU64::new(u64::MAX));
    let out = seen.clone();
    let mut cycles = 0u32;
    let mut at_start = 0u64;
    let handle = spawn_periodic(
        RtSettings::unprivileged("no-alloc"),
        Duration::from_micros(200),
        Arc::new(AtomicBool::new(false)),
        move |_tick| {
            cycles += 1;
            let now = thread_allocations();
            match cycles {
                10 => at_start = now,
                310 => {
                    out.store(now - at_start, Ordering::Relaxed);
                    return ControlFlow::Break(());
                }
                _ => {}
            }
            ControlFlow::Continue(())
        },
    )
    .unwrap();
    let report = handle.join().unwrap().unwrap();
    assert_eq!(report.stats.cycles, 310);
    let n = seen.load(Ordering::Relaxed);
    assert_eq!(n, 0, "the spawned loop allocated {n} times in 300 cycles");
}
