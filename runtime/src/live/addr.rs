//! Where the live view listens: loopback by default, so only this host
//! sees the run; another address only when asked for by name
//! (`--live-addr`).

use std::net::{IpAddr, Ipv4Addr, SocketAddr};

/// `127.0.0.1:8765`, Foxglove's usual WebSocket port on loopback.
pub const DEFAULT_ADDR: SocketAddr = SocketAddr::new(IpAddr::V4(Ipv4Addr::LOCALHOST), 8765);

/// `addr` is reachable from this host only (a loopback address).
pub fn is_local(addr: SocketAddr) -> bool {
    addr.ip().is_loopback()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_loopback_is_local() {
        assert!(is_local(DEFAULT_ADDR));
        assert!(is_local("[::1]:9000".parse().unwrap()));
        assert!(!is_local("0.0.0.0:8765".parse().unwrap()));
        assert!(!is_local("192.168.1.10:8765".parse().unwrap()));
    }
}
