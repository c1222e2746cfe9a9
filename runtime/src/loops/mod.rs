//! The loops of a real-time run, each a plain struct whose `tick` takes
//! the time and talks to its devices (through the driver traits) and to
//! the other loops (through iceoryx2 topics). The master, virtual-point
//! and flight loops run the roles' cores of `teleop_roles` (the very ticks
//! the lockstep simulator runs), converting topic samples and driver
//! readings to the cores' inputs and their outputs back, one conversion
//! function per type; only who advances the clock and where the samples
//! travel differ. Time crosses into the cores as `teleop_roles::Nanos`.
//!
//! After construction no tick allocates, locks or logs: bad inputs are
//! counted and put the loop in its safe state.

pub mod amplifier;
pub mod core_frames;
pub mod flight;
pub mod late_write;
pub mod master;
pub mod plant;
pub mod virtual_point;
pub mod wmr_link;
pub mod wmr_master;
pub mod wmr_plant;
pub mod wmr_slave;

/// `[f64; 3]` → nalgebra.
pub fn v3(a: &[f64; 3]) -> nalgebra::Vector3<f64> {
    nalgebra::Vector3::new(a[0], a[1], a[2])
}

/// nalgebra → `[f64; 3]`.
pub fn arr(v: &nalgebra::Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}
