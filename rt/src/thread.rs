//! Real-time thread settings (name, CPU pinning, `SCHED_FIFO`, `mlockall`,
//! stack pre-touch) applied inside the loop's own thread, and
//! [`spawn_periodic`], which runs a [`Periodic`] loop on such a thread.
//!
//! A refused setting is reported once, plainly, in the [`RtReport`] and the
//! loop runs on; with [`RtSettings::strict`] the refusal is an error
//! instead.

use std::ffi::CString;
use std::fmt;
use std::ops::ControlFlow;
use std::sync::Arc;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use thread_priority::{
    RealtimeThreadSchedulePolicy, ThreadPriority, ThreadPriorityValue, ThreadSchedulePolicy,
    set_thread_priority_and_policy, thread_native_id,
};

use crate::clock::{Clock, MonotonicClock};
use crate::periodic::{Periodic, PeriodicError, Tick};
use crate::stats::{LoopStats, Steal, StealError, read_cpu_times};

/// How a real-time loop thread is set up.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RtSettings {
    /// Thread name (the kernel keeps the first 15 bytes).
    pub name: String,
    /// CPU to pin the thread to, if any.
    pub cpu: Option<usize>,
    /// `SCHED_FIFO` priority (1..=99), if any; `None` keeps the normal
    /// scheduler.
    pub priority: Option<u8>,
    /// Lock all current and future memory of the process
    /// (`mlockall(MCL_CURRENT | MCL_FUTURE)`, done once per process).
    pub lock_memory: bool,
    /// Bytes of stack to touch at start-up so the loop never page-faults on
    /// its stack (0 for none).
    pub prefault_stack_bytes: usize,
    /// Make every refusal an error instead of a line in the report.
    pub strict: bool,
}

impl RtSettings {
    /// Settings that ask for nothing but a name (normal scheduler, no pin,
    /// no memory lock, no pre-touch).
    pub fn unprivileged(name: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            cpu: None,
            priority: None,
            lock_memory: false,
            prefault_stack_bytes: 0,
            strict: false,
        }
    }
}

/// A setting the system refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// The name has an interior NUL byte.
    NameInvalid,
    /// `pthread_setname_np` failed with this errno.
    Name {
        /// The error number.
        errno: i32,
    },
    /// `sched_setaffinity` to this CPU failed (no such CPU, or outside the
    /// process's cpuset).
    Affinity {
        /// The CPU asked for.
        cpu: usize,
    },
    /// The priority is outside `SCHED_FIFO`'s range 1..=99.
    FifoPriority {
        /// The priority asked for.
        priority: u8,
    },
    /// `sched_setscheduler(SCHED_FIFO)` failed with this errno.
    Fifo {
        /// The priority asked for.
        priority: u8,
        /// The error number.
        errno: i32,
    },
    /// `mlockall` failed with this errno.
    Mlock {
        /// The error number.
        errno: i32,
    },
}

/// The symbolic name of the error numbers these calls return.
fn errno_name(errno: i32) -> String {
    match errno {
        libc::EPERM => "EPERM".into(),
        libc::EINVAL => "EINVAL".into(),
        libc::ENOMEM => "ENOMEM".into(),
        libc::EAGAIN => "EAGAIN".into(),
        libc::ESRCH => "ESRCH".into(),
        libc::ERANGE => "ERANGE".into(),
        e => format!("errno {e}"),
    }
}

impl fmt::Display for Refusal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Refusal::NameInvalid => write!(f, "thread name refused: it contains a NUL byte"),
            Refusal::Name { errno } => write!(f, "thread name refused: {}", errno_name(errno)),
            Refusal::Affinity { cpu } => write!(
                f,
                "pinning to CPU {cpu} refused (no such CPU, or outside this process's cpuset)"
            ),
            Refusal::FifoPriority { priority } => {
                write!(f, "SCHED_FIFO priority {priority} refused: outside 1..=99")
            }
            Refusal::Fifo {
                priority,
                errno: libc::EPERM,
            } => write!(
                f,
                "SCHED_FIFO priority {priority} refused: EPERM (no privilege or a cgroup without \
                 RT budget: see cpu.rt_runtime_us)"
            ),
            Refusal::Fifo { priority, errno } => write!(
                f,
                "SCHED_FIFO priority {priority} refused: {}",
                errno_name(errno)
            ),
            Refusal::Mlock { errno } => {
                let why = match errno {
                    libc::ENOMEM => {
                        " (RLIMIT_MEMLOCK too low: raise it, e.g. LimitMEMLOCK=infinity)"
                    }
                    libc::EPERM => " (no privilege: needs CAP_IPC_LOCK)",
                    _ => "",
                };
                write!(f, "mlockall refused: {}{why}", errno_name(errno))
            }
        }
    }
}

impl std::error::Error for Refusal {}

/// What became of one setting.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Not asked for.
    NotRequested,
    /// Done.
    Applied,
    /// Asked for and refused.
    Refused(Refusal),
}

