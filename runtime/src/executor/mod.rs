//! The real-time periodic executor: an injected [`Clock`] (real or
//! simulated), the absolute-grid [`Periodic`] loop that counts and skips
//! missed periods, allocation-free deadline [`stats`], and the real-time
//! thread setup with [`spawn_periodic`].

pub mod clock;
pub mod histogram;
pub mod periodic;
pub mod pool;
pub mod rt;
pub mod stats;

pub use clock::{Clock, MonotonicClock, SimulatedClock};
pub use histogram::Histogram;
pub use periodic::{Periodic, PeriodicError, Tick};
pub use rt::{
    LoopError, LoopReport, Outcome, Refusal, RtReport, RtSettings, apply, spawn_periodic,
};
pub use stats::{CpuTimes, LoopStats, Steal, StealError, parse_proc_stat, read_cpu_times};
