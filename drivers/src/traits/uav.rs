//! Quadrotor UAV commanded by collective thrust and body rates.

use crate::lifecycle::Lifecycle;

/// Collective thrust and body rates, the input of (4.15): the law's own
/// command type (a driver writes `thrust` and `body_rates`; the law's
/// `flags` are for the loop's counts).
pub use teleop_control::uav::UavCommand;

/// Validated vehicle status.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct UavStatus {
    /// Time of the status, s (monotonic).
    pub t: f64,
    /// Motors armed (turning or allowed to).
    pub armed: bool,
    /// Airborne, as the vehicle reports it.
    pub flying: bool,
    /// Battery voltage, V.
    pub battery_voltage: f64,
}

/// What the vehicle accepts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UavLimits {
    /// Largest collective thrust, N.
    pub max_thrust: f64,
    /// Largest body rate magnitude per axis, rad/s.
    pub max_rate: f64,
}

/// A UAV: write thrust and body rates, read status.
///
/// On silence a driver never keeps doing the last thing it was told: it
/// sends commands only from `write` (no thread repeats them), so a caller
/// that stops writing leaves the vehicle to its own failsafe; `deactivate`
/// (and `finalize`, and dropping an active driver) hands a flying vehicle
/// to its failsafe, pilot or land mode, each driver documents which and
/// `drivers/README.md` lists them. Only [`Uav::emergency_stop`] cuts the
/// motors.
pub trait Uav: Lifecycle {
    /// The command limits.
    fn limits(&self) -> UavLimits;
    /// Read the status at `time`.
    fn read(&mut self, time: f64, period: f64) -> Result<UavStatus, Self::Error>;
    /// Command, held over `[time, time + period)`; only when active, only
    /// finite and within [`UavLimits`].
    fn write(&mut self, time: f64, period: f64, command: &UavCommand) -> Result<(), Self::Error>;
    /// Cut the motors now, whatever the state; the device is left
    /// inactive (or finalized if it was).
    fn emergency_stop(&mut self) -> Result<(), Self::Error>;
}

impl<T: Uav + ?Sized> Uav for &mut T {
    fn limits(&self) -> UavLimits {
        T::limits(self)
    }
    fn read(&mut self, time: f64, period: f64) -> Result<UavStatus, Self::Error> {
        T::read(self, time, period)
    }
    fn write(&mut self, time: f64, period: f64, command: &UavCommand) -> Result<(), Self::Error> {
        T::write(self, time, period, command)
    }
    fn emergency_stop(&mut self) -> Result<(), Self::Error> {
        T::emergency_stop(self)
    }
}
