//! The [`SessionLedger`] a receiving role keeps of its peer's sessions:
//! the [`SessionGate`] of `teleop_link` plus one row of counts per
//! session, for the report.
//!
//! A session is one run of a sender process: every packet it sends carries
//! the id (wire format v2), so the receiver tells a restarted peer (a new
//! id; its sequence numbers start at 1 again) from a straggler or a replay
//! of the process it replaced (a retired id, refused). How a process draws
//! its own id is the runtime's business (`teleop_runtime::link::session`).

use teleop_link::{Admission, SessionGate, SessionRefused};

use crate::time::Nanos;

/// Rows a [`SessionLedger`] keeps: the first `SESSION_ROWS − 1` sessions
/// and the newest (a run that sees more overwrites the last row, counted
/// in [`SessionLedger::dropped_rows`]).
pub const SESSION_ROWS: usize = 8;

/// What a receiving loop saw of one session of its peer.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PeerSession {
    /// The session id.
    pub id: u64,
    /// When its first packet reached the loop (the loop's clock).
    pub first_t: Nanos,
    /// When its last packet did.
    pub last_t: Nanos,
    /// Its packets given to the loop (after the decoder).
    pub received: u64,
    /// Accepted by the sequence gate.
    pub accepted: u64,
    /// Refused by the sequence gate (stale, duplicate) or the law.
    pub rejected: u64,
    /// Its packets received before the first accepted one (0: the first
    /// packet of a new session opens it at once).
    pub before_first_accept: u64,
}

/// The peer's sessions as one receiving loop saw them: the gate, and a
/// row of counts per session. Fixed size, allocation-free.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SessionLedger {
    gate: SessionGate,
    rows: [PeerSession; SESSION_ROWS],
    len: usize,
    dropped_rows: u64,
}

impl SessionLedger {
    /// A ledger that has seen no session.
    pub const fn new() -> Self {
        Self {
            gate: SessionGate::new(),
            rows: [PeerSession {
                id: 0,
                first_t: Nanos::ZERO,
                last_t: Nanos::ZERO,
                received: 0,
                accepted: 0,
                rejected: 0,
                before_first_accept: 0,
            }; SESSION_ROWS],
            len: 0,
            dropped_rows: 0,
        }
    }

    /// A packet of `session` reached the loop at `t`: the gate's verdict
    /// ([`SessionGate::admit`]); an adopted or new session opens its row.
    /// A refused packet is counted by the gate, not in any row.
    pub fn admit(&mut self, t: Nanos, session: u64) -> Result<Admission, SessionRefused> {
        let a = self.gate.admit(session)?;
        if !matches!(a, Admission::Current) {
            self.open(t, session);
        }
        if let Some(r) = self.current_row_mut() {
            r.received += 1;
            r.last_t = t;
        }
        Ok(a)
    }

    fn open(&mut self, t: Nanos, id: u64) {
        if self.len == SESSION_ROWS {
            self.dropped_rows += 1;
            self.len -= 1;
        }
        self.rows[self.len] = PeerSession {
            id,
            first_t: t,
            last_t: t,
            ..PeerSession::default()
        };
        self.len += 1;
    }

    fn current_row_mut(&mut self) -> Option<&mut PeerSession> {
        self.len.checked_sub(1).map(|i| &mut self.rows[i])
    }

    /// The sequence gate accepted the packet just admitted.
    pub fn accepted(&mut self) {
        if let Some(r) = self.current_row_mut() {
            r.accepted += 1;
        }
    }

    /// The sequence gate (or the law) refused the packet just admitted.
    pub fn rejected(&mut self) {
        if let Some(r) = self.current_row_mut() {
            r.rejected += 1;
            if r.accepted == 0 {
                r.before_first_accept += 1;
            }
        }
    }

    /// The row of the session in force (its index in [`rows`](Self::rows)).
    pub fn current_row(&self) -> Option<usize> {
        self.len.checked_sub(1)
    }

    /// One row per session seen, oldest first.
    pub fn rows(&self) -> &[PeerSession] {
        &self.rows[..self.len]
    }

    /// Sessions seen (rows overwritten included).
    pub fn sessions(&self) -> u64 {
        self.len as u64 + self.dropped_rows
    }

    /// Rows overwritten because more than [`SESSION_ROWS`] sessions came.
    pub fn dropped_rows(&self) -> u64 {
        self.dropped_rows
    }

    /// The gate (switches, packets of retired sessions refused).
    pub fn gate(&self) -> &SessionGate {
        &self.gate
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_count_each_session_and_refusals_stay_out() {
        let mut l = SessionLedger::new();
        assert_eq!(l.admit(Nanos(1), 0xA), Ok(Admission::Adopted));
        l.accepted();
        l.admit(Nanos(2), 0xA).unwrap();
        l.rejected();
        assert_eq!(
            l.admit(Nanos(3), 0xB),
            Ok(Admission::Switched { retired: 0xA })
        );
        l.accepted();
        assert!(l.admit(Nanos(4), 0xA).is_err(), "retired");
        let rows = l.rows();
        assert_eq!(rows.len(), 2);
        assert_eq!(
            (
                rows[0].id,
                rows[0].received,
                rows[0].accepted,
                rows[0].rejected
            ),
            (0xA, 2, 1, 1)
        );
        assert_eq!(rows[0].before_first_accept, 0);
        assert_eq!(
            (rows[1].id, rows[1].received, rows[1].first_t),
            (0xB, 1, Nanos(3))
        );
        assert_eq!((l.gate().switches(), l.gate().refused()), (1, 1));
        assert_eq!(l.sessions(), 2);
    }

    #[test]
    fn a_ledger_keeps_the_first_rows_and_the_newest() {
        let mut l = SessionLedger::new();
        for s in 1..=(SESSION_ROWS as u64 + 2) {
            l.admit(Nanos(s), s).unwrap();
        }
        assert_eq!(l.rows().len(), SESSION_ROWS);
        assert_eq!(l.rows()[SESSION_ROWS - 2].id, SESSION_ROWS as u64 - 1);
        assert_eq!(l.rows()[SESSION_ROWS - 1].id, SESSION_ROWS as u64 + 2);
        assert_eq!(
            (l.dropped_rows(), l.sessions()),
            (2, SESSION_ROWS as u64 + 2)
        );
    }
}
