//! Test helpers: a fixed-seed byte generator for the parser property tests,
//! the read of a fake device's end of a pseudo-terminal, a bounded wait,
//! and the lockstep cycle of a UAV driver and its fake vehicle.

/// SplitMix64: a tiny fixed-seed generator (tests only).
pub(crate) struct SplitMix(pub u64);

impl SplitMix {
    /// The next 64 random bits.
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A number below `n` (`n > 0`).
    pub(crate) fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n.max(1)
    }

    /// `len` random bytes, biased towards `alphabet` half of the time so
    /// that the parsers see near-valid input too.
    pub(crate) fn bytes(&mut self, len: usize, alphabet: &[u8]) -> Vec<u8> {
        (0..len)
            .map(|_| {
                let r = self.next_u64();
                if r & 1 == 0 && !alphabet.is_empty() {
                    alphabet[(r >> 8) as usize % alphabet.len()]
                } else {
                    (r >> 16) as u8
                }
            })
            .collect()
    }
}

/// Read what is queued on the master end of a pseudo-terminal (a fake
/// device's side) into `buf`; 0 when nothing is. `TTYPort::read` polls
/// first and reports the other side's hang-up before the bytes still
/// queued (a driver's last packets on finalize or drop), so this
/// read(2)s the descriptor directly; `port` keeps owning it.
#[cfg(any(feature = "asctec", feature = "pioneer"))]
pub(crate) fn read_pty(port: &serialport::TTYPort, buf: &mut [u8]) -> usize {
    use serialport::SerialPort;
    use std::io::Read;
    use std::mem::ManuallyDrop;
    use std::os::fd::{AsRawFd, FromRawFd};
    if port.bytes_to_read().unwrap_or(0) == 0 {
        return 0;
    }
    // SAFETY: the descriptor is open for as long as `port` lives, and
    // `ManuallyDrop` never closes it.
    let mut fd = ManuallyDrop::new(unsafe { std::fs::File::from_raw_fd(port.as_raw_fd()) });
    fd.read(buf).unwrap_or(0)
}

/// Wait (bounded: 5 s, looking every 1 ms) until `done`; panics saying
/// what did not happen otherwise. A bound on a failure, never a
/// measurement: no check depends on how long this took.
#[cfg(any(feature = "asctec", feature = "mavlink", feature = "pioneer"))]
pub(crate) fn wait(what: &str, mut done: impl FnMut() -> bool) {
    for _ in 0..5000 {
        if done() {
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    panic!("{what} within 5 s");
}

/// The cycle of the UAV drivers' lockstep tests, s (a 100 Hz flight loop).
#[cfg(any(feature = "asctec", feature = "mavlink"))]
pub(crate) const UAV_DT: f64 = 0.01;

/// What one lockstep cycle returns: the read, and the write if one was made.
#[cfg(any(feature = "asctec", feature = "mavlink"))]
pub(crate) type UavStep<E> = (Result<crate::UavStatus, E>, Option<Result<(), E>>);

/// A UAV driver and its fake vehicle stepped in lockstep on the test's
/// time: each [`cycle`](Self::cycle) runs the vehicle to the cycle's time,
/// reads, optionally writes, and lets the vehicle take in what was sent.
#[cfg(any(feature = "asctec", feature = "mavlink"))]
pub(crate) trait UavLockstep: Sized {
    /// The driver's error.
    type Error: core::fmt::Debug;

    /// One cycle of [`UAV_DT`] with an optional command.
    fn cycle(&mut self, command: Option<crate::UavCommand>) -> UavStep<Self::Error>;

    /// Cycles (at most `max`) until `done`; whether it happened.
    fn until(
        &mut self,
        max: usize,
        command: Option<crate::UavCommand>,
        mut done: impl FnMut(&Self) -> bool,
    ) -> bool {
        (0..max).any(|_| {
            let _ = self.cycle(command);
            done(self)
        })
    }

    /// Cycle for `seconds` with `command`, every read and write accepted.
    fn fly(&mut self, seconds: f64, command: crate::UavCommand) {
        for _ in 0..(seconds / UAV_DT).round() as usize {
            let (s, w) = self.cycle(Some(command));
            s.unwrap();
            w.expect("written").unwrap();
        }
    }
}
