//! Part 1: wake-up lateness of the runtime's periodic executor at 1 kHz
//! against cyclictest with the same period, priority and CPU, in
//! interleaved, counterbalanced segments (runtime, cyclictest, cyclictest,
//! runtime, runtime, cyclictest, …), idle and under
//! a load generator; plus the naive relative `thread::sleep` loop, whose
//! drift is the reason for the absolute grid.
//!
//! Each runtime segment is a child process (as each cyclictest run is):
//! [`spawn_periodic`] with `SCHED_FIFO`, the pin and `mlockall`, whose body
//! only stores the tick's lateness in a preallocated slot. The steal of
//! `/proc/stat` is read around every segment.

use std::fs::File;
use std::io::Write;
use std::ops::ControlFlow;
use std::path::Path;
use std::process::{Child, Command};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

use serde::{Deserialize, Serialize};
use teleop_rt::{
    Clock, MonotonicClock, RtReport, RtSettings, Steal, apply, read_cpu_times, spawn_periodic,
};

use crate::child::{self, ChildError};
use crate::config::{BenchConfig, JitterConfig};
use crate::cyclictest::{self, CyclictestError};
use crate::inject::Inject;
use crate::stats::{Percentiles, UsHistogram};

/// How a loop segment keeps time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Method {
    /// The runtime's executor: absolute grid, `clock_nanosleep(TIMER_ABSTIME)`.
    Executor,
    /// `thread::sleep(period)` after each wake-up (relative).
    NaiveSleep,
}

/// What became of the real-time settings of a loop.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct RtOutcome {
    /// Every requested setting applied.
    pub applied: bool,
    /// The refusals, as the runtime words them.
    pub refusals: Vec<String>,
}

impl RtOutcome {
    fn of(r: &RtReport) -> Self {
        Self {
            applied: r.all_applied(),
            refusals: r.refusals().map(|x| x.to_string()).collect(),
        }
    }
}

/// What one loop segment (child process) measured.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct LoopSegment {
    /// The real-time settings.
    pub rt: RtOutcome,
    /// Executed cycles.
    pub cycles: u64,
    /// Periods skipped (executor), or periods lost to drift (naive).
    pub missed: u64,
    /// Executor: the ticks that came after one or more skipped periods
    /// (each is one overrun, however many periods it skipped).
    pub skips: u64,
    /// Lateness (executor: wake-up − deadline; naive: wake-up − (previous
    /// wake-up + period)), 1 µs bins.
    pub histogram: UsHistogram,
    /// Naive only: how far the last wake-up is behind the grid
    /// `t0 + n·T` \[ns\].
    pub drift_ns: u64,
    /// First wake-up to last \[ns\].
    pub elapsed_ns: u64,
}

