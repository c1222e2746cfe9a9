//! One WMR run: the loops on their threads (or this process's role of
//! them), the relay, the recorder; joined at the end.

use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use teleop_topics::open_node;

use super::recorder::{RecordOptions, WmrRecording, record};
use super::roles::{self, WmrMasterSummary, WmrSlaveSummary};
use crate::config::WmrRunConfig;
use crate::loops::wmr_plant::WmrPlantCounts;
use crate::record::sink::TopicSink;
use crate::run::link::{LinkPlan, LinkSummary};
use crate::run::{
    Launch, LoopRow, Role, RunError, join, launch, start_live, supervise_until_end, wind_down,
};
use teleop_rt::Clock;

/// What `teleop run` of a WMR scenario was asked to do.
#[derive(Debug, Clone)]
pub struct WmrRunOptions {
    /// The configuration.
    pub cfg: Arc<WmrRunConfig>,
    /// This process's role.
    pub role: Role,
    /// How long the loops run \[s\].
    pub duration: f64,
    /// The shared start (Unix seconds), see [`crate::run::RunOptions`].
    pub start_at: Option<f64>,
    /// Keep every core frame for the recording (`--mcap`).
    pub keep_cores: bool,
    /// Serve the run live (Foxglove WebSocket) on this address; the
    /// process must run the recorder.
    pub live: Option<SocketAddr>,
}

/// Everything a WMR run produced.
#[derive(Debug)]
pub struct WmrRunResult {
    /// The role run.
    pub role: Role,
    /// The loops this process ran.
    pub loops: Vec<LoopRow>,
    /// Plant counts, if it ran here.
    pub plant: Option<WmrPlantCounts>,
    /// Master summary, if it ran here.
    pub master: Option<WmrMasterSummary>,
    /// Slave summary, if it ran here.
    pub slave: Option<WmrSlaveSummary>,
    /// The recording, if this process recorded.
    pub recording: Option<WmrRecording>,
    /// The relays' counts, if this process relayed.
    pub link: Option<LinkSummary>,
    /// This process's session id.
    pub session: u64,
    /// Dead nodes cleaned when the loops' nodes were created.
    pub cleaned_dead_nodes: u64,
    /// Stopped by SIGINT/SIGTERM.
    pub interrupted: bool,
    /// Seconds the loops ran.
    pub duration: f64,
}

/// Run `opts.role` of a WMR scenario for `opts.duration` s (or until a
/// signal).
pub fn run(opts: &WmrRunOptions) -> Result<WmrRunResult, RunError> {
    let cfg = &opts.cfg;
    let role = opts.role;
    let records = role.runs(Role::Recorder) && cfg.rt.rt.record;
    // The live view only: the `--mcap` file is written after the run,
    // from the report (`report::write_mcap`).
    let sink = start_live(opts.live, records, role)?
        .map(|live| TopicSink::empty(None, Some(live), &cfg.merged, BTreeMap::new()))
        .transpose()
        .map_err(|e| RunError::Recorder(format!("recorder: {e}")))?;
    let Launch {
        session,
        stop,
        link_stop,
        relay,
        clock,
        mut sp,
    } = launch(
        &cfg.rt,
        LinkPlan::wmr(cfg),
        role,
        opts.start_at,
        opts.duration,
    )?;
    let (start_ns, end_ns) = (sp.start_ns, sp.end_ns);
    let th = &cfg.rt.threads;
    let lp = &cfg.scenario.loops;
    // The plant leads by 20 ms and half a device period, as the UAV's:
    // each controller reads the step its force (command) then acts over
    // (the zero-order hold the PSPM books assume).
    let lead = 20_000_000 + (lp.master * 0.5e9).round() as u64;
    let plant = role
        .runs(Role::Plant)
        .then(|| {
            sp.spawn(
                "plant",
                &th.plant,
                lp.master,
                lead,
                roles::plant(cfg.clone(), lead as f64 * 1e-9),
            )
        })
        .transpose()?;
    let master = role
        .runs(Role::Master)
        .then(|| {
            sp.spawn(
                "master",
                &th.master,
                lp.master,
                0,
                roles::master(cfg.clone(), session),
            )
        })
        .transpose()?;
    let slave = role
        .runs(Role::Slave)
        .then(|| {
            sp.spawn(
                "slave",
                &th.slave,
                lp.slave,
                0,
                roles::slave(
                    cfg.clone(),
                    crate::run::slave_starts_held(role, opts.start_at),
                    session,
                ),
            )
        })
        .transpose()?;
    let recorder_stop = Arc::new(AtomicBool::new(false));
    let recorder = records
        .then(|| {
            let cfg = cfg.clone();
            let stop = recorder_stop.clone();
            let opts = RecordOptions {
                name: cfg.name.clone(),
                origin_ns: start_ns,
                end_ns,
                keep_cores: opts.keep_cores,
                sink,
            };
            std::thread::Builder::new()
                .name("tp-recorder".into())
                .spawn(move || {
                    let node = open_node(&cfg.rt.rt.namespace, "recorder")
                        .map_err(|e| format!("recorder: {e}"))?;
                    record(&node, &cfg.scenario, opts, &stop)
                })
                .map_err(RunError::Spawn)
        })
        .transpose()?;
    let (sup, sup_stop) = supervise_until_end(&sp, &clock, &stop, opts.duration, None)?;
    let interrupted = stop.load(Ordering::Relaxed);
    sup_stop.store(true, Ordering::Relaxed);
    let mut loops = Vec::new();
    let mut cleaned = 0;
    let plant = join("plant", plant, &mut loops, &mut cleaned)?;
    let master = join("master", master, &mut loops, &mut cleaned)?;
    let slave = join("slave", slave, &mut loops, &mut cleaned)?;
    let (link, recording) = wind_down(&recorder_stop, &link_stop, relay, recorder)?;
    let _ = sup.and_then(|h| h.join().ok());
    let duration = clock.now().min(end_ns).saturating_sub(start_ns) as f64 * 1e-9;
    Ok(WmrRunResult {
        role,
        loops,
        plant,
        master,
        slave,
        recording,
        link,
        session,
        cleaned_dead_nodes: cleaned,
        interrupted,
        duration,
    })
}
