//! teleop-drivers: the traits through which every loop talks to a device
//! (the only part built by default: no features), simulated backends
//! (features `sim` and `hil`: in-process in lockstep, or through the
//! plant's iceoryx2 topics in real time), real protocol drivers behind
//! cargo features (`maxbotix`, `vicon`, `asctec`, `mavlink`,
//! `openhaptics`, `pioneer`; `real` = all of them), each with its
//! protocol's codec in a module of its own (`asctec::codec`, ...), and the
//! choice of backend per device from the run's TOML (`select`, feature
//! `hil`).
//!
//! The traits follow embedded-hal: each device has an associated error
//! type whose [`Error::kind`] maps to the shared [`ErrorKind`], and every
//! trait has a blanket impl for `&mut T`. Each cycle is split as in
//! ros2_control: `read(time, period)` then the loop's update then
//! `write(time, period, command)`, where the command is held over
//! `[time, time + period)`. A device has a [`Lifecycle`]; only an
//! [`State::Active`] device may be commanded. Every reading is validated
//! ([`validate`]): a non-finite, out-of-range or time-reversed reading is
//! an error, never a value.

pub mod error;
pub mod lifecycle;
pub mod traits;
pub mod validate;

#[cfg(feature = "hil")]
pub mod hil;
#[cfg(feature = "hil")]
pub mod select;
#[cfg(feature = "sim")]
pub mod sim;

#[cfg(feature = "openhaptics")]
mod actuator_work;
#[cfg(feature = "asctec")]
pub mod asctec;
#[cfg(any(feature = "asctec", feature = "pioneer"))]
mod frame_sync;
#[cfg(feature = "mavlink")]
pub mod mavlink;
#[cfg(feature = "maxbotix")]
pub mod maxbotix;
#[cfg(feature = "openhaptics")]
pub mod openhaptics;
#[cfg(feature = "pioneer")]
pub mod pioneer;
#[cfg(any(feature = "maxbotix", feature = "asctec", feature = "pioneer"))]
pub mod serial;
#[cfg(feature = "vicon")]
pub mod vicon;

#[cfg(all(
    test,
    any(
        feature = "maxbotix",
        feature = "vicon",
        feature = "asctec",
        feature = "mavlink",
        feature = "pioneer"
    )
))]
pub(crate) mod testutil;

pub use error::{Error, ErrorCounts, ErrorKind, ErrorType};
pub use lifecycle::{Lifecycle, LifecycleState, State, TransitionError};
pub use traits::{
    BaseCommand, BaseMode, BodyName, BodyPose, HapticDevice, HapticLimits, HapticReading,
    MobileBase, MocapFrameInfo, MotionCapture, Odometry, RangeFinder, RangeLimits, RangeSample,
    Uav, UavCommand, UavLimits, UavStatus,
};
