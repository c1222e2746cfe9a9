//! Replay of a recording's core channels (`core/ROLE`): each role's
//! recorded tick frames fed through a fresh core built from the recorded
//! config as the run built it (its `cores` record says by which program
//! and from when, [`CoreStarts`]), every output compared byte for byte
//! ([`teleop_roles::tape::replay`]). The replay is the same for every
//! role; only building the fresh core is the role's, and that is the
//! function the simulator and the runtime's loops call.

use std::path::Path;

use nalgebra::Vector3;
use teleop_roles::Core;
use teleop_roles::uav::{Flight, Master, VirtualEnvironment};
use teleop_roles::wmr::{WmrMasterCore, WmrSlaveCore};
use teleop_sim::scenario::ScenarioError;
use teleop_sim::scenario::uav::rig::FlightRig;
use teleop_sim::scenario::uav::teleop::{master_core, ve_core};
use teleop_sim::scenario::wmr::teleop::{master_core as wmr_master_core, slave_core};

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

/// Replay every core channel of the `teleop run` recording at `path`.
pub fn replay_run(path: &Path) -> Result<Vec<CoreReplay>, String> {
    let (recorded, meta) = load(path)?;
    let config = meta
        .get("config")
        .and_then(|c| c.get("toml"))
        .ok_or_else(|| format!("{}: no `config.toml` metadata", path.display()))?;
    if !is_run_recording(&meta) {
        return Err(format!(
            "{}: no `{CORES_METADATA}` record of `teleop run`: not a `teleop run --mcap` recording, or one made before the cores were recorded",
            path.display()
        ));
    }
    let starts = starts(&meta).map_err(|e| format!("{}: {e}", path.display()))?;
    // Replay needs every tick: a frame the recorder missed is a gap in
    // its channel's sequence numbers (the loop's publisher numbers each).
    for (topic, msgs) in recorded.iter().filter(|(t, _)| t.starts_with(CORE_PREFIX)) {
        if let Some(first) = msgs.first().filter(|m| m.1 != 1) {
            return Err(format!(
                "{}: `{topic}` starts at frame #{}: its core's first ticks were not recorded, replay needs every tick",
                path.display(),
                first.1
            ));
        }
        if let Some(w) = msgs.windows(2).find(|w| w[1].1 != w[0].1.wrapping_add(1)) {
            return Err(format!(
                "{}: `{topic}` has a gap after frame #{} (next #{}): replay needs every tick",
                path.display(),
                w[0].1,
                w[1].1
            ));
        }
    }
    let replays = replay_cores(
        config,
        &starts,
        recorded
            .iter()
            .map(|(t, m)| (t.as_str(), m.iter().map(|(_, _, d)| d.as_slice()).collect())),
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
    if start.frames_missing > 0 {
        return Err(format!(
            "the recording lacks {} of its ticks' frames; replay needs every tick",
            start.frames_missing
        ));
    }
    let e = |e: ScenarioError| e.to_string();
    let t0 = start.started;
    match AnyRunConfig::load(Some(config), None).map_err(|e| e.to_string())? {
        AnyRunConfig::Wmr(c) => {
            let s = &c.scenario;
            match role {
                WmrMasterCore::ROLE => through(wmr_master_core(s, t0).map_err(e)?, frames),
                WmrSlaveCore::ROLE => {
                    through(slave_core(s, start.held_at_start, t0).map_err(e)?, frames)
                }
                other => Err(format!("no WMR core is called `{other}`")),
            }
        }
        AnyRunConfig::Uav(c) => {
            let s = &c.scenario;
            match role {
                Master::ROLE => {
                    let limit = start
                        .force_limit
                        .ok_or_else(|| format!("the `cores` record has no `{role}.force_limit`"))?;
                    // The device starts at rest at its centre (as the loop).
                    let core = master_core(s, Vector3::zeros(), limit, t0).map_err(e)?;
                    through(core, frames)
                }
                VirtualEnvironment::ROLE => {
                    through(ve_core(s, start.held_at_start, t0).map_err(e)?, frames)
                }
                Flight::ROLE => through(FlightRig::core(&s.flight(), t0).map_err(e)?, frames),
                other => Err(format!("no UAV core is called `{other}`")),
            }
        }
    }
}

fn through<C: Core>(mut core: C, frames: Vec<&[u8]>) -> Result<u64, String> {
    teleop_roles::tape::replay(&mut core, frames).map_err(|e| e.to_string())
}
