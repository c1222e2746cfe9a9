//! The simulated Phantom of a real-time run: `haptic/state` in,
//! `haptic/force` out.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use teleop_control::ParamError;
use teleop_sim::plant::PhantomParams;
use teleop_topics::{HapticForce, HapticState, Node, Publisher, Subscriber, streams};

use super::{HilError, HilOpenError, active, hil_lifecycle, positive, readable, seconds, t_ns};
use crate::lifecycle::LifecycleState;
use crate::traits::{HapticDevice, HapticLimits, HapticReading};
use crate::validate::{self, Invalid, Monotonic};

/// Settings of [`HapticOverTopics`]; the limits default to the simulated
/// Phantom's ([`PhantomParams::default`]) and must match the plant's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HilHapticConfig {
    /// No new `haptic/state` sample for longer than this is an error of
    /// kind `Timeout`, s (20 ms: 20 missed 1 kHz samples).
    pub timeout: f64,
    /// Largest force per axis, N; a larger command is refused.
    pub max_force: f64,
    /// Centre of the workspace, m.
    pub workspace_center: [f64; 3],
    /// Half extent of the workspace per axis, m.
    pub workspace_half_extent: [f64; 3],
    /// A reading farther from the centre than `workspace_margin` times the
    /// half extent (per axis) is refused; the simulated stops are soft, so
    /// the tip may penetrate them (2, as the in-process backend).
    pub workspace_margin: f64,
    /// Largest plausible tip speed per axis, m/s; a faster reading is refused.
    pub max_speed: f64,
}

impl Default for HilHapticConfig {
    fn default() -> Self {
        let p = PhantomParams::default();
        Self {
            timeout: 0.02,
            max_force: p.max_force,
            workspace_center: p.workspace_center,
            workspace_half_extent: p.workspace_half_extent,
            workspace_margin: 2.0,
            max_speed: 10.0,
        }
    }
}

impl HilHapticConfig {
    /// Checks every field; names the first bad one.
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("timeout", self.timeout)?;
        positive("max_force", self.max_force)?;
        if !self.workspace_center.iter().all(|v| v.is_finite()) {
            return Err(ParamError::new("workspace_center", "must be finite"));
        }
        for h in self.workspace_half_extent {
            positive("workspace_half_extent", h)?;
        }
        if !(self.workspace_margin.is_finite() && self.workspace_margin >= 1.0) {
            return Err(ParamError::new(
                "workspace_margin",
                "must be finite and >= 1",
            ));
        }
        positive("max_speed", self.max_speed)?;
        Ok(())
    }
}

/// The plant's Phantom behind [`HapticDevice`]: `read` returns the newest
/// `haptic/state` sample, validated; `write` publishes `haptic/force`.
/// Leaving the active state (deactivate, finalize) publishes a zero force.
#[derive(Debug)]
pub struct HapticOverTopics {
    config: HilHapticConfig,
    timeout_ns: u64,
    state: Subscriber<HapticState>,
    force: Publisher<HapticForce>,
    life: LifecycleState,
    clock: Monotonic,
    /// The last accepted sample's reading and header time.
    current: Option<(HapticReading, u64)>,
    /// The last accepted sample's stretch without force: since when (ns,
    /// 0: none) and from where.
    zero_force: (u64, [f64; 3]),
    /// When this device first published a force (ns; 0: not yet).
    first_write_ns: u64,
    /// The stretch a reading already reported (each is reported once).
    reported_ns: u64,
    /// The newest sample's refusal, until a newer sample arrives.
    refused: Option<HilError>,
    /// Latest caller time seen, ns (stamps the safe command).
    now_ns: u64,
}

impl HapticOverTopics {
    /// A device on `node`'s `haptic/state` and `haptic/force`.
    pub fn new(node: &Node, config: &HilHapticConfig) -> Result<Self, HilOpenError> {
        config.validate()?;
        Ok(Self {
            config: *config,
            timeout_ns: t_ns(config.timeout),
            state: node.subscriber(&streams::HAPTIC_STATE)?,
            force: node.publisher(&streams::HAPTIC_FORCE)?,
            life: LifecycleState::new(),
            clock: Monotonic::new(),
            current: None,
            zero_force: (0, [0.0; 3]),
            first_write_ns: 0,
            reported_ns: 0,
            refused: None,
            now_ns: 0,
        })
    }

    /// The settings in force.
    pub fn config(&self) -> &HilHapticConfig {
        &self.config
    }

    /// What the `haptic/state` subscriber has seen (gaps, restarts).
    pub fn state_stats(&self) -> teleop_topics::SubscriberStats {
        self.state.stats()
    }

