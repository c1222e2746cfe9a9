//! teleop-rt: the real-time layer every loop of teleop runs on, and
//! nothing of the application (no topics, no simulator, no network).
//!
//! - [`clock`]: the injected [`Clock`], the real `CLOCK_MONOTONIC` one and
//!   its simulated twin, so the executor's logic is tested without sleeping.
//! - [`periodic`]: the absolute-grid loop `t0 + k·T`
//!   (`clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)`) that counts and
//!   skips missed periods: it never drifts and never bursts.
//! - [`stats`], [`histogram`]: allocation-free lateness and compute-time
//!   histograms of a loop, and the CPU steal seen over a run.
//! - [`thread`]: the real-time thread setup (name, CPU pin, `SCHED_FIFO`,
//!   `mlockall`, stack pre-touch) whose refusals are reported plainly, and
//!   [`spawn_periodic`].
//! - [`pool`]: the pre-sized pool allocator a loop thread allocates from
//!   after its warm-up, counting what it serves.
//! - [`supervisor`]: each loop's [`Heartbeat`](supervisor::Heartbeat), the
//!   systemd watchdog supervisor and `sd_notify`.

pub mod clock;
pub mod histogram;
pub mod periodic;
pub mod pool;
pub mod stats;
pub mod supervisor;
pub mod thread;

pub use clock::{Clock, MonotonicClock, SimulatedClock};
pub use histogram::Histogram;
pub use periodic::{Periodic, PeriodicError, Tick};
pub use stats::{CpuTimes, LoopStats, Steal, StealError, parse_proc_stat, read_cpu_times};
pub use thread::{
    LoopError, LoopReport, Outcome, Refusal, RtReport, RtSettings, apply, spawn_periodic,
};
