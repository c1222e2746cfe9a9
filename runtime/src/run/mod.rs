//! `teleop run`: the loops of a UAV teleoperation on real-time threads,
//! as one process (`--role all`) or one process per role (`plant`,
//! `master`, `slave`, `recorder`), all wired through iceoryx2 under the
//! run's namespace; then the same report as `teleop sim` plus the
//! per-loop deadline table.

pub mod link;
pub mod link_report;
pub mod recorder;
pub mod report;
pub mod roles;
pub mod signals;
pub mod silence;
pub mod thread;
pub mod wmr;

use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use teleop_topics::open_node;

use crate::config::{RunConfig, ThreadSpec};
use crate::live::{LiveError, LiveServer};
use crate::record::progress::RunProgress;
use crate::record::sink::TopicSink;
use recorder::Recording;
use roles::{FlightSummary, MasterSummary, VpSummary};
use teleop_rt::supervisor::{self, Heartbeat, SupervisorReport};
use teleop_rt::{Clock, MonotonicClock, RtSettings};
use thread::{LoopFailure, LoopOutcome, LoopSpec, RtLoop, spawn_loop};

/// Which part of the system this process runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Role {
    /// Every loop and the recorder, as threads of this process.
    All,
    /// The simulated devices in real time (hardware in the loop).
    Plant,
    /// The haptic servo.
    Master,
    /// The virtual environment and the flight stack.
    Slave,
    /// The recorder only (trace, figures, summary from the topics).
    Recorder,
}

impl Role {
    /// The role's name.
    pub fn name(self) -> &'static str {
        match self {
            Self::All => "all",
            Self::Plant => "plant",
            Self::Master => "master",
            Self::Slave => "slave",
            Self::Recorder => "recorder",
        }
    }

    pub(crate) fn runs(self, part: Role) -> bool {
        self == Role::All || self == part
    }
}

/// What `teleop run` was asked to do.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The configuration.
    pub cfg: Arc<RunConfig>,
    /// The role of this process.
    pub role: Role,
    /// How long the loops run \[s\].
    pub duration: f64,
    /// Also record every drained sample to this MCAP file (the process
    /// must run the recorder).
    pub mcap: Option<PathBuf>,
    /// Also serve every drained sample live (Foxglove WebSocket) on this
    /// address (the process must run the recorder).
    pub live: Option<SocketAddr>,
    /// Start the loops at this `CLOCK_REALTIME` instant (Unix seconds)
    /// instead of 0.3 s from now: processes of one run (several roles,
    /// several hosts with synchronised clocks) then share the time origin
    /// of the scenario's script (operator, `[link_cut]`).
    pub start_at: Option<f64>,
}

