//! The master loop replayed: `master/inputs` through [`MasterCore`],
//! compared on `master/state`.

use teleop_drivers::traits::HapticReading;
use teleop_topics::{MASTER_MAX_PACKETS, MasterState, streams};

use super::json_tokens::Fields;
use super::rt::{Replayed, as_recorded};
use crate::config::RunConfig;
use crate::loops::master_core::{Feedback, MasterCore};
use crate::loops::v3;
use crate::record::json::JsonMessage;

/// One recorded master tick's inputs, read back exactly.
pub struct MasterInput {
    t: f64,
    dt: f64,
    t0: f64,
    force_limit: f64,
    reading: Option<HapticReading>,
    packets: [Feedback; MASTER_MAX_PACKETS],
    n: usize,
}

/// [`MasterCore`] as `teleop replay` steps it.
pub struct MasterReplay(MasterCore);

impl Replayed for MasterReplay {
    const NAME: &'static str = "master";
    const INPUTS: &'static str = streams::MASTER_INPUTS.name;
    const OUTPUT: &'static str = MasterState::TOPIC;
    type Input = MasterInput;

    fn parse(f: &Fields<'_>) -> Option<MasterInput> {
        let n = usize::try_from(f.u32("n_packets")?).ok()?;
        if n > MASTER_MAX_PACKETS {
            return None;
        }
        let mut packets = [Feedback::default(); MASTER_MAX_PACKETS];
        for (i, p) in packets.iter_mut().enumerate().take(n) {
            *p = Feedback {
                session: f.packet_session(i)?,
                seq: f.u64_at("packet_seq", i)?,
                sample: f.f64s("packet_sample", 3 * i)?,
            };
        }
        let released_at = if f.u32("released")? != 0 {
            Some(v3(&f.f64s("released_position", 0)?))
        } else {
            None
        };
        let reading = if f.u32("reading_ok")? != 0 {
            Some(HapticReading {
                t: f.f64("reading_t")?,
                position: v3(&f.f64s("position", 0)?),
                velocity: v3(&f.f64s("velocity", 0)?),
                buttons: f.u32("buttons")?,
                released_at,
            })
        } else {
            None
        };
        Some(MasterInput {
            t: f.f64("t")?,
            dt: f.f64("dt")?,
            t0: f.f64("t0")?,
            force_limit: f.f64("force_limit")?,
            reading,
            packets,
            n,
        })
    }

    fn build(cfg: &RunConfig, first: &MasterInput) -> Result<Self, String> {
        let s = &cfg.scenario;
        MasterCore::new(
            s.master,
            s.watchdog,
            s.link.master_to_slave.send_period,
            first.force_limit,
            first.t0,
        )
        .map(Self)
        .map_err(|e| e.to_string())
    }

    fn step(&mut self, seq: u64, i: &MasterInput) -> Vec<u8> {
        let tick = self
            .0
            .tick(i.t, i.dt, i.reading.as_ref(), &i.packets[..i.n]);
        as_recorded(tick.state, seq, i.t)
    }
}