impl Outcome {
    fn from_result(r: Result<(), Refusal>) -> Self {
        match r {
            Ok(()) => Outcome::Applied,
            Err(e) => Outcome::Refused(e),
        }
    }
}

/// What [`apply`] did, setting by setting.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RtReport {
    /// The thread name asked for.
    pub name: String,
    /// Naming the thread.
    pub naming: Outcome,
    /// Pinning to [`RtSettings::cpu`].
    pub affinity: Outcome,
    /// The CPU asked for.
    pub cpu: Option<usize>,
    /// `SCHED_FIFO` at [`RtSettings::priority`].
    pub fifo: Outcome,
    /// The priority asked for.
    pub priority: Option<u8>,
    /// `mlockall` (process-wide: `Applied` also when an earlier call in this
    /// process did it).
    pub mlock: Outcome,
    /// Bytes of stack pre-touched.
    pub prefaulted_stack_bytes: usize,
}

impl RtReport {
    /// The refusals, in the order the settings were applied.
    pub fn refusals(&self) -> impl Iterator<Item = Refusal> + '_ {
        [self.naming, self.affinity, self.fifo, self.mlock]
            .into_iter()
            .filter_map(|o| match o {
                Outcome::Refused(r) => Some(r),
                _ => None,
            })
    }

    /// True when every requested setting was applied.
    pub fn all_applied(&self) -> bool {
        self.refusals().next().is_none()
    }
}

impl fmt::Display for RtReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let show = |o: Outcome, what: String| match o {
            Outcome::NotRequested => format!("{what}: not requested"),
            Outcome::Applied => format!("{what}: applied"),
            Outcome::Refused(r) => r.to_string(),
        };
        writeln!(f, "thread {:?}:", self.name)?;
        writeln!(f, "  {}", show(self.naming, "name".into()))?;
        let cpu = self.cpu.map_or("pin".into(), |c| format!("pin to CPU {c}"));
        writeln!(f, "  {}", show(self.affinity, cpu))?;
        let prio = self
            .priority
            .map_or("SCHED_FIFO".into(), |p| format!("SCHED_FIFO priority {p}"));
        writeln!(f, "  {}", show(self.fifo, prio))?;
        writeln!(
            f,
            "  {}",
            show(self.mlock, "mlockall(MCL_CURRENT|MCL_FUTURE)".into())
        )?;
        write!(
            f,
            "  stack pre-touched: {} KiB",
            self.prefaulted_stack_bytes / 1024
        )
    }
}

/// Names the calling thread (truncated to the kernel's 15 bytes, on a char
/// boundary).
fn set_name(name: &str) -> Result<(), Refusal> {
    let mut end = name.len().min(15);
    while !name.is_char_boundary(end) {
        end -= 1;
    }
    let c = CString::new(&name[..end]).map_err(|_| Refusal::NameInvalid)?;
    // SAFETY: pthread_self() is the calling thread, alive for the call; `c`
    // is a NUL-terminated string of at most 16 bytes, as Linux requires.
    let r = unsafe { libc::pthread_setname_np(libc::pthread_self(), c.as_ptr()) };
    if r == 0 {
        Ok(())
    } else {
        Err(Refusal::Name { errno: r })
    }
}

/// Pins the calling thread to `cpu`, refusing first (core_affinity would
/// panic on a CPU past `CPU_SETSIZE`) a CPU that is not in this process's
/// affinity mask.
fn pin(cpu: usize) -> Result<(), Refusal> {
    let allowed = core_affinity::get_core_ids().is_some_and(|ids| ids.iter().any(|c| c.id == cpu));
    if cpu < libc::CPU_SETSIZE as usize
        && allowed
        && core_affinity::set_for_current(core_affinity::CoreId { id: cpu })
    {
        Ok(())
    } else {
        Err(Refusal::Affinity { cpu })
    }
}

fn set_fifo(priority: u8) -> Result<(), Refusal> {
    let value =
        ThreadPriorityValue::try_from(priority).map_err(|_| Refusal::FifoPriority { priority })?;
    set_thread_priority_and_policy(
        thread_native_id(),
        ThreadPriority::Crossplatform(value),
        ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo),
    )
    .map_err(|e| match e {
        thread_priority::Error::OS(errno) => Refusal::Fifo { priority, errno },
        _ => Refusal::FifoPriority { priority },
    })
}

/// `mlockall(MCL_CURRENT | MCL_FUTURE)`, once per process; later calls
/// return the first call's result.
fn lock_memory() -> Result<(), Refusal> {
    static LOCKED: OnceLock<Result<(), Refusal>> = OnceLock::new();
    *LOCKED.get_or_init(|| {
        // SAFETY: mlockall takes flags only and touches no Rust memory.
        let r = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
        if r == 0 {
            Ok(())
        } else {
            Err(Refusal::Mlock {
                errno: std::io::Error::last_os_error().raw_os_error().unwrap_or(0),
            })
        }
    })
}

