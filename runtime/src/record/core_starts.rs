//! The `cores` metadata record: which program made a recording's core
//! channels (`core/ROLE`) and how each core was built to start, so `teleop
//! replay` builds its fresh cores exactly as the run did. A simulated
//! run's cores start at time zero from the scenario's config; a `teleop
//! run`'s start at their loop's first tick on `CLOCK_MONOTONIC`, from the
//! run's config, a slave may start held (a slave process started into a
//! running link awaits the operator's re-engage) and the haptic master's
//! force limit is the smaller of the law's and its device's. Every core
//! frame of `teleop run` carries its core's start ([`CoreStart::of_frame`]),
//! so the recorder of any process writes the record.

use std::collections::BTreeMap;

use teleop_roles::Nanos;
use teleop_topics::CoreFrame;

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
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CoreStart {
    /// The time it was built to start at.
    pub started: Nanos,
    /// It started held, awaiting re-engage.
    pub held_at_start: bool,
    /// The force limit it was built with \[N\] (the haptic master's).
    pub force_limit: Option<f64>,
    /// Ticks whose frame the recording lacks (replay needs every tick):
    /// frames its loop could not publish, and, where the recorder keeps
    /// the frames without their sequence numbers, ones it missed.
    pub frames_missing: u64,
}

impl CoreStart {
    /// The start a core frame carries.
    pub fn of_frame(f: &CoreFrame) -> Self {
        Self {
            started: Nanos(f.started_ns),
            held_at_start: f.held_at_start != 0,
            force_limit: (!f.force_limit.is_nan()).then_some(f.force_limit),
            frames_missing: f.frames_lost,
        }
    }

    /// Set in `f` (every frame a loop publishes carries it).
    pub fn stamp(&self, f: &mut CoreFrame) {
        f.started_ns = self.started.0;
        f.held_at_start = u32::from(self.held_at_start);
        f.force_limit = self.force_limit.unwrap_or(f64::NAN);
        f.frames_lost = self.frames_missing;
    }
}

/// The record: the source and each role's start.
#[derive(Debug, Clone, PartialEq)]
pub struct CoreStarts {
    /// Who made the core channels.
    pub source: CoreSource,
    /// By [`Core::ROLE`](teleop_roles::Core::ROLE).
    pub roles: BTreeMap<String, CoreStart>,
}

impl CoreStarts {
    /// The record's entries: `source`, and `ROLE.started_ns`,
    /// `ROLE.held_at_start`, `ROLE.frames_missing` per role, and
    /// `ROLE.force_limit` for a core that has one (the float's shortest
    /// round-trip form).
    pub fn to_metadata(&self) -> BTreeMap<String, String> {
        let mut m = BTreeMap::from([("source".to_owned(), self.source.name().to_owned())]);
        for (role, s) in &self.roles {
            m.insert(format!("{role}.started_ns"), s.started.0.to_string());
            m.insert(format!("{role}.held_at_start"), s.held_at_start.to_string());
            m.insert(
                format!("{role}.frames_missing"),
                s.frames_missing.to_string(),
            );
            if let Some(f) = s.force_limit {
                m.insert(format!("{role}.force_limit"), f.to_string());
            }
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
            let (k, lost) = get("frames_missing")?;
            let frames_missing = lost.parse().map_err(|_| bad(&k, lost))?;
            // A force limit is a positive finite force: "NaN", "inf" or
            // "-1" parse as floats and would rebuild a core no loop ran.
            let force_limit = match get("force_limit") {
                Ok((k, f)) => Some(
                    f.parse::<f64>()
                        .ok()
                        .filter(|x| x.is_finite() && *x > 0.0)
                        .ok_or_else(|| {
                            format!("`cores.{k}`: `{f}` is not a positive finite force")
                        })?,
                ),
                Err(_) => None,
            };
            roles.insert(
                role.to_owned(),
                CoreStart {
                    started: Nanos(started),
                    held_at_start,
                    force_limit,
                    frames_missing,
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
    fn a_frame_carries_its_start() {
        let s = CoreStart {
            started: Nanos(5),
            held_at_start: true,
            force_limit: Some(3.5),
            frames_missing: 2,
        };
        let mut f = CoreFrame::default();
        assert_eq!(CoreStart::of_frame(&f).force_limit, None);
        s.stamp(&mut f);
        assert_eq!(CoreStart::of_frame(&f), s);
    }

    #[test]
    fn the_record_reads_back_and_names_a_bad_entry() {
        let s = CoreStarts {
            source: CoreSource::Run,
            roles: BTreeMap::from([
                (
                    "wmr_slave".to_owned(),
                    CoreStart {
                        started: Nanos(123_456_789_012),
                        held_at_start: true,
                        force_limit: None,
                        frames_missing: 0,
                    },
                ),
                (
                    "haptic_master".to_owned(),
                    CoreStart {
                        force_limit: Some(0.1 + 0.2),
                        ..Default::default()
                    },
                ),
            ]),
        };
        let mut m = s.to_metadata();
        assert_eq!(CoreStarts::from_metadata(&m), Ok(s));
        m.insert("wmr_slave.held_at_start".into(), "yes".into());
        let e = CoreStarts::from_metadata(&m).unwrap_err();
        assert!(
            e.contains("wmr_slave.held_at_start") && e.contains("yes"),
            "{e}"
        );
        m.insert("wmr_slave.held_at_start".into(), "true".into());
        for f in ["NaN", "inf", "-1", "0"] {
            m.insert("haptic_master.force_limit".into(), f.into());
            let e = CoreStarts::from_metadata(&m).unwrap_err();
            assert!(
                e.contains("haptic_master.force_limit") && e.contains(f),
                "{e}"
            );
        }
        m.insert("haptic_master.force_limit".into(), "3.5".into());
        assert!(CoreStarts::from_metadata(&m).is_ok());
        m.remove("wmr_slave.held_at_start");
        let e = CoreStarts::from_metadata(&m).unwrap_err();
        assert!(e.contains("missing"), "{e}");
    }
}
