//! Time sources for the periodic executor: the real monotonic clock and a
//! simulated twin that advances only when told, so the executor's logic is
//! tested deterministically (an injected clock, as in copper-rs).
//!
//! Times are `u64` nanoseconds on the clock's own monotonic scale (for the
//! real clock, `CLOCK_MONOTONIC`: about 584 years of range).

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

/// Nanoseconds in one second.
pub const NS_PER_S: u64 = 1_000_000_000;

/// A monotonic time source that can sleep until an absolute deadline.
///
/// Implementations must not allocate, lock or log in either method: they
/// run inside real-time loops.
pub trait Clock {
    /// The current time in nanoseconds; never decreases.
    fn now(&self) -> u64;
    /// Sleeps until `now() >= deadline_ns` (returns at once if the deadline
    /// has passed). A real clock may wake later than the deadline.
    fn sleep_until(&self, deadline_ns: u64);
    /// Busy-waits until `now() >= deadline_ns` without a syscall other
    /// than the clock read (the spin-tail of a dedicated core). A
    /// simulated clock jumps instead.
    fn spin_until(&self, deadline_ns: u64) {
        while self.now() < deadline_ns {
            std::hint::spin_loop();
        }
    }
}

/// The real clock: `clock_gettime(CLOCK_MONOTONIC)` and
/// `clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, …)`, retried on `EINTR`
/// so a signal never shortens a sleep.
#[derive(Debug, Clone, Copy, Default)]
pub struct MonotonicClock;

impl MonotonicClock {
    /// The real monotonic clock.
    pub const fn new() -> Self {
        Self
    }
}

impl Clock for MonotonicClock {
    fn now(&self) -> u64 {
        let mut ts = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC is
        // always supported on Linux, so the call cannot fail (EFAULT and
        // EINVAL are excluded by construction).
        let r = unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
        debug_assert_eq!(r, 0, "clock_gettime(CLOCK_MONOTONIC) failed");
        ts.tv_sec as u64 * NS_PER_S + ts.tv_nsec as u64
    }

    fn sleep_until(&self, deadline_ns: u64) {
        let ts = libc::timespec {
            tv_sec: (deadline_ns / NS_PER_S) as libc::time_t,
            tv_nsec: (deadline_ns % NS_PER_S) as libc::c_long,
        };
        loop {
            // SAFETY: `ts` is a valid timespec with 0 <= tv_nsec < 1e9; with
            // TIMER_ABSTIME the remaining-time pointer is unused and may be
            // null.
            let r = unsafe {
                libc::clock_nanosleep(
                    libc::CLOCK_MONOTONIC,
                    libc::TIMER_ABSTIME,
                    &ts,
                    std::ptr::null_mut(),
                )
            };
            // clock_nanosleep returns the error number itself (not -1 and
            // errno). EINTR: a signal woke us early, sleep again to the same
            // absolute deadline. Anything else (EINVAL) cannot happen with a
            // normalised timespec; returning early is then the safe choice.
            if r != libc::EINTR {
                break;
            }
        }
    }
}

#[derive(Debug, Default)]
struct SimState {
    now: AtomicU64,
    oversleep: AtomicU64,
}

/// A simulated clock: time moves only by [`advance`](Self::advance),
/// [`set`](Self::set) or a [`sleep_until`](Clock::sleep_until), which jumps
/// straight to its deadline (plus any injected oversleep).
///
/// Clones share one time line, so a test keeps a handle while the executor
/// owns another. Nothing allocates after construction.
#[derive(Debug, Clone, Default)]
pub struct SimulatedClock {
    state: Arc<SimState>,
}

impl SimulatedClock {
    /// A simulated clock reading `start_ns`.
    pub fn new(start_ns: u64) -> Self {
        let clock = Self::default();
        clock.state.now.store(start_ns, Ordering::Relaxed);
        clock
    }

    /// Moves time forward by `ns` (emulates compute time in a loop body;
    /// more than a period emulates an overrun).
    pub fn advance(&self, ns: u64) {
        self.state.now.fetch_add(ns, Ordering::Relaxed);
    }

    /// Sets the time to `ns` if that is later than now (time never goes
    /// back).
    pub fn set(&self, ns: u64) {
        self.state.now.fetch_max(ns, Ordering::Relaxed);
    }

    /// Makes the next `sleep_until` wake `ns` after its deadline (emulates
    /// wake-up latency: a preempted thread or a host that steals the CPU).
    pub fn inject_oversleep(&self, ns: u64) {
        self.state.oversleep.store(ns, Ordering::Relaxed);
    }
}

impl Clock for SimulatedClock {
    fn now(&self) -> u64 {
        self.state.now.load(Ordering::Relaxed)
    }

    fn sleep_until(&self, deadline_ns: u64) {
        self.set(deadline_ns);
        let extra = self.state.oversleep.swap(0, Ordering::Relaxed);
        self.advance(extra);
    }

    fn spin_until(&self, deadline_ns: u64) {
        self.set(deadline_ns);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn simulated_clock_jumps_to_deadlines_and_oversleeps_once() {
        let c = SimulatedClock::new(10);
        let h = c.clone();
        c.sleep_until(100);
        assert_eq!(h.now(), 100);
        c.sleep_until(50); // past: returns at once, no going back
        assert_eq!(c.now(), 100);
        h.advance(5);
        assert_eq!(c.now(), 105);
        h.inject_oversleep(7);
        c.sleep_until(200);
        assert_eq!(c.now(), 207);
        c.sleep_until(300);
        assert_eq!(c.now(), 300);
    }

    #[test]
    fn monotonic_clock_moves_forward_and_sleeps_to_a_deadline() {
        let c = MonotonicClock::new();
        let a = c.now();
        c.sleep_until(a + 1_000_000);
        let b = c.now();
        assert!(b >= a + 1_000_000, "woke before the deadline: {a} -> {b}");
        c.sleep_until(0); // long past: returns at once
    }
}
