//! The master loop replayed: `master/inputs` through [`Master`],
//! compared on `master/state`.

use nalgebra::Vector3;
use teleop_drivers::traits::HapticReading;
use teleop_roles::Nanos;
use teleop_roles::uav::{Master, MasterInputs};
use teleop_topics::{MASTER_MAX_PACKETS, MasterState, streams};

use super::json_tokens::Fields;
use super::rt::{Replayed, as_recorded};
use crate::config::RunConfig;
use crate::loops::master::{feedback, haptic_sample, master_state};
use crate::loops::v3;
use crate::record::json::JsonMessage;

/// One recorded master tick's inputs, read back exactly.
pub struct MasterInput {
    t: f64,
    t0: f64,
    force_limit: f64,
    inputs: MasterInputs,
}

/// [`Master`] as `teleop replay` steps it.
pub struct MasterReplay(Master);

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
        let mut inputs = MasterInputs {
            dt: Nanos::from_secs(f.f64("dt")?),
            ..Default::default()
        };
        for i in 0..n {
            inputs.feedback.push(feedback(
                f.packet_session(i)?,
                f.u64_at("packet_seq", i)?,
                &f.f64s("packet_sample", 3 * i)?,
            ));
        }
        let released_at = if f.u32("released")? != 0 {
            Some(v3(&f.f64s("released_position", 0)?))
        } else {
            None
        };
        inputs.reading = if f.u32("reading_ok")? != 0 {
            Some(haptic_sample(&HapticReading {
                t: f.f64("reading_t")?,
                position: v3(&f.f64s("position", 0)?),
                velocity: v3(&f.f64s("velocity", 0)?),
                buttons: f.u32("buttons")?,
                released_at,
            }))
        } else {
            None
        };
        Some(MasterInput {
            t: f.f64("t")?,
            t0: f.f64("t0")?,
            force_limit: f.f64("force_limit")?,
            inputs,
        })
    }

    fn build(cfg: &RunConfig, first: &MasterInput) -> Result<Self, String> {
        let s = &cfg.scenario;
        Master::new(
            s.master,
            Vector3::zeros(),
            s.watchdog,
            Nanos::from_secs(s.link.master_to_slave.send_period),
            first.force_limit,
            Nanos::from_secs(first.t0),
        )
        .map(Self)
        .map_err(|e| e.to_string())
    }

    fn step(&mut self, seq: u64, i: &MasterInput) -> Vec<u8> {
        let tick = self.0.tick(Nanos::from_secs(i.t), &i.inputs);
        as_recorded(master_state(&tick.books), seq, i.t)
    }
}
