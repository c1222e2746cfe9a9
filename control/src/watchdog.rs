//! Link-loss watchdog: what a side does when the other side goes silent.

use crate::error::{ParamError, positive};

/// Parameters of [`LinkWatchdog`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WatchdogParams {
    /// Silence after which the side goes to its hold state `T_hold` \[s\].
    pub hold_after: f64,
    /// Silence after which a UAV lands `T_land` \[s\] (`≥ hold_after`).
    pub land_after: f64,
}

impl Default for WatchdogParams {
    /// `T_hold = 0.5 s`: well above the thesis's worst packet separation
    /// (300 ms, §5.1) so normal loss never trips it; `T_land = 5 s`.
    fn default() -> Self {
        Self {
            hold_after: 0.5,
            land_after: 5.0,
        }
    }
}

impl WatchdogParams {
    /// Check every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("hold_after", self.hold_after)?;
        positive("land_after", self.land_after)?;
        if self.land_after < self.hold_after {
            return Err(ParamError::new("land_after", "must be >= hold_after"));
        }
        Ok(())
    }
}

/// The link state as the watchdog sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LinkState {
    /// Packets arrive; the side follows the peer.
    Engaged,
    /// Silent for `T_hold`: slave — the virtual point stops (`q(k) → 0`),
    /// the UAV holds position, the WMR stops; master — the set-position
    /// holds (PSPM keeps it passive) and the operator is told. The default:
    /// the safe state.
    #[default]
    Holding,
    /// Silent for `T_land` (UAV only): land.
    Landing,
    /// Packets arrive again, but the side stays in its safe state until the
    /// operator deliberately re-engages (a packet with the re-engage flag).
    AwaitingReengage,
}

/// Watches packet arrivals on one side. Pure: the caller passes the time.
///
/// Re-engagement is never automatic: after a hold, only a packet carrying
/// the operator's re-engage flag brings the side back to
/// [`LinkState::Engaged`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkWatchdog {
    params: WatchdogParams,
    last_packet: f64,
    state: LinkState,
    trips: u64,
}

