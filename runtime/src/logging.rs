//! The process's log: `tracing` events of teleop, Zenoh and iceoryx2
//! (its `tracing` logger) as lines on stderr. Never from a loop's hot
//! path: loops count what happened, and the CLI, the recorder and the
//! link relay say it, on their normal-priority threads.
//!
//! Levels: `--log` if given, else `RUST_LOG`, else [`DEFAULT_FILTER`],
//! in `tracing_subscriber::EnvFilter` syntax (`debug`,
//! `info,zenoh=debug`). Under systemd (`JOURNAL_STREAM` set: stderr goes
//! to the journal) a line carries no timestamp and no colour, since
//! journald stamps and stores each line itself; on a terminal it carries
//! both.

use tracing_subscriber::EnvFilter;

/// teleop's own events from `info` up; the libraries' warnings and
/// errors only (Zenoh says a line per session event at `info`).
pub const DEFAULT_FILTER: &str = "info,zenoh=warn,iceoryx2=warn";

/// A `--log` filter that does not parse.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FilterError(pub String);

impl core::fmt::Display for FilterError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "--log: {}", self.0)
    }
}

impl std::error::Error for FilterError {}

/// The filter `--log` (`cli`), `RUST_LOG` (`env`) or the default says.
pub fn filter(cli: Option<&str>, env: Option<&str>) -> Result<EnvFilter, FilterError> {
    match (cli, env) {
        (Some(f), _) => EnvFilter::try_new(f).map_err(|e| FilterError(format!("`{f}`: {e}"))),
        // A bad RUST_LOG is not the command line's fault: the default.
        (None, Some(f)) => {
            Ok(EnvFilter::try_new(f).unwrap_or_else(|_| EnvFilter::new(DEFAULT_FILTER)))
        }
        (None, None) => Ok(EnvFilter::new(DEFAULT_FILTER)),
    }
}

/// Install the process's subscriber (once; a second call keeps the
/// first) with the filter of `--log` `cli`.
pub fn init(cli: Option<&str>) -> Result<(), FilterError> {
    let env = std::env::var("RUST_LOG").ok();
    let filter = filter(cli, env.as_deref())?;
    let journal = std::env::var_os("JOURNAL_STREAM").is_some();
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_target(false);
    let _ = if journal {
        builder.without_time().with_ansi(false).try_init()
    } else {
        builder
            .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
            .try_init()
    };
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_command_line_wins_and_a_bad_filter_is_named() {
        assert_eq!(
            filter(Some("debug"), Some("error")).unwrap().to_string(),
            "debug"
        );
        assert_eq!(filter(None, Some("warn")).unwrap().to_string(), "warn");
        assert_eq!(
            filter(None, Some("=[")).unwrap().to_string(),
            EnvFilter::new(DEFAULT_FILTER).to_string()
        );
        let e = filter(Some("info,zenoh=loud"), None).unwrap_err();
        assert!(e.to_string().contains("zenoh=loud"), "{e}");
    }
}
