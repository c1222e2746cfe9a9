//! The simulated clock and the lockstep multi-rate scheduler.
//!
//! Every loop of the system runs at its own period (thesis ch. 5.1-5.2;
//! the loop table of `README.md`): the haptic servo at 1 ms, the WMR servo at
//! 2 ms, the virtual environment and the Vicon at 10 ms, the UAV backstepping
//! and its command link at 20 ms, plus the plant integration step. In sim all
//! of them are stepped in lockstep on one [`SimClock`] whose tick is the
//! greatest common divisor of the periods ([`MultiRate`]).
//!
//! Time is an integer number of nanoseconds (`u64`), so a run of any length
//! has no floating-point drift: after 3.6 million ticks of 1 ms the clock
//! reads exactly 3600 s, where `t += 0.001` would not.
//!
//! # Order of execution within a tick
//!
//! At the tick time `t = n * tick`, [`MultiRate::due_at`] reports every loop
//! whose grid point `phase + m * period` equals `t`. The caller runs the due
//! loops **in registration order** (the order of [`MultiRate::add`] calls,
//! which is also the order [`Due::iter`] yields them), all seeing the same
//! time `t`, and only then advances the clock by one tick. Register loops in
//! causal order (e.g. sensors before controllers before the plant step) to
//! get a deterministic, documented data flow.

use core::fmt;

/// Nanoseconds per second.
pub const NANOS_PER_SEC: u64 = 1_000_000_000;

/// Most loops a [`MultiRate`] holds (fixed size, so a tick never allocates).
pub const MAX_LOOPS: usize = 32;

/// Default smallest base tick a [`MultiRate`] accepts: 10 µs (100 kHz).
///
/// The fastest loop of the system is the 1 kHz haptic servo (thesis 5.1) and
/// a plant integration step of 0.1 ms is already fine; a gcd below 10 µs
/// means the periods are not meaningfully commensurate (e.g. 1 ms and
/// 0.333333 ms have a gcd of 1 ns) and is rejected.
pub const DEFAULT_MIN_TICK_NS: u64 = 10_000;

/// Why a clock or schedule could not be built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ScheduleError {
    /// A period or tick of zero nanoseconds.
    ZeroPeriod {
        /// The loop (or `"tick"`).
        name: &'static str,
    },
    /// More than [`MAX_LOOPS`] loops registered.
    TooManyLoops,
    /// The greatest common divisor of the periods is below the minimum tick:
    /// the periods are not commensurate on a usable grid.
    NotCommensurate {
        /// The loop whose registration made the gcd too small.
        name: &'static str,
        /// Its period, ns.
        period_ns: u64,
        /// The gcd it would have produced, ns.
        gcd_ns: u64,
        /// The minimum accepted tick, ns.
        min_tick_ns: u64,
    },
    /// An explicitly requested base tick does not divide a loop period
    /// (or phase).
    NotMultiple {
        /// The loop.
        name: &'static str,
        /// Its period (or phase), ns.
        period_ns: u64,
        /// The requested tick, ns.
        tick_ns: u64,
    },
    /// A phase offset not smaller than the period.
    PhaseTooLarge {
        /// The loop.
        name: &'static str,
        /// Its phase, ns.
        phase_ns: u64,
        /// Its period, ns.
        period_ns: u64,
    },
    /// A time in seconds that is not finite, negative, or not a whole number
    /// of nanoseconds.
    NotNanoseconds {
        /// The offending value, s.
        secs: f64,
    },
}

impl fmt::Display for ScheduleError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::ZeroPeriod { name } => write!(f, "loop `{name}`: period must be > 0 ns"),
            Self::TooManyLoops => write!(f, "more than {MAX_LOOPS} loops registered"),
            Self::NotCommensurate {
                name,
                period_ns,
                gcd_ns,
                min_tick_ns,
            } => write!(
                f,
                "loop `{name}` (period {period_ns} ns) is not commensurate with the others: \
                 the common tick would be {gcd_ns} ns, below the minimum {min_tick_ns} ns"
            ),
            Self::NotMultiple {
                name,
                period_ns,
                tick_ns,
            } => write!(
                f,
                "loop `{name}`: {period_ns} ns is not a multiple of the base tick {tick_ns} ns"
            ),
            Self::PhaseTooLarge {
                name,
                phase_ns,
                period_ns,
            } => write!(
                f,
                "loop `{name}`: phase {phase_ns} ns must be smaller than the period {period_ns} ns"
            ),
            Self::NotNanoseconds { secs } => {
                write!(
                    f,
                    "{secs} s is not a finite, non-negative whole number of nanoseconds"
                )
            }
        }
    }
}

