//! Replay of a recording's core channels (`core/ROLE`): each role's
//! recorded tick frames fed through a fresh core built from the recorded
//! config ([`teleop_roles::tape::replay`]), every output compared byte for
//! byte. The replay is the same for every role; only building the fresh
//! core is the role's (from the recorded config).

use teleop_roles::Core;
use teleop_roles::uav::{Flight, Master, VirtualEnvironment};
use teleop_roles::wmr::{WmrMasterCore, WmrSlaveCore};

use crate::record::sink::CORE_PREFIX;

/// One core channel's replay.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CoreReplay {
    /// [`Core::ROLE`].
    pub role: String,
    /// Ticks replayed identical, or where and why not.
    pub result: Result<u64, String>,
}

/// Replay every `core/ROLE` channel of `channels` (topic, frames) with
/// fresh cores built from `config`, the recording's whole configuration.
pub fn replay_cores<'a>(
    config: &str,
    channels: impl IntoIterator<Item = (&'a str, Vec<&'a [u8]>)>,
) -> Vec<CoreReplay> {
    channels
        .into_iter()
        .filter_map(|(topic, frames)| {
            let role = topic.strip_prefix(CORE_PREFIX)?;
            Some(CoreReplay {
                role: role.to_owned(),
                result: replay_role(role, config, frames),
            })
        })
        .collect()
}

fn replay_role(role: &str, config: &str, frames: Vec<&[u8]>) -> Result<u64, String> {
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

fn through<C: Core>(mut core: C, frames: Vec<&[u8]>) -> Result<u64, String> {
    teleop_roles::tape::replay(&mut core, frames).map_err(|e| e.to_string())
}
