//! When the sender offers its next packet: a send-rate divider.

use teleop_control::ParamError;

use crate::time::NANOS_PER_SEC;

/// Says when the next send is due, on the integer-nanosecond grid
/// `phase + k * period` (the channel's `send_period`, thesis 5.1), so a
/// sender whose loop runs every tick (e.g. the 1 kHz haptic servo) sends
/// at its own rate.
///
/// [`SendTimer::poll`] returns `true` at most once per grid point: at the
/// first poll at or after it. If the caller polls late and misses several
/// grid points, it sends once and the timer skips to the next grid point
/// after `now` (no burst of catch-up sends).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SendTimer {
    period_ns: u64,
    next_ns: u64,
}

impl SendTimer {
    /// A timer with period `period_ns` (> 0), first due at t = 0.
    pub fn new(period_ns: u64) -> Result<Self, ParamError> {
        if period_ns == 0 {
            return Err(ParamError::new("send_period", "must be at least 1 ns"));
        }
        Ok(Self {
            period_ns,
            next_ns: 0,
        })
    }

    /// A timer with period `period` s, rounded to the nearest nanosecond.
    pub fn from_secs(period: f64) -> Result<Self, ParamError> {
        teleop_control::error::positive("send_period", period)?;
        let ns = (period * NANOS_PER_SEC as f64).round();
        if ns < 1.0 || ns >= u64::MAX as f64 {
            return Err(ParamError::new(
                "send_period",
                "must be between 1 ns and 584 years",
            ));
        }
        Self::new(ns as u64)
    }

    /// First due at `phase_ns` instead of 0.
    pub fn with_phase(mut self, phase_ns: u64) -> Self {
        self.next_ns = phase_ns;
        self
    }

    /// The period, ns.
    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }

    /// The next grid point at which a send is due, ns.
    pub fn next_due_ns(&self) -> u64 {
        self.next_ns
    }

    /// `true` if a send is due at `now_ns`; then advances to the next grid
    /// point after `now_ns`.
    pub fn poll(&mut self, now_ns: u64) -> bool {
        if now_ns < self.next_ns {
            return false;
        }
        let missed = (now_ns - self.next_ns) / self.period_ns;
        self.next_ns = self
            .next_ns
            .saturating_add(self.period_ns.saturating_mul(missed.saturating_add(1)));
        true
    }

    /// How many grid points have come due by `now`, at most `cap`, and
    /// advance past `now`: a loop slower than its link's send period (a
    /// late tick of the runtime) sends that many packets at its tick, each
    /// with its own number and its own fate in the network, as the
    /// simulator's finer step would have. 0 if none is due.
    pub fn due(&mut self, now: crate::Nanos, cap: u64) -> u64 {
        let next = self.next_ns;
        if now.0 < next || !self.poll(now.0) {
            return 0;
        }
        ((now.0 - next) / self.period_ns + 1).min(cap)
    }

    /// [`SendTimer::poll`] with the time in seconds (rounded to the nearest
    /// ns). A non-finite or negative `t` is never due (returns `false`).
    pub fn poll_secs(&mut self, t: f64) -> bool {
        if !(t.is_finite() && t >= 0.0) {
            return false;
        }
        let ns = (t * NANOS_PER_SEC as f64).round();
        let ns = if ns >= u64::MAX as f64 {
            u64::MAX
        } else {
            ns as u64
        };
        self.poll(ns)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Nanos;

    #[test]
    fn a_late_tick_sends_what_came_due_up_to_the_cap() {
        let mut timer = SendTimer::new(5).unwrap();
        assert_eq!(timer.due(Nanos(0), 4), 1);
        assert_eq!(timer.due(Nanos(3), 4), 0);
        assert_eq!(timer.due(Nanos(16), 4), 3, "grid points 5, 10, 15");
        assert_eq!(timer.due(Nanos(100), 4), 4, "capped");
        assert_eq!(timer.next_due_ns(), 105);
    }

    #[test]
    fn sends_once_per_period_from_a_faster_loop() {
        let mut timer = SendTimer::from_secs(0.005).unwrap();
        let mut sends = 0;
        let mut at = [0u64; 4];
        for tick in 0..1000u64 {
            // 1 ms loop for 1 s.
            if timer.poll(tick * 1_000_000) {
                if sends < 4 {
                    at[sends] = tick;
                }
                sends += 1;
            }
        }
        assert_eq!(sends, 200);
        assert_eq!(at, [0, 5, 10, 15]);
    }

    #[test]
    fn late_poll_sends_once_and_skips() {
        let mut timer = SendTimer::new(10).unwrap().with_phase(3);
        assert!(!timer.poll(2));
        assert!(timer.poll(3));
        assert!(!timer.poll(12));
        assert!(timer.poll(47)); // missed 13, 23, 33, 43
        assert_eq!(timer.next_due_ns(), 53);
        assert!(!timer.poll(52));
        assert!(timer.poll(53));
    }

    #[test]
    fn seconds_interface_and_guards() {
        let mut timer = SendTimer::from_secs(0.005).unwrap();
        assert!(!timer.poll_secs(f64::NAN));
        assert!(!timer.poll_secs(-1.0));
        assert!(timer.poll_secs(0.0));
        assert!(!timer.poll_secs(0.004));
        assert!(timer.poll_secs(0.005));
        assert!(timer.poll_secs(f64::MAX));
        assert!(SendTimer::from_secs(0.0).is_err());
        assert!(SendTimer::from_secs(1e-12).is_err());
        assert_eq!(SendTimer::new(0).unwrap_err().field, "send_period");
    }
}
