//! The one TOML file of a run: the real-time part ([`RtPart`]: `[rt]`,
//! `[threads.*]`, `[backends]`, documented in `config/rt.toml`) and the
//! scenario's sections (the simulator's UAV teleoperation config, so a
//! scenario file runs unchanged in sim and in rt).
//!
//! A user's file is merged over the documented defaults; every unknown or
//! invalid key is an error that names its full path.

mod faults;
mod transport;
mod wmr;

use serde::Deserialize;
use teleop_drivers::select::{
    BaseBackend, HapticBackend, MocapBackend, OpenBackendError, SonarBackend, UavBackend,
};
use teleop_sim::scenario::ScenarioError;
use teleop_sim::scenario::config::{invalid, merge};
use teleop_sim::scenario::uav::teleop::{self, Config as Scenario};

pub use faults::{FaultsSection, LateWrite, Stall};
pub use transport::{TransportKind, TransportSection, ZenohSection};
pub use wmr::{AnyRunConfig, DEFAULT_SCENARIO, WmrRunConfig, default_text_of, scenario_named};

/// The documented real-time defaults.
pub const RT_DEFAULT: &str = include_str!("rt.toml");

/// The top-level keys the real-time part owns; every other key belongs to
/// the scenario.
const RT_KEYS: [&str; 5] = ["rt", "threads", "backends", "transport", "faults"];

/// A configuration error: the key's path and the reason.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConfigError(pub String);

impl core::fmt::Display for ConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "config: {}", self.0)
    }
}

impl std::error::Error for ConfigError {}

impl From<ScenarioError> for ConfigError {
    fn from(e: ScenarioError) -> Self {
        Self(e.to_string())
    }
}

/// `[rt]`: process-wide settings.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RtSection {
    /// iceoryx2 service prefix of the run.
    pub namespace: String,
    /// Seed of the plant's noise, the random operator and the link model.
    pub seed: u64,
    /// `mlockall` at start-up.
    pub lock_memory: bool,
    /// Stack bytes pre-touched per real-time thread, in KiB.
    pub prefault_stack_kib: usize,
    /// A refused real-time setting stops the run.
    pub strict: bool,
    /// Record trace, figures and summary.
    pub record: bool,
    /// Slack of the (4.39) storage check in rt \[J\] (and of the WMR's
    /// port and storage checks).
    pub storage_tolerance: f64,
    /// The scenario this run runs (any of `teleop sim --list`).
    pub scenario: String,
}

/// `[threads.<loop>]`: one real-time thread.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThreadSpec {
    /// Thread name.
    pub name: String,
    /// `SCHED_FIFO` priority 1..=99; absent: the normal scheduler.
    pub priority: Option<u8>,
    /// CPU to pin to; absent: any.
    pub cpu: Option<usize>,
    /// Busy-wait this long before each deadline \[µs\].
    #[serde(default)]
    pub spin_tail_us: u64,
}

/// `[threads]`: the loops of a UAV teleoperation (plant, master,
/// virtual_point, flight) or of a WMR one (plant, master, slave).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Threads {
    /// Plant (hardware in the loop), at the master period.
    pub plant: ThreadSpec,
    /// Haptic servo.
    pub master: ThreadSpec,
    /// The WMR slave (500 Hz).
    pub slave: ThreadSpec,
    /// Virtual environment.
    pub virtual_point: ThreadSpec,
    /// Backstepping and UAV command.
    pub flight: ThreadSpec,
}

/// `[backends]`: which driver each device uses.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Backends {
    /// The haptic device.
    pub haptic: HapticBackend,
    /// The vehicle.
    pub uav: UavBackend,
    /// The motion-capture system.
    pub mocap: MocapBackend,
    /// The wheeled robot: the plant's (`sim`, over `wmr/odometry` and
    /// `wmr/cmd`) or a Pioneer 3-DX on a serial port (`pioneer`).
    pub base: BaseBackend,
    /// The WMR's sonar ring: the plant's (`sim`, over `wmr/sonar`) or the
    /// Pioneer base's own (`pioneer`).
    pub sonar: SonarBackend,
}

/// The real-time part of a run's config.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RtPart {
    /// Process-wide settings.
    pub rt: RtSection,
    /// The loops' threads.
    pub threads: Threads,
    /// The devices' drivers.
    pub backends: Backends,
    /// How the link's packets travel.
    pub transport: TransportSection,
    /// Fault injection (tests, drills).
    pub faults: FaultsSection,
}

/// A whole run's configuration.
#[derive(Debug, Clone)]
pub struct RunConfig {
    /// The real-time part.
    pub rt: RtPart,
    /// The scenario (gains, plants, link, checks).
    pub scenario: Scenario,
    /// The merged TOML, as the run used it (kept in the report).
    pub merged: String,
}

