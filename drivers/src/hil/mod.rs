//! Simulated backends of a real-time run (feature `hil`): the devices that
//! the `plant` role simulates, reached through its iceoryx2 topics
//! ([`teleop_topics::streams`]) exactly as a real driver reaches a device.
//!
//! - [`HapticOverTopics`]: reads `haptic/state`, writes `haptic/force`.
//! - [`UavOverTopics`]: writes `uav/cmd`, reads `uav/truth` for its status.
//! - [`MocapOverTopics`]: reads every frame of `uav/mocap`, in order.
//! - [`BaseOverTopics`]: writes `wmr/cmd`, reads `wmr/odometry`.
//! - [`RangesOverTopics`]: reads every reading of `wmr/sonar`.
//!
//! Each constructor takes the role's [`Node`](teleop_topics::Node) and its
//! settings and opens its ports at once (an error names the topic). The
//! `time` argument of `read`/`write` is seconds of `CLOCK_MONOTONIC`, the
//! clock the topic headers carry (`t_ns = (time * 1e9) as u64`): staleness
//! is the newest sample's header time against the caller's `time`. Neither
//! `read` nor `write` allocates after construction (iceoryx2 copies in
//! shared memory; errors are `Copy` with `&'static str` topic names).
//!
//! A sample that fails validation is an error, never a value, and stays
//! refused: until a newer sample arrives, reads repeat its error instead of
//! falling back on an older sample.

mod base;
mod haptic;
mod mocap;
mod ranges;
mod uav;

pub use base::{BaseOverTopics, HilBaseConfig};
pub use haptic::{HapticOverTopics, HilHapticConfig};
pub use mocap::{HilMocapConfig, MocapOverTopics};
pub use ranges::{HilRangesConfig, RangesOverTopics, SONARS};
pub use uav::{HilUavConfig, UavOverTopics};

use core::fmt;

use teleop_control::ParamError;
use teleop_topics::{OpenError, ReceiveError, SendError};

use crate::error::{Error, ErrorKind};
use crate::lifecycle::{LifecycleState, State, TransitionError};
use crate::validate::Invalid;

