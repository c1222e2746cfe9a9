//! The recorder: one more iceoryx2 subscriber, never code inside a loop.
//! It samples every stream on its own schedule, so it never goes blind
//! when a process dies: an absolute-deadline timer at the trace period
//! (`run.record_period`, 10 ms) on a normal-priority thread (not a
//! real-time loop: a late wake-up delays a row, a missed one is skipped
//! and counted). Each tick it drains every stream (every sample to the
//! MCAP sink and into the tallies: minimum margins and clearances, the
//! loops' last `diag/loops` samples) and appends one trace row with the
//! simulator's columns from the newest sample of each stream. A stream
//! with no new sample for [`silent_after`] is silent: its columns are NaN
//! in that row and the span is kept ([`Silence`]); the report names the
//! spans a check could not see. The plant's `uav/truth` keeps the UAV's
//! columns flowing while the slave is dead.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use nalgebra::Vector3;
use teleop_control::master::HapticMaster;
use teleop_sim::scenario::uav::balance::{Balance, BooksSample};
use teleop_sim::scenario::uav::teleop::{COLUMNS, Config, Tally, clearance};
use teleop_sim::summary::PacketCounts;
use teleop_sim::trace::Trace;
use teleop_topics::{
    FlightInputs, HapticState, LoopDiag, MasterInputs, MasterState, Node, OpenError,
    UavEstimateSample, UavTruth, VpInputs, VpState, streams,
};

use super::silence::{Silence, StreamWatch, silent_after};
use crate::loops::v3;
use crate::record::core_frames::CoreChannels;
use crate::record::core_starts::CORES_METADATA;
use crate::record::json::JsonMessage;
use crate::record::run_trace::RunTrace;
use crate::record::sink::TopicSink;
use teleop_roles::Nanos;
use teleop_rt::{Clock, MonotonicClock, Periodic};

/// Master states and device states kept to pair them for the storage
/// check (the master's state names the device reading it used).
const PAIRING: usize = 16;

/// The trace begins once every stream of its columns has been heard, or
/// this long after its origin at the latest (a stream that never comes is
/// then silent from the start) \[s\].
const START_GRACE: f64 = 1.0;

/// The streams whose columns make the trace, in [`Watches`] order.
const TRACED: usize = 4;

/// What the recorder hands back.
#[derive(Debug, Clone)]
pub struct Recording {
    /// The trace (columns of [`COLUMNS`]).
    pub trace: Trace,
    /// The tallies the trace cannot give (minimum over every sample seen).
    pub tally: Tally,
    /// The last `diag/loops` sample of each loop, by name.
    pub diag: BTreeMap<String, LoopDiag>,
    /// Samples lost to the recorder's buffers, per stream (sequence gaps:
    /// the recorder was not scheduled in time; the loops are unaffected).
    pub gaps: BTreeMap<&'static str, u64>,
    /// Samples whose sequence number was not above the last one seen, over
    /// every recorded stream (iceoryx2 delivers in order: expected 0).
    pub out_of_order: u64,
    /// Times a stream's numbering restarted (a publisher's process was
    /// restarted).
    pub restarts: u64,
    /// Rows written.
    pub rows: u64,
    /// Trace periods the recorder woke too late for (skipped, no row).
    pub missed_rows: u64,
    /// The spans in which a stream was silent (its columns NaN), in
    /// stream order.
    pub silences: Vec<Silence>,
    /// Why the MCAP file ended early (names the file), if it did.
    pub mcap_error: Option<String>,
}

struct Ports {
    haptic: teleop_topics::Subscriber<HapticState>,
    master: teleop_topics::Subscriber<MasterState>,
    inputs: teleop_topics::Subscriber<MasterInputs>,
    truth: teleop_topics::Subscriber<UavTruth>,
    vp: teleop_topics::Subscriber<VpState>,
    vp_inputs: teleop_topics::Subscriber<VpInputs>,
    estimate: teleop_topics::Subscriber<UavEstimateSample>,
    flight_inputs: teleop_topics::Subscriber<FlightInputs>,
    diag: teleop_topics::Subscriber<LoopDiag>,
}