impl std::error::Error for ScheduleError {}

/// Converts seconds to whole nanoseconds, rejecting values that are not
/// finite, negative, too large for `u64`, or not a whole number of
/// nanoseconds (up to f64 rounding: relative 1e-12 plus 1e-6 ns).
pub fn ns_from_secs(secs: f64) -> Result<u64, ScheduleError> {
    let err = ScheduleError::NotNanoseconds { secs };
    if !secs.is_finite() || secs < 0.0 {
        return Err(err);
    }
    let x = secs * NANOS_PER_SEC as f64;
    if x >= u64::MAX as f64 {
        return Err(err);
    }
    let r = x.round();
    if (x - r).abs() > 1e-12 * x + 1e-6 {
        return Err(err);
    }
    Ok(r as u64)
}

/// Nanoseconds to seconds, correctly rounded (exact below 2^53 ns, ~104 days).
pub fn secs_from_ns(ns: u64) -> f64 {
    ns as f64 / NANOS_PER_SEC as f64
}

/// Greatest common divisor (Euclid); `gcd(a, 0) = a`.
pub const fn gcd(mut a: u64, mut b: u64) -> u64 {
    while b != 0 {
        let t = a % b;
        a = b;
        b = t;
    }
    a
}

/// The simulated clock: integer nanoseconds advanced by a fixed base tick.
///
/// Starts at 0. [`SimClock::advance`] saturates at `u64::MAX` ns (584 years)
/// instead of wrapping.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SimClock {
    now_ns: u64,
    tick_ns: u64,
    ticks: u64,
}

impl SimClock {
    /// A clock at t = 0 that advances by `tick_ns` per tick (> 0).
    pub fn new(tick_ns: u64) -> Result<Self, ScheduleError> {
        if tick_ns == 0 {
            return Err(ScheduleError::ZeroPeriod { name: "tick" });
        }
        Ok(Self {
            now_ns: 0,
            tick_ns,
            ticks: 0,
        })
    }

    /// Current time, ns.
    pub fn now_ns(&self) -> u64 {
        self.now_ns
    }

    /// Current time, s (correctly rounded from the integer nanoseconds).
    pub fn now(&self) -> f64 {
        secs_from_ns(self.now_ns)
    }

    /// The base tick, ns.
    pub fn tick_ns(&self) -> u64 {
        self.tick_ns
    }

    /// The base tick, s.
    pub fn tick(&self) -> f64 {
        secs_from_ns(self.tick_ns)
    }

    /// Ticks advanced since t = 0.
    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    /// Advances by one tick and returns the new time, ns.
    pub fn advance(&mut self) -> u64 {
        self.now_ns = self.now_ns.saturating_add(self.tick_ns);
        self.ticks = self.ticks.saturating_add(1);
        self.now_ns
    }
}

/// Handle of one loop registered in a [`MultiRate`] (its registration index).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct LoopId(u8);

impl LoopId {
    /// Registration index (0 for the first loop added).
    pub fn index(self) -> usize {
        usize::from(self.0)
    }
}

/// The set of loops due at one tick: a bitset over [`LoopId`]s.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Due(u32);

impl Due {
    /// No loop due.
    pub const NONE: Self = Self(0);

    /// Whether `id` is due.
    pub fn is_due(self, id: LoopId) -> bool {
        self.0 & (1u32 << id.0) != 0
    }

    /// Number of due loops.
    pub fn count(self) -> u32 {
        self.0.count_ones()
    }

    /// Whether no loop is due.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// The raw bitset (bit i = loop registered i-th).
    pub fn bits(self) -> u32 {
        self.0
    }

    /// The due loops in registration order (allocation-free).
    pub fn iter(self) -> DueIter {
        DueIter(self.0)
    }
}

impl IntoIterator for Due {
    type Item = LoopId;
    type IntoIter = DueIter;
    fn into_iter(self) -> DueIter {
        self.iter()
    }
}

/// Iterator over the due loops of a [`Due`], lowest registration index first.
#[derive(Debug, Clone, Copy)]
pub struct DueIter(u32);

impl Iterator for DueIter {
    type Item = LoopId;
    fn next(&mut self) -> Option<LoopId> {
        if self.0 == 0 {
            return None;
        }
        let i = self.0.trailing_zeros();
        self.0 &= self.0 - 1;
        // i < 32 = MAX_LOOPS, fits in u8.
        Some(LoopId(i as u8))
    }
}

