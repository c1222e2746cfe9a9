//! The trace and the 3-D view of a `teleop run` recording: the
//! recorder's trace rows on channel `trace` (the columns `teleop sim`
//! writes), `/tf` and `/scene` from the UAV's truth and the virtual
//! point, and the metadata `teleop plot` reads (scenario, columns,
//! figures of the run's report), all through the recorder's
//! [`TopicSink`] (so to the file and the live view alike).

use teleop_sim::scenario::uav::teleop::{COLUMNS, Config, Tally, report};
use teleop_sim::trace::Trace;
use teleop_topics::UavTruth;

use super::foxglove::{
    FRAME_TRANSFORMS, SCENE_UPDATE, frame_transforms_schema, scene_update_schema,
};
use super::json::{TRACE_TOPIC, trace_schema, write_row};
use super::mcap::McapError;
use super::scene::{Frame, SCENE_TOPIC, TF_TOPIC, UavObstacle, View};
use super::sink::{SinkChannel, TopicSink, plot_metadata};

/// The trace and 3-D channels of a run's sink.
#[derive(Debug)]
pub struct RunTrace {
    trace: SinkChannel,
    tf: SinkChannel,
    scene: SinkChannel,
    names: Vec<String>,
    seq: [u32; 3],
    view: View,
    buf: Vec<u8>,
}

impl RunTrace {
    /// Add the channels to `sink` and write the metadata of scenario
    /// `scenario` run with `cfg` (its figures are those of the report).
    pub fn begin(sink: &mut TopicSink, scenario: &str, cfg: &Config) -> Result<Self, McapError> {
        let empty = Trace::new(COLUMNS);
        let figs = report(scenario, "", 0, cfg, empty.clone(), &Tally::default()).figures;
        let trace = sink.add_json_channel(TRACE_TOPIC, "teleop.TraceRow", &trace_schema(&empty))?;
        let tf = sink.add_json_channel(TF_TOPIC, FRAME_TRANSFORMS, &frame_transforms_schema())?;
        let scene = sink.add_json_channel(SCENE_TOPIC, SCENE_UPDATE, &scene_update_schema())?;
        for (name, m) in plot_metadata(scenario, None, &empty, &figs) {
            sink.metadata(name, m)?;
        }
        let obstacles = cfg
            .virtual_point
            .obstacles
            .as_slice()
            .iter()
            .map(|o| UavObstacle {
                center: o.center,
                mu: o.mu,
                d: o.d,
            })
            .collect();
        Ok(Self {
            trace,
            tf,
            scene,
            names: COLUMNS.iter().map(|(n, _)| (*n).to_owned()).collect(),
            seq: [0; 3],
            view: View::uav(obstacles),
            buf: Vec::with_capacity(4096),
        })
    }

    fn put(&mut self, sink: &mut TopicSink, which: usize, t_ns: u64) -> Result<(), McapError> {
        let ch = [self.trace, self.tf, self.scene][which];
        let seq = self.seq[which];
        self.seq[which] += 1;
        sink.write_json(ch, seq, t_ns, &self.buf)
    }

    /// One trace row (`row`, columns of [`COLUMNS`]; NaN, written
    /// `null`, for a silent stream's) logged at `t_ns`, and the 3-D view
    /// then (every 20 ms) from the UAV's `truth` and the virtual point's
    /// position `p` (none while the plant is silent; the virtual point
    /// left out while `p` is NaN).
    pub fn write_row(
        &mut self,
        sink: &mut TopicSink,
        t_ns: u64,
        row: &[f64],
        truth: Option<&UavTruth>,
        p: [f64; 3],
    ) -> Result<(), McapError> {
        write_row(&self.names, row, &mut self.buf);
        self.put(sink, 0, t_ns)?;
        let Some(Frame { tf, scene }) =
            truth.and_then(|u| self.view.uav_pose(t_ns, u.position, u.quaternion, p))
        else {
            return Ok(());
        };
        self.buf.clear();
        let _ = serde_json::to_writer(&mut self.buf, &tf);
        self.put(sink, 1, t_ns)?;
        if let Some(s) = scene {
            self.buf.clear();
            let _ = serde_json::to_writer(&mut self.buf, &s);
            self.put(sink, 2, t_ns)?;
        }
        Ok(())
    }
}