fn open(node: &Node) -> Result<Ports, OpenError> {
    Ok(Ports {
        haptic: node.subscriber(&streams::HAPTIC_STATE)?,
        master: node.subscriber(&streams::MASTER_STATE)?,
        inputs: node.subscriber(&streams::MASTER_INPUTS)?,
        truth: node.subscriber(&streams::UAV_TRUTH)?,
        vp: node.subscriber(&streams::VP_STATE)?,
        vp_inputs: node.subscriber(&streams::VP_INPUTS)?,
        estimate: node.subscriber(&streams::UAV_ESTIMATE)?,
        flight_inputs: node.subscriber(&streams::FLIGHT_INPUTS)?,
        diag: node.subscriber(&streams::DIAG_LOOPS)?,
    })
}

/// Record until `stop` is set, then drain once more. `t_origin_ns` is the
/// trace's time zero (the run's start; `None`: the first sample's time),
/// `t_end_ns` the run's end: no row after it (the samples of the loops'
/// last moments still go to the sink).
/// Every drained sample also goes to `sink` (an MCAP file) if given; a
/// write error there ends the file (never the loops, nor the trace and
/// report, which are in memory) and is kept in [`Recording::mcap_error`]
/// naming the file.
pub fn record(
    node: &Node,
    cfg: &Config,
    t_origin_ns: Option<u64>,
    t_end_ns: u64,
    stop: &Arc<AtomicBool>,
    sink: Option<TopicSink>,
) -> Result<Recording, String> {
    let mut p = open(node).map_err(|e| format!("recorder: {e}"))?;
    let mut sink = sink;
    // Every tick of the three cores, for `teleop replay`.
    let mut cores = CoreChannels::open(
        node,
        &[
            &streams::CORE_HAPTIC_MASTER,
            &streams::CORE_VIRTUAL_ENVIRONMENT,
            &streams::CORE_FLIGHT,
        ],
        sink.as_mut(),
    )?;
    let e0 = HapticMaster::new(cfg.master, Vector3::zeros())
        .map_err(|e| format!("recorder: master: {e}"))?
        .energy();
    // The trace, the 3-D view and what `teleop plot` reads, in the sink.
    let (run_trace, begin_error) = match sink
        .as_mut()
        .map(|s| RunTrace::begin(s, super::report::NAME, cfg))
    {
        Some(Ok(t)) => (Some(t), None),
        Some(Err(e)) => (None, Some(format!("recorder: {e}"))),
        None => (None, None),
    };
    let clock = MonotonicClock::new();
    let period_ns = Nanos::from_secs(cfg.run.record_period).0.max(1);
    let first = t_origin_ns.map_or_else(|| clock.now(), |o| o.max(clock.now()));
    let mut timer = Periodic::with_start(clock, period_ns, first)
        .map_err(|e| format!("recorder: run.record_period: {e}"))?;
    let mut r = Recorder {
        cfg,
        e0,
        origin: t_origin_ns,
        end: t_end_ns,
        trace: Trace::new(COLUMNS),
        tally: Tally {
            // V_m(0) = 0: the device starts at rest at the centre, ȳ = 0.
            balance: Balance::new(e0),
            min_vp_clearance: f64::INFINITY,
            min_uav_clearance: f64::INFINITY,
            ..Default::default()
        },
        haptic: Vec::with_capacity(PAIRING),
        masters: Vec::with_capacity(PAIRING),
        truth: None,
        vp: None,
        storage_margin: 0.0,
        port_margin: e0,
        publisher_restarts: [0; 2],
        // The books begin at the first paired sample: a recorder started
        // mid-run (restarted) sees the loops' books from there.
        new_books: true,
        diag: BTreeMap::new(),
        watches: Watches::new(cfg),
        began: false,
        kept_rows: 0,
        sink,
        run_trace,
        mcap_error: begin_error,
    };
    loop {
        let stopping = stop.load(Ordering::Relaxed);
        timer.wait_next();
        r.drain(&mut p);
        r.drain_cores(&mut cores);
        r.row(timer.clock().now());
        if stopping {
            break;
        }
    }
    let missed_rows = timer.stats().missed;
    if let Some(s) = &mut r.sink
        && !cores.starts().roles.is_empty()
        && let Err(e) = s.metadata(CORES_METADATA, cores.starts().to_metadata())
    {
        r.mcap_error.get_or_insert(format!("recorder: {e}"));
    }
    let mut gaps = BTreeMap::from([
        (streams::HAPTIC_STATE.name, p.haptic.stats().gaps),
        (streams::MASTER_STATE.name, p.master.stats().gaps),
        (streams::MASTER_INPUTS.name, p.inputs.stats().gaps),
        (streams::UAV_TRUTH.name, p.truth.stats().gaps),
        (streams::VP_STATE.name, p.vp.stats().gaps),
        (streams::VP_INPUTS.name, p.vp_inputs.stats().gaps),
        (streams::UAV_ESTIMATE.name, p.estimate.stats().gaps),
        (streams::FLIGHT_INPUTS.name, p.flight_inputs.stats().gaps),
    ]);
    gaps.extend(cores.gaps());
    let stats = [
        p.haptic.stats(),
        p.master.stats(),
        p.inputs.stats(),
        p.truth.stats(),
        p.vp.stats(),
        p.vp_inputs.stats(),
        p.estimate.stats(),
        p.flight_inputs.stats(),
    ];
    let out_of_order = stats.iter().map(|s| s.out_of_order).sum();
    let restarts = stats.iter().map(|s| s.restarts).sum();
    if let Some(s) = r.sink.take()
        && let Err(e) = s.finish()
    {
        r.mcap_error.get_or_insert(format!("recorder: {e}"));
    }
    Ok(r.finish(gaps, out_of_order, restarts, missed_rows))
}

