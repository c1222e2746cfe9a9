//! The session gate: which run of the peer process a receiver listens to.
//!
//! Each start of a sender process draws a new random session id and puts it
//! in every packet (wire format v2). A restarted sender numbers its packets
//! from 1 again, so the receiver's sequence gate, which only takes packets
//! newer than the last accepted one (the "no data duplication" assumption
//! of the passivity proofs, Th. 3.1 and (4.39); Lee and Huang 2009b), would
//! refuse the new process until it passed the old count. The gate here
//! tells the two apart: the receiver resets its sequence gate when the
//! session switches, and never takes a packet of a retired session again,
//! so no packet (and no energy) of the old process is used after the
//! switch, and none of the new process twice.
//!
//! Pure, allocation-free, fixed size: a receiving loop calls it per packet.

use core::fmt;

/// How many retired sessions a [`SessionGate`] remembers. A packet of an
/// older one (more than this many restarts ago) would be taken for a new
/// session: the receiver then switches again and, treating the switch as a
/// link loss, still moves nothing until the operator re-engages.
pub const RETIRED_SESSIONS: usize = 8;

/// What [`SessionGate::admit`] made of a packet's session.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Admission {
    /// The first session this gate has seen: adopted, not a switch (the
    /// receiver started after, or with, its peer).
    Adopted,
    /// The session in force.
    Current,
    /// A new session: the peer process restarted. The receiver resets its
    /// sequence gate and treats the switch like a link loss.
    Switched {
        /// The session it replaced, refused from now on.
        retired: u64,
    },
}

/// Why [`SessionGate::admit`] refused a packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SessionRefused {
    /// The packet belongs to a session the gate has retired: a straggler
    /// of a replaced process, or a replay.
    Retired {
        /// The packet's session.
        session: u64,
    },
    /// Session 0, which no sender draws (the decoder refuses it first).
    Zero,
}

impl fmt::Display for SessionRefused {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SessionRefused::Retired { session } => write!(
                f,
                "packet of retired session {session:#018x}: its sender process was replaced by a newer one (a straggler or a replay)"
            ),
            SessionRefused::Zero => f.write_str("session id 0 is never drawn by a sender"),
        }
    }
}

impl std::error::Error for SessionRefused {}

/// The session in force and the last [`RETIRED_SESSIONS`] retired ones.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SessionGate {
    /// The session in force; 0 before the first packet.
    current: u64,
    /// Retired sessions, a ring; 0 = empty slot.
    retired: [u64; RETIRED_SESSIONS],
    /// The ring slot the next retired session goes to.
    next: usize,
    /// Switches so far.
    switches: u64,
    /// Packets refused so far.
    refused: u64,
}

impl SessionGate {
    /// A gate that has seen no session yet.
    pub const fn new() -> Self {
        Self {
            current: 0,
            retired: [0; RETIRED_SESSIONS],
            next: 0,
            switches: 0,
            refused: 0,
        }
    }

    /// Judge a packet of `session`: adopt the first session seen, pass the
    /// one in force, switch to a new one (retiring the old), refuse a
    /// retired one or 0. Every refusal and switch is counted.
    pub fn admit(&mut self, session: u64) -> Result<Admission, SessionRefused> {
        if session == 0 {
            self.refused = self.refused.saturating_add(1);
            return Err(SessionRefused::Zero);
        }
        if session == self.current {
            return Ok(Admission::Current);
        }
        if self.is_retired(session) {
            self.refused = self.refused.saturating_add(1);
            return Err(SessionRefused::Retired { session });
        }
        let retired = self.current;
        self.current = session;
        if retired == 0 {
            return Ok(Admission::Adopted);
        }
        self.retired[self.next] = retired;
        self.next = (self.next + 1) % RETIRED_SESSIONS;
        self.switches = self.switches.saturating_add(1);
        Ok(Admission::Switched { retired })
    }

    /// True if `session` is one of the remembered retired sessions.
    pub fn is_retired(&self, session: u64) -> bool {
        session != 0 && self.retired.contains(&session)
    }

    /// The session in force, if any packet was admitted yet.
    pub const fn current(&self) -> Option<u64> {
        if self.current == 0 {
            None
        } else {
            Some(self.current)
        }
    }

    /// Session switches so far (the adoption of the first is not one).
    pub const fn switches(&self) -> u64 {
        self.switches
    }

    /// Packets refused so far (retired sessions, session 0).
    pub const fn refused(&self) -> u64 {
        self.refused
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn adopts_the_first_passes_it_and_switches_to_a_new_one() {
        let mut g = SessionGate::new();
        assert_eq!(g.current(), None);
        assert_eq!(g.admit(0xA), Ok(Admission::Adopted));
        assert_eq!(g.admit(0xA), Ok(Admission::Current));
        assert_eq!(g.switches(), 0);
        assert_eq!(g.admit(0xB), Ok(Admission::Switched { retired: 0xA }));
        assert_eq!(g.current(), Some(0xB));
        assert_eq!(g.switches(), 1);
        assert_eq!(g.admit(0xB), Ok(Admission::Current));
    }

    #[test]
    fn a_retired_session_is_refused_from_then_on() {
        let mut g = SessionGate::new();
        g.admit(0xA).unwrap();
        g.admit(0xB).unwrap();
        for _ in 0..3 {
            assert_eq!(g.admit(0xA), Err(SessionRefused::Retired { session: 0xA }));
        }
        assert_eq!(g.current(), Some(0xB), "a straggler does not switch back");
        assert_eq!((g.switches(), g.refused()), (1, 3));
        // A third process retires the second; both stay refused.
        assert_eq!(g.admit(0xC), Ok(Admission::Switched { retired: 0xB }));
        assert!(g.admit(0xA).is_err() && g.admit(0xB).is_err());
        assert_eq!(g.admit(0), Err(SessionRefused::Zero));
        assert_eq!((g.switches(), g.refused()), (2, 6));
        assert!(
            SessionRefused::Retired { session: 0xA }
                .to_string()
                .contains("retired session 0x000000000000000a")
        );
    }

    #[test]
    fn remembers_the_last_retired_sessions_in_a_ring() {
        let mut g = SessionGate::new();
        g.admit(1).unwrap();
        for s in 2..=(RETIRED_SESSIONS as u64 + 2) {
            assert_eq!(g.admit(s), Ok(Admission::Switched { retired: s - 1 }));
        }
        // Sessions 2..=N+1 are remembered; session 1 has fallen out of the
        // ring, so its replay would open a switch (and a link loss).
        for s in 2..=(RETIRED_SESSIONS as u64 + 1) {
            assert!(g.is_retired(s), "{s}");
        }
        assert!(!g.is_retired(1));
        assert_eq!(
            g.admit(1),
            Ok(Admission::Switched {
                retired: RETIRED_SESSIONS as u64 + 2
            })
        );
    }
}