/// The documented default of a whole run, as `teleop config --default`
/// prints it.
pub fn default_text() -> String {
    // The scenario first: its top-level `start` key must come before any
    // table header.
    format!(
        "{}\n# ---- the real-time part ----\n\n{RT_DEFAULT}",
        teleop::TELEOP
    )
}

fn parse(text: &str, what: &str) -> Result<toml::Table, ConfigError> {
    toml::from_str(text).map_err(|e| ConfigError(format!("{what}: {e}")))
}

/// The rt defaults, the scenario's default and `user` merged (in that
/// order), split into the rt part and the scenario's table.
fn split(scenario: &str, user: Option<&str>) -> Result<(RtPart, toml::Table, String), ConfigError> {
    let mut table = parse(RT_DEFAULT, "built-in rt default")?;
    merge(&mut table, parse(scenario, "built-in scenario default")?);
    if let Some(u) = user {
        merge(&mut table, parse(u, "your file")?);
    }
    let merged = toml::to_string(&table).map_err(|e| ConfigError(e.to_string()))?;
    let mut rt_table = toml::Table::new();
    for k in RT_KEYS {
        if let Some(v) = table.remove(k) {
            rt_table.insert(k.to_owned(), v);
        }
    }
    let rt: RtPart = typed(rt_table)?;
    Ok((rt, table, merged))
}

fn typed<T: serde::de::DeserializeOwned>(table: toml::Table) -> Result<T, ConfigError> {
    serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
        let path = e.path().to_string();
        ConfigError(format!("`{path}`: {}", e.into_inner().message().trim()))
    })
}

impl RunConfig {
    /// The defaults with `user` (a whole or partial TOML file) merged over
    /// them, checked.
    pub fn load(user: Option<&str>) -> Result<Self, ConfigError> {
        Self::load_scenario(teleop::TELEOP, user)
    }

    /// The UAV scenario whose documented default is `scenario`, with the
    /// rt defaults and `user` merged over it, checked.
    pub fn load_scenario(scenario: &str, user: Option<&str>) -> Result<Self, ConfigError> {
        let (rt, table, merged) = split(scenario, user)?;
        let mut scenario: Scenario = typed(table)?;
        scenario.run.validate()?;
        scenario.checks.storage_tolerance = rt.rt.storage_tolerance;
        let cfg = Self {
            rt,
            scenario,
            merged,
        };
        cfg.validate()?;
        Ok(cfg)
    }

    /// Every value checked before a thread starts, with its key's path.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let s = &self.scenario;
        self.rt.validate()?;
        self.rt.faults.of_loops(&faults::UAV_LOOPS, "UAV")?;
        for (key, p) in [
            ("loops.master", s.loops.master),
            ("loops.virtual_point", s.loops.virtual_point),
            ("loops.backstepping", s.loops.backstepping),
        ] {
            period(key, p)?;
        }
        let v = |section: &str, r: Result<(), teleop_control::ParamError>| {
            r.map_err(|e| ConfigError::from(invalid(section, e)))
        };
        v("master", s.master.validate())?;
        v("phantom", s.phantom.validate())?;
        v("watchdog", s.watchdog.validate())?;
        v("virtual_point", s.virtual_point.validate())?;
        v("quadrotor", s.quadrotor.validate())?;
        v("wind", s.wind.validate())?;
        v("mocap", s.mocap.validate())?;
        v("estimator", s.estimator.validate())?;
        v("backstepping", s.backstepping.validate())?;
        v("link.master_to_slave", s.link.master_to_slave.validate())?;
        v("link.slave_to_master", s.link.slave_to_master.validate())?;
        Ok(())
    }
}

/// A WMR backend's refusal, with the key's path (`backends.base.max_nu`,
/// `backends.sonar.kind`).
fn backend_error(e: &OpenBackendError) -> ConfigError {
    let (section, field, why) = match e {
        OpenBackendError::Config { device, error, .. } => (*device, error.field, error.reason),
        OpenBackendError::Sim {
            device,
            error: teleop_drivers::hil::HilOpenError::Config(error),
        } => (*device, error.field, error.reason),
        _ => return ConfigError(format!("`backends`: {e}")),
    };
    let section = if section.contains("sonar") {
        "backends.sonar"
    } else {
        "backends.base"
    };
    ConfigError(format!("`{section}.{field}`: {why}"))
}

/// A loop period within `[1e-5, 1] s`, else an error naming `key`.
pub(crate) fn period(key: &str, p: f64) -> Result<(), ConfigError> {
    if p.is_finite() && (1e-5..=1.0).contains(&p) {
        Ok(())
    } else {
        Err(ConfigError(format!(
            "`{key}`: period {p} s must be within [1e-5, 1] s"
        )))
    }
}