struct Recorder<'a> {
    cfg: &'a Config,
    e0: f64,
    origin: Option<u64>,
    end: u64,
    trace: Trace,
    tally: Tally,
    haptic: Vec<HapticState>,
    masters: Vec<MasterState>,
    truth: Option<UavTruth>,
    vp: Option<VpState>,
    storage_margin: f64,
    port_margin: f64,
    /// The numbering restarts seen of `haptic/state` and `master/state`.
    publisher_restarts: [u64; 2],
    /// The next paired sample starts new energy books.
    new_books: bool,
    diag: BTreeMap<String, LoopDiag>,
    watches: Watches,
    /// The first row is written.
    began: bool,
    /// Rows up to the last one at which a traced stream was live (the
    /// trace is cut there at the end: nothing ran after it).
    kept_rows: usize,
    sink: Option<TopicSink>,
    run_trace: Option<RunTrace>,
    mcap_error: Option<String>,
}

/// The streams the recorder watches for silence: the four whose columns
/// make the trace, then `uav/estimate` (no column; its silence is the
/// flight loop's).
struct Watches([StreamWatch; TRACED + 1]);

impl Watches {
    const HAPTIC: usize = 0;
    const MASTER: usize = 1;
    const TRUTH: usize = 2;
    const VP: usize = 3;
    const ESTIMATE: usize = 4;

    fn new(cfg: &Config) -> Self {
        let w = |name, period| StreamWatch::new(name, silent_after(period, cfg.run.record_period));
        let l = &cfg.loops;
        Self([
            // The plant steps at the servo rate and publishes every step.
            w(streams::HAPTIC_STATE.name, l.master),
            w(streams::MASTER_STATE.name, l.master),
            w(streams::UAV_TRUTH.name, l.master),
            w(streams::VP_STATE.name, l.virtual_point),
            w(streams::UAV_ESTIMATE.name, l.backstepping),
        ])
    }
}

fn keep<T>(ring: &mut Vec<T>, v: T) {
    if ring.len() == PAIRING {
        ring.remove(0);
    }
    ring.push(v);
}

