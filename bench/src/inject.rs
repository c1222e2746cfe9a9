//! `--inject`: faults put into the thing measured, to show that each check
//! of `--check` can fail.
//!
//! The jitter faults act in the loop body of the runtime's executor in the
//! bench's child process, before the body reads the clock whose difference
//! to the tick's deadline it records: the lateness recorded is then a real
//! measurement of a loop whose work starts later, as if the executor
//! delivered its ticks later. The e2e fault delays the emulated link of the
//! `teleop run` wiring the e2e part measures.

use std::fmt;

use serde::{Deserialize, Serialize};

/// The faults of one run (all off by default).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Inject {
    /// `stall=US/N`: busy-wait `stall_us` µs at the start of every
    /// `stall_every`-th cycle's body (0: off). `stall=500/10` is half a
    /// period every tenth cycle at 1 kHz; `stall=1500/10` overruns into the
    /// next period (a missed deadline) every tenth cycle.
    pub stall_us: u64,
    /// See `stall_us`.
    pub stall_every: u64,
    /// `double`: every cycle's body busy-waits as long as its wake-up was
    /// late, so the work starts twice as late as the executor woke it: a 2x
    /// regression of the executor at every quantile.
    pub double: bool,
    /// `link=MS`: the e2e part's master-to-slave link delays every packet
    /// by this many milliseconds instead of 0.
    pub link_delay_ms: u64,
    /// `typed=US`: the IPC part's typed-topic receiver busy-waits this many
    /// µs after each message before it reads the arrival clock, as a typed
    /// layer that much slower than raw iceoryx2 would deliver.
    pub typed_us: u64,
}

/// A `--inject` word that is not one of the faults.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct InjectError(pub String);

impl fmt::Display for InjectError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "bad --inject `{}`: expected stall=US/N, double, link=MS or typed=US",
            self.0
        )
    }
}

impl std::error::Error for InjectError {}

impl Inject {
    /// Parses the `--inject` words (`stall=500/10`, `double`, `link=40`,
    /// `typed=20`).
    pub fn parse<S: AsRef<str>>(words: &[S]) -> Result<Self, InjectError> {
        let mut i = Inject::default();
        for w in words {
            let w = w.as_ref().trim();
            let bad = || InjectError(w.to_string());
            match w.split_once('=') {
                None if w == "double" => i.double = true,
                None if w.is_empty() => {}
                Some(("stall", v)) => {
                    let (us, n) = v.split_once('/').ok_or_else(bad)?;
                    i.stall_us = us.trim().parse().map_err(|_| bad())?;
                    i.stall_every = n.trim().parse().map_err(|_| bad())?;
                    if i.stall_us == 0 || i.stall_every == 0 {
                        return Err(bad());
                    }
                }
                Some(("link", v)) => {
                    i.link_delay_ms = v.trim().parse().map_err(|_| bad())?;
                }
                Some(("typed", v)) => {
                    i.typed_us = v.trim().parse().map_err(|_| bad())?;
                }
                _ => return Err(bad()),
            }
        }
        Ok(i)
    }

    /// True when no fault is injected.
    pub fn is_none(&self) -> bool {
        *self == Inject::default()
    }

    /// Whether cycle `i` (0-based) of a loop stalls.
    pub fn stalls(&self, i: u64) -> bool {
        self.stall_every > 0 && self.stall_us > 0 && i % self.stall_every == self.stall_every - 1
    }

    /// How long the body of a cycle busy-waits before it reads the clock
    /// \[ns\], given its wake-up lateness and its index.
    pub fn delay_ns(&self, lateness_ns: u64, i: u64) -> u64 {
        let mut d = 0;
        if self.double {
            d += lateness_ns;
        }
        if self.stalls(i) {
            d += self.stall_us * 1000;
        }
        d
    }
}

impl fmt::Display for Inject {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut w = Vec::new();
        if self.stall_every > 0 {
            w.push(format!(
                "stall={}/{} (busy-wait {} µs every {}th cycle)",
                self.stall_us, self.stall_every, self.stall_us, self.stall_every
            ));
        }
        if self.double {
            w.push("double (each body starts twice as late as its wake-up)".into());
        }
        if self.link_delay_ms > 0 {
            w.push(format!(
                "link={} (e2e link delay {} ms)",
                self.link_delay_ms, self.link_delay_ms
            ));
        }
        if self.typed_us > 0 {
            w.push(format!(
                "typed={} (the typed topic's receiver {} µs slower)",
                self.typed_us, self.typed_us
            ));
        }
        if w.is_empty() {
            f.write_str("none")
        } else {
            f.write_str(&w.join(", "))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_faults() {
        let i = Inject::parse(&["stall=500/10", "double", "link=40", "typed=20"]).unwrap();
        assert_eq!(
            i,
            Inject {
                stall_us: 500,
                stall_every: 10,
                double: true,
                link_delay_ms: 40,
                typed_us: 20,
            }
        );
        assert!(Inject::parse::<&str>(&[]).unwrap().is_none());
        for bad in [
            "stall=500",
            "stall=0/10",
            "stall=5/x",
            "slow",
            "link=",
            "typed=x",
            "double=1",
        ] {
            assert!(Inject::parse(&[bad]).is_err(), "{bad}");
        }
    }

    #[test]
    fn the_stall_hits_every_nth_cycle_and_double_adds_the_lateness() {
        let i = Inject::parse(&["stall=500/10"]).unwrap();
        let hit: Vec<u64> = (0..30).filter(|&k| i.stalls(k)).collect();
        assert_eq!(hit, vec![9, 19, 29]);
        assert_eq!(i.delay_ns(30_000, 9), 500_000);
        assert_eq!(i.delay_ns(30_000, 8), 0);
        let d = Inject::parse(&["double"]).unwrap();
        assert_eq!(d.delay_ns(30_000, 9), 30_000);
        assert_eq!(Inject::default().delay_ns(30_000, 9), 0);
    }
}
