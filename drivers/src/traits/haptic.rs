//! Haptic master device (Phantom / Touch).

use nalgebra::Vector3;

use crate::lifecycle::Lifecycle;

/// One validated reading of the device tip.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HapticReading {
    /// Time of the reading, s (monotonic).
    pub t: f64,
    /// Tip position, m.
    pub position: Vector3<f64>,
    /// Tip velocity, m/s.
    pub velocity: Vector3<f64>,
    /// Button bit mask (bit `i` set: button `i` pressed).
    pub buttons: u32,
    /// The device's amplifier let go of the last force written (it went
    /// unrenewed past the amplifier's hold): zero force since the tip was
    /// here \[m\]. The master books the rest of that force's period as
    /// zero force. `None`: the last force is applied, or the device does
    /// not say (a real driver: its amplifier's watchdog is not observable).
    pub released_at: Option<Vector3<f64>>,
    /// `∫τᵀdq` of the force the device's actuator really applied since it
    /// started, over its encoder positions \[J\], as its driver books it:
    /// the master books each period from it
    /// ([`HapticMaster::measured_work`](teleop_control::master::HapticMaster::measured_work)).
    /// `None`: the device does not say (the master assumes its last force
    /// held, and `released_at` where it let go).
    pub actuator_work: Option<f64>,
}

/// What the device can do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HapticLimits {
    /// Largest force the device renders, N (per axis or norm, as the
    /// backend documents); a larger command is refused.
    pub max_force: f64,
    /// Centre of the workspace, m.
    pub workspace_center: Vector3<f64>,
    /// Half extent of the workspace per axis, m; a reading outside it (with
    /// a margin the backend documents) is refused.
    pub workspace_half_extent: Vector3<f64>,
}

/// A haptic device: read position/velocity/buttons, write force.
pub trait HapticDevice: Lifecycle {
    /// The device limits.
    fn limits(&self) -> HapticLimits;
    /// Read the device at `time` (start of a cycle of length `period`).
    fn read(&mut self, time: f64, period: f64) -> Result<HapticReading, Self::Error>;
    /// Command `force` (N), held over `[time, time + period)`. Only an
    /// active device accepts it; a non-finite or too large force is
    /// refused and nothing is sent.
    fn write(&mut self, time: f64, period: f64, force: &Vector3<f64>) -> Result<(), Self::Error>;
}

impl<T: HapticDevice + ?Sized> HapticDevice for &mut T {
    fn limits(&self) -> HapticLimits {
        T::limits(self)
    }
    fn read(&mut self, time: f64, period: f64) -> Result<HapticReading, Self::Error> {
        T::read(self, time, period)
    }
    fn write(&mut self, time: f64, period: f64, force: &Vector3<f64>) -> Result<(), Self::Error> {
        T::write(self, time, period, force)
    }
}