/// A run that could not start or ended in error.
#[derive(Debug)]
pub enum RunError {
    /// A thread could not be spawned.
    Spawn(std::io::Error),
    /// A loop failed to start (names it and why).
    Loop(&'static str, LoopFailure),
    /// A loop thread panicked.
    Panicked(&'static str),
    /// The recorder failed.
    Recorder(String),
    /// A loop ran no cycle within 5 s of the start (names it).
    NoFirstCycle(String),
    /// The live view could not start (names the address).
    Live(LiveError),
    /// The link relay could not start (names why).
    Link(String),
}

impl core::fmt::Display for RunError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Spawn(e) => write!(f, "cannot spawn a thread: {e}"),
            Self::Loop(n, e) => write!(f, "loop `{n}`: {e}"),
            Self::Panicked(n) => write!(f, "loop `{n}` panicked"),
            Self::Recorder(e) => write!(f, "{e}"),
            Self::NoFirstCycle(n) => write!(f, "loop `{n}` ran no cycle within 5 s of the start"),
            Self::Link(e) => write!(f, "{e}"),
            Self::Live(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for RunError {}

/// One loop's deadline statistics in the report.
#[derive(Debug, Clone)]
pub struct LoopRow {
    /// The loop.
    pub name: String,
    /// The loop's full report (settings' fate, histograms, steal).
    pub report: teleop_rt::LoopReport,
    /// The allocator calls of its cycles.
    pub allocations: thread::AllocationReport,
}

/// Everything a run produced.
#[derive(Debug)]
pub struct RunResult {
    /// The role run.
    pub role: Role,
    /// The loops this process ran.
    pub loops: Vec<LoopRow>,
    /// Plant counts, if it ran here.
    pub plant: Option<crate::loops::plant::PlantCounts>,
    /// Master summary, if it ran here.
    pub master: Option<MasterSummary>,
    /// Virtual-environment summary, if it ran here.
    pub vp: Option<VpSummary>,
    /// Flight summary, if it ran here.
    pub flight: Option<FlightSummary>,
    /// The recording, if this process recorded.
    pub recording: Option<Recording>,
    /// The link relays' counts, if this process relayed.
    pub link: Option<link::LinkSummary>,
    /// This process's session id (drawn at its start; every link packet
    /// its master or slave sent carried it).
    pub session: u64,
    /// The supervisor's report.
    pub supervisor: Option<SupervisorReport>,
    /// Dead nodes cleaned when the loops' nodes were created.
    pub cleaned_dead_nodes: u64,
    /// The run was stopped by SIGINT/SIGTERM before its end.
    pub interrupted: bool,
    /// Seconds the loops ran.
    pub duration: f64,
}

pub(crate) type Handle<S> = JoinHandle<Result<LoopOutcome<S>, LoopFailure>>;

/// Whether a slave starting with `role` and `start_at` begins in its hold
/// state, awaiting the operator's deliberate re-engage (device button 1),
/// exactly as after a link loss. A slave moves the vehicle at once only at
/// the run's scheduled start, which it knows from `--role all` (the loops
/// of one process start together) or from `--start-at` (the processes of
/// one run share it, and it must lie ahead). Every other start, a slave
/// restarted by hand or by systemd's `Restart=` among them, holds: it
/// cannot tell a restart from a first start, so it takes the safe side.
pub fn slave_starts_held(role: Role, start_at: Option<f64>) -> bool {
    role != Role::All && start_at.is_none()
}

fn settings(rt: &crate::config::RtPart, t: &ThreadSpec) -> RtSettings {
    RtSettings {
        name: t.name.clone(),
        cpu: t.cpu,
        priority: t.priority,
        lock_memory: rt.rt.lock_memory,
        prefault_stack_bytes: rt.rt.prefault_stack_kib * 1024,
        strict: rt.rt.strict,
    }
}

/// Spawns the loop threads of a run on a common grid and keeps their
/// heartbeats for the supervisor.
pub(crate) struct Spawner {
    pub(crate) rt: crate::config::RtPart,
    pub(crate) stop: Arc<AtomicBool>,
    pub(crate) start_ns: u64,
    pub(crate) end_ns: u64,
    pub(crate) beats: Vec<(String, Heartbeat)>,
}

impl Spawner {
    /// Spawn loop `name` on `spec`'s thread every `period` s, its first
    /// deadline `lead_ns` before the run's start.
    pub(crate) fn spawn<L, F>(
        &mut self,
        name: &'static str,
        spec: &ThreadSpec,
        period: f64,
        lead_ns: u64,
        init: F,
    ) -> Result<Handle<L::Summary>, RunError>
    where
        L: RtLoop,
        F: FnOnce(&teleop_topics::Node, f64) -> Result<L, String> + Send + 'static,
    {
        let hb = Heartbeat::new();
        self.beats.push((name.to_owned(), hb.clone()));
        let spec = LoopSpec {
            name,
            settings: settings(&self.rt, spec),
            period_ns: (period * 1e9).round() as u64,
            spin_tail_ns: spec.spin_tail_us * 1000,
            namespace: self.rt.rt.namespace.clone(),
            start_ns: self.start_ns - lead_ns,
            end_ns: self.end_ns,
            stall: self
                .rt
                .faults
                .stall_of(name)
                .map(|(at, ns)| (self.start_ns + (at * 1e9).round() as u64, ns)),
        };
        spawn_loop(spec, self.stop.clone(), hb, init).map_err(RunError::Spawn)
    }
}

/// Wait for loop `name`'s thread and file its deadline report.
pub(crate) fn join<S>(
    name: &'static str,
    h: Option<Handle<S>>,
    loops: &mut Vec<LoopRow>,
    cleaned: &mut u64,
) -> Result<Option<S>, RunError> {
    let Some(h) = h else { return Ok(None) };
    match h.join() {
        Ok(Ok(o)) => {
            *cleaned += o.cleaned_dead_nodes;
            loops.push(LoopRow {
                name: o.name.to_owned(),
                report: o.report,
                allocations: o.allocations,
            });
            Ok(Some(o.summary))
        }
        Ok(Err(e)) => Err(RunError::Loop(name, e)),
        Err(_) => Err(RunError::Panicked(name)),
    }
}

/// The live view on `addr` (`--live`), if asked for, started before any
/// loop so a taken port stops nothing; refused for a process that does
/// not record (`records`: it runs the recorder, `rt.record` is on).
pub(crate) fn start_live(
    addr: Option<SocketAddr>,
    records: bool,
    role: Role,
) -> Result<Option<LiveServer>, RunError> {
    if let (Some(addr), false) = (addr, records) {
        return Err(RunError::Recorder(format!(
            "--live {addr}: role `{}` does not record here (run `all` or `recorder` with rt.record = true)",
            role.name()
        )));
    }
    let live = addr
        .map(LiveServer::start)
        .transpose()
        .map_err(RunError::Live)?;
    if let Some(l) = &live {
        tracing::info!(
            "teleop run: live view on ws://{} (Foxglove: Open connection, Foxglove WebSocket)",
            l.local_addr()
        );
    }
    Ok(live)
}

/// Run `opts.role` for `opts.duration` seconds (or until SIGINT/SIGTERM).
pub fn run(opts: &RunOptions) -> Result<RunResult, RunError> {
    let cfg = &opts.cfg;
    let records = opts.role.runs(Role::Recorder) && cfg.rt.rt.record;
    // The MCAP file and the live server are set up before any loop
    // starts, so a bad path or a taken port stops nothing.
    let live = start_live(opts.live, records, opts.role)?;
    let sink = match &opts.mcap {
        Some(path) if !records => {
            return Err(RunError::Recorder(format!(
                "--mcap {}: role `{}` does not record here (run `all` or `recorder` with rt.record = true)",
                path.display(),
                opts.role.name()
            )));
        }
        path if path.is_some() || live.is_some() => Some(
            TopicSink::open(path.as_deref(), live, &cfg.merged, run_metadata(opts))
                .map_err(|e| RunError::Recorder(format!("recorder: {e}")))?,
        ),
        _ => None,
    };
    let recorded = sink.as_ref().and_then(TopicSink::messages_counter);
    let Launch {
        session,
        stop,
        link_stop,
        relay,
        clock,
        mut sp,
    } = launch(
        &cfg.rt,
        link::LinkPlan::uav(cfg),
        opts.role,
        opts.start_at,
        opts.duration,
    )?;
    let (start_ns, end_ns) = (sp.start_ns, sp.end_ns);
    let th = &cfg.rt.threads;
    let lp = &cfg.scenario.loops;
    let role = opts.role;
    // The plant leads by a few periods so the devices have a first sample
    // when the controllers' first ticks read them, and by half a period
    // more: the master reads the plant's newest step and its force acts
    // over the very next one, the zero-order hold its books (PSPM's D_min)
    // assume; in phase, the master read the step before and its force
    // acted one step late.
    let plant = role
        .runs(Role::Plant)
        .then(|| {
            sp.spawn(
                "plant",
                &th.plant,
                lp.master,
                20_000_000 + (lp.master * 0.5e9).round() as u64,
                roles::plant(cfg.clone()),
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
    let vp = role
        .runs(Role::Slave)
        .then(|| {
            sp.spawn(
                "virtual_point",
                &th.virtual_point,
                lp.virtual_point,
                0,
                roles::virtual_point(cfg.clone(), slave_starts_held(role, opts.start_at), session),
            )
        })
        .transpose()?;
    let flight = role
        .runs(Role::Slave)
        .then(|| {
            sp.spawn(
                "flight",
                &th.flight,
                lp.backstepping,
                0,
                roles::flight(cfg.clone()),
            )
        })
        .transpose()?;
    let recorder_stop = Arc::new(AtomicBool::new(false));
    let recorder = records
        .then(|| {
            spawn_recorder(
                cfg.clone(),
                (role == Role::All || opts.start_at.is_some()).then_some(start_ns),
                end_ns,
                &recorder_stop,
                sink,
            )
        })
        .transpose()?;

    let (sup, sup_stop) = supervise_until_end(&sp, &clock, &stop, opts.duration, recorded)?;
    let interrupted = stop.load(Ordering::Relaxed);
    sup_stop.store(true, Ordering::Relaxed);
    let mut loops = Vec::new();
    let mut cleaned = 0;
    let plant = join("plant", plant, &mut loops, &mut cleaned)?;
    let master = join("master", master, &mut loops, &mut cleaned)?;
    let vp = join("virtual_point", vp, &mut loops, &mut cleaned)?;
    let flight = join("flight", flight, &mut loops, &mut cleaned)?;
    let (link, recording) = wind_down(&recorder_stop, &link_stop, relay, recorder)?;
    let supervisor = sup.and_then(|h| h.join().ok());
    let duration = clock.now().min(end_ns).saturating_sub(start_ns) as f64 * 1e-9;
    Ok(RunResult {
        role,
        loops,
        plant,
        master,
        vp,
        flight,
        recording,
        link,
        session,
        supervisor,
        cleaned_dead_nodes: cleaned,
        interrupted,
        duration,
    })
}

/// The run's first deadline (`CLOCK_MONOTONIC` ns): `start_at` (Unix
/// seconds, at least 0.1 s ahead), or 0.3 s from now, time for every
/// thread to set itself up.
pub(crate) fn start_time(clock: &MonotonicClock, start_at: Option<f64>) -> Result<u64, RunError> {
    Ok(match start_at {
        None => clock.now() + 300_000_000,
        Some(at) => {
            let real = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0.0, |d| d.as_secs_f64());
            let ahead = at - real;
            if ahead.is_nan() || ahead < 0.1 {
                return Err(RunError::Link(format!(
                    "--start-at {at:.3}: that is {:.3} s from now; the loops need at least 0.1 s to set up",
                    ahead
                )));
            }
            clock.now() + (ahead * 1e9) as u64
        }
    })
}

/// Once every loop has run its first cycle, tell systemd and start the
/// supervisor; then wait for the end or a signal (showing progress). The
/// caller stops the supervisor (the returned flag) before joining.
pub(crate) fn supervise_until_end(
    sp: &Spawner,
    clock: &MonotonicClock,
    stop: &Arc<AtomicBool>,
    duration: f64,
    recorded: Option<Arc<std::sync::atomic::AtomicU64>>,
) -> Result<(Option<JoinHandle<SupervisorReport>>, Arc<AtomicBool>), RunError> {
    let (start_ns, end_ns) = (sp.start_ns, sp.end_ns);
    // Ready once every loop has run its first cycle; then the watchdog.
    let beats: Vec<Heartbeat> = sp.beats.iter().map(|(_, b)| b.clone()).collect();
    let sup_stop = Arc::new(AtomicBool::new(false));
    let mut sup = None;
    if !beats.is_empty() {
        let until_start = Duration::from_nanos(start_ns.saturating_sub(clock.now()));
        if supervisor::wait_first_beats(&beats, until_start + Duration::from_secs(5)).is_ok() {
            let _ = supervisor::notify_ready();
            sup = Some(
                supervisor::spawn(sp.beats.clone(), sup_stop.clone()).map_err(RunError::Spawn)?,
            );
        }
    } else {
        let _ = supervisor::notify_ready();
    }
    // Wait for the end (or a signal); stop the supervisor just before the
    // loops end so their last cycle is not taken for a stall.
    let mut progress = RunProgress::new(duration, recorded);
    while !stop.load(Ordering::Relaxed) && clock.now() + 50_000_000 < end_ns {
        std::thread::sleep(Duration::from_millis(20));
        progress.tick(clock.now().saturating_sub(start_ns) as f64 * 1e-9);
    }
    progress.finish();
    Ok((sup, sup_stop))
}

/// What [`launch`] set up.
pub(crate) struct Launch {
    /// This process's session.
    pub(crate) session: u64,
    /// SIGINT/SIGTERM.
    pub(crate) stop: Arc<AtomicBool>,
    /// Stops the relay.
    pub(crate) link_stop: Arc<AtomicBool>,
    /// The relay thread, if this role relays.
    pub(crate) relay: Option<link::LinkThread>,
    /// The run's clock.
    pub(crate) clock: MonotonicClock,
    /// The loops' spawner, on the run's grid.
    pub(crate) sp: Spawner,
}

/// The start of every run: one session per process start (drawn before
/// any loop), the stop flag, the link first (a Zenoh session that cannot
/// open stops the run before any loop starts), the common first deadline
/// and the spawner on it.
pub(crate) fn launch(
    rt: &crate::config::RtPart,
    plan: link::LinkPlan,
    role: Role,
    start_at: Option<f64>,
    duration: f64,
) -> Result<Launch, RunError> {
    let session = crate::link::session::draw().map_err(RunError::Link)?;
    let stop = signals::stop_flag();
    let link_stop = Arc::new(AtomicBool::new(false));
    let relay = link::needs_relay(role)
        .then(|| link::spawn(plan, role, link_stop.clone()))
        .transpose()
        .map_err(RunError::Link)?;
    let clock = MonotonicClock::new();
    let start_ns = start_time(&clock, start_at)?;
    let end_ns = start_ns + (duration * 1e9) as u64;
    if let Some(r) = &relay {
        r.start(start_ns);
    }
    let sp = Spawner {
        rt: rt.clone(),
        stop: stop.clone(),
        start_ns,
        end_ns,
        beats: Vec::new(),
    };
    Ok(Launch {
        session,
        stop,
        link_stop,
        relay,
        clock,
        sp,
    })
}

/// After the loops have joined: tell systemd, let the last samples reach
/// the recorder, stop it and the relay, and collect both.
pub(crate) fn wind_down<R>(
    recorder_stop: &AtomicBool,
    link_stop: &AtomicBool,
    relay: Option<link::LinkThread>,
    recorder: Option<JoinHandle<Result<R, String>>>,
) -> Result<(Option<link::LinkSummary>, Option<R>), RunError> {
    let _ = supervisor::notify_stopping();
    std::thread::sleep(Duration::from_millis(50));
    recorder_stop.store(true, Ordering::Relaxed);
    link_stop.store(true, Ordering::Relaxed);
    let link = relay.and_then(link::LinkThread::join);
    let recording = match recorder {
        Some(h) => Some(
            h.join()
                .map_err(|_| RunError::Panicked("recorder"))?
                .map_err(RunError::Recorder)?,
        ),
        None => None,
    };
    Ok((link, recording))
}

/// The `run` metadata record of an MCAP recording.
fn run_metadata(opts: &RunOptions) -> BTreeMap<String, String> {
    BTreeMap::from([
        ("role".to_owned(), opts.role.name().to_owned()),
        ("namespace".to_owned(), opts.cfg.rt.rt.namespace.clone()),
        ("duration_s".to_owned(), opts.duration.to_string()),
    ])
}

fn spawn_recorder(
    cfg: Arc<RunConfig>,
    origin: Option<u64>,
    end: u64,
    stop: &Arc<AtomicBool>,
    sink: Option<TopicSink>,
) -> Result<JoinHandle<Result<Recording, String>>, RunError> {
    let stop = stop.clone();
    std::thread::Builder::new()
        .name("tp-recorder".into())
        .spawn(move || {
            let node = open_node(&cfg.rt.rt.namespace, "recorder")
                .map_err(|e| format!("recorder: {e}"))?;
            recorder::record(&node, &cfg.scenario, origin, end, &stop, sink)
        })
        .map_err(RunError::Spawn)
}