impl Recorder<'_> {
    /// Append `sample` to the sink (MCAP file, live view), if there is
    /// one. The first write error ends the file for good (said once,
    /// kept for the report); the trace and the live view go on.
    fn log<T: JsonMessage>(&mut self, sample: &T) {
        if let Some(s) = &mut self.sink
            && let Err(e) = s.write(sample)
        {
            let msg = format!("recorder: {e}");
            tracing::error!(
                "teleop run: {msg}; MCAP recording stopped, the loops and the report go on"
            );
            self.mcap_error = Some(msg);
        }
    }

    /// The trace row and the 3-D view to the sink (see [`RunTrace`]);
    /// an error is handled as in [`Recorder::log`].
    fn log_row(&mut self, t_ns: u64, row: &[f64], u: Option<&UavTruth>, p: [f64; 3]) {
        if let (Some(s), Some(t)) = (&mut self.sink, &mut self.run_trace)
            && let Err(e) = t.write_row(s, t_ns, row, |v| {
                u.and_then(|u| v.uav_pose(t_ns, u.position, u.quaternion, p))
            })
        {
            let msg = format!("recorder: {e}");
            tracing::error!(
                "teleop run: {msg}; MCAP recording stopped, the loops and the report go on"
            );
            self.mcap_error = Some(msg);
        }
    }

    /// Every core frame waiting to the sink; an error is handled as in
    /// [`Recorder::log`].
    fn drain_cores(&mut self, cores: &mut CoreChannels) {
        if let Err(e) = cores.drain(self.sink.as_mut()) {
            let msg = format!("recorder: {e}");
            tracing::error!(
                "teleop run: {msg}; MCAP recording stopped, the loops and the report go on"
            );
            self.mcap_error = Some(msg);
        }
    }

    fn drain(&mut self, p: &mut Ports) {
        while let Ok(Some(h)) = p.haptic.receive() {
            self.log(&h);
            self.heard(Watches::HAPTIC, h.header.t_ns);
            self.new_books |= self.new_publisher(p.haptic.stats().restarts, 0);
            keep(&mut self.haptic, h);
        }
        while let Ok(Some(i)) = p.inputs.receive() {
            self.log(&i);
        }
        while let Ok(Some(m)) = p.master.receive() {
            self.log(&m);
            self.heard(Watches::MASTER, m.header.t_ns);
            self.new_books |= self.new_publisher(p.master.stats().restarts, 1);
            self.pair(&m);
            self.master_counts(&m);
            keep(&mut self.masters, m);
        }
        while let Ok(Some(u)) = p.truth.receive() {
            self.log(&u);
            self.heard(Watches::TRUTH, u.header.t_ns);
            let c = clearance(self.cfg, &v3(&u.position));
            self.tally.min_uav_clearance = self.tally.min_uav_clearance.min(c);
            self.truth = Some(u);
        }
        while let Ok(Some(d)) = p.diag.receive() {
            self.log(&d);
            self.diag.insert(d.name.as_str().to_owned(), d);
        }
        while let Ok(Some(i)) = p.vp_inputs.receive() {
            self.log(&i);
        }
        while let Ok(Some(i)) = p.flight_inputs.receive() {
            self.log(&i);
        }
        while let Ok(Some(e)) = p.estimate.receive() {
            self.log(&e);
            self.heard(Watches::ESTIMATE, e.header.t_ns);
        }
        while let Ok(Some(v)) = p.vp.receive() {
            self.log(&v);
            self.heard(Watches::VP, v.header.t_ns);
            let c = clearance(self.cfg, &v3(&v.p));
            self.tally.min_vp_clearance = self.tally.min_vp_clearance.min(c);
            self.tally.master_to_slave = PacketCounts {
                received: v.up_received,
                accepted: v.up_accepted,
                rejected: v.up_rejected,
                ..Default::default()
            };
            self.vp = Some(v);
        }
    }

    /// Whether the publisher of `haptic/state` (`which` 0: the device's
    /// plant) or `master/state` (1: the master) is a new process since the
    /// last look, from the stream's count of numbering restarts.
    fn new_publisher(&mut self, restarts: u64, which: usize) -> bool {
        let seen = std::mem::replace(&mut self.publisher_restarts[which], restarts);
        restarts != seen
    }

    /// A sample of stream `i` stamped `t_ns`; the first sample of any
    /// stream is the trace's origin if the run's start is not known.
    fn heard(&mut self, i: usize, t_ns: u64) {
        self.origin.get_or_insert(t_ns);
        self.watches.0[i].heard(t_ns);
    }

    /// The counts travel in the states themselves: the last one seen is
    /// the run's.
    fn master_counts(&mut self, m: &MasterState) {
        self.tally.pspm_accepted = m.accepted;
        self.tally.pspm_modulated = m.modulated;
        self.tally.master_energy_final = m.energy;
        self.tally.slave_to_master = PacketCounts {
            accepted: m.accepted,
            rejected: m.rejected,
            modulated: m.modulated,
            ..Default::default()
        };
    }

    /// (4.39) and Th. 4.2 i) on a master state and the device state it
    /// read ([`Balance`], as the simulator checks them).
    fn pair(&mut self, m: &MasterState) {
        // Cumulative: the newest is the run's.
        self.tally.pspm_deficit = Some(m.deficit);
        let Some(h) = self
            .haptic
            .iter()
            .rev()
            .find(|h| h.header.t_ns.abs_diff(m.reading_t_ns) < 50_000)
        else {
            return;
        };
        let books = BooksSample {
            port: h.port_energy,
            device: h.device_energy,
            spring: m.spring_energy,
            energy: m.energy,
            pending: m.pending_dissipation,
        };
        // A new master (its own reservoir) or a new device (its own port
        // integral) starts new books: each is checked from its own start.
        self.storage_margin = if std::mem::take(&mut self.new_books) {
            self.tally.balance.restart(&books)
        } else {
            self.tally.balance.sample(&books)
        };
        self.port_margin = h.port_energy + self.e0 - m.energy - m.pending_dissipation;
    }

    /// The row read at `now_ns`: the newest sample of each live stream,
    /// NaN for the columns of a silent one.
    fn row(&mut self, now_ns: u64) {
        let Some(origin) = self.origin.filter(|o| now_ns >= *o && now_ns < self.end) else {
            return;
        };
        let t = Nanos(now_ns - origin).secs();
        let w = &self.watches.0;
        let ready = w[..TRACED].iter().all(StreamWatch::seen) || t >= START_GRACE;
        if !(self.began || ready) {
            return;
        }
        self.began = true;
        let mut live = [false; TRACED + 1];
        for (l, w) in live.iter_mut().zip(self.watches.0.iter_mut()) {
            *l = w.row(t, now_ns);
        }
        let h = self.haptic.last().filter(|_| live[Watches::HAPTIC]);
        let m = self.masters.last().filter(|_| live[Watches::MASTER]);
        let u = self.truth.as_ref().filter(|_| live[Watches::TRUTH]);
        let v = self.vp.as_ref().filter(|_| live[Watches::VP]);
        let nan3 = [f64::NAN; 3];
        let q = h.map_or(nan3, |h| h.position);
        let f = h.map_or(nan3, |h| h.human_force);
        let tau = m.map_or(nan3, |m| m.tau);
        let ybar = m.map_or(nan3, |m| m.ybar);
        let x = u.map_or(nan3, |u| u.position);
        let xd = u.map_or(nan3, |u| u.velocity);
        let p = v.map_or(nan3, |v| v.p);
        let pd = v.map_or(nan3, |v| v.p_dot);
        let g = v.map_or(nan3, |v| v.gradient);
        let or_nan = |o: Option<f64>| o.unwrap_or(f64::NAN);
        let port = or_nan(h.map(|h| h.port_energy));
        let cfg = self.cfg;
        let (xv, pv) = (v3(&x), v3(&p));
        let row = [
            t,
            q[0],
            q[1],
            q[2],
            f[0],
            f[1],
            f[2],
            tau[0],
            tau[1],
            tau[2],
            x[0],
            x[1],
            x[2],
            p[0],
            p[1],
            p[2],
            xd[0],
            xd[1],
            xd[2],
            pd[0],
            pd[1],
            pd[2],
            g[0],
            g[1],
            g[2],
            ybar[0],
            ybar[1],
            ybar[2],
            or_nan(m.map(|m| m.energy)),
            port,
            or_nan((h.is_some() && m.is_some()).then_some(self.port_margin)),
            or_nan((h.is_some() && m.is_some()).then_some(self.storage_margin)),
            or_nan(v.map(|_| clearance(cfg, &pv))),
            or_nan(u.map(|_| clearance(cfg, &xv))),
            (xv - pv).norm(),
            -x[2],
            or_nan(v.map(|v| f64::from(v.link_state))),
            or_nan(h.map(|h| v3(&h.velocity).norm())),
            or_nan(u.map(|u| u.accel_norm)),
        ];
        self.trace.push(&row);
        if live[..TRACED].iter().any(|l| *l) {
            self.kept_rows = self.trace.len();
        }
        let truth = u.copied();
        self.log_row(now_ns, &row, truth.as_ref(), p);
    }

    fn finish(
        mut self,
        gaps: BTreeMap<&'static str, u64>,
        out_of_order: u64,
        restarts: u64,
        missed_rows: u64,
    ) -> Recording {
        // Rows after every traced stream fell silent for good show a run
        // that is over (the other processes ended first): cut them.
        self.trace.truncate(self.kept_rows);
        let end = self
            .trace
            .column("t")
            .and_then(|t| t.last().copied())
            .unwrap_or(0.0);
        let silences = self
            .watches
            .0
            .iter()
            .flat_map(|w| w.silences(end))
            .filter(|s| s.to > s.from)
            .collect();
        Recording {
            trace: self.trace,
            tally: self.tally,
            diag: self.diag,
            gaps,
            out_of_order,
            restarts,
            rows: self.kept_rows as u64,
            missed_rows,
            silences,
            mcap_error: self.mcap_error,
        }
    }
}