/// Runs one loop segment in this process (the child side).
pub fn run_segment(
    method: Method,
    cfg: &JitterConfig,
    cycles: u64,
    inject: Inject,
) -> Result<LoopSegment, std::io::Error> {
    let settings = RtSettings {
        name: "bench-jitter".into(),
        cpu: Some(cfg.cpu),
        priority: Some(cfg.priority),
        lock_memory: true,
        prefault_stack_bytes: 256 * 1024,
        strict: false,
    };
    let period = Duration::from_micros(cfg.period_us);
    let n = usize::try_from(cycles).unwrap_or(usize::MAX).max(1);
    let slots: Arc<[AtomicU64]> = (0..n).map(|_| AtomicU64::new(0)).collect();
    let limit = cfg.histogram_limit_us;
    match method {
        Method::Executor => {
            let body_slots = Arc::clone(&slots);
            let skips = Arc::new(AtomicU64::new(0));
            let body_skips = Arc::clone(&skips);
            let mut i = 0usize;
            let stop = Arc::new(AtomicBool::new(false));
            let clock = MonotonicClock::new();
            let handle = spawn_periodic(settings, period, stop, move |tick| {
                // The loop body: the clock read, minus the tick's deadline,
                // stored into a preallocated slot (without a fault the read
                // is tens of ns after the executor's own wake-up read, the
                // same whole µs). A fault of `--inject` busy-waits first.
                let mut now = clock.now();
                let until = now + inject.delay_ns(tick.lateness, i as u64);
                while now < until {
                    now = clock.now();
                }
                body_slots[i].store(now.saturating_sub(tick.deadline), Ordering::Relaxed);
                if tick.missed > 0 {
                    body_skips.fetch_add(1, Ordering::Relaxed);
                }
                i += 1;
                if i >= body_slots.len() {
                    ControlFlow::Break(())
                } else {
                    ControlFlow::Continue(())
                }
            })?;
            let report = handle
                .join()
                .map_err(|_| std::io::Error::other("the loop thread panicked"))?
                .map_err(std::io::Error::other)?;
            let mut histogram = UsHistogram::default();
            for s in slots.iter() {
                histogram.record_ns(s.load(Ordering::Relaxed), limit);
            }
            Ok(LoopSegment {
                rt: RtOutcome::of(&report.rt),
                cycles: report.stats.cycles,
                missed: report.stats.missed,
                skips: skips.load(Ordering::Relaxed),
                histogram,
                drift_ns: 0,
                elapsed_ns: report.elapsed_ns,
            })
        }
        Method::NaiveSleep => {
            let body_slots = Arc::clone(&slots);
            let handle = std::thread::Builder::new()
                .name("bench-naive".into())
                .stack_size(settings.prefault_stack_bytes + 2 * 1024 * 1024)
                .spawn(move || {
                    let rt = apply(&settings).map_err(std::io::Error::other)?;
                    let clock = MonotonicClock::new();
                    let t_ns = period.as_nanos() as u64;
                    let t0 = clock.now();
                    let mut prev = t0;
                    for slot in body_slots.iter() {
                        std::thread::sleep(period);
                        let now = clock.now();
                        slot.store(now.saturating_sub(prev + t_ns), Ordering::Relaxed);
                        prev = now;
                    }
                    Ok::<_, std::io::Error>((rt, t0, prev))
                })?;
            let (rt, t0, last) = handle
                .join()
                .map_err(|_| std::io::Error::other("the loop thread panicked"))??;
            let mut histogram = UsHistogram::default();
            for s in slots.iter() {
                histogram.record_ns(s.load(Ordering::Relaxed), limit);
            }
            let t_ns = period.as_nanos() as u64;
            let drift = (last - t0).saturating_sub(n as u64 * t_ns);
            Ok(LoopSegment {
                rt: RtOutcome::of(&rt),
                cycles: n as u64,
                missed: drift / t_ns,
                skips: 0,
                histogram,
                drift_ns: drift,
                elapsed_ns: last - t0,
            })
        }
    }
}

/// Whose segment comes next in a pair.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Turn {
    Runtime,
    Cyclictest,
}

/// One measured segment as the report shows it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SegmentResult {
    /// Wake-up lateness.
    pub lateness: Percentiles,
    /// Missed deadlines (the runtime's count; cyclictest's implied by its
    /// latencies: a wake-up `l` late skips `floor(l / T)` periods).
    pub missed: u64,
    /// Overruns: the runtime's ticks that came after a skip; cyclictest's
    /// wake-ups a period or more late (each skips one or more periods).
    #[serde(default)]
    pub skips: u64,
    /// Host steal during the segment, all CPUs (−1: unknown).
    pub steal: f64,
    /// The segment's samples, 1 µs bins.
    #[serde(default)]
    pub histogram: UsHistogram,
}

/// One side (runtime or cyclictest) of a condition.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Side {
    /// The segments in run order.
    pub segments: Vec<SegmentResult>,
    /// All segments' samples together.
    pub pooled: Percentiles,
    /// All segments' samples together, 1 µs bins (for the figure).
    pub histogram: UsHistogram,
    /// Missed deadlines over all segments.
    pub missed: u64,
    /// Overruns over all segments (see [`SegmentResult::skips`]).
    #[serde(default)]
    pub skips: u64,
    /// Why this side has no (or fewer) results.
    pub error: Option<String>,
}

impl Side {
    /// Adds one segment's samples, missed periods, overruns and steal.
    pub fn add(&mut self, h: &UsHistogram, missed: u64, skips: u64, steal: f64) {
        self.segments.push(SegmentResult {
            lateness: h.percentiles(),
            missed,
            skips,
            steal,
            histogram: h.clone(),
        });
        self.histogram.merge(h);
        self.pooled = self.histogram.percentiles();
        self.missed += missed;
        self.skips += skips;
    }
}

