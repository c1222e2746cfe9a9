//! The WMR run's recorder: a subscriber thread on the normal scheduler,
//! never a loop. Every trace period it drains `wmr/truth`, `wmr/slave`,
//! `wmr/master` and `diag/loops`, books every master state against the
//! device step it read ([`WmrBooks`]), and appends one row with the
//! simulator's columns (`teleop_sim::scenario::wmr::teleop::COLUMNS`) from
//! the newest sample of each stream, so the simulator's trace checks and
//! figures run unchanged on it. A stream not heard for
//! [`silent_after`] its period (a process died, a loop stalled) gives NaN
//! columns from then on, and the span is named in the report
//! ([`Silence`]); so does a stream not heard yet.
//! With `--mcap` it also keeps every frame of `core/wmr_master` and
//! `core/wmr_slave` (each tick's core inputs and outputs, what `teleop
//! replay` feeds fresh cores), about 0.6 MB per second of run, kept in
//! memory and written to the file with the trace at the end. With
//! `--live` every drained sample, each row and the 3-D view (robot,
//! world, sonar rays) also go to the live view as they come
//! ([`TopicSink`], [`RunTrace`]).

use std::collections::{BTreeMap, VecDeque};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use teleop_roles::tape::CoreTape;
use teleop_roles::wmr::{WmrMasterCore, WmrSlaveCore};
use teleop_sim::scenario::wmr::teleop::{COLUMNS, Config};
use teleop_sim::trace::Trace;
use teleop_topics::{
    CoreFrame, LoopDiag, Node, Subscriber, Topic, WmrMasterBooks, WmrSlaveBooks, WmrTruth, streams,
};

use super::books::WmrBooks;
use crate::record::core_starts::{CoreSource, CoreStart, CoreStarts};
use crate::record::json::JsonMessage;
use crate::record::mcap::McapError;
use crate::record::run_trace::RunTrace;
use crate::record::sink::TopicSink;
use crate::run::silence::{Silence, StreamWatch, silent_after};
use teleop_roles::Nanos;
use teleop_rt::{Clock, MonotonicClock, Periodic};
use teleop_sim::world::World;

/// Device steps kept to pair the master's books with (1 s at 1 kHz: the
/// recorder drains every 10-20 ms, and a master book names a step at most
/// a few ms old).
const TRUTH_KEPT: usize = 1024;

/// Slave books kept to pair with (0.25 s at 500 Hz).
const SLAVE_KEPT: usize = 128;

/// What the recorder hands back.
#[derive(Debug, Clone)]
pub struct WmrRecording {
    /// The trace's time zero (`CLOCK_MONOTONIC` ns).
    pub origin_ns: u64,
    /// The trace (the simulator's WMR columns).
    pub trace: Trace,
    /// The energy books.
    pub books: WmrBooks,
    /// The newest sample of each stream at the end.
    pub truth: Option<WmrTruth>,
    /// The master's last books.
    pub master: Option<WmrMasterBooks>,
    /// The slave's last books.
    pub slave: Option<WmrSlaveBooks>,
    /// The last `diag/loops` sample of each loop, by name.
    pub diag: BTreeMap<String, LoopDiag>,
    /// Samples lost to the recorder's buffers, per stream.
    pub gaps: BTreeMap<&'static str, u64>,
    /// Rows written.
    pub rows: u64,
    /// Trace periods the recorder woke too late for.
    pub missed_rows: u64,
    /// The spans in which a traced stream was silent.
    pub silences: Vec<Silence>,
    /// The cores' frames, if kept (`--mcap`): master, slave.
    pub cores: Vec<CoreTape>,
    /// How each core whose frames were kept was built (from its newest
    /// frame).
    pub starts: CoreStarts,
}

struct Ports {
    truth: Subscriber<WmrTruth>,
    master: Subscriber<WmrMasterBooks>,
    slave: Subscriber<WmrSlaveBooks>,
    diag: Subscriber<LoopDiag>,
    cores: Vec<(Subscriber<CoreFrame>, KeptTape)>,
    starts: CoreStarts,
}

