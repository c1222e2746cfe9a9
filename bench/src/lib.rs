//! teleop-bench: the numbers a lab needs before it trusts the runtime with
//! a haptic servo, each measured side by side with a baseline in the same
//! run (a shared VM with host steal is too noisy for absolute figures).
//!
//! 1. [`jitter`]: wake-up lateness of the runtime's periodic executor at
//!    1 kHz against `cyclictest`, interleaved, idle and loaded, plus the
//!    naive relative-sleep loop.
//! 2. [`ipc`]: one-way latency of the typed iceoryx2 topics against raw
//!    iceoryx2, crossbeam-channel and UDP loopback.
//! 3. [`step`]: the cost of one step of each control law, allocations
//!    counted.
//! 4. [`rtf`]: the simulator's real-time factor per scenario.
//! 5. [`e2e`]: haptic sample to UAV command through the `teleop run`
//!    wiring, against its structural bound.
//!
//! [`runner::run`] runs the parts asked for and [`check`] holds the report
//! to the deadlines of the [`config`]; the `teleop-bench` binary writes it
//! as JSON, Markdown and a PNG. [`inject`] puts faults into what is
//! measured, to show each check failing.

pub mod check;
pub mod child;
pub mod config;
pub mod cyclictest;
pub mod e2e;
pub mod inject;
pub mod ipc;
pub mod jitter;
pub mod plot;
pub mod report;
pub mod rtf;
pub mod runner;
pub mod stats;
pub mod step;