    fn publish(&mut self, force: [f64; 3]) -> Result<(), HilError> {
        let sample = HapticForce {
            force,
            ..HapticForce::default()
        };
        self.force
            .publish(self.now_ns, sample)
            .map_err(HilError::Send)?;
        if self.first_write_ns == 0 {
            self.first_write_ns = self.now_ns.max(1);
        }
        Ok(())
    }

    fn safe(&mut self) -> Result<(), HilError> {
        self.publish([0.0; 3])
    }

    /// Validate `s` against the limits and the last accepted sample.
    fn accept(&self, s: &HapticState) -> Result<HapticReading, Invalid> {
        let position = Vector3::from(s.position);
        let velocity = Vector3::from(s.velocity);
        validate::all_finite(position.iter().chain(velocity.iter()))?;
        validate::all_finite(s.zero_force_position.iter())?;
        let reported = s.actuator_work_reported != 0;
        if reported {
            validate::all_finite([s.actuator_work].iter())?;
        }
        if self.current.is_some_and(|(_, last)| s.header.t_ns < last) {
            return Err(Invalid::NonMonotonic);
        }
        let c = &self.config;
        for i in 0..3 {
            let reach = c.workspace_margin * c.workspace_half_extent[i];
            validate::in_range(position[i] - c.workspace_center[i], -reach, reach)?;
        }
        validate::all_within(velocity.iter(), c.max_speed)?;
        Ok(HapticReading {
            t: seconds(s.header.t_ns),
            position,
            velocity,
            buttons: s.buttons,
            released_at: None,
            actuator_work: reported.then_some(s.actuator_work),
        })
    }

    /// Where the plant's amplifier stopped pushing, once per stretch
    /// without force, if that stretch began after this device's first
    /// force (an older one belongs to a master before it).
    fn take_release(&mut self) -> Option<Vector3<f64>> {
        let (since, at) = self.zero_force;
        if since == 0
            || self.first_write_ns == 0
            || since < self.first_write_ns
            || since == self.reported_ns
        {
            return None;
        }
        self.reported_ns = since;
        Some(Vector3::from(at))
    }
}

hil_lifecycle!(HapticOverTopics);

impl HapticDevice for HapticOverTopics {
    fn limits(&self) -> HapticLimits {
        let c = &self.config;
        HapticLimits {
            max_force: c.max_force,
            workspace_center: Vector3::from(c.workspace_center),
            workspace_half_extent: Vector3::from(c.workspace_half_extent),
        }
    }

    /// The newest `haptic/state` sample (the same one again if nothing new
    /// arrived), its `t` the sample's header time; `released_at` once per
    /// stretch in which the plant's amplifier pushed nothing (it let go of
    /// a stale force, refused one, or was told zero), where it began.
    /// Refused: a non-finite
    /// sample (`Malformed`), one outside `workspace_margin` × the half
    /// extent or faster than `max_speed`, or older than the last accepted
    /// one (`OutOfRange`); none yet (`Disconnected`); none newer than
    /// `timeout` before `time` (`Timeout`).
    fn read(&mut self, time: f64, period: f64) -> Result<HapticReading, HilError> {
        readable(&self.life)?;
        validate::cycle(time, period)?;
        self.clock.check(time)?;
        let now = t_ns(time);
        self.now_ns = self.now_ns.max(now);
        if let Some(s) = self.state.latest().map_err(HilError::Receive)? {
            match self.accept(&s) {
                Ok(r) => {
                    self.current = Some((r, s.header.t_ns));
                    self.zero_force = (s.zero_force_since_ns, s.zero_force_position);
                    self.refused = None;
                }
                Err(why) => {
                    let e = HilError::BadSample {
                        topic: self.state.name(),
                        why,
                    };
                    self.refused = Some(e);
                    return Err(e);
                }
            }
        } else if let Some(e) = self.refused {
            return Err(e);
        }
        let Some((reading, t)) = self.current else {
            return Err(HilError::NoSample(self.state.name()));
        };
        if now.saturating_sub(t) > self.timeout_ns {
            return Err(HilError::Stale(self.state.name()));
        }
        Ok(HapticReading {
            released_at: self.take_release(),
            ..reading
        })
    }

