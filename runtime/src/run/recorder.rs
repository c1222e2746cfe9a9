//! The recorder: one more iceoryx2 subscriber, never code inside a loop.
//! It sleeps on the `vp/state` wake-up event (100 Hz), then drains the
//! streams and appends one trace row with the simulator's columns, so the
//! run is reported exactly as `teleop sim` reports it. It keeps the few
//! figures the report needs over every sample it sees (minimum margins
//! and clearances) and the loops' last `diag/loops` samples.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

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

use crate::loops::{secs, v3};
use crate::record::json::JsonMessage;
use crate::record::run_trace::RunTrace;
use crate::record::sink::TopicSink;

/// Master states and device states kept to pair them for the storage
/// check (the master's state names the device reading it used).
const PAIRING: usize = 16;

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
    wake: teleop_topics::WakeListener,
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
        wake: node.wake_listener(streams::VP_STATE.name)?,
    })
}

/// Record until `stop` is set, then drain once more. `t_origin_ns` is the
/// trace's time zero (the run's start; `None`: the first sample's time).
/// Every drained sample also goes to `sink` (an MCAP file) if given; a
/// write error there ends the file (never the loops, nor the trace and
/// report, which are in memory) and is kept in [`Recording::mcap_error`]
/// naming the file.
pub fn record(
    node: &Node,
    cfg: &Config,
    t_origin_ns: Option<u64>,
    stop: &Arc<AtomicBool>,
    sink: Option<TopicSink>,
) -> Result<Recording, String> {
    let mut p = open(node).map_err(|e| format!("recorder: {e}"))?;
    let e0 = HapticMaster::new(cfg.master, Vector3::zeros())
        .map_err(|e| format!("recorder: master: {e}"))?
        .energy();
    // The trace, the 3-D view and what `teleop plot` reads, in the sink.
    let mut sink = sink;
    let (run_trace, begin_error) = match sink
        .as_mut()
        .map(|s| RunTrace::begin(s, super::report::NAME, cfg))
    {
        Some(Ok(t)) => (Some(t), None),
        Some(Err(e)) => (None, Some(format!("recorder: {e}"))),
        None => (None, None),
    };
    let mut r = Recorder {
        cfg,
        e0,
        origin: t_origin_ns,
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
        storage_margin: 0.0,
        port_margin: e0,
        diag: BTreeMap::new(),
        rows: 0,
        sink,
        run_trace,
        mcap_error: begin_error,
    };
    loop {
        let stopping = stop.load(Ordering::Relaxed);
        // Blocks in the kernel; the timeout only bounds how long a stop
        // takes to be seen when no loop is publishing.
        let _ = p.wake.wait(Duration::from_millis(200));
        r.drain(&mut p);
        if stopping {
            break;
        }
    }
    let gaps = BTreeMap::from([
        (streams::HAPTIC_STATE.name, p.haptic.stats().gaps),
        (streams::MASTER_STATE.name, p.master.stats().gaps),
        (streams::MASTER_INPUTS.name, p.inputs.stats().gaps),
        (streams::UAV_TRUTH.name, p.truth.stats().gaps),
        (streams::VP_STATE.name, p.vp.stats().gaps),
        (streams::VP_INPUTS.name, p.vp_inputs.stats().gaps),
        (streams::UAV_ESTIMATE.name, p.estimate.stats().gaps),
        (streams::FLIGHT_INPUTS.name, p.flight_inputs.stats().gaps),
    ]);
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
    Ok(r.finish(gaps, out_of_order, restarts))
}

