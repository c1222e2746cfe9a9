//! Why the live view could not start: small and `Copy`, naming the
//! address.

use std::net::SocketAddr;

/// What went wrong.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LiveFailure {
    /// Another process (an earlier `teleop run --live`, a Foxglove
    /// bridge) listens on the port.
    InUse,
    /// The address cannot be bound here: not an address of this host, or
    /// a privileged port (the OS's reason).
    Refused(std::io::ErrorKind),
    /// The server's I/O thread could not be started.
    Runtime(std::io::ErrorKind),
    /// This `teleop` was built without the `live` feature.
    NotBuilt,
}

/// The live view on `addr` could not start.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LiveError {
    /// The address asked for.
    pub addr: SocketAddr,
    /// Why.
    pub failure: LiveFailure,
}

impl LiveError {
    /// The error for a failed bind of `addr` with OS error `kind`.
    pub fn bind(addr: SocketAddr, kind: std::io::ErrorKind) -> Self {
        let failure = match kind {
            std::io::ErrorKind::AddrInUse => LiveFailure::InUse,
            k => LiveFailure::Refused(k),
        };
        Self { addr, failure }
    }
}

impl core::fmt::Display for LiveError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let a = self.addr;
        match self.failure {
            LiveFailure::InUse => write!(
                f,
                "live view: {a} is in use (another `teleop run --live`?); pick another with --live-addr"
            ),
            LiveFailure::Refused(k) => write!(f, "live view: cannot listen on {a}: {k}"),
            LiveFailure::Runtime(k) => {
                write!(f, "live view on {a}: cannot start its I/O thread: {k}")
            }
            LiveFailure::NotBuilt => write!(
                f,
                "live view on {a}: this teleop was built without the `live` feature"
            ),
        }
    }
}

impl std::error::Error for LiveError {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_the_address() {
        let addr: SocketAddr = "127.0.0.1:8765".parse().unwrap();
        let e = LiveError::bind(addr, std::io::ErrorKind::AddrInUse);
        assert_eq!(e.failure, LiveFailure::InUse);
        assert!(e.to_string().contains("127.0.0.1:8765 is in use"), "{e}");
        let e = LiveError::bind(addr, std::io::ErrorKind::PermissionDenied);
        assert!(matches!(e.failure, LiveFailure::Refused(_)));
        assert!(e.to_string().contains("127.0.0.1:8765"), "{e}");
    }
}