/// Touches `bytes` of stack below the caller, a page per frame.
#[inline(never)]
fn prefault_stack(bytes: usize) {
    const CHUNK: usize = 4096;
    let mut page = [0u8; CHUNK];
    // black_box keeps the page (and so the frame) from being optimised away.
    std::hint::black_box(&mut page);
    if bytes > CHUNK {
        prefault_stack(bytes - CHUNK);
    }
    std::hint::black_box(&page);
}

/// Applies `settings` to the calling thread: name, CPU pin, `SCHED_FIFO`,
/// `mlockall` (once per process), stack pre-touch. Each refusal is in the
/// report; with `strict`, the first one is returned as the error instead.
pub fn apply(settings: &RtSettings) -> Result<RtReport, Refusal> {
    let check = |o: Outcome| match o {
        Outcome::Refused(r) if settings.strict => Err(r),
        o => Ok(o),
    };
    let naming = check(Outcome::from_result(set_name(&settings.name)))?;
    let affinity = check(match settings.cpu {
        None => Outcome::NotRequested,
        Some(cpu) => Outcome::from_result(pin(cpu)),
    })?;
    let fifo = check(match settings.priority {
        None => Outcome::NotRequested,
        Some(p) => Outcome::from_result(set_fifo(p)),
    })?;
    let mlock = check(if settings.lock_memory {
        Outcome::from_result(lock_memory())
    } else {
        Outcome::NotRequested
    })?;
    if settings.prefault_stack_bytes > 0 {
        prefault_stack(settings.prefault_stack_bytes);
    }
    Ok(RtReport {
        name: settings.name.clone(),
        naming,
        affinity,
        cpu: settings.cpu,
        fifo,
        priority: settings.priority,
        mlock,
        prefaulted_stack_bytes: settings.prefault_stack_bytes,
    })
}

/// Why a periodic loop thread did not run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LoopError {
    /// A strict setting was refused.
    Rt(Refusal),
    /// The period is invalid.
    Period(PeriodicError),
}

impl fmt::Display for LoopError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LoopError::Rt(r) => write!(f, "strict real-time setting: {r}"),
            LoopError::Period(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for LoopError {}

/// What a periodic loop thread returns when it ends.
#[derive(Debug, Clone)]
pub struct LoopReport {
    /// What became of the real-time settings.
    pub rt: RtReport,
    /// Lateness, compute time, misses and cycles.
    pub stats: LoopStats,
    /// The period in nanoseconds.
    pub period_ns: u64,
    /// From the first deadline to the end of the last cycle, in ns.
    pub elapsed_ns: u64,
    /// CPU steal over the run (all CPUs), or why `/proc/stat` could not be
    /// read.
    pub steal: Result<Steal, StealError>,
}

impl fmt::Display for LoopReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{}", self.rt)?;
        writeln!(f, "{}", LoopStats::table_header())?;
        writeln!(f, "{}", self.stats.table_row(&self.rt.name))?;
        match &self.steal {
            Ok(s) => write!(f, "{s} over {:.3} s", self.elapsed_ns as f64 / 1e9),
            Err(e) => write!(f, "steal unknown: {e}"),
        }
    }
}

/// Runs `body` every `period` on a new thread set up by `settings`, until
/// `body` returns [`ControlFlow::Break`] or `stop` is set (checked before
/// each wait, so a stop takes effect within one period).
///
/// The settings are applied inside the new thread; `/proc/stat` is read at
/// the start and at the end, outside the loop. The loop itself only sleeps,
/// reads the clock and the stop flag, and calls `body`.
pub fn spawn_periodic<F>(
    settings: RtSettings,
    period: Duration,
    stop: Arc<AtomicBool>,
    mut body: F,
) -> std::io::Result<JoinHandle<Result<LoopReport, LoopError>>>
where
    F: FnMut(&Tick) -> ControlFlow<()> + Send + 'static,
{
    // Room for the pre-touched stack on top of what the loop needs.
    let stack = settings.prefault_stack_bytes + 2 * 1024 * 1024;
    std::thread::Builder::new()
        .name(settings.name.clone())
        .stack_size(stack)
        .spawn(move || {
            let rt = apply(&settings).map_err(LoopError::Rt)?;
            let period_ns = u64::try_from(period.as_nanos()).unwrap_or(u64::MAX);
            let start = read_cpu_times();
            let mut periodic =
                Periodic::new(MonotonicClock::new(), period_ns).map_err(LoopError::Period)?;
            let t0 = periodic.t0();
            while !stop.load(Ordering::Relaxed) {
                let tick = periodic.wait_next();
                let flow = body(&tick);
                periodic.finish_cycle();
                if flow.is_break() {
                    break;
                }
            }
            let elapsed_ns = periodic.clock().now().saturating_sub(t0);
            let end = read_cpu_times();
            let steal = start.and_then(|s| end.map(|e| Steal::between(s, e)));
            Ok(LoopReport {
                rt,
                stats: periodic.into_stats(),
                period_ns,
                elapsed_ns,
                steal,
            })
        })
}
