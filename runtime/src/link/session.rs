//! Sessions in the runtime: this process's own session id, drawn once at
//! its start (the ledger a receiving role keeps of its peer's sessions is
//! `teleop_roles::session::SessionLedger`).
//!
//! A session is one run of a sender process: every packet it sends carries
//! the id (wire format v2), so the receiver tells a restarted peer (a new
//! id; its sequence numbers start at 1 again) from a straggler or a replay
//! of the process it replaced (a retired id, refused).

/// This process's session id: 64 random bits from the OS (`getrandom(2)`,
/// the kernel's CSPRNG), drawn once at the start of `teleop run`, never on
/// a loop's path. Never 0. Random, not from the run's seed: a restarted
/// process with the same config must get another id, or its peer would
/// take it for the one it replaced.
pub fn draw() -> Result<u64, String> {
    for _ in 0..16 {
        let mut b = [0u8; 8];
        // SAFETY: the buffer is valid for 8 bytes for the call's duration.
        let n = unsafe { libc::getrandom(b.as_mut_ptr().cast(), b.len(), 0) };
        if n != b.len() as isize {
            let err = std::io::Error::last_os_error();
            if err.kind() == std::io::ErrorKind::Interrupted {
                continue;
            }
            return Err(format!(
                "link session: cannot draw a random session id (getrandom: {err})"
            ));
        }
        let id = u64::from_le_bytes(b);
        if id != 0 {
            return Ok(id);
        }
    }
    Err("link session: getrandom gave only zeros".into())
}

/// A session id from `seed` for the sender `who`: for runs on simulated
/// time (tests of the loops and the relay), which must be reproducible
/// bit for bit from their seed. Never 0. Not for `teleop run` (see
/// [`draw`]).
pub fn seeded(seed: u64, who: &str) -> u64 {
    teleop_sim::rng::Rng::fork(seed, who).next_u64().max(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_are_non_zero_and_differ() {
        let a = draw().unwrap();
        let b = draw().unwrap();
        assert!(a != 0 && b != 0);
        // 2^-64 to fail by chance.
        assert_ne!(a, b);
        assert_eq!(seeded(1, "master"), seeded(1, "master"));
        assert_ne!(seeded(1, "master"), seeded(1, "slave"));
    }
}
