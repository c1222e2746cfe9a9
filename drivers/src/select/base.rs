//! The WMR's base and the sonars read with it: the plant's robot and ring
//! over topics, or a Pioneer 3-DX (its sonar ring included) on its serial
//! port.
//!
//! One object, [`AnyBase`], is both the [`MobileBase`] and the
//! [`RangeFinder`] of the slave loop, which holds it once and calls both
//! traits on it. A Pioneer's odometry and sonar ranges arrive in the same
//! SIPs on the same port, read by one [`Pioneer`](crate::pioneer::Pioneer)
//! driver: nothing is shared between two owners, so there is no mutex (or
//! any other lock) on the loop's hot path. The `sim` backend pairs the two
//! topic-backed devices in the same object.

use core::fmt;

use serde::{Deserialize, Serialize};
use teleop_control::ParamError;
use teleop_topics::Node;

use super::{OpenBackendError, SonarBackend, dispatch};
use crate::error::{Error, ErrorKind, ErrorType};
use crate::hil::{BaseOverTopics, HilBaseConfig, HilError, RangesOverTopics};
use crate::lifecycle::{Lifecycle, State};
use crate::traits::{
    BaseCommand, BaseMode, MobileBase, Odometry, RangeFinder, RangeLimits, RangeSample,
};

#[cfg(feature = "pioneer")]
use crate::pioneer::{Pioneer, PioneerConfig, PioneerError};

const BASE: &str = "WMR base";
const SONAR: &str = "WMR sonar ring";

/// Which wheeled robot a WMR run drives (`kind = "sim"` or `"pioneer"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", deny_unknown_fields, rename_all = "snake_case")]
pub enum BaseBackend {
    /// The plant's simulated robot, over `wmr/odometry` and `wmr/cmd`.
    Sim(HilBaseConfig),
    /// A Pioneer 3-DX (or another ARCOS robot) on a serial port (feature
    /// `pioneer`), driven kinematically (ν, ω as `VEL`, `RVEL`): only the
    /// kinematic modes. Unset fields are the driver's P3-DX defaults
    /// ([`PioneerConfig::default`](crate::pioneer::PioneerConfig)).
    Pioneer {
        /// Serial device path: the robot's host port, e.g. `/dev/ttyS0`, or
        /// a USB adapter's `/dev/ttyUSB0`.
        port: String,
        /// Baud rate (9600, ARCOS's host port default; a robot whose
        /// `HostBaud` was raised needs the same rate here).
        #[serde(default = "pioneer_baud")]
        baud: u32,
        /// Largest |ν| the driver passes on, m/s (0.75; at most 2.2, the
        /// P3-DX's firmware limit). A larger command is refused, not
        /// clamped (the slave counts it as a write error and the robot
        /// keeps its previous command): set it to the scenario's reach.
        max_nu: Option<f64>,
        /// Largest |ω| the driver passes on, rad/s (1.745 = 100°/s; at
        /// most 500°/s), refused beyond as `max_nu`.
        max_omega: Option<f64>,
        /// No valid SIP for this long is an error, s (0.3: three of the
        /// robot's 100 ms SIP cycles; the slave's core then stops the
        /// robot).
        silence: Option<f64>,
        /// How long the handshake may take before the run gives up, naming
        /// the port, s (2: a robot that is off or on another port never
        /// answers).
        connect_timeout: Option<f64>,
    },
}

fn pioneer_baud() -> u32 {
    9600
}

impl Default for BaseBackend {
    fn default() -> Self {
        Self::Sim(HilBaseConfig::default())
    }
}

