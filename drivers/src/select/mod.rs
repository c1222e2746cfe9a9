//! The backend of each device, chosen in the run's TOML (feature `hil`).
//!
//! Each device has a tagged enum whose `kind` names the backend:
//!
//! ```toml
//! [haptic]
//! kind = "sim"            # the plant's Phantom over haptic/state, haptic/force
//! timeout = 0.02
//!
//! [uav]
//! kind = "mavlink"        # needs the cargo feature `mavlink`
//! address = "127.0.0.1:14580"
//!
//! [mocap]
//! kind = "vicon"          # needs the cargo feature `vicon`
//! body = "hummingbird"
//!
//! [base]
//! kind = "pioneer"        # needs the cargo feature `pioneer`
//! port = "/dev/ttyS0"
//!
//! [sonar]
//! kind = "pioneer"        # the ring of the Pioneer base
//! ```
//!
//! Every variant parses whatever features are compiled in, so a config is
//! never rejected for naming a backend this build lacks; `open` then
//! returns [`OpenBackendError::FeatureMissing`] naming the feature. A
//! misspelt `kind` or an unknown key is a parse error naming it. `open`
//! builds the driver (a `sim` backend opens its topics on the given node);
//! the caller then runs the lifecycle (`configure`, `activate`, …) on the
//! [`AnyHaptic`] / [`AnyUav`] / [`AnyMocap`] / [`AnyBase`], which
//! implement the device traits by dispatch. The WMR's base and sonar ring
//! are one [`AnyBase`], both `MobileBase` and `RangeFinder` (a Pioneer's
//! ring is read from the base's own SIPs). Swapping a simulated backend for a real one is a
//! config change plus a cargo feature.

mod base;
mod haptic;
mod mocap;
mod sonar;
mod uav;

pub use base::{AnyBase, AnyBaseError, BaseBackend};
pub use haptic::{AnyHaptic, AnyHapticError, HapticBackend};
pub use mocap::{AnyMocap, AnyMocapError, MocapBackend};
pub use sonar::SonarBackend;
pub use uav::{AnyUav, AnyUavError, MavlinkAutopilot, UavBackend};

use core::fmt;

use serde::{Deserialize, Serialize};
use teleop_control::ParamError;

use crate::hil::HilOpenError;

/// The backend of every device of a run; each defaults to `sim`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Backends {
    /// The haptic master device.
    pub haptic: HapticBackend,
    /// The vehicle.
    pub uav: UavBackend,
    /// The motion-capture system.
    pub mocap: MocapBackend,
    /// The wheeled robot (WMR runs).
    pub base: BaseBackend,
    /// The WMR's sonar ring.
    pub sonar: SonarBackend,
}

/// A backend could not be opened.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OpenBackendError {
    /// The config names a backend whose driver is not compiled in.
    FeatureMissing {
        /// The device, as the message says it ("UAV").
        device: &'static str,
        /// The backend's `kind`.
        backend: &'static str,
        /// The cargo feature that compiles it.
        feature: &'static str,
    },
    /// The simulated backend could not open its topics, or a setting is
    /// out of range.
    Sim {
        /// The device.
        device: &'static str,
        /// What failed.
        error: HilOpenError,
    },
    /// A setting of a real backend is out of range.
    Config {
        /// The device.
        device: &'static str,
        /// The backend's `kind`.
        backend: &'static str,
        /// The setting and why.
        error: ParamError,
    },
}

impl fmt::Display for OpenBackendError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::FeatureMissing {
                device,
                backend,
                feature,
            } => write!(
                f,
                "backend `{backend}` for the {device} needs the cargo feature `{feature}` (build with --features real)"
            ),
            Self::Sim { device, error } => write!(f, "backend `sim` for the {device}: {error}"),
            Self::Config {
                device,
                backend,
                error,
            } => write!(f, "backend `{backend}` for the {device}: {error}"),
        }
    }
}

impl std::error::Error for OpenBackendError {}

