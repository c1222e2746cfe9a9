//! Counting rejected packets by [`Reason`], for a link's diagnostics.
//!
//! [`RejectCounts`] is a plain array of `u64`: counting is one add, never
//! allocates, and so may run in a real-time loop.

use super::error::WireError;

/// Why a packet was rejected, without the values: one per [`WireError`]
/// variant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Reason {
    /// [`WireError::Truncated`].
    Truncated,
    /// [`WireError::TooLong`].
    TooLong,
    /// [`WireError::BadMagic`].
    BadMagic,
    /// [`WireError::WrongVersion`].
    WrongVersion,
    /// [`WireError::BadChecksum`].
    BadChecksum,
    /// [`WireError::UnknownDirection`].
    UnknownDirection,
    /// [`WireError::UnknownSampleKind`].
    UnknownSampleKind,
    /// [`WireError::ReservedNonZero`].
    ReservedNonZero,
    /// [`WireError::ZeroSession`].
    ZeroSession,
    /// [`WireError::NonFinite`].
    NonFinite,
    /// [`WireError::NegativeEnergy`].
    NegativeEnergy,
    /// [`WireError::InvalidEcho`].
    InvalidEcho,
    /// [`WireError::UnknownFlags`].
    UnknownFlags,
    /// [`WireError::WrongDirection`].
    WrongDirection,
    /// [`WireError::WrongSampleKind`].
    WrongSampleKind,
}

impl Reason {
    /// How many reasons there are.
    pub const COUNT: usize = 15;

    /// Every reason, in the order of the enum: the length reasons first
    /// (decode judges magic and version before the length), then check
    /// order.
    pub const ALL: [Reason; Reason::COUNT] = [
        Reason::Truncated,
        Reason::TooLong,
        Reason::BadMagic,
        Reason::WrongVersion,
        Reason::BadChecksum,
        Reason::UnknownDirection,
        Reason::UnknownSampleKind,
        Reason::ReservedNonZero,
        Reason::ZeroSession,
        Reason::NonFinite,
        Reason::NegativeEnergy,
        Reason::InvalidEcho,
        Reason::UnknownFlags,
        Reason::WrongDirection,
        Reason::WrongSampleKind,
    ];

    /// A stable snake_case name for reports and logs.
    pub const fn name(self) -> &'static str {
        match self {
            Reason::Truncated => "truncated",
            Reason::TooLong => "too_long",
            Reason::BadMagic => "bad_magic",
            Reason::WrongVersion => "wrong_version",
            Reason::BadChecksum => "bad_checksum",
            Reason::UnknownDirection => "unknown_direction",
            Reason::UnknownSampleKind => "unknown_sample_kind",
            Reason::ReservedNonZero => "reserved_non_zero",
            Reason::ZeroSession => "zero_session",
            Reason::NonFinite => "non_finite",
            Reason::NegativeEnergy => "negative_energy",
            Reason::InvalidEcho => "invalid_echo",
            Reason::UnknownFlags => "unknown_flags",
            Reason::WrongDirection => "wrong_direction",
            Reason::WrongSampleKind => "wrong_sample_kind",
        }
    }

    /// Position of this reason in [`Reason::ALL`].
    const fn index(self) -> usize {
        self as usize
    }
}

/// One counter per [`Reason`]; counters saturate at `u64::MAX`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RejectCounts {
    counts: [u64; Reason::COUNT],
}

impl RejectCounts {
    /// All counters at zero.
    pub const fn new() -> Self {
        Self {
            counts: [0; Reason::COUNT],
        }
    }

    /// Counts one rejection under `error`'s reason.
    pub fn count(&mut self, error: &WireError) {
        self.count_reason(error.reason());
    }

    /// Counts one rejection under `reason`.
    pub fn count_reason(&mut self, reason: Reason) {
        let c = &mut self.counts[reason.index()];
        *c = c.saturating_add(1);
    }

    /// Rejections counted under `reason`.
    pub const fn get(&self, reason: Reason) -> u64 {
        self.counts[reason.index()]
    }

    /// Rejections counted under all reasons (saturating).
    pub fn total(&self) -> u64 {
        self.counts.iter().fold(0u64, |a, &c| a.saturating_add(c))
    }

    /// `(name, count)` for every reason, in [`Reason::ALL`] order, zeros
    /// included.
    pub fn iter(&self) -> impl Iterator<Item = (&'static str, u64)> + '_ {
        Reason::ALL.iter().map(|&r| (r.name(), self.get(r)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::Field;

    #[test]
    fn all_is_in_enum_order() {
        for (i, r) in Reason::ALL.iter().enumerate() {
            assert_eq!(r.index(), i, "{r:?}");
        }
    }

    #[test]
    fn names_are_distinct() {
        let mut names: Vec<&str> = Reason::ALL.iter().map(|r| r.name()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), Reason::COUNT);
    }

    #[test]
    fn counts_by_reason() {
        let mut c = RejectCounts::default();
        assert_eq!(c.total(), 0);
        c.count(&WireError::BadChecksum {
            expected: 1,
            found: 2,
        });
        c.count(&WireError::BadChecksum {
            expected: 3,
            found: 4,
        });
        c.count(&WireError::NonFinite {
            field: Field::Sample(0),
        });
        assert_eq!(c.get(Reason::BadChecksum), 2);
        assert_eq!(c.get(Reason::NonFinite), 1);
        assert_eq!(c.get(Reason::Truncated), 0);
        assert_eq!(c.total(), 3);
        let listed: Vec<(&str, u64)> = c.iter().filter(|&(_, n)| n > 0).collect();
        assert_eq!(listed, vec![("bad_checksum", 2), ("non_finite", 1)]);
        assert_eq!(c.iter().count(), Reason::COUNT);
    }

    #[test]
    fn saturates() {
        let mut c = RejectCounts::new();
        c.counts[Reason::TooLong.index()] = u64::MAX;
        c.count_reason(Reason::TooLong);
        assert_eq!(c.get(Reason::TooLong), u64::MAX);
        c.count_reason(Reason::BadMagic);
        assert_eq!(c.total(), u64::MAX);
    }
}