impl RtPart {
    /// Every rt value checked before a thread starts, with its key's path.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let cores = std::thread::available_parallelism().map_or(1, usize::from);
        for (key, t) in [
            ("plant", &self.threads.plant),
            ("master", &self.threads.master),
            ("slave", &self.threads.slave),
            ("virtual_point", &self.threads.virtual_point),
            ("flight", &self.threads.flight),
        ] {
            if let Some(p) = t.priority
                && !(1..=99).contains(&p)
            {
                return Err(ConfigError(format!(
                    "`threads.{key}.priority`: {p} is not a SCHED_FIFO priority (1..=99)"
                )));
            }
            if let Some(c) = t.cpu
                && c >= cores
            {
                return Err(ConfigError(format!(
                    "`threads.{key}.cpu`: CPU {c} does not exist (this machine has {cores})"
                )));
            }
            if t.name.is_empty() || t.name.contains('\0') {
                return Err(ConfigError(format!(
                    "`threads.{key}.name`: must be non-empty, without NUL"
                )));
            }
        }
        let namespace = &self.rt.namespace;
        if namespace.is_empty()
            || !namespace
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
        {
            return Err(ConfigError(format!(
                "`rt.namespace`: {namespace:?} must be non-empty ASCII letters, digits, - _ ."
            )));
        }
        if !(self.rt.storage_tolerance.is_finite() && self.rt.storage_tolerance >= 0.0) {
            return Err(ConfigError(
                "`rt.storage_tolerance`: must be finite and >= 0".into(),
            ));
        }
        let b = &self.backends;
        b.base.validate(&b.sonar).map_err(|e| backend_error(&e))?;
        self.transport.validate()?;
        self.faults.validate(&b.haptic, &b.uav, &b.base)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_loads_and_prints_as_one_file() {
        let c = RunConfig::load(None).unwrap();
        assert_eq!(c.rt.threads.master.priority, Some(85));
        assert_eq!(c.scenario.loops.master, 0.001);
        // The printed default is itself a valid run file.
        RunConfig::load(Some(&default_text())).unwrap();
    }

    #[test]
    fn bad_values_name_their_key() {
        let cases = [
            (
                "[threads.master]\npriority = 120\n",
                "threads.master.priority",
            ),
            ("[threads.master]\nprioritty = 80\n", "prioritty"),
            ("[rt]\nseed = \"one\"\n", "rt.seed"),
            (
                "[master]\ncoupling = [-1.0, 40.0, 40.0]\n",
                "master.coupling",
            ),
            ("[loops]\nmaster = 0.0\n", "loops.master"),
            ("[backends.uav]\nkind = \"hummingbird\"\n", "backends.uav"),
            (
                "[link.master_to_slave]\nsend_period = -1.0\n",
                "link.master_to_slave",
            ),
            ("[transport]\nkind = \"udp\"\n", "transport.kind"),
            (
                "[transport.zenoh]\nconnect = [\"tcp/127.0.0.1:7447\"]\n",
                "transport.zenoh.connect",
            ),
            (
                "[transport.zenoh]\nlisten = [\"tls/127.0.0.1\"]\n",
                "transport.zenoh.listen",
            ),
            (
                "[transport.zenoh]\nrobot = \"a/b\"\n",
                "transport.zenoh.robot",
            ),
            (
                "[transport]\nrelay_period_us = 0\n",
                "transport.relay_period_us",
            ),
            (
                "[faults]\nstall = [{ loop = \"servo\", at = 1.0, ms = 20.0 }]\n",
                "faults.stall[0].loop",
            ),
            (
                "[faults]\nstall = [{ loop = \"master\", at = 1.0, ms = 0.0 }]\n",
                "faults.stall[0].ms",
            ),
            (
                "[faults]\nstall = [{ loop = \"master\", at = 1.0, ms = 20.0 }]\n\
                 [backends.haptic]\nkind = \"openhaptics\"\n",
                "faults.stall[0]",
            ),
            (
                "[faults]\nlate_write = { at = 1.0, every = 0.02, ms = 25.0 }\n",
                "faults.late_write.ms",
            ),
            (
                "[faults]\nlate_write = { at = 1.0, every = 0.002, ms = 3.0 }\n",
                "faults.late_write.every",
            ),
            (
                "[faults]\nlate_write = { at = -1.0, every = 0.02, ms = 3.0 }\n",
                "faults.late_write.at",
            ),
            (
                "[faults]\nlate_write = { at = 1.0, every = 0.02, ms = 3.0 }\n\
                 [backends.haptic]\nkind = \"openhaptics\"\n",
                "faults.late_write",
            ),
        ];
        for (toml, key) in cases {
            let e = RunConfig::load(Some(toml)).unwrap_err().to_string();
            assert!(e.contains(key), "{toml:?} → {e}");
        }
    }
}