/// Match `$on` over the listed (possibly `#[cfg]`-gated) one-field
/// variants of `Self`, binding the field to `$d`.
macro_rules! dispatch {
    ($on:expr, $d:ident => $body:expr; $($(#[$m:meta])* $v:ident),+ $(,)?) => {
        match $on {
            $( $(#[$m])* Self::$v($d) => $body, )+
        }
    };
}
pub(crate) use dispatch;

/// `Some(v)` checked finite and `> 0`, naming `field`.
#[cfg(any(
    feature = "openhaptics",
    feature = "asctec",
    feature = "mavlink",
    feature = "vicon"
))]
pub(crate) fn positive_opt(field: &'static str, v: Option<f64>) -> Result<(), ParamError> {
    match v {
        Some(v) => crate::hil::positive(field, v).map(|_| ()),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hil::testutil::nodes;
    use crate::{
        BaseMode, Error, ErrorKind, HapticDevice, Lifecycle, MobileBase, MotionCapture,
        RangeFinder, Uav,
    };

    fn parse(text: &str) -> Result<Backends, String> {
        toml::from_str::<Backends>(text).map_err(|e| e.to_string())
    }

    #[test]
    fn an_empty_config_is_all_sim_and_settings_parse() {
        assert_eq!(parse("").unwrap(), Backends::default());
        let b = parse(
            r#"
            [haptic]
            kind = "sim"
            timeout = 0.05
            max_force = 3.0
            [uav]
            kind = "sim"
            battery_voltage = 12.6
            [mocap]
            kind = "sim"
            body = "hummingbird"
            "#,
        )
        .unwrap();
        let HapticBackend::Sim(h) = &b.haptic else {
            panic!("{b:?}")
        };
        assert_eq!((h.timeout, h.max_force), (0.05, 3.0));
        assert_eq!(h.workspace_margin, 2.0, "unset keys keep their defaults");
        let UavBackend::Sim(u) = &b.uav else {
            panic!("{b:?}")
        };
        assert_eq!(u.battery_voltage, 12.6);
        assert_eq!(b.mocap.body(), "hummingbird");
    }

    #[test]
    fn real_backends_parse_whatever_features_are_compiled() {
        let b = parse(
            r#"
            [haptic]
            kind = "openhaptics"
            library = "/opt/openhaptics/lib/libHD.so"
            max_force = 3.3
            [uav]
            kind = "asctec"
            port = "/dev/ttyUSB0"
            baud = 115200
            [mocap]
            kind = "vicon"
            bind = "0.0.0.0:51001"
            body = "hummingbird"
            "#,
        )
        .unwrap();
        assert!(matches!(b.haptic, HapticBackend::Openhaptics { .. }));
        assert!(matches!(b.uav, UavBackend::Asctec { baud: 115_200, .. }));
        assert_eq!(b.mocap.body(), "hummingbird");
        let b = parse(
            r#"
            [uav]
            kind = "mavlink"
            address = "127.0.0.1:14580"
            autopilot = "ardupilot"
            guided_mode = 20
            "#,
        )
        .unwrap();
        let UavBackend::Mavlink {
            address,
            autopilot,
            guided_mode,
            ..
        } = b.uav
        else {
            panic!("{b:?}")
        };
        assert_eq!(address.port(), 14580);
        assert_eq!(
            (autopilot, guided_mode),
            (MavlinkAutopilot::Ardupilot, Some(20))
        );
    }

    #[test]
    fn a_misspelt_kind_or_key_is_an_error_naming_it() {
        let e = parse("[uav]\nkind = \"asctek\"\nport = \"/dev/ttyUSB0\"\n").unwrap_err();
        assert!(e.contains("asctek"), "{e}");
        let e = parse("[haptic]\nkind = \"sim\"\ntimeuot = 0.1\n").unwrap_err();
        assert!(e.contains("timeuot"), "{e}");
        let e = parse("[mocap]\nkind = \"vicon\"\nbdy = \"x\"\n").unwrap_err();
        assert!(e.contains("bdy"), "{e}");
        let e = parse("[uav]\nport = \"/dev/ttyUSB0\"\n").unwrap_err();
        assert!(e.contains("kind"), "{e}");
        let e = parse("[drone]\nkind = \"sim\"\n").unwrap_err();
        assert!(e.contains("drone"), "{e}");
    }

    #[test]
    fn sim_backends_open_on_the_node_and_work_through_the_traits() {
        let (node, _plant) = nodes("select-sim");
        let b = Backends::default();
        let mut h = b.haptic.open(&node).unwrap();
        let mut u = b.uav.open(&node).unwrap();
        let mut m = b.mocap.open(&node).unwrap();
        assert_eq!(
            (h.backend(), u.backend(), m.backend()),
            ("sim", "sim", "sim")
        );
        h.configure().unwrap();
        u.configure().unwrap();
        m.configure().unwrap();
        // No plant publishes: the errors keep their kinds through dispatch.
        assert_eq!(
            h.read(1.0, 0.001).unwrap_err().kind(),
            ErrorKind::Disconnected
        );
        assert_eq!(
            u.read(1.0, 0.02).unwrap_err().kind(),
            ErrorKind::Disconnected
        );
        assert_eq!(m.read(1.0, 0.02).unwrap(), None);
        assert!(m.bodies().is_empty());
        assert_eq!(h.limits().max_force, 7.9);
        assert_eq!(u.limits().max_rate, 3.5);
        h.finalize().unwrap();
        u.finalize().unwrap();
        m.finalize().unwrap();
        // The WMR's base and ring: one object, both traits.
        let mut w = b.base.open(&b.sonar, &node, BaseMode::Kinematic).unwrap();
        assert_eq!(w.backend(), "sim");
        w.start(|_| panic!("a sim base needs no clock")).unwrap();
        assert_eq!(w.state(), crate::State::Active);
        assert_eq!(
            MobileBase::read(&mut w, 1.0, 0.002).unwrap_err().kind(),
            ErrorKind::Disconnected
        );
        assert_eq!(
            RangeFinder::read(&mut w, 1.0, 0.002).unwrap_err().kind(),
            ErrorKind::Disconnected
        );
        assert_eq!(RangeFinder::limits(&w).max, 6.45);
        w.finalize().unwrap();
        // Finalizing leaves the ports open until the device is dropped; a
        // second haptic device at once is refused: `haptic/force` takes one
        // publisher.
        drop(h);
        let _first = b.haptic.open(&node).unwrap();
        let e = b.haptic.open(&node).unwrap_err();
        assert!(e.to_string().contains("haptic/force"), "{e}");
        let bad = HapticBackend::Sim(crate::hil::HilHapticConfig {
            max_force: -1.0,
            ..Default::default()
        });
        let e = bad.open(&node).unwrap_err();
        assert!(e.to_string().contains("max_force"), "{e}");
    }

    #[cfg(not(feature = "asctec"))]
    #[test]
    fn a_backend_without_its_feature_is_a_clear_error() {
        let (node, _plant) = nodes("select-missing");
        let b = parse("[uav]\nkind = \"asctec\"\nport = \"/dev/ttyUSB0\"\n").unwrap();
        let e = b.uav.open(&node).unwrap_err();
        assert_eq!(
            e.to_string(),
            "backend `asctec` for the UAV needs the cargo feature `asctec` (build with --features real)"
        );
    }

    #[cfg(not(feature = "pioneer"))]
    #[test]
    fn a_pioneer_without_its_feature_is_a_clear_error() {
        let (node, _plant) = nodes("select-missing-pioneer");
        let b = parse(
            "[base]\nkind = \"pioneer\"\nport = \"/dev/ttyS0\"\n[sonar]\nkind = \"pioneer\"\n",
        )
        .unwrap();
        let e = b
            .base
            .open(&b.sonar, &node, BaseMode::Kinematic)
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "backend `pioneer` for the WMR base needs the cargo feature `pioneer` (build with --features real)"
        );
    }

    #[cfg(all(
        feature = "asctec",
        feature = "mavlink",
        feature = "vicon",
        feature = "openhaptics"
    ))]
    #[test]
    fn real_backends_open_with_their_features() {
        let (node, _plant) = nodes("select-real");
        let b = parse(
            r#"
            [haptic]
            kind = "openhaptics"
            library = "/nonexistent/libHD.so"
            [uav]
            kind = "mavlink"
            address = "127.0.0.1:9"
            bind = "127.0.0.1:0"
            [mocap]
            kind = "vicon"
            bind = "127.0.0.1:0"
            "#,
        )
        .unwrap();
        let mut h = b.haptic.open(&node).unwrap();
        assert_eq!(h.backend(), "openhaptics");
        // The absent library is named when the lifecycle opens it.
        let e = h.configure().unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Disconnected);
        assert!(e.to_string().contains("/nonexistent/libHD.so"), "{e}");
        let mut u = b.uav.open(&node).unwrap();
        assert_eq!(u.backend(), "mavlink");
        u.configure().unwrap();
        assert_eq!(u.limits().max_thrust, 30.0, "the driver's default");
        assert_eq!(
            u.write(0.0, 0.01, &Default::default()).unwrap_err().kind(),
            ErrorKind::NotActive
        );
        let mut m = b.mocap.open(&node).unwrap();
        assert_eq!(m.backend(), "vicon");
        m.configure().unwrap();
        assert_eq!(m.read(0.0, 0.01).unwrap(), None);
        let a = parse("[uav]\nkind = \"asctec\"\nport = \"/nonexistent/tty\"\n").unwrap();
        let mut u = a.uav.open(&node).unwrap();
        assert_eq!(u.backend(), "asctec");
        let e = u.configure().unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Disconnected, "{e}");
        let bad = parse("[uav]\nkind = \"asctec\"\nport = \"/dev/null\"\nsilence = 0.0\n").unwrap();
        let e = bad.uav.open(&node).unwrap_err();
        assert!(e.to_string().contains("silence"), "{e}");
    }
}