/// A core's frames as kept, and the first one's sequence number.
struct KeptTape {
    role: &'static str,
    tape: CoreTape,
    first_seq: Option<u64>,
}

/// A core's stream and its tape, opened only when the frames are kept.
fn core_stream(
    node: &Node,
    topic: &Topic<CoreFrame>,
    tape: CoreTape,
) -> Result<(Subscriber<CoreFrame>, KeptTape), String> {
    let sub = node
        .subscriber(topic)
        .map_err(|err| format!("recorder: {err}"))?;
    Ok((
        sub,
        KeptTape {
            role: tape.role,
            tape,
            first_seq: None,
        },
    ))
}

/// What the recorder of a WMR run is to do besides its trace and books.
pub struct RecordOptions {
    /// The scenario's name (the live view's figures).
    pub name: String,
    /// The trace's time zero (`CLOCK_MONOTONIC` ns, the run's start).
    pub origin_ns: u64,
    /// No row after this instant.
    pub end_ns: u64,
    /// Keep every core frame (`--mcap`).
    pub keep_cores: bool,
    /// The live view's sink (`--live`), with no channel yet.
    pub sink: Option<TopicSink>,
}

/// Record until `stop` is set, then drain once more (see
/// [`RecordOptions`]).
pub fn record(
    node: &Node,
    cfg: &Config,
    opts: RecordOptions,
    stop: &Arc<AtomicBool>,
) -> Result<WmrRecording, String> {
    let RecordOptions {
        name,
        origin_ns,
        end_ns,
        keep_cores,
        sink,
    } = opts;
    let e = |err: teleop_topics::OpenError| format!("recorder: {err}");
    let mut p = Ports {
        truth: node.subscriber(&streams::WMR_TRUTH).map_err(e)?,
        master: node.subscriber(&streams::WMR_MASTER).map_err(e)?,
        slave: node.subscriber(&streams::WMR_SLAVE).map_err(e)?,
        diag: node.subscriber(&streams::DIAG_LOOPS).map_err(e)?,
        cores: if keep_cores {
            vec![
                core_stream(
                    node,
                    &streams::CORE_WMR_MASTER,
                    CoreTape::of::<WmrMasterCore>(),
                )?,
                core_stream(
                    node,
                    &streams::CORE_WMR_SLAVE,
                    CoreTape::of::<WmrSlaveCore>(),
                )?,
            ]
        } else {
            Vec::new()
        },
        starts: CoreStarts {
            source: CoreSource::Run,
            roles: BTreeMap::new(),
        },
    };
    let live = match sink {
        Some(mut s) => {
            let world =
                World::new(cfg.world.clone()).map_err(|err| format!("recorder: world: {err}"))?;
            s.add_topic::<WmrTruth>()
                .and_then(|()| s.add_topic::<WmrMasterBooks>())
                .and_then(|()| s.add_topic::<WmrSlaveBooks>())
                .and_then(|()| s.add_topic::<LoopDiag>())
                .and_then(|()| RunTrace::wmr(&mut s, &name, cfg, world))
                .map(|view| (s, view))
                .map(Some)
                .map_err(|err| format!("recorder: {err}"))?
        }
        None => None,
    };
    let clock = MonotonicClock::new();
    let period_ns = Nanos::from_secs(cfg.run.record_period).0.max(1);
    let mut timer = Periodic::with_start(clock, period_ns, origin_ns.max(clock.now()))
        .map_err(|err| format!("recorder: run.record_period: {err}"))?;
    let mut r = Recorder {
        cfg,
        origin: origin_ns,
        end: end_ns,
        trace: Trace::new(COLUMNS),
        books: WmrBooks::new(cfg),
        truths: VecDeque::with_capacity(TRUTH_KEPT),
        slaves: VecDeque::with_capacity(SLAVE_KEPT),
        master: None,
        diag: BTreeMap::new(),
        rows: 0,
        watches: watches(cfg),
        live,
    };
    loop {
        let stopping = stop.load(Ordering::Relaxed);
        timer.wait_next();
        r.drain(&mut p);
        r.row(timer.clock().now());
        if stopping {
            break;
        }
    }
    let mut gaps = BTreeMap::from([
        (streams::WMR_TRUTH.name, p.truth.stats().gaps),
        (streams::WMR_MASTER.name, p.master.stats().gaps),
        (streams::WMR_SLAVE.name, p.slave.stats().gaps),
    ]);
    let topics = [streams::CORE_WMR_MASTER.name, streams::CORE_WMR_SLAVE.name];
    for ((sub, tape), name) in p.cores.iter().zip(topics) {
        let missed = sub.stats().gaps;
        gaps.insert(name, missed);
        // The tape keeps no sequence numbers: what the recorder missed,
        // before its first frame or between two, is said in the record.
        if let Some(s) = p.starts.roles.get_mut(tape.role) {
            let before = tape.first_seq.map_or(0, |q| q.saturating_sub(1));
            s.frames_missing += missed + before;
        }
    }
    if let Some((s, _)) = r.live.take() {
        // A sink with no file cannot fail to finish.
        let _ = s.finish();
    }
    let end = r
        .trace
        .column("t")
        .and_then(|t| t.last().copied())
        .unwrap_or(0.0);
    let silences = r
        .watches
        .iter()
        .flat_map(|w| w.silences(end))
        .filter(|s| s.to > s.from)
        .collect();
    Ok(WmrRecording {
        silences,
        origin_ns,
        trace: r.trace,
        books: r.books,
        truth: r.truths.back().copied(),
        master: r.master,
        slave: r.slaves.back().copied(),
        diag: r.diag,
        gaps,
        rows: r.rows,
        missed_rows: timer.stats().missed,
        cores: p.cores.into_iter().map(|(_, k)| k.tape).collect(),
        starts: p.starts,
    })
}