struct Recorder<'a> {
    cfg: &'a Config,
    e0: f64,
    origin: Option<u64>,
    trace: Trace,
    tally: Tally,
    haptic: Vec<HapticState>,
    masters: Vec<MasterState>,
    truth: Option<UavTruth>,
    storage_margin: f64,
    port_margin: f64,
    diag: BTreeMap<String, LoopDiag>,
    rows: u64,
    sink: Option<TopicSink>,
    run_trace: Option<RunTrace>,
    mcap_error: Option<String>,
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
            eprintln!("teleop run: {msg}; MCAP recording stopped, the loops and the report go on");
            self.mcap_error = Some(msg);
        }
    }

    /// The trace row and the 3-D view to the sink (see [`RunTrace`]);
    /// an error is handled as in [`Recorder::log`].
    fn log_row(&mut self, t_ns: u64, row: &[f64], u: &UavTruth, v: &VpState) {
        if let (Some(s), Some(t)) = (&mut self.sink, &mut self.run_trace)
            && let Err(e) = t.write_row(s, t_ns, row, u, v)
        {
            let msg = format!("recorder: {e}");
            eprintln!("teleop run: {msg}; MCAP recording stopped, the loops and the report go on");
            self.mcap_error = Some(msg);
        }
    }

    fn drain(&mut self, p: &mut Ports) {
        while let Ok(Some(h)) = p.haptic.receive() {
            self.log(&h);
            self.origin.get_or_insert(h.header.t_ns);
            keep(&mut self.haptic, h);
        }
        while let Ok(Some(i)) = p.inputs.receive() {
            self.log(&i);
        }
        while let Ok(Some(m)) = p.master.receive() {
            self.log(&m);
            self.pair(&m);
            keep(&mut self.masters, m);
        }
        while let Ok(Some(u)) = p.truth.receive() {
            self.log(&u);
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
        }
        while let Ok(Some(v)) = p.vp.receive() {
            self.log(&v);
            let c = clearance(self.cfg, &v3(&v.p));
            self.tally.min_vp_clearance = self.tally.min_vp_clearance.min(c);
            self.row(&v);
        }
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
        self.storage_margin = self.tally.balance.sample(&books);
        self.port_margin = h.port_energy + self.e0 - m.energy - m.pending_dissipation;
    }

    fn row(&mut self, v: &VpState) {
        let (Some(h), Some(m), Some(u)) = (self.haptic.last(), self.masters.last(), self.truth)
        else {
            return;
        };
        let origin = *self.origin.get_or_insert(v.header.t_ns);
        let t = secs(v.header.t_ns.saturating_sub(origin));
        let x = v3(&u.position);
        let p = v3(&v.p);
        let q = h.position;
        let row = [
            t,
            q[0],
            q[1],
            q[2],
            h.human_force[0],
            h.human_force[1],
            h.human_force[2],
            m.tau[0],
            m.tau[1],
            m.tau[2],
            x.x,
            x.y,
            x.z,
            p.x,
            p.y,
            p.z,
            u.velocity[0],
            u.velocity[1],
            u.velocity[2],
            v.p_dot[0],
            v.p_dot[1],
            v.p_dot[2],
            v.gradient[0],
            v.gradient[1],
            v.gradient[2],
            m.ybar[0],
            m.ybar[1],
            m.ybar[2],
            m.energy,
            h.port_energy,
            self.port_margin,
            self.storage_margin,
            clearance(self.cfg, &p),
            clearance(self.cfg, &x),
            (x - p).norm(),
            -x.z,
            f64::from(v.link_state),
            v3(&h.velocity).norm(),
            u.accel_norm,
        ];
        self.trace.push(&row);
        self.rows += 1;
        // The counts travel in the states themselves: the last one seen
        // is the run's.
        self.tally.pspm_accepted = m.accepted;
        self.tally.pspm_modulated = m.modulated;
        self.tally.master_energy_final = m.energy;
        self.tally.master_to_slave = PacketCounts {
            received: v.up_received,
            accepted: v.up_accepted,
            rejected: v.up_rejected,
            ..Default::default()
        };
        self.tally.slave_to_master = PacketCounts {
            accepted: m.accepted,
            rejected: m.rejected,
            modulated: m.modulated,
            ..Default::default()
        };
        self.log_row(v.header.t_ns, &row, &u, v);
    }

    fn finish(
        self,
        gaps: BTreeMap<&'static str, u64>,
        out_of_order: u64,
        restarts: u64,
    ) -> Recording {
        Recording {
            trace: self.trace,
            tally: self.tally,
            diag: self.diag,
            gaps,
            out_of_order,
            restarts,
            rows: self.rows,
            mcap_error: self.mcap_error,
        }
    }
}
