//! The samples master and slave exchange, and how a receiver screens them.
//!
//! Both directions carry a sequence number (incremented by one per packet
//! by the sender), two signal samples in master units (metres of device
//! travel, see [`scaling`](super::scaling)), the PSPM energy shuffled with
//! the packet (master joules; the sender takes it from its PSPM's outbox
//! when it builds the packet, so it is sent once) and [`PacketFlags`]. The
//! wire encoding is not this module's business: these are plain `Copy`
//! structs.
//!
//! A receiver accepts a packet only if it is newer than the last accepted
//! one (the "no data duplication" assumption of Th. 3.1-3.4), finite, with
//! non-negative energy, and from a peer in the same [`WmrMode`]. A packet
//! flagged [`PacketFlags::FAULT`] is consumed (its sequence number counts)
//! but its content is not used; the receiver reports the peer fault.

use super::mode::WmrMode;
use crate::pspm::{Rejection, SequenceGate, Stale};

/// Packet flags: bit 0 is [`FAULT`](Self::FAULT), bit 1
/// [`REENGAGE`](Self::REENGAGE), bits 8-15 the sender's [`WmrMode::code`].
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
#[repr(transparent)]
pub struct PacketFlags(pub u32);

impl PacketFlags {
    /// The sender's own inputs were not finite when it built the packet
    /// (it is in its safe state); the signal is meaningless.
    pub const FAULT: u32 = 1;
    /// The operator asks to re-engage after a link loss (master → slave):
    /// the slave leaves its stop only on a packet carrying it (the link
    /// watchdog's deliberate re-engage, `teleop_control::watchdog`).
    pub const REENGAGE: u32 = 2;
    const MODE_SHIFT: u32 = 8;
    const MODE_MASK: u32 = 0xff << Self::MODE_SHIFT;

    /// Flags for a sender in `mode`, faulty or not.
    pub const fn new(mode: WmrMode, fault: bool) -> Self {
        let f = if fault { Self::FAULT } else { 0 };
        Self(f | (mode.code() << Self::MODE_SHIFT))
    }

    /// The sender's mode, if the flags name a valid one.
    pub const fn mode(self) -> Option<WmrMode> {
        WmrMode::from_code((self.0 & Self::MODE_MASK) >> Self::MODE_SHIFT)
    }

    /// The sender was faulty.
    pub const fn fault(self) -> bool {
        self.0 & Self::FAULT != 0
    }

    /// These flags with [`REENGAGE`](Self::REENGAGE) set to `on`.
    pub const fn with_reengage(self, on: bool) -> Self {
        if on {
            Self(self.0 | Self::REENGAGE)
        } else {
            Self(self.0 & !Self::REENGAGE)
        }
    }

    /// The operator asked to re-engage.
    pub const fn reengage(self) -> bool {
        self.0 & Self::REENGAGE != 0
    }
}

/// Master → slave: the set-position samples `q(k)` of (3.7), (3.9),
/// (3.25), (3.31), (3.33), (3.44).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[repr(C)]
pub struct MasterToSlave {
    /// Sequence number, +1 per packet.
    pub seq: u64,
    /// `(q₁, q₂)` \[m\] at the time the packet was built.
    pub q: [f64; 2],
    /// `ΔE₂` shuffled by the `c₂` PSPM \[J\], heading modes; else 0.
    pub energy: f64,
    /// Mode and fault.
    pub flags: PacketFlags,
}

/// Slave → master: the feedback signals of ch. 3, in master metres.
///
/// `signal[0]`: `p_ν/η₁` (dynamic modes, `p_ν = ν + δ_ν/b_ν`) or `ν/η₁`
/// (kinematic). `signal[1]`: `φ/η₂` (heading modes), `p_ω/η₂` (mode 2,
/// `p_ω = ω + δ_ω/b_ω`) or `ω/η₂` (mode 4).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[repr(C)]
pub struct SlaveToMaster {
    /// Sequence number, +1 per packet.
    pub seq: u64,
    /// The two feedback samples \[m\].
    pub signal: [f64; 2],
    /// `ΔE_ω/ρ` shuffled by the `u_ω` PSPM [master J], heading modes.
    pub energy: f64,
    /// Mode and fault.
    pub flags: PacketFlags,
}

/// Why a packet was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PacketRejection {
    /// Same sequence number as the last accepted one.
    Duplicate,
    /// Older than the last accepted one.
    OutOfOrder,
    /// A signal or the energy, or the receiver's own state, not finite.
    NonFinite,
    /// Negative shuffled energy.
    NegativeEnergy,
    /// The sender runs another tele-driving mode (or sent no valid mode).
    ModeMismatch,
    /// The sender flagged itself faulty; the packet was consumed but not
    /// used, and the receiver reports the fault until the next good packet.
    PeerFault,
}