struct Recorder<'a> {
    cfg: &'a Config,
    origin: u64,
    end: u64,
    trace: Trace,
    books: WmrBooks,
    truths: VecDeque<WmrTruth>,
    slaves: VecDeque<WmrSlaveBooks>,
    master: Option<WmrMasterBooks>,
    diag: BTreeMap<String, LoopDiag>,
    rows: u64,
    /// `wmr/truth`, `wmr/master`, `wmr/slave`, in [`TRUTH`], [`MASTER`],
    /// [`SLAVE`] order.
    watches: [StreamWatch; 3],
    /// The live view's sink and its trace and 3-D channels.
    live: Option<(TopicSink, RunTrace)>,
}

const TRUTH: usize = 0;
const MASTER: usize = 1;
const SLAVE: usize = 2;

/// The traced streams' watches: the plant publishes its truth at the
/// device rate, the master its books at its own, the slave at its own.
fn watches(cfg: &Config) -> [StreamWatch; 3] {
    let w = |name, period| StreamWatch::new(name, silent_after(period, cfg.run.record_period));
    [
        w(streams::WMR_TRUTH.name, cfg.loops.master),
        w(streams::WMR_MASTER.name, cfg.loops.master),
        w(streams::WMR_SLAVE.name, cfg.loops.slave),
    ]
}

fn keep<T>(ring: &mut VecDeque<T>, cap: usize, v: T) {
    if ring.len() == cap {
        ring.pop_front();
    }
    ring.push_back(v);
}