impl BaseBackend {
    /// The backend's `kind`.
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Sim(_) => "sim",
            Self::Pioneer { .. } => "pioneer",
        }
    }

    /// `Ok` if the base can be driven in `mode`: a Pioneer only
    /// kinematically.
    pub fn check_mode(&self, mode: BaseMode) -> Result<(), ParamError> {
        match (self, mode) {
            (Self::Pioneer { .. }, BaseMode::Dynamic) => Err(ParamError::new(
                "kind",
                "a Pioneer takes velocity commands (ν, ω) only: it needs a kinematic mode",
            )),
            _ => Ok(()),
        }
    }

    /// Every setting checked without opening anything: the pair with
    /// `sonar` ([`SonarBackend::check_with`]), a `sim` base's fields, and
    /// (with the feature `pioneer`) a Pioneer's; the error names the
    /// device and the field.
    pub fn validate(&self, sonar: &SonarBackend) -> Result<(), OpenBackendError> {
        sonar
            .check_with(self)
            .map_err(|error| OpenBackendError::Config {
                device: SONAR,
                backend: sonar.kind(),
                error,
            })?;
        match (self, sonar) {
            (Self::Sim(b), SonarBackend::Sim(s)) => {
                let sim = |device| {
                    move |e| OpenBackendError::Sim {
                        device,
                        error: crate::hil::HilOpenError::Config(e),
                    }
                };
                b.validate().map_err(sim(BASE))?;
                s.validate().map_err(sim(SONAR))
            }
            #[cfg(feature = "pioneer")]
            _ => self.pioneer_config(sonar).map(|_| ()),
            #[cfg(not(feature = "pioneer"))]
            _ => Ok(()),
        }
    }

    /// The driver's settings of a Pioneer base with its ring, checked.
    #[cfg(feature = "pioneer")]
    fn pioneer_config(&self, sonar: &SonarBackend) -> Result<PioneerConfig, OpenBackendError> {
        let (
            Self::Pioneer {
                baud,
                max_nu,
                max_omega,
                silence,
                connect_timeout,
                ..
            },
            SonarBackend::Pioneer {
                min_range,
                max_range,
                sensors,
            },
        ) = (self, sonar)
        else {
            return Err(OpenBackendError::Config {
                device: SONAR,
                backend: sonar.kind(),
                error: ParamError::new("kind", "does not go with [backends.base]"),
            });
        };
        let d = PioneerConfig::default();
        let mut c = PioneerConfig {
            baud: *baud,
            max_nu: max_nu.unwrap_or(d.max_nu),
            max_omega: max_omega.unwrap_or(d.max_omega),
            silence: silence.unwrap_or(d.silence),
            connect_timeout: connect_timeout.unwrap_or(d.connect_timeout),
            sonar: true,
            sonar_min: min_range.unwrap_or(d.sonar_min),
            sonar_max: max_range.unwrap_or(d.sonar_max),
            ..d
        };
        if let Some(s) = sensors {
            c.sensors = SonarBackend::masks(s).map_err(|error| OpenBackendError::Config {
                device: SONAR,
                backend: "pioneer",
                error,
            })?;
        }
        c.validate().map_err(|e| {
            // The driver's field names, as the config spells them.
            let (device, field) = match e.field {
                "sonar_min" => (SONAR, "min_range"),
                "sonar_max" => (SONAR, "max_range"),
                "sensors" => (SONAR, "sensors"),
                f => (BASE, f),
            };
            OpenBackendError::Config {
                device,
                backend: "pioneer",
                error: ParamError::new(field, e.reason),
            }
        })?;
        Ok(c)
    }

    /// Build the base in `mode` with the sonar ring `sonar`, checked as
    /// [`validate`](Self::validate) and [`check_mode`](Self::check_mode)
    /// do (a `sim` backend opens its topics on `node`; a Pioneer opens its
    /// port in [`AnyBase::start`]).
    pub fn open(
        &self,
        sonar: &SonarBackend,
        node: &Node,
        mode: BaseMode,
    ) -> Result<AnyBase, OpenBackendError> {
        self.validate(sonar)?;
        self.check_mode(mode)
            .map_err(|error| OpenBackendError::Config {
                device: BASE,
                backend: self.kind(),
                error,
            })?;
        match (self, sonar) {
            (Self::Sim(b), SonarBackend::Sim(s)) => {
                let sim = |device| move |error| OpenBackendError::Sim { device, error };
                let base = BaseOverTopics::new(node, mode, b).map_err(sim(BASE))?;
                let sonar = RangesOverTopics::new(node, s).map_err(sim(SONAR))?;
                Ok(AnyBase::Sim { base, sonar })
            }
            #[cfg(feature = "pioneer")]
            (Self::Pioneer { port, .. }, _) => {
                let c = self.pioneer_config(sonar)?;
                Pioneer::new(port, c)
                    .map(AnyBase::Pioneer)
                    .map_err(|_| OpenBackendError::Config {
                        device: BASE,
                        backend: "pioneer",
                        error: ParamError::new("port", "refused by the driver"),
                    })
            }
            #[cfg(not(feature = "pioneer"))]
            (Self::Pioneer { .. }, _) => Err(OpenBackendError::FeatureMissing {
                device: BASE,
                backend: "pioneer",
                feature: "pioneer",
            }),
            // `validate` refused every other pair.
            _ => Err(OpenBackendError::Config {
                device: SONAR,
                backend: sonar.kind(),
                error: ParamError::new("kind", "does not go with [backends.base]"),
            }),
        }
    }
}