impl From<Rejection> for PacketRejection {
    fn from(r: Rejection) -> Self {
        match r {
            Rejection::Duplicate => PacketRejection::Duplicate,
            Rejection::OutOfOrder => PacketRejection::OutOfOrder,
            Rejection::NonFinite => PacketRejection::NonFinite,
            Rejection::NegativeEnergy => PacketRejection::NegativeEnergy,
        }
    }
}

impl From<Stale> for PacketRejection {
    fn from(s: Stale) -> Self {
        Rejection::from(s).into()
    }
}

/// Packet counters of one receiver and sender.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LinkStats {
    /// Packets built.
    pub sent: u64,
    /// Packets accepted.
    pub accepted: u64,
    /// Refused duplicates.
    pub duplicates: u64,
    /// Refused late packets.
    pub out_of_order: u64,
    /// Refused non-finite or negative-energy packets.
    pub malformed: u64,
    /// Refused packets from a peer in another mode.
    pub mode_mismatch: u64,
    /// Packets flagged faulty by the peer.
    pub peer_faults: u64,
}

impl LinkStats {
    /// Count the outcome of one reception.
    pub fn record<T>(&mut self, outcome: &Result<T, PacketRejection>) {
        match outcome {
            Ok(_) => self.accepted += 1,
            Err(PacketRejection::Duplicate) => self.duplicates += 1,
            Err(PacketRejection::OutOfOrder) => self.out_of_order += 1,
            Err(PacketRejection::NonFinite | PacketRejection::NegativeEnergy) => {
                self.malformed += 1
            }
            Err(PacketRejection::ModeMismatch) => self.mode_mismatch += 1,
            Err(PacketRejection::PeerFault) => self.peer_faults += 1,
        }
    }
}

/// The checks every receiver makes before touching its PSPMs, in order:
/// mode, finiteness of `values` and `energy`, `energy ≥ 0`, freshness of
/// `seq` (checked, not yet accepted), and the fault flag (a faulty packet's
/// `seq` *is* accepted, so an older good packet cannot undo the fault).
pub(crate) fn screen(
    gate: &mut SequenceGate,
    mode: WmrMode,
    seq: u64,
    flags: PacketFlags,
    values: &[f64; 2],
    energy: f64,
) -> Result<(), PacketRejection> {
    if flags.mode() != Some(mode) {
        return Err(PacketRejection::ModeMismatch);
    }
    if !(values.iter().all(|v| v.is_finite()) && energy.is_finite()) {
        return Err(PacketRejection::NonFinite);
    }
    if energy < 0.0 {
        return Err(PacketRejection::NegativeEnergy);
    }
    gate.check(seq)?;
    if flags.fault() {
        gate.accept(seq)?;
        return Err(PacketRejection::PeerFault);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_carry_mode_and_fault() {
        for m in WmrMode::ALL {
            for fault in [false, true] {
                let f = PacketFlags::new(m, fault);
                assert_eq!(f.mode(), Some(m));
                assert_eq!(f.fault(), fault);
            }
        }
        assert_eq!(PacketFlags(0).mode(), None);
        let r = PacketFlags::new(WmrMode::KinematicRate, true).with_reengage(true);
        assert_eq!(
            (r.mode(), r.fault(), r.reengage()),
            (Some(WmrMode::KinematicRate), true, true)
        );
        assert!(!r.with_reengage(false).reengage());
    }

    #[test]
    fn screening_order() {
        let mode = WmrMode::DynamicRate;
        let ok = PacketFlags::new(mode, false);
        let mut g = SequenceGate::new();
        let other = PacketFlags::new(WmrMode::KinematicRate, false);
        assert_eq!(
            screen(&mut g, mode, 1, other, &[0.0; 2], 0.0),
            Err(PacketRejection::ModeMismatch)
        );
        assert_eq!(
            screen(&mut g, mode, 1, ok, &[f64::NAN, 0.0], 0.0),
            Err(PacketRejection::NonFinite)
        );
        assert_eq!(
            screen(&mut g, mode, 1, ok, &[0.0; 2], -1e-9),
            Err(PacketRejection::NegativeEnergy)
        );
        assert_eq!(screen(&mut g, mode, 1, ok, &[0.0; 2], 0.0), Ok(()));
        // Checked, not accepted: the caller accepts after using it.
        assert_eq!(g.last(), None);
        g.accept(1).unwrap();
        assert_eq!(
            screen(&mut g, mode, 1, ok, &[0.0; 2], 0.0),
            Err(PacketRejection::Duplicate)
        );
        let faulty = PacketFlags::new(mode, true);
        assert_eq!(
            screen(&mut g, mode, 3, faulty, &[0.0; 2], 0.0),
            Err(PacketRejection::PeerFault)
        );
        assert_eq!(
            screen(&mut g, mode, 2, ok, &[0.0; 2], 0.0),
            Err(PacketRejection::OutOfOrder)
        );
        let mut s = LinkStats::default();
        s.record::<()>(&Err(PacketRejection::PeerFault));
        s.record(&Ok(()));
        assert_eq!((s.peer_faults, s.accepted), (1, 1));
    }
}