    /// Publishes `force` on `haptic/force`, stamped with `time`; refused
    /// (nothing sent) unless active, finite and within `±max_force` per
    /// axis.
    fn write(&mut self, time: f64, period: f64, force: &Vector3<f64>) -> Result<(), HilError> {
        active(&self.life)?;
        validate::cycle(time, period)?;
        validate::all_within(force.iter(), self.config.max_force)?;
        self.now_ns = self.now_ns.max(t_ns(time));
        self.publish([force.x, force.y, force.z])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hil::testutil::nodes;
    use crate::{Error, ErrorKind, Lifecycle};

    const T0: f64 = 1000.0;
    const DT: f64 = 0.001;

    fn state(x: f64) -> HapticState {
        HapticState {
            position: [x, 0.0, 0.01],
            velocity: [0.1, 0.0, 0.0],
            buttons: 2,
            ..HapticState::default()
        }
    }

    #[test]
    fn round_trip_through_a_fake_plant() {
        let (dev_node, plant) = nodes("haptic-round-trip");
        let mut dev = HapticOverTopics::new(&dev_node, &HilHapticConfig::default()).unwrap();
        let mut pub_state = plant.publisher(&streams::HAPTIC_STATE).unwrap();
        let mut sub_force = plant.subscriber(&streams::HAPTIC_FORCE).unwrap();
        dev.configure().unwrap();
        let e = dev.read(T0, DT).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Disconnected);
        assert!(e.to_string().contains("haptic/state"), "{e}");

        pub_state.publish(t_ns(T0), state(0.01)).unwrap();
        pub_state.publish(t_ns(T0 + DT), state(0.02)).unwrap();
        let r = dev.read(T0 + DT, DT).unwrap();
        assert_eq!(r.position, Vector3::new(0.02, 0.0, 0.01), "the newest");
        assert_eq!(r.buttons, 2);
        assert!((r.t - (T0 + DT)).abs() < 1e-6);
        // The same sample again is fine while it is fresh.
        assert_eq!(dev.read(T0 + 2.0 * DT, DT).unwrap(), r);

        let f = Vector3::new(1.0, -2.0, 0.5);
        assert_eq!(
            dev.write(T0 + 2.0 * DT, DT, &f).unwrap_err().kind(),
            ErrorKind::NotActive
        );
        assert_eq!(sub_force.receive().unwrap(), None, "nothing sent");
        dev.activate().unwrap();
        dev.write(T0 + 2.0 * DT, DT, &f).unwrap();
        let got = sub_force.receive().unwrap().unwrap();
        assert_eq!(got.force, [1.0, -2.0, 0.5]);
        assert_eq!(got.header.t_ns, t_ns(T0 + 2.0 * DT));

        for bad in [f64::NAN, f64::INFINITY, 8.0] {
            let e = dev
                .write(T0 + 3.0 * DT, DT, &Vector3::new(0.0, bad, 0.0))
                .unwrap_err();
            assert_ne!(e.kind(), ErrorKind::NotActive);
        }
        assert_eq!(sub_force.receive().unwrap(), None, "refused: nothing sent");

        dev.deactivate().unwrap();
        assert_eq!(sub_force.receive().unwrap().unwrap().force, [0.0; 3]);
        assert_eq!(
            dev.write(T0 + 4.0 * DT, DT, &f).unwrap_err().kind(),
            ErrorKind::NotActive
        );
        dev.finalize().unwrap();
        assert_eq!(sub_force.receive().unwrap().unwrap().force, [0.0; 3]);
        assert_eq!(
            dev.read(T0 + 5.0 * DT, DT).unwrap_err().kind(),
            ErrorKind::NotActive
        );
    }

    #[test]
    fn each_stretch_without_force_is_reported_once() {
        let (dev_node, plant) = nodes("haptic-release");
        let mut dev = HapticOverTopics::new(&dev_node, &HilHapticConfig::default()).unwrap();
        let mut pub_state = plant.publisher(&streams::HAPTIC_STATE).unwrap();
        dev.configure().unwrap();
        dev.activate().unwrap();
        let zero_since = |since: f64, x: f64| HapticState {
            zero_force_since_ns: t_ns(since),
            zero_force_position: [x, 0.0, 0.01],
            ..state(x + 0.001)
        };
        // Before this device's first force: a stretch of an earlier master.
        pub_state
            .publish(t_ns(T0), zero_since(T0 - DT, 0.01))
            .unwrap();
        dev.write(T0 + DT, DT, &Vector3::new(0.5, 0.0, 0.0))
            .unwrap();
        assert_eq!(dev.read(T0 + DT, DT).unwrap().released_at, None);
        pub_state
            .publish(t_ns(T0 + 2.0 * DT), zero_since(T0 - DT, 0.01))
            .unwrap();
        assert_eq!(dev.read(T0 + 2.0 * DT, DT).unwrap().released_at, None);
        // The force applied, then a stretch without it after the write.
        pub_state
            .publish(t_ns(T0 + 3.0 * DT), state(0.015))
            .unwrap();
        assert_eq!(dev.read(T0 + 3.0 * DT, DT).unwrap().released_at, None);
        pub_state
            .publish(t_ns(T0 + 5.0 * DT), zero_since(T0 + 4.0 * DT, 0.02))
            .unwrap();
        let r = dev.read(T0 + 5.0 * DT, DT).unwrap();
        assert_eq!(r.released_at, Some(Vector3::new(0.02, 0.0, 0.01)));
        assert_eq!(r.position, Vector3::new(0.021, 0.0, 0.01));
        // Once: the same sample again, or a newer one of the same stretch.
        assert_eq!(dev.read(T0 + 5.5 * DT, DT).unwrap().released_at, None);
        pub_state
            .publish(t_ns(T0 + 6.0 * DT), zero_since(T0 + 4.0 * DT, 0.02))
            .unwrap();
        assert_eq!(dev.read(T0 + 6.0 * DT, DT).unwrap().released_at, None);
        // A new stretch is news again.
        pub_state
            .publish(t_ns(T0 + 8.0 * DT), zero_since(T0 + 7.0 * DT, 0.03))
            .unwrap();
        assert_eq!(
            dev.read(T0 + 8.0 * DT, DT).unwrap().released_at,
            Some(Vector3::new(0.03, 0.0, 0.01))
        );
        // A non-finite position of it is a malformed sample.
        let mut bad = zero_since(T0 + 7.0 * DT, 0.03);
        bad.zero_force_position[1] = f64::NAN;
        pub_state.publish(t_ns(T0 + 9.0 * DT), bad).unwrap();
        assert_eq!(
            dev.read(T0 + 9.0 * DT, DT).unwrap_err().kind(),
            ErrorKind::Malformed
        );
    }

