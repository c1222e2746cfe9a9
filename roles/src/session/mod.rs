//! What a receiving role keeps of its peer's sessions (wire format v2):
//! the ledger of sessions seen, and the master's PSPM books per session
//! (Algorithm 1, (2.4), (4.38)).

pub mod energy;
pub mod ledger;

pub use energy::{PspmMark, SessionEnergy, SessionMarks};
pub use ledger::{PeerSession, SESSION_ROWS, SessionLedger};
