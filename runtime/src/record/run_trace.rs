//! The trace and the 3-D view of a `teleop run` recording: the
//! recorder's trace rows on channel `trace` (the columns `teleop sim`
//! writes), `/tf` and `/scene` (a UAV run's truth and virtual point, a
//! WMR run's robot, world and sonar rays), and the metadata `teleop plot`
//! reads (scenario, columns, figures of the run's report), all through
//! the recorder's [`TopicSink`] (so to the file and the live view alike).

use teleop_sim::scenario::FigureSpec;
use teleop_sim::scenario::uav::teleop::{COLUMNS, Config, Tally, report};
use teleop_sim::scenario::wmr::teleop as wmr;
use teleop_sim::trace::Trace;
use teleop_sim::world::World;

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
    /// Add the channels of a UAV run to `sink` and write the metadata of
    /// scenario `scenario` run with `cfg` (its figures are those of the
    /// report).
    pub fn begin(sink: &mut TopicSink, scenario: &str, cfg: &Config) -> Result<Self, McapError> {
        let empty = Trace::new(COLUMNS);
        let figs = report(scenario, "", 0, cfg, empty.clone(), &Tally::default()).figures;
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
        Self::with_view(sink, scenario, &empty, &figs, View::uav(obstacles))
    }

    /// The same for a WMR run of `scenario` with `cfg` in `world` (built
    /// from `cfg.world`): the world and the sonar rays drawn, the report's
    /// figures.
    pub fn wmr(
        sink: &mut TopicSink,
        scenario: &str,
        cfg: &wmr::Config,
        world: World,
    ) -> Result<Self, McapError> {
        let empty = Trace::new(wmr::COLUMNS);
        let figs = wmr::figures(scenario, cfg, cfg.mode);
        Self::with_view(sink, scenario, &empty, &figs, View::wmr(world, cfg.sonar))
    }

    fn with_view(
        sink: &mut TopicSink,
        scenario: &str,
        empty: &Trace,
        figs: &[FigureSpec],
        view: View,
    ) -> Result<Self, McapError> {
        let trace = sink.add_json_channel(TRACE_TOPIC, "teleop.TraceRow", &trace_schema(empty))?;
        let tf = sink.add_json_channel(TF_TOPIC, FRAME_TRANSFORMS, &frame_transforms_schema())?;
        let scene = sink.add_json_channel(SCENE_TOPIC, SCENE_UPDATE, &scene_update_schema())?;
        for (name, m) in plot_metadata(scenario, None, empty, figs) {
            sink.metadata(name, m)?;
        }
        Ok(Self {
            trace,
            tf,
            scene,
            names: empty.columns().iter().map(|c| c.name.clone()).collect(),
            seq: [0; 3],
            view,
            buf: Vec::with_capacity(4096),
        })
    }

    fn put(&mut self, sink: &mut TopicSink, which: usize, t_ns: u64) -> Result<(), McapError> {
        let ch = [self.trace, self.tf, self.scene][which];
        let seq = self.seq[which];
        self.seq[which] += 1;
        sink.write_json(ch, seq, t_ns, &self.buf)
    }

    /// One trace row (`row`, in the columns the view was begun with; NaN,
    /// written `null`, for a silent stream's) logged at `t_ns`, and the
    /// 3-D view then: what `frame` draws with the view (every 20 ms; none
    /// while the plant is silent), e.g. `|v| v.wmr_pose(t_ns, x, y, φ)`.
    pub fn write_row(
        &mut self,
        sink: &mut TopicSink,
        t_ns: u64,
        row: &[f64],
        frame: impl FnOnce(&mut View) -> Option<Frame>,
    ) -> Result<(), McapError> {
        write_row(&self.names, row, &mut self.buf);
        self.put(sink, 0, t_ns)?;
        let Some(Frame { tf, scene }) = frame(&mut self.view) else {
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