/// The naive loop of a condition.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NaiveResult {
    /// Overshoot of each relative sleep.
    pub overshoot: Percentiles,
    /// Behind the grid after `cycles` wake-ups \[ns\].
    pub drift_ns: u64,
    /// Wake-ups.
    pub cycles: u64,
    /// Host steal during it.
    pub steal: f64,
}

/// One load condition.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Condition {
    /// `idle` or `load`.
    pub name: String,
    /// The load generator's command line (empty when idle).
    pub load: String,
    /// The runtime's executor.
    pub runtime: Side,
    /// cyclictest.
    pub cyclictest: Side,
    /// The naive loop (None if it failed).
    pub naive: Option<NaiveResult>,
    /// The real-time settings of the runtime's segments (the first refusal
    /// seen, or all applied).
    pub rt: RtOutcome,
    /// Why the condition was not measured (a load generator that could not
    /// start).
    #[serde(default)]
    pub error: Option<String>,
}

/// The whole part.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JitterReport {
    /// Period \[µs\].
    pub period_us: u64,
    /// Priority and CPU of both loops.
    pub priority: u8,
    /// CPU.
    pub cpu: usize,
    /// cyclictest's version, or why it is absent.
    pub cyclictest: Result<String, String>,
    /// The conditions measured.
    pub conditions: Vec<Condition>,
    /// Notes (load generator missing, PM QoS not held, …).
    pub notes: Vec<String>,
}

