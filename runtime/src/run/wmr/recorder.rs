//! The WMR run's recorder: a subscriber thread on the normal scheduler,
//! never a loop. Every trace period it drains `wmr/truth`, `wmr/slave`,
//! `wmr/master` and `diag/loops`, books every master state against the
//! device step it read ([`WmrBooks`]), and appends one row with the
//! simulator's columns (`teleop_sim::scenario::wmr::teleop::COLUMNS`) from
//! the newest sample of each stream, so the simulator's trace checks and
//! figures run unchanged on it. A stream not heard yet gives NaN columns.
//! With `--mcap` it also keeps every frame of `core/wmr_master` and
//! `core/wmr_slave` (each tick's core inputs and outputs, what `teleop
//! replay` feeds fresh cores), about 0.6 MB per second of run, kept in
//! memory and written to the file with the trace at the end.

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
use crate::executor::{Clock, MonotonicClock, Periodic};
use crate::record::core_starts::{CoreSource, CoreStart, CoreStarts};
use teleop_roles::Nanos;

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

/// Record until `stop` is set, then drain once more; the trace's time
/// zero is `origin_ns` (the run's start), no row after `end_ns`; with
/// `keep_cores`, every core frame too.
pub fn record(
    node: &Node,
    cfg: &Config,
    origin_ns: u64,
    end_ns: u64,
    keep_cores: bool,
    stop: &Arc<AtomicBool>,
) -> Result<WmrRecording, String> {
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
    Ok(WmrRecording {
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
            keep(&mut self.truths, TRUTH_KEPT, t);
        }
        while let Ok(Some(s)) = p.slave.receive() {
            keep(&mut self.slaves, SLAVE_KEPT, s);
        }
        while let Ok(Some(m)) = p.master.receive() {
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
        let d = self.truths.back();
        let m = self.master.as_ref();
        let s = self.slaves.back();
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
        self.trace.push(&[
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
        ]);
        self.rows += 1;
    }
}