/// The base (and its sonar ring) of whichever backend the config chose.
#[derive(Debug)]
#[allow(
    clippy::large_enum_variant,
    reason = "one per slave for the whole run, never moved in a loop; a box would add an indirection to every call"
)]
pub enum AnyBase {
    /// The plant's robot and sonars over topics.
    Sim {
        /// `wmr/odometry`, `wmr/cmd`.
        base: BaseOverTopics,
        /// `wmr/sonar`.
        sonar: RangesOverTopics,
    },
    /// A Pioneer and its sonar ring, one driver on one port.
    #[cfg(feature = "pioneer")]
    Pioneer(Pioneer),
}

impl AnyBase {
    /// The backend's `kind`.
    pub fn backend(&self) -> &'static str {
        match self {
            Self::Sim { .. } => "sim",
            #[cfg(feature = "pioneer")]
            Self::Pioneer(_) => "pioneer",
        }
    }

    /// The Pioneer driver, if this is one (its counters, robot id, SIP).
    #[cfg(feature = "pioneer")]
    pub fn pioneer(&self) -> Option<&Pioneer> {
        match self {
            Self::Pioneer(p) => Some(p),
            Self::Sim { .. } => None,
        }
    }

    /// Configure and activate the base and its ring. A `sim` backend is
    /// ready at once. A Pioneer opens its port, then its handshake is
    /// driven by reads at the times `next` returns (called before each
    /// read with the base, for a caller that watches it; it may wait a
    /// little first, and its times must not go backwards) until the first
    /// SIP's odometry, and it is activated (motors on, zero velocities).
    /// No answer within its `connect_timeout` (or no SIP within `silence`
    /// after it) is an error naming the port; the driver is finalized
    /// then. Start-up only: it blocks for the handshake, never call it
    /// from a tick.
    #[cfg_attr(not(feature = "pioneer"), allow(unused_mut, unused_variables))]
    pub fn start(&mut self, mut next: impl FnMut(&Self) -> f64) -> Result<(), AnyBaseError> {
        match self {
            Self::Sim { base, sonar } => {
                base.configure()?;
                base.activate()?;
                sonar.configure()?;
                sonar.activate()?;
                Ok(())
            }
            #[cfg(feature = "pioneer")]
            Self::Pioneer(_) => {
                let r = self.connect(&mut next);
                if r.is_err() {
                    let _ = self.finalize();
                }
                r
            }
        }
    }

    /// The Pioneer's handshake, read by read (see [`AnyBase::start`]).
    #[cfg(feature = "pioneer")]
    fn connect(&mut self, next: &mut impl FnMut(&Self) -> f64) -> Result<(), AnyBaseError> {
        self.configure()?;
        let mut first: Option<f64> = None;
        let mut last: Option<f64> = None;
        loop {
            let t = next(self);
            let Self::Pioneer(p) = self else {
                return Ok(());
            };
            let c = *p.config();
            let period = last.map_or(1e-3, |l| t - l).max(1e-6);
            last = Some(t);
            let since = t - *first.get_or_insert(t);
            match MobileBase::read(p, t, period) {
                Ok(_) => break,
                // Under way: the driver's own timeouts end it (NoSync, Silent).
                Err(PioneerError::Connecting { .. }) => {}
                // A broken or refused first SIP: wait for a good one, bounded.
                Err(PioneerError::Frame(_) | PioneerError::Sip(_) | PioneerError::Invalid(_))
                    if since <= c.connect_timeout + c.silence => {}
                Err(e) => return Err(e.into()),
            }
        }
        self.activate()
    }
}

/// The error of [`AnyBase`]: its backend's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AnyBaseError {
    /// From the topic-backed robot or sonars.
    Sim(HilError),
    /// From the Pioneer.
    #[cfg(feature = "pioneer")]
    Pioneer(PioneerError),
}

impl fmt::Display for AnyBaseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        dispatch!(self, e => write!(f, "{e}"); Sim, #[cfg(feature = "pioneer")] Pioneer)
    }
}