/// The error of every topic-backed simulated device.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HilError {
    /// Read or commanded in a lifecycle state that does not allow it.
    NotActive(State),
    /// A lifecycle transition not allowed from the current state.
    Transition(TransitionError),
    /// The cycle arguments or a command failed validation (or the
    /// caller's time went backwards).
    Invalid(Invalid),
    /// No sample has ever arrived on the topic (the plant is not running,
    /// or runs under another namespace).
    NoSample(&'static str),
    /// The newest sample on the topic is older than the timeout.
    Stale(&'static str),
    /// A sample on the topic failed validation.
    BadSample {
        /// The topic.
        topic: &'static str,
        /// Why it was refused.
        why: Invalid,
    },
    /// Publishing failed.
    Send(SendError),
    /// Receiving failed.
    Receive(ReceiveError),
}

impl fmt::Display for HilError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NotActive(s) => {
                write!(f, "simulated device (topics): not allowed in state {s:?}")
            }
            Self::Transition(e) => write!(f, "simulated device (topics): {e}"),
            Self::Invalid(e) => write!(f, "simulated device (topics): {e}"),
            Self::NoSample(t) => write!(
                f,
                "topic `{t}`: no sample yet (is the plant running, under the same namespace?)"
            ),
            Self::Stale(t) => write!(f, "topic `{t}`: no new sample within the timeout"),
            Self::BadSample { topic, why } => write!(f, "topic `{topic}`: sample refused: {why}"),
            Self::Send(e) => write!(f, "{e}"),
            Self::Receive(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for HilError {}

impl Error for HilError {
    fn kind(&self) -> ErrorKind {
        match self {
            Self::NotActive(_) | Self::Transition(_) => ErrorKind::NotActive,
            Self::Invalid(e) => e.kind(),
            Self::NoSample(_) => ErrorKind::Disconnected,
            Self::Stale(_) => ErrorKind::Timeout,
            Self::BadSample { why, .. } => why.kind(),
            Self::Send(SendError::Loan(_)) => ErrorKind::Io,
            Self::Send(SendError::Deliver(_)) | Self::Receive(_) => ErrorKind::Disconnected,
        }
    }
}

crate::error::lifecycle_and_validation_errors!(HilError);

/// A topic-backed device could not be created.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HilOpenError {
    /// A port could not be opened (the error names the topic).
    Topic(OpenError),
    /// A setting is out of range (the error names it).
    Config(ParamError),
}

impl fmt::Display for HilOpenError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Topic(e) => write!(f, "{e}"),
            Self::Config(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for HilOpenError {}

impl From<OpenError> for HilOpenError {
    fn from(e: OpenError) -> Self {
        Self::Topic(e)
    }
}

impl From<ParamError> for HilOpenError {
    fn from(e: ParamError) -> Self {
        Self::Config(e)
    }
}

/// `CLOCK_MONOTONIC` seconds to the nanoseconds of a topic header
/// (negative and non-finite times saturate to 0).
pub fn t_ns(time: f64) -> u64 {
    (time * 1e9) as u64
}

/// A header's nanoseconds to seconds.
pub fn seconds(t_ns: u64) -> f64 {
    t_ns as f64 * 1e-9
}

/// `v` if finite and `> 0`, else a [`ParamError`] naming `field`.
pub(crate) fn positive(field: &'static str, v: f64) -> Result<f64, ParamError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(ParamError::new(field, "must be finite and > 0"))
    }
}

/// Readable (inactive or active) or `NotActive`.
pub(crate) fn readable(life: &LifecycleState) -> Result<(), HilError> {
    if life.is_readable() {
        Ok(())
    } else {
        Err(HilError::NotActive(life.state()))
    }
}

/// Active or `NotActive`.
pub(crate) fn active(life: &LifecycleState) -> Result<(), HilError> {
    if life.is_active() {
        Ok(())
    } else {
        Err(HilError::NotActive(life.state()))
    }
}

/// Implement [`Lifecycle`](crate::Lifecycle) for a topic-backed device with
/// a `life: LifecycleState` field and a `safe(&mut self) -> Result<(),
/// HilError>` method that publishes its safe command; `safe` runs after
/// `deactivate` and `finalize` have changed the state (the state changes
/// even if publishing fails, and the failure is returned).
macro_rules! hil_lifecycle {
    ($t:ty) => {
        impl crate::error::ErrorType for $t {
            type Error = crate::hil::HilError;
        }
        impl crate::lifecycle::Lifecycle for $t {
            fn state(&self) -> crate::lifecycle::State {
                self.life.state()
            }
            /// The ports are open from construction: only the state changes.
            fn configure(&mut self) -> Result<(), crate::hil::HilError> {
                Ok(self.life.go(crate::lifecycle::State::Inactive)?)
            }
            fn activate(&mut self) -> Result<(), crate::hil::HilError> {
                Ok(self.life.go(crate::lifecycle::State::Active)?)
            }
            fn deactivate(&mut self) -> Result<(), crate::hil::HilError> {
                self.life.go(crate::lifecycle::State::Inactive)?;
                self.safe()
            }
            fn finalize(&mut self) -> Result<(), crate::hil::HilError> {
                self.life.go(crate::lifecycle::State::Finalized)?;
                self.safe()
            }
        }
    };
}
pub(crate) use hil_lifecycle;

#[cfg(test)]
pub(crate) mod testutil {
    //! A unique iceoryx2 namespace per test, and the node of a fake plant.

    /// `teleop-test-<pid>-<name>`: tests running in parallel never meet.
    pub(crate) fn namespace(name: &str) -> String {
        format!("teleop-test-{}-{name}", std::process::id())
    }

    /// The device's node and the fake plant's node in one fresh namespace.
    pub(crate) fn nodes(name: &str) -> (teleop_topics::Node, teleop_topics::Node) {
        let ns = namespace(name);
        let device = teleop_topics::open_node(&ns, "device").expect("device node");
        let plant = teleop_topics::open_node(&ns, "plant").expect("plant node");
        (device, plant)
    }
}
