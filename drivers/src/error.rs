//! The shared error vocabulary (embedded-hal style).

use core::fmt;

/// What went wrong, in terms generic code can react to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ErrorKind {
    /// The device is absent, unplugged or its link closed.
    Disconnected,
    /// The device stayed silent for longer than its timeout.
    Timeout,
    /// Bytes or values arrived that do not follow the protocol.
    Malformed,
    /// A reading or command is finite but outside the device's range
    /// (or a timestamp went backwards).
    OutOfRange,
    /// The device was commanded (or a transition was asked) in a
    /// lifecycle state that does not allow it.
    NotActive,
    /// An operating-system I/O error.
    Io,
    /// Anything else.
    Other,
}

impl fmt::Display for ErrorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Disconnected => "device disconnected",
            Self::Timeout => "device silent (timeout)",
            Self::Malformed => "malformed data",
            Self::OutOfRange => "value out of range",
            Self::NotActive => "device not active",
            Self::Io => "I/O error",
            Self::Other => "other error",
        })
    }
}

impl ErrorKind {
    /// Every kind, in declaration order.
    pub const ALL: [ErrorKind; 7] = [
        Self::Disconnected,
        Self::Timeout,
        Self::Malformed,
        Self::OutOfRange,
        Self::NotActive,
        Self::Io,
        Self::Other,
    ];

    /// Its name as a report's key (`out_of_range`).
    pub fn key(self) -> &'static str {
        match self {
            Self::Disconnected => "disconnected",
            Self::Timeout => "timeout",
            Self::Malformed => "malformed",
            Self::OutOfRange => "out_of_range",
            Self::NotActive => "not_active",
            Self::Io => "io",
            Self::Other => "other",
        }
    }
}

/// How many errors of each [`ErrorKind`] a loop saw from one device
/// operation (a loop's summary says why its readings failed, not only
/// how often). `Copy`, allocation-free.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ErrorCounts([u64; 7]);

impl ErrorCounts {
    /// Count `e`.
    pub fn add(&mut self, e: &impl Error) {
        self.0[e.kind() as usize] += 1;
    }

    /// The count of `kind`.
    pub fn get(&self, kind: ErrorKind) -> u64 {
        self.0[kind as usize]
    }

    /// Every kind with its count (zeros included).
    pub fn iter(&self) -> impl Iterator<Item = (ErrorKind, u64)> + '_ {
        ErrorKind::ALL.into_iter().map(|k| (k, self.get(k)))
    }
}

/// A device error: anything that can say which [`ErrorKind`] it is.
pub trait Error: fmt::Debug {
    /// The generic kind of this error.
    fn kind(&self) -> ErrorKind;
}

impl Error for ErrorKind {
    fn kind(&self) -> ErrorKind {
        *self
    }
}

/// A device's error type.
pub trait ErrorType {
    /// The error every operation of the device returns.
    type Error: Error;
}

impl<T: ErrorType + ?Sized> ErrorType for &mut T {
    type Error = T::Error;
}

/// `From<TransitionError>` and `From<Invalid>` for a driver error enum with
/// the variants `Transition(TransitionError)` and `Invalid(Invalid)`, which
/// every driver has (a refused lifecycle step, a reading that failed
/// validation). Unused in the traits-only build (no backend feature).
#[allow(unused_macros)]
macro_rules! lifecycle_and_validation_errors {
    ($error:ty) => {
        impl From<$crate::lifecycle::TransitionError> for $error {
            fn from(e: $crate::lifecycle::TransitionError) -> Self {
                Self::Transition(e)
            }
        }

        impl From<$crate::validate::Invalid> for $error {
            fn from(e: $crate::validate::Invalid) -> Self {
                Self::Invalid(e)
            }
        }
    };
}
#[allow(unused_imports)]
pub(crate) use lifecycle_and_validation_errors;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_each_kind_apart() {
        let mut c = ErrorCounts::default();
        c.add(&ErrorKind::Timeout);
        c.add(&ErrorKind::Timeout);
        c.add(&ErrorKind::Other);
        assert_eq!(c.get(ErrorKind::Timeout), 2);
        assert_eq!(c.get(ErrorKind::Other), 1);
        assert_eq!(c.get(ErrorKind::Disconnected), 0);
        assert_eq!(c.iter().map(|(_, n)| n).sum::<u64>(), 3);
        for (i, k) in ErrorKind::ALL.into_iter().enumerate() {
            assert_eq!(k as usize, i, "{k:?} out of order");
        }
    }
}
