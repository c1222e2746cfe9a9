//! The master's PSPM energy accounting per slave session: the books of
//! (4.38) at each session's start, so the report shows what each session
//! of the slave cost the reservoir.
//!
//! The reservoir `E(k)` and the set-position `ȳ(k)` carry over a session
//! switch (the master's storage inequality (4.39) runs on unbroken); the
//! balance of one session follows from Algorithm 1's step (2.4) summed over
//! its receptions:
//! `Σ ΔP̄ = E(start) − E(end) + Σ D_min + Σ ΔE_y − Σ ΔE_x + deficit`.

use teleop_control::master::HapticMaster;

use super::ledger::{PeerSession, SESSION_ROWS, SessionLedger};

/// The master PSPM's cumulative books at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PspmMark {
    /// `E(k)` \[J\].
    pub energy: f64,
    /// `Σ D_min` recycled \[J\].
    pub recycled: f64,
    /// `Σ ΔE_y` shuffled in \[J\] (0 for the UAV master, §4.3.2).
    pub energy_in: f64,
    /// `Σ ΔE_x` above the ceiling, discarded \[J\].
    pub energy_out: f64,
    /// Energy no reservoir covered \[J\].
    pub deficit: f64,
    /// Receptions accepted by PSPM.
    pub accepted: u64,
    /// Of those, modulated.
    pub modulated: u64,
}

impl PspmMark {
    /// The books of `law`'s PSPM now.
    pub fn of(law: &HapticMaster) -> Self {
        let s = law.pspm().stats();
        Self {
            energy: law.energy(),
            recycled: s.recycled,
            energy_in: s.energy_in,
            energy_out: s.energy_out,
            deficit: s.deficit,
            accepted: s.accepted,
            modulated: s.modulated,
        }
    }
}

/// One slave session's packets and PSPM energy, as the master saw them.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SessionEnergy {
    /// The session's packets.
    pub session: PeerSession,
    /// The books when its first packet arrived.
    pub start: PspmMark,
    /// The books when the next session's first packet arrived (or now).
    pub end: PspmMark,
}

impl SessionEnergy {
    /// `Σ ΔP̄`, the spring-energy jumps PSPM paid for in this session's
    /// receptions \[J\] (the balance of (2.4) over the session).
    pub fn paid(&self) -> f64 {
        let (a, b) = (&self.start, &self.end);
        a.energy - b.energy + (b.recycled - a.recycled) + (b.energy_in - a.energy_in)
            - (b.energy_out - a.energy_out)
            + (b.deficit - a.deficit)
    }
}

/// The marks a master keeps beside its [`SessionLedger`], one per row.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SessionMarks {
    starts: [PspmMark; SESSION_ROWS],
}

impl SessionMarks {
    /// No session yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// A session opened the ledger's `row` with `law`'s books as they are.
    pub fn open(&mut self, row: usize, law: &HapticMaster) {
        if let Some(m) = self.starts.get_mut(row) {
            *m = PspmMark::of(law);
        }
    }

    /// Each session of `ledger` with its energy, `law`'s books now ending
    /// the last.
    pub fn sessions(
        &self,
        ledger: &SessionLedger,
        law: &HapticMaster,
    ) -> [Option<SessionEnergy>; SESSION_ROWS] {
        let rows = ledger.rows();
        let now = PspmMark::of(law);
        let mut out = [None; SESSION_ROWS];
        for (i, r) in rows.iter().enumerate() {
            let end = self.starts.get(i + 1).filter(|_| i + 1 < rows.len());
            out[i] = Some(SessionEnergy {
                session: *r,
                start: self.starts[i],
                end: end.copied().unwrap_or(now),
            });
        }
        out
    }
}
