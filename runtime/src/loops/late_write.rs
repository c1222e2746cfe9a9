//! Fault injection (`[faults] late_write`): the master's force write comes
//! late, as if the host preempted the servo thread between its device read
//! and its write. The device meanwhile applies the force it had (or lets
//! go of it, past its amplifier's hold), so the force computed from the
//! reading starts later than the reading: what the master's books must
//! account for from the device's reported actuator work
//! ([`HapticMaster::measured_work`](teleop_control::master::HapticMaster::measured_work),
//! errata item 8). Refused with a real device, like every fault.

use std::time::Duration;

use crate::config::LateWrite;

/// When the master's writes are late.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LateWrites {
    next: f64,
    every: f64,
    delay: Duration,
    count: u64,
}

impl LateWrites {
    /// The schedule of `fault` for a loop started at `t0` (seconds of
    /// `CLOCK_MONOTONIC`).
    pub fn new(t0: f64, fault: &LateWrite) -> Self {
        Self {
            next: t0 + fault.at,
            every: fault.every,
            delay: Duration::from_secs_f64(fault.ms * 1e-3),
            count: 0,
        }
    }

    /// Just before the force write of the tick at `t`: the thread sleeps
    /// if a late write is due (fault injection only: a sleep on the hot
    /// path).
    pub fn before_write(&mut self, t: f64) {
        if t < self.next {
            return;
        }
        while self.next <= t {
            self.next += self.every;
        }
        self.count += 1;
        std::thread::sleep(self.delay);
    }

    /// The writes made late so far.
    pub fn count(&self) -> u64 {
        self.count
    }
}