impl LinkWatchdog {
    /// A watchdog that counts the link as alive at `t0`.
    pub fn new(params: WatchdogParams, t0: f64) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(Self {
            params,
            last_packet: t0,
            state: LinkState::Engaged,
            trips: 0,
        })
    }

    /// A watchdog for a side that starts in its safe state: it follows the
    /// peer only after a packet carrying the operator's re-engage flag, as
    /// after a link loss (a restarted slave must not act on the operator's
    /// push before the operator deliberately re-engages). Silent from `t0`
    /// on, it holds after `T_hold` and lands after `T_land` as any side.
    pub fn awaiting_reengage(params: WatchdogParams, t0: f64) -> Result<Self, ParamError> {
        Ok(Self {
            state: LinkState::AwaitingReengage,
            ..Self::new(params, t0)?
        })
    }

    /// An accepted packet arrived at `t`; `reengage` is its operator flag.
    pub fn packet(&mut self, t: f64, reengage: bool) {
        if t.is_finite() && t > self.last_packet {
            self.last_packet = t;
        }
        match self.state {
            LinkState::Engaged => {}
            LinkState::Holding | LinkState::Landing | LinkState::AwaitingReengage => {
                self.state = if reengage {
                    LinkState::Engaged
                } else {
                    LinkState::AwaitingReengage
                };
            }
        }
    }

    /// The peer restarted at `t` (a packet of a new session): treated like a
    /// link loss. The side goes to its safe state and stays there until the
    /// operator's deliberate re-engage, counted as a trip if it was engaged.
    /// The packet that opened the session cannot re-engage by itself: pass
    /// it to [`packet`](Self::packet) with `reengage = false`.
    pub fn peer_restarted(&mut self, t: f64) {
        if t.is_finite() && t > self.last_packet {
            self.last_packet = t;
        }
        if self.state == LinkState::Engaged {
            self.trips += 1;
        }
        self.state = LinkState::AwaitingReengage;
    }

    /// Advance to time `t`; returns the state in force.
    pub fn update(&mut self, t: f64) -> LinkState {
        let silence = t - self.last_packet;
        let next = if silence >= self.params.land_after {
            LinkState::Landing
        } else if silence >= self.params.hold_after {
            match self.state {
                LinkState::Landing => LinkState::Landing,
                _ => LinkState::Holding,
            }
        } else {
            self.state
        };
        if self.state == LinkState::Engaged && next != LinkState::Engaged {
            self.trips += 1;
        }
        self.state = next;
        self.state
    }

    /// The state in force.
    pub fn state(&self) -> LinkState {
        self.state
    }

    /// How often the link was lost.
    pub fn trips(&self) -> u64 {
        self.trips
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hold_land_and_deliberate_reengage() {
        let mut w = LinkWatchdog::new(WatchdogParams::default(), 0.0).unwrap();
        w.packet(0.1, false);
        assert_eq!(w.update(0.5), LinkState::Engaged);
        assert_eq!(w.update(0.61), LinkState::Holding);
        assert_eq!(w.update(5.2), LinkState::Landing);
        w.packet(6.0, false);
        assert_eq!(w.state(), LinkState::AwaitingReengage);
        assert_eq!(w.update(6.1), LinkState::AwaitingReengage);
        w.packet(6.2, true);
        assert_eq!(w.update(6.3), LinkState::Engaged);
        assert_eq!(w.trips(), 1);
        assert!(
            WatchdogParams {
                hold_after: 1.0,
                land_after: 0.5
            }
            .validate()
            .is_err()
        );
    }

    /// Started in its safe state, the side ignores packets without the
    /// re-engage flag, holds and lands on silence like any side, and
    /// follows the peer from the first flagged packet; starting is not a
    /// link loss (no trip counted).
    #[test]
    fn a_side_started_awaiting_reengage_follows_only_the_operators_flag() {
        let p = WatchdogParams::default();
        let mut w = LinkWatchdog::awaiting_reengage(p, 10.0).unwrap();
        assert_eq!(w.update(10.1), LinkState::AwaitingReengage);
        w.packet(10.2, false);
        assert_eq!(w.update(10.3), LinkState::AwaitingReengage);
        assert_eq!(w.update(10.8), LinkState::Holding);
        assert_eq!(w.update(15.3), LinkState::Landing);
        w.packet(15.4, false);
        assert_eq!(w.update(15.5), LinkState::AwaitingReengage);
        w.packet(15.6, true);
        assert_eq!(w.update(15.7), LinkState::Engaged);
        assert_eq!(w.trips(), 0);
        assert!(
            LinkWatchdog::awaiting_reengage(
                WatchdogParams {
                    hold_after: -1.0,
                    ..p
                },
                0.0
            )
            .is_err()
        );
    }

    #[test]
    fn a_peer_restart_is_a_link_loss_without_the_silence() {
        let mut w = LinkWatchdog::new(WatchdogParams::default(), 0.0).unwrap();
        w.packet(0.1, false);
        assert_eq!(w.update(0.2), LinkState::Engaged);
        // A new session 10 ms later: no silence, still a loss.
        w.peer_restarted(0.21);
        w.packet(0.21, false);
        assert_eq!(w.update(0.22), LinkState::AwaitingReengage);
        assert_eq!(w.trips(), 1);
        w.packet(0.3, false);
        assert_eq!(w.update(0.31), LinkState::AwaitingReengage);
        w.packet(0.4, true);
        assert_eq!(w.update(0.41), LinkState::Engaged);
        // A restart while already holding is not a second trip.
        assert_eq!(w.update(1.0), LinkState::Holding);
        w.peer_restarted(1.1);
        assert_eq!(w.update(1.15), LinkState::AwaitingReengage);
        assert_eq!(w.trips(), 2);
    }
}
