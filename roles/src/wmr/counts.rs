//! What a WMR core counted.

/// Per-side counts of a WMR core.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct WmrCounts {
    /// Device (or odometry) readings refused: missing or non-finite.
    pub bad_readings: u64,
    /// Packets given to the core.
    pub received: u64,
    /// Accepted by the law (sequence gate, screening, PSPM).
    pub accepted: u64,
    /// Of those, modulated by a PSPM.
    pub modulated: u64,
    /// Refused: retired session, stale, duplicate, wrong mode, non-finite,
    /// faulty peer, a bad reading of this tick, or beyond [`MAX_PACKETS`](super::MAX_PACKETS).
    pub rejected: u64,
    /// Packets sent.
    pub sent: u64,
    /// Stretches of zero force the master booked as such (its device's
    /// amplifier let go, [`WmrMaster::release`](teleop_control::wmr::WmrMaster::release)).
    pub releases: u64,
}