impl std::error::Error for AnyBaseError {}

impl Error for AnyBaseError {
    fn kind(&self) -> ErrorKind {
        dispatch!(self, e => e.kind(); Sim, #[cfg(feature = "pioneer")] Pioneer)
    }
}

impl From<HilError> for AnyBaseError {
    fn from(e: HilError) -> Self {
        Self::Sim(e)
    }
}

#[cfg(feature = "pioneer")]
impl From<PioneerError> for AnyBaseError {
    fn from(e: PioneerError) -> Self {
        Self::Pioneer(e)
    }
}

impl ErrorType for AnyBase {
    type Error = AnyBaseError;
}

impl Lifecycle for AnyBase {
    fn state(&self) -> State {
        match self {
            Self::Sim { base, .. } => base.state(),
            #[cfg(feature = "pioneer")]
            Self::Pioneer(p) => p.state(),
        }
    }
    fn configure(&mut self) -> Result<(), AnyBaseError> {
        match self {
            Self::Sim { base, sonar } => {
                base.configure()?;
                Ok(sonar.configure()?)
            }
            #[cfg(feature = "pioneer")]
            Self::Pioneer(p) => Ok(p.configure()?),
        }
    }
    fn activate(&mut self) -> Result<(), AnyBaseError> {
        match self {
            Self::Sim { base, sonar } => {
                base.activate()?;
                Ok(sonar.activate()?)
            }
            #[cfg(feature = "pioneer")]
            Self::Pioneer(p) => Ok(p.activate()?),
        }
    }
    /// Both devices, even if the first fails (its error is returned).
    fn deactivate(&mut self) -> Result<(), AnyBaseError> {
        match self {
            Self::Sim { base, sonar } => {
                let b = base.deactivate();
                let s = sonar.deactivate();
                b?;
                Ok(s?)
            }
            #[cfg(feature = "pioneer")]
            Self::Pioneer(p) => Ok(p.deactivate()?),
        }
    }
    /// Both devices, even if the first fails (its error is returned).
    fn finalize(&mut self) -> Result<(), AnyBaseError> {
        match self {
            Self::Sim { base, sonar } => {
                let b = base.finalize();
                let s = sonar.finalize();
                b?;
                Ok(s?)
            }
            #[cfg(feature = "pioneer")]
            Self::Pioneer(p) => Ok(p.finalize()?),
        }
    }
}

impl MobileBase for AnyBase {
    fn mode(&self) -> BaseMode {
        match self {
            Self::Sim { base, .. } => base.mode(),
            #[cfg(feature = "pioneer")]
            Self::Pioneer(p) => p.mode(),
        }
    }
    fn read(&mut self, time: f64, period: f64) -> Result<Odometry, AnyBaseError> {
        match self {
            Self::Sim { base, .. } => Ok(base.read(time, period)?),
            #[cfg(feature = "pioneer")]
            Self::Pioneer(p) => Ok(MobileBase::read(p, time, period)?),
        }
    }
    fn write(&mut self, time: f64, period: f64, command: &BaseCommand) -> Result<(), AnyBaseError> {
        match self {
            Self::Sim { base, .. } => Ok(base.write(time, period, command)?),
            #[cfg(feature = "pioneer")]
            Self::Pioneer(p) => Ok(p.write(time, period, command)?),
        }
    }
}

impl RangeFinder for AnyBase {
    fn limits(&self) -> RangeLimits {
        match self {
            Self::Sim { sonar, .. } => sonar.limits(),
            #[cfg(feature = "pioneer")]
            Self::Pioneer(p) => RangeFinder::limits(p),
        }
    }
    fn read(&mut self, time: f64, period: f64) -> Result<bool, AnyBaseError> {
        match self {
            Self::Sim { sonar, .. } => Ok(sonar.read(time, period)?),
            #[cfg(feature = "pioneer")]
            Self::Pioneer(p) => Ok(RangeFinder::read(p, time, period)?),
        }
    }
    fn ranges(&self) -> &[Option<RangeSample>] {
        match self {
            Self::Sim { sonar, .. } => sonar.ranges(),
            #[cfg(feature = "pioneer")]
            Self::Pioneer(p) => p.ranges(),
        }
    }
}

#[cfg(all(test, feature = "pioneer"))]
mod tests;
