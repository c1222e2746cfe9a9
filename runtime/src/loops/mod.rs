//! The loops of a real-time run, each a plain struct whose `tick` takes
//! the time and talks to its devices (through the driver traits) and to
//! the other loops (through iceoryx2 topics). They hold the same control
//! objects the lockstep simulator steps (`teleop_control`'s HapticMaster,
//! VirtualPoint, Backstepping, MocapEstimator, LinkWatchdog) with the same
//! order of operations; only who advances the clock and where the samples
//! travel differ.
//!
//! After construction no tick allocates, locks or logs: bad inputs are
//! counted and put the loop in its safe state.

pub mod amplifier;
pub mod flight;
pub mod flight_core;
pub mod master;
pub mod master_core;
pub mod plant;
pub mod session_energy;
pub mod virtual_point;
pub mod vp_core;
pub mod wmr_link;
pub mod wmr_master;
pub mod wmr_plant;
pub mod wmr_slave;

/// Nanoseconds of `CLOCK_MONOTONIC` → seconds.
pub fn secs(t_ns: u64) -> f64 {
    t_ns as f64 * 1e-9
}

/// Seconds of `CLOCK_MONOTONIC` → nanoseconds (negative and NaN map to 0).
pub fn nanos(t: f64) -> u64 {
    (t * 1e9).round().max(0.0) as u64
}

/// `[f64; 3]` → nalgebra.
pub fn v3(a: &[f64; 3]) -> nalgebra::Vector3<f64> {
    nalgebra::Vector3::new(a[0], a[1], a[2])
}

/// nalgebra → `[f64; 3]`.
pub fn arr(v: &nalgebra::Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// How many send periods of `timer` have come due by `t` (seconds), at
/// most `cap`, and advance it past `t`: a loop slower than its link's send
/// period sends that many packets at its tick, each with its own number
/// (and its own fate in the network), as the simulator does at its finer
/// step.
pub fn due_sends(timer: &mut teleop_roles::SendTimer, t: f64, cap: u64) -> u64 {
    let now = nanos(t);
    let next = timer.next_due_ns();
    if now < next || !timer.poll(now) {
        return 0;
    }
    ((now - next) / timer.period_ns() + 1).min(cap)
}