    #[test]
    fn a_silent_plant_is_a_timeout_naming_the_topic() {
        let (dev_node, plant) = nodes("haptic-stale");
        let mut dev = HapticOverTopics::new(&dev_node, &HilHapticConfig::default()).unwrap();
        let mut pub_state = plant.publisher(&streams::HAPTIC_STATE).unwrap();
        dev.configure().unwrap();
        pub_state.publish(t_ns(T0), state(0.0)).unwrap();
        dev.read(T0, DT).unwrap();
        dev.read(T0 + 0.019, DT).unwrap();
        let e = dev.read(T0 + 0.021, DT).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Timeout);
        assert!(e.to_string().contains("haptic/state"), "{e}");
        pub_state.publish(t_ns(T0 + 0.022), state(0.0)).unwrap();
        dev.read(T0 + 0.022, DT).unwrap();
        // A caller time going backwards is refused.
        assert_eq!(dev.read(T0, DT).unwrap_err().kind(), ErrorKind::OutOfRange);
    }

    #[test]
    fn bad_samples_are_refused_with_their_kind_and_stay_refused() {
        let (dev_node, plant) = nodes("haptic-bad");
        let mut dev = HapticOverTopics::new(&dev_node, &HilHapticConfig::default()).unwrap();
        let mut pub_state = plant.publisher(&streams::HAPTIC_STATE).unwrap();
        dev.configure().unwrap();
        let mut t = T0;
        let mut send = |s: HapticState, at: f64| pub_state.publish(t_ns(at), s).unwrap();
        send(state(0.0), t);
        dev.read(t, DT).unwrap();
        let cases = [
            (state(f64::NAN), ErrorKind::Malformed),
            (
                HapticState {
                    velocity: [0.0, f64::INFINITY, 0.0],
                    ..state(0.0)
                },
                ErrorKind::Malformed,
            ),
            (state(0.5), ErrorKind::OutOfRange), // far outside the workspace
            (
                HapticState {
                    velocity: [0.0, 0.0, 50.0],
                    ..state(0.0)
                },
                ErrorKind::OutOfRange,
            ),
        ];
        for (bad, kind) in cases {
            t += DT;
            send(bad, t);
            assert_eq!(dev.read(t, DT).unwrap_err().kind(), kind, "{bad:?}");
            // No newer sample: the refusal stands, the older sample is not used.
            assert_eq!(dev.read(t + DT * 0.5, DT).unwrap_err().kind(), kind);
            t += DT;
            send(state(0.0), t);
            dev.read(t, DT).unwrap();
        }
        // A sample stamped before the last accepted one.
        send(state(0.0), t - 0.005);
        assert_eq!(dev.read(t, DT).unwrap_err().kind(), ErrorKind::OutOfRange);
    }

    #[test]
    fn bad_settings_are_named() {
        let (dev_node, _plant) = nodes("haptic-config");
        let e = HapticOverTopics::new(
            &dev_node,
            &HilHapticConfig {
                timeout: 0.0,
                ..HilHapticConfig::default()
            },
        )
        .unwrap_err();
        assert!(e.to_string().contains("timeout"), "{e}");
    }
}
