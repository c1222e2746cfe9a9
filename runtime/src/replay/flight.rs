//! The flight loop replayed: `flight/inputs` through [`Flight`],
//! compared on `uav/estimate` (which carries the command).

use nalgebra::{Matrix3, Rotation3};
use teleop_roles::Nanos;
use teleop_roles::uav::flight::MocapEnd;
use teleop_roles::uav::{Flight, FlightInputs};
use teleop_topics::{FLIGHT_MAX_FRAMES, Header, UavEstimateSample, VpState, mocap_end, streams};

use super::json_tokens::Fields;
use super::rt::{Replayed, as_recorded};
use crate::config::RunConfig;
use crate::loops::flight::{desired, mocap_frame, uav_estimate_sample};
use crate::loops::v3;
use crate::record::json::JsonMessage;

/// One recorded flight tick's inputs, read back exactly.
pub struct FlightInput {
    t: f64,
    t0: f64,
    inputs: FlightInputs,
}

/// [`Flight`] as `teleop replay` steps it.
pub struct FlightReplay(Flight);

impl Replayed for FlightReplay {
    const NAME: &'static str = "flight";
    const INPUTS: &'static str = streams::FLIGHT_INPUTS.name;
    const OUTPUT: &'static str = UavEstimateSample::TOPIC;
    type Input = FlightInput;

    fn parse(f: &Fields<'_>) -> Option<FlightInput> {
        let n = usize::try_from(f.u32("n_frames")?).ok()?;
        if n > FLIGHT_MAX_FRAMES {
            return None;
        }
        let mut inputs = FlightInputs {
            dt: Nanos::from_secs(f.f64("dt")?),
            ..Default::default()
        };
        for i in 0..n {
            let m: [f64; 9] = f.f64s("frame_attitude", 9 * i)?;
            inputs.frames.push(mocap_frame(
                f.f64_at("frame_t", i)?,
                v3(&f.f64s("frame_position", 3 * i)?),
                Rotation3::from_matrix_unchecked(Matrix3::from_column_slice(&m)),
            ));
        }
        inputs.end = match f.u32("mocap_end")? {
            mocap_end::NONE => MocapEnd::Drained,
            mocap_end::TIMEOUT => MocapEnd::Timeout,
            mocap_end::REFUSED => MocapEnd::Refused,
            _ => return None,
        };
        // The fields of the sample the core reads; the rest stay zero.
        inputs.desired = if f.u32("desired_read")? != 0 {
            Some(desired(&VpState {
                header: Header {
                    seq: 0,
                    t_ns: f.u64("desired_t_ns")?,
                },
                x: f.f64s("desired", 0)?,
                v: f.f64s("desired", 3)?,
                a: f.f64s("desired", 6)?,
                j: f.f64s("desired", 9)?,
                landed: f.u32("desired_landed")?,
                placed: f.u32("desired_placed")?,
                origin_t_ns: f.u64("desired_origin_t_ns")?,
                ..Default::default()
            }))
        } else {
            None
        };
        Some(FlightInput {
            t: f.f64("t")?,
            t0: f.f64("t0")?,
            inputs,
        })
    }

    fn build(cfg: &RunConfig, first: &FlightInput) -> Result<Self, String> {
        let s = &cfg.scenario;
        Flight::new(s.backstepping, s.estimator, Nanos::from_secs(first.t0))
            .map(Self)
            .map_err(|e| e.to_string())
    }

    fn step(&mut self, seq: u64, i: &FlightInput) -> Vec<u8> {
        let tick = self.0.tick(Nanos::from_secs(i.t), &i.inputs);
        as_recorded(uav_estimate_sample(&tick.estimate), seq, i.t)
    }
}
