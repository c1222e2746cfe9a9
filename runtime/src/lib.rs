//! teleop-runtime: runs the control loops of teleop on real-time threads
//! (the threads themselves, their deadlines and the systemd watchdog are
//! `teleop-rt`'s).
//!
//! - [`loops`]: the plant (hardware in the loop), master, virtual-point and
//!   flight loops, wired through iceoryx2 topics and the driver traits.
//! - [`link`]: the network link between master and slave: one
//!   `Transport` interface, the channel model (lockstep or emulated on
//!   `CLOCK_MONOTONIC`) and Zenoh with mutual TLS (feature `zenoh`), the
//!   relay that moves wire-format packets, the loops' decoding receiver.
//! - [`config`]: the one TOML file of a run.
//! - [`run`]: roles, threads or processes, the recorder and the report of
//!   `teleop run`.
//! - [`live`]: the Foxglove WebSocket live view of `teleop run --live`.
//! - [`logging`]: the process's `tracing` log (teleop, Zenoh, iceoryx2),
//!   `--log` / `RUST_LOG`, journald-friendly under systemd.
//! - [`record`], [`replay`]: MCAP recordings, `teleop plot`, and the
//!   determinism contract of `teleop replay`.

pub mod config;
pub mod link;
pub mod live;
pub mod logging;
pub mod loops;
pub mod record;
pub mod replay;
pub mod run;
