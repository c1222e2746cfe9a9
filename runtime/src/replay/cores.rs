//! Replay of a recording's core channels (`core/ROLE`): each role's
//! recorded tick frames fed through a fresh core built from the recorded
//! config as the run built it (its `cores` record says by which program
//! and from when, [`CoreStarts`]), every output compared byte for byte
//! ([`teleop_roles::tape::replay`]). The replay is the same for every
//! role; only building the fresh core is the role's, and that is the
//! function the simulator and the runtime's loops call.

use std::path::Path;

use teleop_roles::Core;
use teleop_roles::uav::{Flight, Master, VirtualEnvironment};
use teleop_roles::wmr::{WmrMasterCore, WmrSlaveCore};
use teleop_sim::scenario::wmr::teleop::{master_core, slave_core};

use super::sim::{Metadata, load};
use crate::config::AnyRunConfig;
use crate::record::core_starts::{CORES_METADATA, CoreSource, CoreStarts};
use crate::record::sink::CORE_PREFIX;

/// One core channel's replay.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CoreReplay {
    /// [`Core::ROLE`].
    pub role: String,
    /// Ticks replayed identical, or where and why not.
    pub result: Result<u64, String>,
}

/// The `cores` record of a recording's metadata (a simulated run's
/// before the record existed: every core from time zero).
pub fn starts(meta: &Metadata) -> Result<CoreStarts, String> {
    meta.get(CORES_METADATA).map_or_else(
        || {
            Ok(CoreStarts {
                source: CoreSource::Sim,
                roles: Default::default(),
            })
        },
        CoreStarts::from_metadata,
    )
}

/// Whether a recording's core channels were made by `teleop run`.
pub fn is_run_recording(meta: &Metadata) -> bool {
    starts(meta).is_ok_and(|s| s.source == CoreSource::Run)
}

/// Whether the file at `path` is a recording whose core channels `teleop
/// run` made.
pub fn is_run_file(path: &Path) -> bool {
    load(path).is_ok_and(|(_, meta)| is_run_recording(&meta))
}

/// Replay every core channel of the `teleop run` recording at `path`.
pub fn replay_run(path: &Path) -> Result<Vec<CoreReplay>, String> {
    let (recorded, meta) = load(path)?;
    let config = meta
        .get("config")
        .and_then(|c| c.get("toml"))
        .ok_or_else(|| format!("{}: no `config.toml` metadata", path.display()))?;
    let starts = starts(&meta).map_err(|e| format!("{}: {e}", path.display()))?;
    let replays = replay_cores(
        config,
        &starts,
        recorded
            .iter()
            .map(|(t, m)| (t.as_str(), m.iter().map(|(_, d)| d.as_slice()).collect())),
    );
    if replays.is_empty() {
        return Err(format!(
            "{}: no `{CORE_PREFIX}ROLE` channel",
            path.display()
        ));
    }
    Ok(replays)
}

/// Replay every `core/ROLE` channel of `channels` (topic, frames) with
/// fresh cores built from `config`, the recording's whole configuration,
/// as `starts` says.
pub fn replay_cores<'a>(
    config: &str,
    starts: &CoreStarts,
    channels: impl IntoIterator<Item = (&'a str, Vec<&'a [u8]>)>,
) -> Vec<CoreReplay> {
    channels
        .into_iter()
        .filter_map(|(topic, frames)| {
            let role = topic.strip_prefix(CORE_PREFIX)?;
            let result = match starts.source {
                CoreSource::Sim => replay_sim_role(role, config, frames),
                CoreSource::Run => replay_run_role(role, config, starts, frames),
            };
            Some(CoreReplay {
                role: role.to_owned(),
                result,
            })
        })
        .collect()
}

fn replay_sim_role(role: &str, config: &str, frames: Vec<&[u8]>) -> Result<u64, String> {
    let wmr = || teleop_sim::scenario::wmr::cores(config).map_err(|e| e.to_string());
    let uav = || teleop_sim::scenario::uav::teleop::cores(config).map_err(|e| e.to_string());
    match role {
        WmrMasterCore::ROLE => through(wmr()?.0, frames),
        WmrSlaveCore::ROLE => through(wmr()?.1, frames),
        Master::ROLE => through(uav()?.0, frames),
        VirtualEnvironment::ROLE => through(uav()?.1, frames),
        Flight::ROLE => through(uav()?.2, frames),
        other => Err(format!("no core is called `{other}`")),
    }
}

fn replay_run_role(
    role: &str,
    config: &str,
    starts: &CoreStarts,
    frames: Vec<&[u8]>,
) -> Result<u64, String> {
    let start = starts.of(role)?;
    if start.frames_lost > 0 {
        return Err(format!(
            "its loop could not publish {} ticks' frames; replay needs every tick",
            start.frames_lost
        ));
    }
    let cfg = match AnyRunConfig::load(Some(config), None).map_err(|e| e.to_string())? {
        AnyRunConfig::Wmr(c) => c,
        AnyRunConfig::Uav(_) => {
            return Err(
                "a UAV run's loops record `master/inputs`, `vp/inputs` and `flight/inputs`, not core channels"
                    .to_owned(),
            );
        }
    };
    let s = &cfg.scenario;
    let e = |e: teleop_sim::scenario::ScenarioError| e.to_string();
    match role {
        WmrMasterCore::ROLE => through(master_core(s, start.started).map_err(e)?, frames),
        WmrSlaveCore::ROLE => through(
            slave_core(s, start.held_at_start, start.started).map_err(e)?,
            frames,
        ),
        other => Err(format!("no WMR core is called `{other}`")),
    }
}

fn through<C: Core>(mut core: C, frames: Vec<&[u8]>) -> Result<u64, String> {
    teleop_roles::tape::replay(&mut core, frames).map_err(|e| e.to_string())
}