/// A fixed set of periodic loops on one integer-nanosecond grid.
///
/// Loops are registered with [`MultiRate::add`] (or
/// [`MultiRate::add_with_phase`]); the base tick is the gcd of all periods
/// and phases unless fixed with [`MultiRate::set_base_tick`]. Loop `i` is due
/// at time `t` iff `t >= phase_i` and `(t - phase_i) % period_i == 0`; with
/// phase 0 every loop is due at t = 0. See the module docs for the order of
/// execution within a tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MultiRate {
    names: [&'static str; MAX_LOOPS],
    periods: [u64; MAX_LOOPS],
    phases: [u64; MAX_LOOPS],
    len: usize,
    gcd_ns: u64,
    fixed_tick_ns: Option<u64>,
    min_tick_ns: u64,
}

impl Default for MultiRate {
    fn default() -> Self {
        Self::new()
    }
}

impl MultiRate {
    /// An empty schedule with minimum tick [`DEFAULT_MIN_TICK_NS`].
    pub fn new() -> Self {
        Self::with_min_tick(DEFAULT_MIN_TICK_NS)
    }

    /// An empty schedule that rejects a base tick below `min_tick_ns`
    /// (0 is treated as 1 ns).
    pub fn with_min_tick(min_tick_ns: u64) -> Self {
        Self {
            names: [""; MAX_LOOPS],
            periods: [0; MAX_LOOPS],
            phases: [0; MAX_LOOPS],
            len: 0,
            gcd_ns: 0,
            fixed_tick_ns: None,
            min_tick_ns: min_tick_ns.max(1),
        }
    }

    /// Registers a loop `name` with period `period_ns` and phase 0.
    pub fn add(&mut self, name: &'static str, period_ns: u64) -> Result<LoopId, ScheduleError> {
        self.add_with_phase(name, period_ns, 0)
    }

    /// Registers a loop due at `phase_ns + m * period_ns`, m = 0, 1, ...
    /// (`phase_ns < period_ns`).
    pub fn add_with_phase(
        &mut self,
        name: &'static str,
        period_ns: u64,
        phase_ns: u64,
    ) -> Result<LoopId, ScheduleError> {
        if period_ns == 0 {
            return Err(ScheduleError::ZeroPeriod { name });
        }
        if phase_ns >= period_ns {
            return Err(ScheduleError::PhaseTooLarge {
                name,
                phase_ns,
                period_ns,
            });
        }
        if self.len >= MAX_LOOPS {
            return Err(ScheduleError::TooManyLoops);
        }
        let g = gcd(gcd(self.gcd_ns, period_ns), phase_ns);
        if let Some(tick) = self.fixed_tick_ns {
            check_multiple(name, period_ns, tick)?;
            check_multiple(name, phase_ns, tick)?;
        } else if g < self.min_tick_ns {
            return Err(ScheduleError::NotCommensurate {
                name,
                period_ns,
                gcd_ns: g,
                min_tick_ns: self.min_tick_ns,
            });
        }
        let i = self.len;
        self.names[i] = name;
        self.periods[i] = period_ns;
        self.phases[i] = phase_ns;
        self.len += 1;
        self.gcd_ns = g;
        Ok(LoopId(i as u8))
    }

    /// Fixes the base tick (e.g. to the plant integration step): every
    /// registered and future period and phase must be a multiple of it.
    pub fn set_base_tick(&mut self, tick_ns: u64) -> Result<(), ScheduleError> {
        if tick_ns == 0 {
            return Err(ScheduleError::ZeroPeriod { name: "tick" });
        }
        for i in 0..self.len {
            check_multiple(self.names[i], self.periods[i], tick_ns)?;
            check_multiple(self.names[i], self.phases[i], tick_ns)?;
        }
        self.fixed_tick_ns = Some(tick_ns);
        Ok(())
    }

    /// The base tick, ns: the fixed tick if set, else the gcd of all periods
    /// and phases; `None` while no loop is registered and no tick is fixed.
    pub fn base_tick_ns(&self) -> Option<u64> {
        self.fixed_tick_ns.or(if self.gcd_ns > 0 {
            Some(self.gcd_ns)
        } else {
            None
        })
    }

    /// A [`SimClock`] at t = 0 ticking at [`MultiRate::base_tick_ns`].
    pub fn clock(&self) -> Result<SimClock, ScheduleError> {
        SimClock::new(self.base_tick_ns().unwrap_or(0))
    }

