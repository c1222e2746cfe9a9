//! `teleop run` of a WMR scenario (ch. 3, §5.1, Fig. 5.1-5.15): the plant
//! (the 2-DOF device with the operator's hand, the robot, its world, its
//! bumper and its sonars, hardware in the loop), the WMR master (1 kHz),
//! the WMR slave (500 Hz), the link relay and the recorder, as threads of
//! one process; then the simulator's checks on the rt books and trace,
//! the per-loop deadline table and the figures.

use teleop_control::watchdog::WatchdogParams;

/// The link watchdog of both WMR cores: the control crate's documented
/// defaults (no packet for 0.5 s: the robot stops and the master's
/// set-position holds; back only on the operator's re-engage). A WMR
/// scenario has no `[watchdog]` section: its channel models never go
/// silent for 0.5 s (90 % loss at 5 ms gives a 0.5 s gap with probability
/// 0.9^100 ≈ 3e-5 per packet).
pub fn watchdog() -> WatchdogParams {
    WatchdogParams::default()
}

pub mod books;
pub mod recorder;
pub mod report;
pub mod roles;
pub mod run;
