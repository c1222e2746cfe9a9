//! The WMR sonar ring's backend: the plant's three sonars over topics, or
//! the sonar ring of a Pioneer base (the same driver and serial port as
//! the base, see [`AnyBase`](super::AnyBase)).

use serde::{Deserialize, Serialize};
use teleop_control::ParamError;

use super::BaseBackend;
use crate::hil::HilRangesConfig;

/// Which sonars a WMR run reads (`kind = "sim"` or `"pioneer"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", deny_unknown_fields, rename_all = "snake_case")]
pub enum SonarBackend {
    /// The plant's three sonars, over `wmr/sonar`.
    Sim(HilRangesConfig),
    /// The sonar ring of the Pioneer of `[backends.base]` (feature
    /// `pioneer`), read from the robot's SIPs: only with a `pioneer` base.
    /// Unset fields are the driver's P3-DX defaults
    /// ([`PioneerConfig::default`](crate::pioneer::PioneerConfig)).
    Pioneer {
        /// Closest reading accepted, m (0.1; the P3-DX's Polaroid
        /// transducers ring down below about 0.15 m, so a closer echo is a
        /// fault, refused).
        min_range: Option<f64>,
        /// A reading of this or more is "no echo", m (5: the ring's
        /// practical reach; a farther obstacle exerts no force anyway).
        max_range: Option<f64>,
        /// The ring sonars each of the three sensors reads, in the
        /// simulator's order right, front, left; a sensor's range is the
        /// nearest of its sonars ([[5], [3, 4], [2]]: −30°, ±10°, +30° on a
        /// P3-DX, whose front ring has no 0° sonar). Another ring layout
        /// (a P3-AT, a rear-facing drive) is a different list.
        sensors: Option<[Vec<u8>; 3]>,
    },
}

impl Default for SonarBackend {
    fn default() -> Self {
        Self::Sim(HilRangesConfig::default())
    }
}

impl SonarBackend {
    /// The backend's `kind`.
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Sim(_) => "sim",
            Self::Pioneer { .. } => "pioneer",
        }
    }

    /// `Ok` if this ring goes with `base`: the Pioneer's ring needs the
    /// Pioneer base (its SIPs carry it), and a Pioneer base needs its own
    /// ring (the plant's sonars see the simulated robot, not the real one:
    /// their ranges would push the operator away from obstacles that are
    /// not there). The error names `kind`.
    pub fn check_with(&self, base: &BaseBackend) -> Result<(), ParamError> {
        match (self, base) {
            (Self::Sim(_), BaseBackend::Sim(_))
            | (Self::Pioneer { .. }, BaseBackend::Pioneer { .. }) => Ok(()),
            (Self::Pioneer { .. }, _) => Err(ParamError::new(
                "kind",
                "\"pioneer\" is the sonar ring of a Pioneer base: it needs [backends.base] kind = \"pioneer\"",
            )),
            (Self::Sim(_), _) => Err(ParamError::new(
                "kind",
                "\"sim\" reads the plant's sonars, which see the simulated robot, not the Pioneer of [backends.base]: use kind = \"pioneer\" (its own ring)",
            )),
        }
    }

    /// The ring sonars of each sensor as bit masks, checked (numbers below
    /// 32, at least one per sensor; the driver checks them against its
    /// ring).
    #[cfg(feature = "pioneer")]
    pub(crate) fn masks(sensors: &[Vec<u8>; 3]) -> Result<[u32; 3], ParamError> {
        let mut masks = [0u32; 3];
        for (m, list) in masks.iter_mut().zip(sensors) {
            for &n in list {
                if n >= 32 {
                    return Err(ParamError::new("sensors", "sonar numbers must be 0..=31"));
                }
                *m |= 1 << n;
            }
            if *m == 0 {
                return Err(ParamError::new(
                    "sensors",
                    "each of the three sensors needs at least one sonar",
                ));
            }
        }
        Ok(masks)
    }
}