impl Recorder<'_> {
    fn drain(&mut self, p: &mut Ports) {
        while let Ok(Some(t)) = p.truth.receive() {
            self.log(&t);
            self.watches[TRUTH].heard(t.header.t_ns);
            keep(&mut self.truths, TRUTH_KEPT, t);
        }
        while let Ok(Some(s)) = p.slave.receive() {
            self.log(&s);
            self.watches[SLAVE].heard(s.header.t_ns);
            keep(&mut self.slaves, SLAVE_KEPT, s);
        }
        while let Ok(Some(m)) = p.master.receive() {
            self.log(&m);
            self.watches[MASTER].heard(m.header.t_ns);
            let step = self
                .truths
                .binary_search_by_key(&m.reading_t_ns, |t| t.header.t_ns)
                .ok()
                .and_then(|i| self.truths.get(i));
            let slave = self
                .slaves
                .iter()
                .rev()
                .find(|s| s.header.t_ns <= m.header.t_ns);
            match step {
                Some(d) if m.reading_ok != 0 => self.books.book(&m, d, slave),
                Some(_) => {}
                None => self.books.unpaired += 1,
            }
            self.master = Some(m);
        }
        while let Ok(Some(d)) = p.diag.receive() {
            self.log(&d);
            self.diag.insert(d.name.as_str().to_owned(), d);
        }
        for (sub, kept) in &mut p.cores {
            while let Ok(Some(f)) = sub.receive() {
                kept.tape.frames.push(f.frame().to_vec());
                kept.first_seq.get_or_insert(f.header.seq);
                p.starts
                    .roles
                    .insert(kept.role.to_owned(), CoreStart::of_frame(&f));
            }
        }
    }

    fn row(&mut self, now: u64) {
        if now > self.end || now < self.origin {
            return;
        }
        let t = (now - self.origin) as f64 * 1e-9;
        let nan2 = [f64::NAN; 2];
        let sc = &self.cfg.scaling;
        let live = self.watches.each_mut().map(|w| w.row(t, now));
        let d = self.truths.back().filter(|_| live[TRUTH]);
        let m = self.master.as_ref().filter(|_| live[MASTER]);
        let s = self.slaves.back().filter(|_| live[SLAVE]);
        let q = d.map_or(nan2, |d| d.q);
        let qd = d.map_or(nan2, |d| d.q_dot);
        let f = d.map_or(nan2, |d| d.human);
        let pose = d.map_or([f64::NAN; 5], |d| d.pose);
        let accel = d.map_or(nan2, |d| d.accel);
        let c = m.map_or(nan2, |m| m.force);
        let ybar = m.map_or(nan2, |m| m.ybar);
        let e = m.map_or(nan2, |m| m.energy);
        let delta = s.map_or(nan2, |s| s.delta);
        let steer = if self.cfg.mode.steers_heading() {
            pose[2]
        } else {
            pose[4]
        };
        let [port1, port2, storage] = self.books.now;
        let row = [
            t,
            q[0],
            q[1],
            qd[0],
            qd[1],
            f[0],
            f[1],
            c[0],
            c[1],
            ybar[0],
            ybar[1],
            pose[3] / sc.eta1,
            steer / sc.eta2,
            pose[3],
            pose[4],
            pose[2],
            pose[0],
            pose[1],
            delta[0],
            delta[1],
            e[0],
            e[1],
            s.map_or(f64::NAN, |s| sc.slave_energy_to_wire(s.energy)),
            port1,
            port2,
            storage,
            d.map_or(f64::NAN, |d| d.distance),
            accel[0],
            accel[1],
            d.map_or(f64::NAN, |d| f64::from(d.engaged)),
            s.map_or(f64::NAN, |s| s.set_position[0]),
        ];
        self.trace.push(&row);
        self.rows += 1;
        if let Some((sink, view)) = &mut self.live {
            let drawn = d.is_some();
            let r = view.write_row(sink, now, &row, |v| {
                drawn.then(|| v.wmr_pose(now, pose[0], pose[1], pose[2]))?
            });
            self.sink_error(r);
        }
    }

    /// `sample` to the live view, if there is one.
    fn log<T: JsonMessage>(&mut self, sample: &T) {
        if let Some((sink, _)) = &mut self.live {
            let r = sink.write(sample);
            self.sink_error(r);
        }
    }

    /// A sink with no file has nothing that fails; should one, the live
    /// view ends, said once, and the recording goes on.
    fn sink_error(&mut self, r: Result<(), McapError>) {
        if let Err(e) = r {
            tracing::warn!(
                "teleop run: recorder: {e}; live view stopped, the loops and the report go on"
            );
            self.live = None;
        }
    }
}
