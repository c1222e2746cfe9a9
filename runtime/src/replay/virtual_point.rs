//! The virtual-environment loop replayed: `vp/inputs` through
//! [`VirtualEnvironment`], compared on `vp/state`.

use teleop_roles::Nanos;
use teleop_roles::uav::{VeInputs, VeSettings, VirtualEnvironment};
use teleop_topics::{Header, UavEstimateSample, VP_MAX_PACKETS, VpState, streams};

use super::json_tokens::Fields;
use super::rt::{Replayed, as_recorded};
use crate::config::RunConfig;
use crate::loops::virtual_point::{uav_estimate, up_packet, vp_state};
use crate::record::json::JsonMessage;

/// One recorded virtual-environment tick's inputs, read back exactly.
pub struct VpInput {
    t: f64,
    t0: f64,
    start_held: bool,
    inputs: VeInputs,
}

/// [`VirtualEnvironment`] as `teleop replay` steps it.
pub struct VpReplay(VirtualEnvironment);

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
        let mut inputs = VeInputs::default();
        for i in 0..n {
            inputs.packets.push(up_packet(
                f.packet_session(i)?,
                f.u64_at("packet_seq", i)?,
                f.u64_at("packet_origin_t_ns", i)?,
                &f.f64s("packet_sample", 3 * i)?,
                u32::try_from(f.u64_at("packet_flags", i)?).ok()?,
            ));
        }
        // The fields of the sample the core reads; the rest stay zero.
        inputs.estimate = if f.u32("estimate_read")? != 0 {
            Some(uav_estimate(&UavEstimateSample {
                header: Header {
                    seq: 0,
                    t_ns: f.u64("estimate_t_ns")?,
                },
                position: f.f64s("estimate_position", 0)?,
                velocity: f.f64s("estimate_velocity", 0)?,
                valid: f.u32("estimate_valid")?,
                ..Default::default()
            }))
        } else {
            None
        };
        Some(VpInput {
            t: f.f64("t")?,
            t0: f.f64("t0")?,
            start_held: f.u32("start_held")? != 0,
            inputs,
        })
    }

    fn build(cfg: &RunConfig, first: &VpInput) -> Result<Self, String> {
        let s = VeSettings {
            start_held: first.start_held,
            ..cfg.scenario.ve_settings()
        };
        VirtualEnvironment::new(&s, Nanos::from_secs(first.t0))
            .map(Self)
            .map_err(|e| e.to_string())
    }

    fn step(&mut self, seq: u64, i: &VpInput) -> Vec<u8> {
        let tick = self.0.tick(Nanos::from_secs(i.t), &i.inputs);
        as_recorded(vp_state(&tick.state), seq, i.t)
    }
}
