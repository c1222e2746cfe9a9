//! One real-time loop thread of a run: set up (name, pin, `SCHED_FIFO`,
//! `mlockall`, stack pre-touch), its own iceoryx2 node, the loop object
//! built inside the thread (so its ports and buffers belong to it and are
//! locked in memory), then the absolute-deadline cycle until the run's end
//! or a stop, then the safe state.
//!
//! Per cycle the thread only sleeps, reads the clock, runs the loop's
//! tick, bumps its heartbeat and, about once a second, publishes its
//! deadline statistics on `diag/loops` (a fixed-size sample). `/proc/stat`
//! is read before and after, never inside.

use std::fmt;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;

use teleop_topics::{LoopDiag, LoopName, Node, Publisher, open_node, streams};

use teleop_roles::Nanos;
use teleop_rt::pool;
use teleop_rt::supervisor::Heartbeat;
use teleop_rt::{
    Clock, LoopReport, MonotonicClock, Periodic, Refusal, RtSettings, Steal, apply, read_cpu_times,
};

/// A loop a run drives: `tick` every period, `safe_stop` once at the end.
pub trait RtLoop {
    /// What the loop hands back when it ends (its counts, for the report).
    type Summary: Send + 'static;
    /// One cycle at `t` (seconds of `CLOCK_MONOTONIC`), `dt` seconds after
    /// the previous one (more than one period after missed deadlines).
    fn tick(&mut self, t: f64, dt: f64);
    /// Devices to their safe state.
    fn safe_stop(&mut self, t: f64);
    /// The loop's counts.
    fn summary(&self) -> Self::Summary;
}

/// How one loop thread runs.
#[derive(Debug, Clone)]
pub struct LoopSpec {
    /// Name of the loop (and of its iceoryx2 node).
    pub name: &'static str,
    /// Thread settings.
    pub settings: RtSettings,
    /// Period \[ns\].
    pub period_ns: u64,
    /// Spin-tail \[ns\] (0: none).
    pub spin_tail_ns: u64,
    /// iceoryx2 namespace of the run.
    pub namespace: String,
    /// First deadline (`CLOCK_MONOTONIC` ns): every thread of a run starts
    /// on a common grid origin.
    pub start_ns: u64,
    /// End of the run (`CLOCK_MONOTONIC` ns).
    pub end_ns: u64,
    /// An injected stall (`[faults]`): after its first tick at or after
    /// this time (`CLOCK_MONOTONIC` ns), the thread sleeps this long (ns),
    /// once.
    pub stall: Option<(u64, u64)>,
}

/// Why a loop thread did not run.
#[derive(Debug, Clone)]
pub enum LoopFailure {
    /// A strict real-time setting was refused.
    Rt(Refusal),
    /// The iceoryx2 node could not be created.
    Node(teleop_topics::NodeError),
    /// The loop could not be built (names the cause).
    Init(String),
}

impl fmt::Display for LoopFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Rt(r) => write!(f, "strict real-time setting refused: {r}"),
            Self::Node(e) => e.fmt(f),
            Self::Init(e) => f.write_str(e),
        }
    }
}

impl std::error::Error for LoopFailure {}

/// What a loop thread returns.
#[derive(Debug)]
pub struct LoopOutcome<S> {
    /// The loop's name.
    pub name: &'static str,
    /// Deadline statistics and the real-time settings' fate.
    pub report: LoopReport,
    /// Dead nodes cleaned up when this loop's node was created.
    pub cleaned_dead_nodes: u64,
    /// The allocator calls of the loop's cycles.
    pub allocations: AllocationReport,
    /// The loop's own counts.
    pub summary: S,
}

/// Spawn the loop built by `init` on its own real-time thread.
pub fn spawn_loop<L, F>(
    spec: LoopSpec,
    stop: Arc<AtomicBool>,
    heartbeat: Heartbeat,
    init: F,
) -> std::io::Result<JoinHandle<Result<LoopOutcome<L::Summary>, LoopFailure>>>
where
    L: RtLoop,
    F: FnOnce(&Node, f64) -> Result<L, String> + Send + 'static,
{
    let stack = spec.settings.prefault_stack_bytes + 2 * 1024 * 1024;
    std::thread::Builder::new()
        .name(spec.settings.name.clone())
        .stack_size(stack)
        .spawn(move || run_loop(spec, stop, heartbeat, init))
}

