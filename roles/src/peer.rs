//! The peer as a core sees it: which of its sessions is in force (the
//! session gate, wire format v2) and whether it is heard (the link
//! watchdog of §4.3, `teleop_control::watchdog`).
//!
//! The watchdog's silence clock starts at the first packet accepted from
//! the peer, not at the core's start: before it, the side is in its safe
//! state by construction (the WMR slave's set-points are `q(0) = 0`, stop;
//! the master's force is its local spring), so a long first delay (the
//! thesis's 1-2 s runs) is not a link loss that would then wait for a
//! re-engage no scripted operator gives. Until then [`PeerLink::state`] is
//! [`LinkState::Holding`].

use teleop_control::ParamError;
use teleop_control::watchdog::{LinkState, LinkWatchdog, WatchdogParams};
use teleop_link::{Admission, SessionGate};

use crate::Nanos;

/// What [`PeerLink::admit`] made of a packet's session.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Admitted {
    /// The session in force.
    Current,
    /// The first session heard, adopted.
    Adopted,
    /// A new session: the peer restarted. The caller resets its sequence
    /// gates (`new_session`); the side is now awaiting the operator's
    /// re-engage, as after a link loss.
    Switched,
}

/// The session gate and the link watchdog of one side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeerLink {
    params: WatchdogParams,
    sessions: SessionGate,
    watchdog: Option<LinkWatchdog>,
    held_at_start: bool,
}

impl PeerLink {
    /// A side with watchdog `params`; `held_at_start`: the side was
    /// restarted, so it awaits the operator's re-engage even on its first
    /// peer's packets (it must not act on a push the operator made before).
    pub fn new(params: WatchdogParams, held_at_start: bool) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(Self {
            params,
            sessions: SessionGate::default(),
            watchdog: None,
            held_at_start,
        })
    }

    /// A packet of the peer's `session` arrived at `now`; refused (`None`)
    /// if its session is retired or 0 (the gate counts it).
    pub fn admit(&mut self, now: Nanos, session: u64) -> Option<Admitted> {
        match self.sessions.admit(session).ok()? {
            Admission::Current => Some(Admitted::Current),
            Admission::Adopted => Some(Admitted::Adopted),
            Admission::Switched { .. } => {
                if let Some(w) = &mut self.watchdog {
                    w.peer_restarted(now.secs());
                }
                Some(Admitted::Switched)
            }
        }
    }

    /// A packet of the session in force was accepted at `now`; `reengage`
    /// is the operator's flag on it (the master passes `true`: it follows
    /// any feedback, PSPM keeping it passive).
    pub fn accepted(&mut self, now: Nanos, reengage: bool) {
        let t = now.secs();
        match &mut self.watchdog {
            Some(w) => w.packet(t, reengage),
            None => {
                // The first packet heard starts the silence clock.
                let w = if self.held_at_start {
                    LinkWatchdog::awaiting_reengage(self.params, t)
                } else {
                    LinkWatchdog::new(self.params, t)
                };
                let mut w = w.expect("params validated in new");
                if self.held_at_start {
                    w.packet(t, reengage);
                }
                self.watchdog = Some(w);
            }
        }
    }

    /// Advance to `now`: the state in force.
    pub fn update(&mut self, now: Nanos) -> LinkState {
        match &mut self.watchdog {
            Some(w) => w.update(now.secs()),
            None => LinkState::Holding,
        }
    }

    /// The state in force (Holding before the first packet).
    pub fn state(&self) -> LinkState {
        self.watchdog.map_or(LinkState::Holding, |w| w.state())
    }

    /// Links lost so far (silences past `T_hold`, peer restarts).
    pub fn trips(&self) -> u64 {
        self.watchdog.map_or(0, |w| w.trips())
    }

    /// The peer's sessions: the one in force, switches, refusals.
    pub fn sessions(&self) -> &SessionGate {
        &self.sessions
    }

    /// The side was restarted: it started awaiting the operator's
    /// re-engage.
    pub fn held_at_start(&self) -> bool {
        self.held_at_start
    }

    /// Whether any packet of the peer was accepted yet.
    pub fn heard(&self) -> bool {
        self.watchdog.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: f64 = 1e9;

    fn at(t: f64) -> Nanos {
        Nanos((t * S) as u64)
    }

    /// A late first packet is not a link loss; a silence after it is; a
    /// restarted peer holds until the flag; a retired session is refused.
    #[test]
    fn silence_counts_from_the_first_packet_and_a_switch_holds() {
        let mut p = PeerLink::new(WatchdogParams::default(), false).unwrap();
        assert_eq!(p.update(at(1.5)), LinkState::Holding);
        assert_eq!(p.admit(at(1.6), 7), Some(Admitted::Adopted));
        p.accepted(at(1.6), false);
        assert_eq!(p.update(at(1.7)), LinkState::Engaged);
        assert_eq!(p.trips(), 0);
        assert_eq!(p.update(at(2.2)), LinkState::Holding);
        assert_eq!(p.trips(), 1);
        assert_eq!(p.admit(at(2.3), 7), Some(Admitted::Current));
        p.accepted(at(2.3), true);
        assert_eq!(p.update(at(2.3)), LinkState::Engaged);
        assert_eq!(p.admit(at(3.0), 9), Some(Admitted::Switched));
        p.accepted(at(3.0), false);
        assert_eq!(p.update(at(3.1)), LinkState::AwaitingReengage);
        assert_eq!(p.admit(at(3.2), 7), None, "retired");
        p.accepted(at(3.3), true);
        assert_eq!(p.update(at(3.3)), LinkState::Engaged);
        assert_eq!(p.trips(), 2);
    }

    /// A restarted side follows its first peer only after the flag.
    #[test]
    fn a_side_held_at_start_waits_for_the_flag() {
        let mut p = PeerLink::new(WatchdogParams::default(), true).unwrap();
        p.admit(at(0.1), 3);
        p.accepted(at(0.1), false);
        assert_eq!(p.update(at(0.2)), LinkState::AwaitingReengage);
        p.accepted(at(0.3), true);
        assert_eq!(p.update(at(0.3)), LinkState::Engaged);
    }
}
