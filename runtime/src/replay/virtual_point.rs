//! The virtual-environment loop replayed: `vp/inputs` through
//! [`VpCore`], compared on `vp/state`.

use teleop_topics::{Header, UavEstimateSample, VP_MAX_PACKETS, VpState, streams};

use super::json_tokens::Fields;
use super::rt::{Replayed, as_recorded};
use crate::config::RunConfig;
use crate::loops::vp_core::{UpPacket, VpCore, VpSettings};
use crate::record::json::JsonMessage;

/// One recorded virtual-environment tick's inputs, read back exactly.
pub struct VpInput {
    t: f64,
    t0: f64,
    start_held: bool,
    estimate: Option<UavEstimateSample>,
    packets: [UpPacket; VP_MAX_PACKETS],
    n: usize,
}

/// [`VpCore`] as `teleop replay` steps it.
pub struct VpReplay(VpCore);

impl Replayed for VpReplay {
    const NAME: &'static str = "virtual point";
    const INPUTS: &'static str = streams::VP_INPUTS.name;
    const OUTPUT: &'static str = VpState::TOPIC;
    type Input = VpInput;

    fn parse(f: &Fields<'_>) -> Option<VpInput> {
        let n = usize::try_from(f.u32("n_packets")?).ok()?;
        if n > VP_MAX_PACKETS {
            return None;
        }
        let mut packets = [UpPacket::default(); VP_MAX_PACKETS];
        for (i, p) in packets.iter_mut().enumerate().take(n) {
            *p = UpPacket {
                session: f.packet_session(i)?,
                seq: f.u64_at("packet_seq", i)?,
                origin_t_ns: f.u64_at("packet_origin_t_ns", i)?,
                sample: f.f64s("packet_sample", 3 * i)?,
                flags: u32::try_from(f.u64_at("packet_flags", i)?).ok()?,
            };
        }
        // The fields of the sample the core reads; the rest stay zero.
        let estimate = if f.u32("estimate_read")? != 0 {
            Some(UavEstimateSample {
                header: Header {
                    seq: 0,
                    t_ns: f.u64("estimate_t_ns")?,
                },
                position: f.f64s("estimate_position", 0)?,
                velocity: f.f64s("estimate_velocity", 0)?,
                valid: f.u32("estimate_valid")?,
                ..Default::default()
            })
        } else {
            None
        };
        Some(VpInput {
            t: f.f64("t")?,
            t0: f.f64("t0")?,
            start_held: f.u32("start_held")? != 0,
            estimate,
            packets,
            n,
        })
    }

    fn build(cfg: &RunConfig, first: &VpInput) -> Result<Self, String> {
        let s = VpSettings {
            start_held: first.start_held,
            ..VpSettings::of(&cfg.scenario)
        };
        VpCore::new(&s, first.t0)
            .map(Self)
            .map_err(|e| e.to_string())
    }

    fn step(&mut self, seq: u64, i: &VpInput) -> Vec<u8> {
        let tick = self.0.tick(i.t, i.estimate.as_ref(), &i.packets[..i.n]);
        as_recorded(tick.state, seq, i.t)
    }
}