fn run_loop<L, F>(
    spec: LoopSpec,
    stop: Arc<AtomicBool>,
    heartbeat: Heartbeat,
    init: F,
) -> Result<LoopOutcome<L::Summary>, LoopFailure>
where
    L: RtLoop,
    F: FnOnce(&Node, f64) -> Result<L, String>,
{
    let rt = apply(&spec.settings).map_err(LoopFailure::Rt)?;
    let node = open_node(&spec.namespace, spec.name).map_err(LoopFailure::Node)?;
    let cleaned_dead_nodes = node.cleaned_dead_nodes;
    let mut diag = node
        .publisher(&streams::DIAG_LOOPS)
        .map_err(|e| LoopFailure::Init(format!("{}: {e}", spec.name)))?;
    let mut body = init(&node, Nanos(spec.start_ns).secs())
        .map_err(|e| LoopFailure::Init(format!("{}: {e}", spec.name)))?;
    // From here on the loop's small allocations (iceoryx2's per-sample
    // `Arc`) come from a pool touched now; the report says whether any
    // call still reached the system allocator.
    let pool_armed = pool::arm(POOL_BLOCKS).is_ok();
    let pool_before = pool::stats();
    let mut pool_warm = None;
    let clock = MonotonicClock::new();
    let mut periodic = Periodic::with_start(clock, spec.period_ns, spec.start_ns)
        .map_err(|e| LoopFailure::Init(format!("{}: {e}", spec.name)))?
        .with_spin_tail(spec.spin_tail_ns);
    let name = LoopName::new(spec.name);
    let per_second = (1_000_000_000 / spec.period_ns).max(1);
    let period = Nanos(spec.period_ns).secs();
    let start = read_cpu_times();
    let mut stall = spec.stall;
    while !stop.load(Ordering::Relaxed) {
        let tick = periodic.wait_next();
        if tick.deadline >= spec.end_ns {
            break;
        }
        body.tick(Nanos(tick.woke).secs(), period * (tick.missed + 1) as f64);
        if let Some((at, ns)) = stall
            && tick.woke >= at
        {
            // Fault injection only (`[faults]`, refused with real devices).
            stall = None;
            std::thread::sleep(std::time::Duration::from_nanos(ns));
        }
        heartbeat.beat();
        if tick.index % per_second == 0 {
            publish_diag(&mut diag, &periodic, name, -1.0);
            if tick.index >= WARM_UP_SECONDS * per_second && pool_warm.is_none() {
                pool_warm = Some(pool::stats());
            }
        }
        periodic.finish_cycle();
    }
    let t_end = periodic.clock().now();
    let pool_after = pool::stats();
    body.safe_stop(Nanos(t_end).secs());
    let end = read_cpu_times();
    let steal = start.and_then(|s| end.map(|e| Steal::between(s, e)));
    let fraction = steal.as_ref().map_or(-1.0, Steal::fraction);
    publish_diag(&mut diag, &periodic, name, fraction);
    let summary = body.summary();
    drop(body);
    drop(diag);
    drop(node);
    let elapsed_ns = t_end.saturating_sub(spec.start_ns);
    Ok(LoopOutcome {
        name: spec.name,
        report: LoopReport {
            rt,
            stats: periodic.into_stats(),
            period_ns: spec.period_ns,
            elapsed_ns,
            steal,
        },
        cleaned_dead_nodes,
        allocations: {
            let warm = pool_warm.unwrap_or(pool_after);
            AllocationReport {
                pool_armed,
                served: pool_after.served - pool_before.served,
                system_warm_up: warm.system() - pool_before.system(),
                system: pool_after.system() - warm.system(),
            }
        },
        summary,
    })
}

/// Blocks of [`pool::BLOCK`] bytes per loop thread.
pub const POOL_BLOCKS: usize = 1024;

/// The first seconds of cycles, in which iceoryx2 connects each port to
/// the peers that appeared (opening their shared memory allocates): the
/// report counts their allocations apart from the steady state's.
pub const WARM_UP_SECONDS: u64 = 2;

/// What a loop's cycles asked of the allocator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct AllocationReport {
    /// The thread's pool was armed (the process's global allocator is
    /// [`pool::PoolAllocator`] in the `teleop` binary).
    pub pool_armed: bool,
    /// Small blocks the pool served during the cycles.
    pub served: u64,
    /// Calls that reached the system allocator in the first
    /// [`WARM_UP_SECONDS`] of cycles (iceoryx2 connecting to new peers).
    pub system_warm_up: u64,
    /// Calls that reached the system allocator after the warm-up (0 is the
    /// goal; a peer port appearing mid-run, e.g. a restarted process,
    /// makes iceoryx2 allocate while it connects).
    pub system: u64,
}

fn publish_diag(
    diag: &mut Publisher<LoopDiag>,
    periodic: &Periodic<MonotonicClock>,
    name: LoopName,
    steal_fraction: f64,
) {
    let s = periodic.stats();
    let q = |h: &teleop_rt::Histogram| [h.p50(), h.p99(), h.p99_9(), h.max()];
    let _ = diag.publish(
        periodic.clock().now(),
        LoopDiag {
            name,
            period_ns: periodic.period(),
            cycles: s.cycles,
            missed: s.missed,
            lateness_ns: q(&s.lateness),
            compute_ns: q(&s.compute),
            steal_fraction,
            ..Default::default()
        },
    );
}