    /// Number of registered loops.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no loop is registered.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Name of loop `id`.
    pub fn name(&self, id: LoopId) -> &'static str {
        self.names[id.index()]
    }

    /// Period of loop `id`, ns.
    pub fn period_ns(&self, id: LoopId) -> u64 {
        self.periods[id.index()]
    }

    /// Phase of loop `id`, ns.
    pub fn phase_ns(&self, id: LoopId) -> u64 {
        self.phases[id.index()]
    }

    /// The loops due at `now_ns` (pure, allocation-free).
    pub fn due_at(&self, now_ns: u64) -> Due {
        let mut bits = 0u32;
        for i in 0..self.len {
            let (p, ph) = (self.periods[i], self.phases[i]);
            if now_ns >= ph && (now_ns - ph).is_multiple_of(p) {
                bits |= 1u32 << i;
            }
        }
        Due(bits)
    }
}

fn check_multiple(name: &'static str, value_ns: u64, tick_ns: u64) -> Result<(), ScheduleError> {
    if value_ns.is_multiple_of(tick_ns) {
        Ok(())
    } else {
        Err(ScheduleError::NotMultiple {
            name,
            period_ns: value_ns,
            tick_ns,
        })
    }
}

/// A [`MultiRate`] schedule driven by its own [`SimClock`]: the lockstep
/// executor's time base.
///
/// Each [`Lockstep::tick`] returns the current time and the loops due at it,
/// then advances the clock, so the first call reports t = 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Lockstep {
    schedule: MultiRate,
    clock: SimClock,
}

impl Lockstep {
    /// A lockstep executor at t = 0 for `schedule`.
    pub fn new(schedule: MultiRate) -> Result<Self, ScheduleError> {
        let clock = schedule.clock()?;
        Ok(Self { schedule, clock })
    }

    /// `(t_ns, due)` for the current tick, then advances the clock.
    pub fn tick(&mut self) -> (u64, Due) {
        let now = self.clock.now_ns();
        let due = self.schedule.due_at(now);
        self.clock.advance();
        (now, due)
    }

    /// The clock (reads the time of the next tick).
    pub fn clock(&self) -> &SimClock {
        &self.clock
    }

