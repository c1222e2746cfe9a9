//! `[transport]`: how the PSPM packets travel between master and slave
//! (documented in `config/rt.toml`). The network *model* the emulator
//! runs is the scenario's `[link.*]`.

use serde::Deserialize;

use super::ConfigError;

/// Which transport carries the link.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum TransportKind {
    /// The scenario's `[link]` channel model on this host, in the relay
    /// thread of each receiving process.
    Emulated,
    /// A Zenoh session to the other host (cargo feature `zenoh`).
    Zenoh,
}

impl TransportKind {
    /// Its name in the config and on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Emulated => "emulated",
            Self::Zenoh => "zenoh",
        }
    }
}

/// `[transport.zenoh]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ZenohSection {
    /// `peer` (default: the two sides connect directly) or `client`
    /// (both connect to a Zenoh router).
    pub mode: String,
    /// Endpoints to connect to, e.g. `tls/192.0.2.10:7447`.
    pub connect: Vec<String>,
    /// Endpoints to listen on, e.g. `tls/0.0.0.0:7447`.
    pub listen: Vec<String>,
    /// First chunk of every key expression.
    pub key_prefix: String,
    /// This link's robot: keys are `<key_prefix>/<robot>/master_to_slave`
    /// and `.../slave_to_master`, so robots and operators share one Zenoh
    /// network without meeting.
    pub robot: String,
    /// PEM file of the certificate authority both sides trust.
    pub ca: String,
    /// PEM file of this side's certificate (signed by `ca`).
    pub cert: String,
    /// PEM file of this side's private key.
    pub key: String,
    /// Allow `tcp/` endpoints: no authentication, no encryption. For a
    /// closed lab network only; refused unless set.
    pub allow_plain_tcp: bool,
    /// How long a side waits at start-up for the other to connect before
    /// the run fails \[s\]: the loops start with the link in place.
    pub peer_timeout_s: f64,
}

/// `[transport]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransportSection {
    /// The transport.
    pub kind: TransportKind,
    /// Relay period \[µs\]: how often the relay thread moves packets.
    pub relay_period_us: u64,
    /// The Zenoh session.
    pub zenoh: ZenohSection,
}

impl TransportSection {
    /// Every value checked, with its key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let err = |k: &str, m: String| Err(ConfigError(format!("`transport.{k}`: {m}")));
        if !(100..=100_000).contains(&self.relay_period_us) {
            return err(
                "relay_period_us",
                format!("{} must be within 100..=100000", self.relay_period_us),
            );
        }
        let z = &self.zenoh;
        if !(z.peer_timeout_s.is_finite() && (0.1..=3600.0).contains(&z.peer_timeout_s)) {
            return err(
                "zenoh.peer_timeout_s",
                format!("{} must be within [0.1, 3600] s", z.peer_timeout_s),
            );
        }
        if !["peer", "client"].contains(&z.mode.as_str()) {
            return err(
                "zenoh.mode",
                format!("{:?} must be \"peer\" or \"client\"", z.mode),
            );
        }
        for (k, v) in [
            ("zenoh.key_prefix", &z.key_prefix),
            ("zenoh.robot", &z.robot),
        ] {
            if v.is_empty()
                || !v
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
            {
                return err(
                    k,
                    format!("{v:?} must be non-empty ASCII letters, digits, - _ . (one key chunk)"),
                );
            }
        }
        for (k, list) in [("zenoh.connect", &z.connect), ("zenoh.listen", &z.listen)] {
            for e in list {
                let Some((proto, addr)) = e.split_once('/') else {
                    return err(k, format!("{e:?} is not an endpoint like tls/host:port"));
                };
                if addr
                    .rsplit_once(':')
                    .is_none_or(|(_, p)| p.parse::<u16>().is_err())
                {
                    return err(k, format!("{e:?}: the address must be host:port"));
                }
                match proto {
                    "tls" => {}
                    "tcp" if z.allow_plain_tcp => {}
                    "tcp" => {
                        return err(
                            k,
                            format!(
                                "{e:?}: plain TCP is neither authenticated nor encrypted; use tls/ (or set transport.zenoh.allow_plain_tcp = true on a closed network)"
                            ),
                        );
                    }
                    _ => return err(k, format!("{e:?}: only tls/ (and tcp/) are built")),
                }
            }
        }
        Ok(())
    }

    /// The Zenoh checks that only apply when this process opens a session:
    /// an endpoint to reach, and for TLS the three PEM files readable.
    pub fn validate_zenoh_session(&self) -> Result<(), ConfigError> {
        let z = &self.zenoh;
        if z.connect.is_empty() && z.listen.is_empty() {
            return Err(ConfigError(
                "`transport.zenoh`: neither `connect` nor `listen` is set (give --connect or --listen)".into(),
            ));
        }
        let tls = z
            .connect
            .iter()
            .chain(&z.listen)
            .any(|e| e.starts_with("tls/"));
        if tls {
            for (k, path) in [("ca", &z.ca), ("cert", &z.cert), ("key", &z.key)] {
                if path.is_empty() {
                    return Err(ConfigError(format!(
                        "`transport.zenoh.{k}`: a tls/ endpoint needs mutual TLS: give the PEM file"
                    )));
                }
                if let Err(e) = std::fs::metadata(path) {
                    return Err(ConfigError(format!(
                        "`transport.zenoh.{k}`: cannot read {path}: {e}"
                    )));
                }
            }
        }
        Ok(())
    }
}
