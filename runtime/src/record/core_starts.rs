//! The `cores` metadata record: which program made a recording's core
//! channels (`core/ROLE`) and how each core was built to start, so `teleop
//! replay` builds its fresh cores exactly as the run did. A simulated
//! run's cores start at time zero from the scenario's config; a `teleop
//! run`'s start at their loop's first tick on `CLOCK_MONOTONIC`, from the
//! run's config, and its slave may start held (a slave process started
//! into a running link awaits the operator's re-engage).

use std::collections::BTreeMap;

use teleop_roles::Nanos;

/// The metadata record's name.
pub const CORES_METADATA: &str = "cores";

/// The program that made the core channels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CoreSource {
    /// `teleop sim`: cores built from the scenario's config.
    Sim,
    /// `teleop run`: cores built from the run's config.
    Run,
}

impl CoreSource {
    const fn name(self) -> &'static str {
        match self {
            Self::Sim => "teleop sim",
            Self::Run => "teleop run",
        }
    }
}

/// How one core was built to start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CoreStart {
    /// The time it was built to start at.
    pub started: Nanos,
    /// It started held, awaiting re-engage.
    pub held_at_start: bool,
    /// Ticks whose frame its loop could not publish (replay needs every
    /// tick).
    pub frames_lost: u64,
}

/// The record: the source and each role's start.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CoreStarts {
    /// Who made the core channels.
    pub source: CoreSource,
    /// By [`Core::ROLE`](teleop_roles::Core::ROLE).
    pub roles: BTreeMap<String, CoreStart>,
}

impl CoreStarts {
    /// The record's entries: `source`, and `ROLE.started_ns`,
    /// `ROLE.held_at_start`, `ROLE.frames_lost` per role.
    pub fn to_metadata(&self) -> BTreeMap<String, String> {
        let mut m = BTreeMap::from([("source".to_owned(), self.source.name().to_owned())]);
        for (role, s) in &self.roles {
            m.insert(format!("{role}.started_ns"), s.started.0.to_string());
            m.insert(format!("{role}.held_at_start"), s.held_at_start.to_string());
            m.insert(format!("{role}.frames_lost"), s.frames_lost.to_string());
        }
        m
    }

    /// The record read back; an entry that does not parse is named.
    pub fn from_metadata(m: &BTreeMap<String, String>) -> Result<Self, String> {
        let source = match m.get("source").map(String::as_str) {
            Some("teleop sim") => CoreSource::Sim,
            Some("teleop run") => CoreSource::Run,
            other => return Err(format!("`cores.source`: {other:?} is not a known source")),
        };
        let mut roles = BTreeMap::new();
        for (key, v) in m {
            let Some(role) = key.strip_suffix(".started_ns") else {
                continue;
            };
            let get = |field: &str| {
                let k = format!("{role}.{field}");
                m.get(&k)
                    .ok_or_else(|| format!("`cores.{k}`: missing"))
                    .map(|s| (k, s))
            };
            let bad = |k: &str, s: &str| format!("`cores.{k}`: `{s}` does not parse");
            let started = v.parse().map_err(|_| bad(key, v))?;
            let (k, held) = get("held_at_start")?;
            let held_at_start = held.parse().map_err(|_| bad(&k, held))?;
            let (k, lost) = get("frames_lost")?;
            let frames_lost = lost.parse().map_err(|_| bad(&k, lost))?;
            roles.insert(
                role.to_owned(),
                CoreStart {
                    started: Nanos(started),
                    held_at_start,
                    frames_lost,
                },
            );
        }
        Ok(Self { source, roles })
    }

    /// The start of `role`, or why there is none.
    pub fn of(&self, role: &str) -> Result<CoreStart, String> {
        self.roles
            .get(role)
            .copied()
            .ok_or_else(|| format!("the `cores` record has no `{role}.started_ns`"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_record_reads_back_and_names_a_bad_entry() {
        let s = CoreStarts {
            source: CoreSource::Run,
            roles: BTreeMap::from([(
                "wmr_slave".to_owned(),
                CoreStart {
                    started: Nanos(123_456_789_012),
                    held_at_start: true,
                    frames_lost: 0,
                },
            )]),
        };
        let mut m = s.to_metadata();
        assert_eq!(CoreStarts::from_metadata(&m), Ok(s));
        m.insert("wmr_slave.held_at_start".into(), "yes".into());
        let e = CoreStarts::from_metadata(&m).unwrap_err();
        assert!(
            e.contains("wmr_slave.held_at_start") && e.contains("yes"),
            "{e}"
        );
        m.remove("wmr_slave.held_at_start");
        let e = CoreStarts::from_metadata(&m).unwrap_err();
        assert!(e.contains("missing"), "{e}");
    }
}