    /// The schedule.
    pub fn schedule(&self) -> &MultiRate {
        &self.schedule
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn thesis_schedule() -> (MultiRate, [LoopId; 6]) {
        let mut s = MultiRate::new();
        let ids = [
            s.add("plant", MS / 2).unwrap(),
            s.add("master", MS).unwrap(),
            s.add("wmr", 2 * MS).unwrap(),
            s.add("virtual_env", 10 * MS).unwrap(),
            s.add("mocap", 10 * MS).unwrap(),
            s.add("backstepping", 20 * MS).unwrap(),
        ];
        (s, ids)
    }

    #[test]
    fn due_counts_over_one_second_are_exact() {
        let (s, ids) = thesis_schedule();
        assert_eq!(s.base_tick_ns(), Some(MS / 2));
        let mut ls = Lockstep::new(s).unwrap();
        let mut counts = [0u32; 6];
        while ls.clock().now_ns() < NANOS_PER_SEC {
            let (_, due) = ls.tick();
            for id in due {
                counts[id.index()] += 1;
            }
        }
        assert_eq!(counts, [2000, 1000, 500, 100, 100, 50]);
        assert_eq!(ls.clock().ticks(), 2000);
        for (k, id) in ids.iter().enumerate() {
            assert_eq!(id.index(), k);
        }
    }

    #[test]
    fn due_order_is_registration_order_and_all_due_at_zero() {
        let (s, _) = thesis_schedule();
        let due = s.due_at(0);
        assert_eq!(due.count(), 6);
        let order: [usize; 6] = {
            let mut o = [99; 6];
            for (k, id) in due.iter().enumerate() {
                o[k] = id.index();
            }
            o
        };
        assert_eq!(order, [0, 1, 2, 3, 4, 5]);
        // At 3 ms only plant and master.
        let d = s.due_at(3 * MS);
        assert_eq!(d.bits(), 0b11);
        // At 20 ms everything.
        assert_eq!(s.due_at(20 * MS).count(), 6);
        // Half a ms: only the plant.
        assert_eq!(s.due_at(MS / 2).bits(), 0b1);
    }

    #[test]
    fn phases_shift_the_grid() {
        let mut s = MultiRate::new();
        let a = s.add_with_phase("mocap", 10 * MS, 3 * MS).unwrap();
        let b = s.add("master", MS).unwrap();
        assert_eq!(s.base_tick_ns(), Some(MS));
        assert!(!s.due_at(0).is_due(a));
        assert!(s.due_at(0).is_due(b));
        assert!(s.due_at(3 * MS).is_due(a));
        assert!(s.due_at(13 * MS).is_due(a));
        assert!(!s.due_at(10 * MS).is_due(a));
        assert!(matches!(
            s.add_with_phase("x", MS, MS),
            Err(ScheduleError::PhaseTooLarge { .. })
        ));
    }

    #[test]
    fn non_commensurate_periods_are_rejected_clearly() {
        let mut s = MultiRate::new();
        s.add("master", MS).unwrap();
        let e = s.add("odd", 333_333).unwrap_err();
        assert_eq!(
            e,
            ScheduleError::NotCommensurate {
                name: "odd",
                period_ns: 333_333,
                gcd_ns: 1,
                min_tick_ns: DEFAULT_MIN_TICK_NS
            }
        );
        let msg = e.to_string();
        assert!(
            msg.contains("odd") && msg.contains("not commensurate"),
            "{msg}"
        );
        // The failed add left the schedule unchanged.
        assert_eq!(s.len(), 1);
        assert_eq!(s.base_tick_ns(), Some(MS));
        // 3 ms and 7 ms are commensurate on a 1 ms grid.
        s.add("a", 3 * MS).unwrap();
        s.add("b", 7 * MS).unwrap();
        assert_eq!(s.base_tick_ns(), Some(MS));
    }

    #[test]
    fn fixed_base_tick_must_divide_every_period() {
        let mut s = MultiRate::new();
        s.add("master", MS).unwrap();
        s.add("wmr", 2 * MS).unwrap();
        let e = s.set_base_tick(400_000).unwrap_err();
        assert!(matches!(
            e,
            ScheduleError::NotMultiple { name: "master", .. }
        ));
        assert!(e.to_string().contains("master"));
        s.set_base_tick(250_000).unwrap();
        assert_eq!(s.base_tick_ns(), Some(250_000));
        assert!(matches!(
            s.add("bad", 1_100_000),
            Err(ScheduleError::NotMultiple { name: "bad", .. })
        ));
        assert_eq!(s.clock().unwrap().tick_ns(), 250_000);
        assert!(s.set_base_tick(0).is_err());
    }

    #[test]
    fn zero_period_and_too_many_loops() {
        let mut s = MultiRate::new();
        assert_eq!(s.add("z", 0), Err(ScheduleError::ZeroPeriod { name: "z" }));
        for _ in 0..MAX_LOOPS {
            s.add("l", MS).unwrap();
        }
        assert_eq!(s.add("l", MS), Err(ScheduleError::TooManyLoops));
        assert_eq!(s.due_at(0).count(), MAX_LOOPS as u32);
        assert!(MultiRate::new().clock().is_err());
        assert!(SimClock::new(0).is_err());
    }

    #[test]
    fn one_hour_of_1ms_ticks_is_exactly_3600_s() {
        let mut c = SimClock::new(MS).unwrap();
        let mut drifting = 0.0f64;
        for _ in 0..3_600_000u32 {
            c.advance();
            drifting += 0.001;
        }
        assert_eq!(c.now_ns(), 3600 * NANOS_PER_SEC);
        assert_eq!(c.now(), 3600.0);
        assert_eq!(c.ticks(), 3_600_000);
        // The failing counterpart: accumulating f64 seconds drifts.
        assert_ne!(drifting, 3600.0);
    }

    #[test]
    fn seconds_nanoseconds_conversion() {
        assert_eq!(ns_from_secs(0.001), Ok(MS));
        assert_eq!(ns_from_secs(0.0005), Ok(MS / 2));
        assert_eq!(ns_from_secs(3600.0), Ok(3600 * NANOS_PER_SEC));
        assert!(ns_from_secs(1.0 / 3.0).is_err());
        assert!(ns_from_secs(-0.001).is_err());
        assert!(ns_from_secs(f64::NAN).is_err());
        assert!(ns_from_secs(f64::INFINITY).is_err());
        assert!(ns_from_secs(1e12).is_err());
        assert_eq!(secs_from_ns(125 * MS), 0.125);
        assert_eq!(gcd(12, 18), 6);
        assert_eq!(gcd(0, 5), 5);
    }

    #[test]
    fn clock_saturates_instead_of_wrapping() {
        let mut c = SimClock::new(u64::MAX / 2 + 1).unwrap();
        c.advance();
        c.advance();
        assert_eq!(c.now_ns(), u64::MAX);
        c.advance();
        assert_eq!(c.now_ns(), u64::MAX);
    }
}