/// `/dev/cpu_dma_latency` held at 0 µs while it is open: cyclictest does
/// this for itself, so the bench does it for both sides.
struct PmQos(#[allow(dead_code)] File);

impl PmQos {
    fn hold() -> Result<Self, std::io::Error> {
        let mut f = File::options().write(true).open("/dev/cpu_dma_latency")?;
        f.write_all(&0i32.to_ne_bytes())?;
        Ok(Self(f))
    }
}

/// The load generator, in a process group of its own, killed (group and
/// all) when dropped.
struct Load(Child);

impl Load {
    fn start(cmd: &[String], seconds: u64) -> Result<Self, std::io::Error> {
        use std::os::unix::process::CommandExt;
        let (prog, args) = cmd
            .split_first()
            .ok_or_else(|| std::io::Error::other("empty load command"))?;
        let mut c = Command::new(prog);
        c.args(args).process_group(0);
        if Path::new(prog)
            .file_name()
            .is_some_and(|n| n == "stress-ng")
        {
            // A safety net should the bench die before it kills the load.
            c.args(["--timeout", &format!("{}s", seconds + 30)]);
        }
        Ok(Self(c.stdin(std::process::Stdio::null()).spawn()?))
    }
}

impl Drop for Load {
    fn drop(&mut self) {
        let pid = self.0.id() as libc::pid_t;
        // SAFETY: kill takes plain integers; the group is the one this
        // child leads (process_group(0) above), so only it and its workers
        // are signalled.
        unsafe {
            libc::kill(-pid, libc::SIGTERM);
        }
        let _ = self.0.wait();
    }
}

fn steal_between(f: impl FnOnce()) -> f64 {
    let a = read_cpu_times();
    f();
    let b = read_cpu_times();
    match (a, b) {
        (Ok(a), Ok(b)) => Steal::between(a, b).fraction(),
        _ => -1.0,
    }
}

fn segment_child(
    method: Method,
    cycles: u64,
    cfg: &JitterConfig,
    inject: Inject,
) -> Result<LoopSegment, ChildError> {
    let mut cmd = child::self_command("__jitter-segment")?;
    cmd.arg(match method {
        Method::Executor => "executor",
        Method::NaiveSleep => "naive",
    })
    .arg(cycles.to_string())
    .arg(serde_json::to_string(cfg).map_err(|_| ChildError::Output)?)
    .arg(serde_json::to_string(&inject).map_err(|_| ChildError::Output)?);
    // Generous: every period could be missed once, plus start-up.
    let timeout = Duration::from_micros(cfg.period_us * cycles * 4) + Duration::from_secs(30);
    child::run_json(&mut cmd, timeout)
}

/// Runs the part: for each condition, `pairs` × (runtime, cyclictest)
/// segments, then the naive loop.
pub fn run(cfg: &BenchConfig, quick: bool, out: &Path, inject: Inject) -> JitterReport {
    let j = &cfg.jitter;
    let seg = j.segments.pick(quick);
    let mut notes = Vec::new();
    let _qos = match PmQos::hold() {
        Ok(q) => Some(q),
        Err(e) => {
            notes.push(format!(
                "/dev/cpu_dma_latency not held at 0 for the runtime's segments: {e}"
            ));
            None
        }
    };
    let mut version: Result<String, String> = Err("not run".into());
    let mut conditions = Vec::new();
    let mut names = vec!["idle"];
    if !j.load_command.is_empty() {
        names.push("load");
    }
    let condition_secs = (2 * seg.pairs as u64 + 1) * seg.cycles * j.period_us / 1_000_000 + 10;
    for name in names {
        let _load = if name == "load" {
            match Load::start(&j.load_command, condition_secs) {
                Ok(l) => {
                    // Let the workers start.
                    std::thread::sleep(Duration::from_millis(500));
                    Some(l)
                }
                Err(e) => {
                    conditions.push(Condition {
                        name: name.into(),
                        load: j.load_command.join(" "),
                        runtime: Side::default(),
                        cyclictest: Side::default(),
                        naive: None,
                        rt: RtOutcome::default(),
                        error: Some(format!(
                            "load generator `{}` could not be started ({e}): \
                             apt-get install stress-ng",
                            j.load_command.join(" ")
                        )),
                    });
                    continue;
                }
            }
        } else {
            None
        };
        eprintln!(
            "jitter [{name}]: {} x (runtime, cyclictest) x {} cycles",
            seg.pairs, seg.cycles
        );
        let mut runtime = Side::default();
        let mut ct = Side::default();
        let mut rt = RtOutcome {
            applied: true,
            refusals: Vec::new(),
        };
        for pair in 0..seg.pairs {
            // Counterbalanced (A B, B A, A B, ...): whatever the order
            // itself does to a segment falls on both sides alike.
            let order = if pair % 2 == 0 {
                [Turn::Runtime, Turn::Cyclictest]
            } else {
                [Turn::Cyclictest, Turn::Runtime]
            };
            for turn in order {
                if turn == Turn::Runtime {
                    let mut result = Err(ChildError::Output);
                    let steal = steal_between(|| {
                        result = segment_child(Method::Executor, seg.cycles, j, inject)
                    });
                    match result {
                        Ok(s) => {
                            if !s.rt.applied && rt.applied {
                                rt = s.rt.clone();
                            }
                            runtime.add(&s.histogram, s.missed, s.skips, steal);
                        }
                        Err(e) => runtime.error = Some(e.to_string()),
                    }
                    continue;
                }
                let json = out.join(format!("cyclictest-{name}-{pair}.json"));
                let mut result = Err(CyclictestError::Missing);
                let steal = steal_between(|| {
                    result = cyclictest::run(
                        j.priority,
                        j.cpu,
                        j.period_us,
                        seg.cycles,
                        j.histogram_limit_us,
                        &json,
                    )
                });
                match result {
                    Ok(r) => {
                        version = Ok(r.version.clone());
                        let missed = r.histogram.implied_missed(j.period_us);
                        let skips = r.histogram.at_least(j.period_us);
                        ct.add(&r.histogram, missed, skips, steal);
                    }
                    Err(e) => {
                        if version.is_err() {
                            version = Err(e.to_string());
                        }
                        ct.error = Some(e.to_string());
                    }
                }
            }
        }
        let mut naive = None;
        let mut result = Err(ChildError::Output);
        let steal = steal_between(|| {
            result = segment_child(Method::NaiveSleep, seg.cycles, j, Inject::default())
        });
        match result {
            Ok(s) => {
                naive = Some(NaiveResult {
                    overshoot: s.histogram.percentiles(),
                    drift_ns: s.drift_ns,
                    cycles: s.cycles,
                    steal,
                })
            }
            Err(e) => notes.push(format!("naive loop [{name}]: {e}")),
        }
        conditions.push(Condition {
            name: name.into(),
            load: if name == "load" {
                j.load_command.join(" ")
            } else {
                String::new()
            },
            runtime,
            cyclictest: ct,
            naive,
            rt,
            error: None,
        });
    }
    JitterReport {
        period_us: j.period_us,
        priority: j.priority,
        cpu: j.cpu,
        cyclictest: version,
        conditions,
        notes,
    }
}
