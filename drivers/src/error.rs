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
