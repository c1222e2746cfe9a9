//! The periodic executor: wake-ups on an absolute grid `t0 + k·T`, with
//! overruns counted and the missed periods skipped.

use std::fmt;

use crate::clock::Clock;
use crate::stats::LoopStats;

/// One wake-up of a [`Periodic`] loop. All times are the clock's
/// nanoseconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tick {
    /// Grid index `k` of this cycle: its deadline is `t0 + k·T`. Indices
    /// of skipped periods are never issued.
    pub index: u64,
    /// The absolute deadline this cycle was due at.
    pub deadline: u64,
    /// When the thread actually woke.
    pub woke: u64,
    /// `woke − deadline` (the wake-up latency).
    pub lateness: u64,
    /// Periods skipped just before this one because their deadlines had
    /// already passed when the loop came back to wait.
    pub missed: u64,
}

/// Why a [`Periodic`] cannot be built.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PeriodicError {
    /// The period is zero.
    ZeroPeriod,
}

impl fmt::Display for PeriodicError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PeriodicError::ZeroPeriod => write!(f, "the period of a periodic loop must be > 0"),
        }
    }
}

impl std::error::Error for PeriodicError {}

/// A periodic executor on the absolute grid `t0 + k·T`.
///
/// [`wait_next`](Self::wait_next) sleeps to the next grid deadline that has
/// not passed yet. When the previous cycle overran (its body, or a late
/// wake-up, carried it past one or more deadlines), those periods are
/// counted as missed and skipped: the loop never drifts (deadlines stay on
/// the grid) and never bursts (it does not run the missed cycles back to
/// back). A deadline exactly equal to the current time is not missed.
///
/// Neither `wait_next` nor [`finish_cycle`](Self::finish_cycle) allocates,
/// locks or logs; their only syscalls are the clock's `now` and
/// `sleep_until`.
#[derive(Debug)]
pub struct Periodic<C: Clock> {
    clock: C,
    period: u64,
    t0: u64,
    next: u64,
    current_woke: Option<u64>,
    spin_tail: u64,
    stats: LoopStats,
}

impl<C: Clock> Periodic<C> {
    /// A loop of period `period_ns` whose first deadline is one period from
    /// now (`t0 = now + T`).
    pub fn new(clock: C, period_ns: u64) -> Result<Self, PeriodicError> {
        let t0 = clock.now().saturating_add(period_ns);
        Self::with_start(clock, period_ns, t0)
    }

    /// A loop of period `period_ns` whose grid starts at `t0_ns` (the first
    /// deadline; if it is already past, the passed periods count as missed).
    pub fn with_start(clock: C, period_ns: u64, t0_ns: u64) -> Result<Self, PeriodicError> {
        if period_ns == 0 {
            return Err(PeriodicError::ZeroPeriod);
        }
        Ok(Self {
            clock,
            period: period_ns,
            t0: t0_ns,
            next: 0,
            current_woke: None,
            spin_tail: 0,
            stats: LoopStats::default(),
        })
    }

    /// Sleep only until `spin_ns` before each deadline and busy-wait the
    /// rest: cuts the wake-up latency on a core dedicated to this loop, and
    /// burns that core meanwhile. Never use it on a shared core, nor with a
    /// tail that is a large part of the period (`sched_rt_runtime_us`
    /// throttles a FIFO thread that never sleeps). 0 turns it off.
    pub fn with_spin_tail(mut self, spin_ns: u64) -> Self {
        self.spin_tail = spin_ns.min(self.period / 2);
        self
    }

    /// The period `T` in nanoseconds.
    pub fn period(&self) -> u64 {
        self.period
    }

    /// The grid origin `t0` (deadline of index 0).
    pub fn t0(&self) -> u64 {
        self.t0
    }

    /// The deadline of grid index `k`: `t0 + k·T`.
    pub fn deadline_of(&self, k: u64) -> u64 {
        self.t0.saturating_add(k.saturating_mul(self.period))
    }

    /// The clock this loop runs on.
    pub fn clock(&self) -> &C {
        &self.clock
    }

    /// The statistics so far.
    pub fn stats(&self) -> &LoopStats {
        &self.stats
    }

    /// Consumes the loop and returns its statistics.
    pub fn into_stats(self) -> LoopStats {
        self.stats
    }

    /// Sleeps until the next grid deadline that has not passed, skipping
    /// (and counting) those that have, and returns the tick. Calls
    /// [`finish_cycle`](Self::finish_cycle) first if the previous cycle did
    /// not.
    pub fn wait_next(&mut self) -> Tick {
        if self.current_woke.is_some() {
            self.finish_cycle();
        }
        let now = self.clock.now();
        let mut deadline = self.deadline_of(self.next);
        let mut missed = 0;
        if now > deadline {
            // Deadlines t0 + j·T (j >= next) strictly before `now`.
            missed = (now - deadline).div_ceil(self.period);
            self.next += missed;
            deadline = self.deadline_of(self.next);
        }
        if self.spin_tail > 0 {
            self.clock
                .sleep_until(deadline.saturating_sub(self.spin_tail));
            self.clock.spin_until(deadline);
        } else {
            self.clock.sleep_until(deadline);
        }
        let woke = self.clock.now();
        let lateness = woke.saturating_sub(deadline);
        let tick = Tick {
            index: self.next,
            deadline,
            woke,
            lateness,
            missed,
        };
        self.next += 1;
        self.current_woke = Some(woke);
        self.stats.missed += missed;
        self.stats.cycles += 1;
        self.stats.lateness.record(lateness);
        tick
    }

    /// Ends the current cycle: records its compute time (now − wake-up) and
    /// returns it in nanoseconds; `None` (and no clock read) if no cycle is
    /// open.
    pub fn finish_cycle(&mut self) -> Option<u64> {
        let woke = self.current_woke.take()?;
        let compute = self.clock.now().saturating_sub(woke);
        self.stats.compute.record(compute);
        Some(compute)
    }
}
