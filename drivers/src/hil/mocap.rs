//! The simulated Vicon of a real-time run: every frame of `uav/mocap`, in
//! order.

use nalgebra::{Quaternion, Rotation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use teleop_control::ParamError;
use teleop_topics::{MocapSample, Node, Subscriber, streams};

use super::{HilError, HilOpenError, hil_lifecycle, positive, readable, seconds, t_ns};
use crate::lifecycle::LifecycleState;
use crate::traits::{BodyName, BodyPose, MocapFrameInfo, MotionCapture};
use crate::validate::{self, Invalid, Monotonic};

/// Settings of [`MocapOverTopics`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HilMocapConfig {
    /// The name the one tracked body is reported under (1-24 bytes).
    pub body: String,
    /// No valid frame delivered for longer than this is an error, s
    /// (0.1 s: ten missed 100 Hz frames); before the first frame it is
    /// counted from the first `read`.
    pub timeout: f64,
    /// Largest `|‖q‖ − 1|` of a frame's quaternion.
    pub quaternion_tolerance: f64,
}

impl Default for HilMocapConfig {
    fn default() -> Self {
        Self {
            body: "uav".to_owned(),
            timeout: 0.1,
            quaternion_tolerance: 1e-6,
        }
    }
}

impl HilMocapConfig {
    /// Checks every field; names the first bad one.
    pub fn validate(&self) -> Result<(), ParamError> {
        BodyName::new(&self.body).ok_or(ParamError::new(
            "body",
            "must be 1-24 bytes of UTF-8 without NUL",
        ))?;
        positive("timeout", self.timeout)?;
        positive("quaternion_tolerance", self.quaternion_tolerance)?;
        Ok(())
    }
}

/// The plant's motion capture behind [`MotionCapture`]: each `read` takes
/// the **next unread** `uav/mocap` frame (oldest first), so a 50 Hz loop
/// that calls `read` until `Ok(None)` sees every 100 Hz frame (the topic
/// buffers 16). The frame's `t` is its capture time.
///
/// A frame is refused if non-finite (`Malformed`), its quaternion is not a
/// unit one within the tolerance, its frame counter is not above the last
/// accepted one (a duplicate or a step back), its delivery time is before
/// the last accepted one, or it was captured after it was delivered
/// (`OutOfRange`). A refused frame is consumed: the next `read` takes the
/// next one, and the current frame stays the last accepted one. A new
/// publisher (the plant's process restarted: the topic's numbering began
/// again) starts a new frame counter: its frames are taken from its first,
/// not refused until they pass the old counter.
#[derive(Debug)]
pub struct MocapOverTopics {
    config: HilMocapConfig,
    name: BodyName,
    timeout_ns: u64,
    tolerance: f64,
    frames: Subscriber<MocapSample>,
    life: LifecycleState,
    clock: Monotonic,
    bodies: [BodyPose; 1],
    has_frame: bool,
    /// Frame counter and delivery time of the last accepted frame.
    last: Option<(u64, u64)>,
    /// Time of the first `read`, ns (the silence count before any frame).
    first_read: Option<u64>,
    /// Publisher restarts seen on `uav/mocap`.
    restarts: u64,
}

impl MocapOverTopics {
    /// A receiver on `node`'s `uav/mocap`.
    pub fn new(node: &Node, config: &HilMocapConfig) -> Result<Self, HilOpenError> {
        config.validate()?;
        let name = BodyName::new(&config.body).ok_or(ParamError::new("body", "invalid"))?;
        Ok(Self {
            config: config.clone(),
            name,
            timeout_ns: t_ns(config.timeout),
            tolerance: config.quaternion_tolerance,
            frames: node.subscriber(&streams::UAV_MOCAP)?,
            life: LifecycleState::new(),
            clock: Monotonic::new(),
            bodies: [BodyPose {
                name,
                position: Vector3::zeros(),
                attitude: Rotation3::identity(),
            }],
            has_frame: false,
            last: None,
            first_read: None,
            restarts: 0,
        })
    }

    /// The settings in force.
    pub fn config(&self) -> &HilMocapConfig {
        &self.config
    }

    /// What the `uav/mocap` subscriber has seen: `gaps` counts frames lost
    /// because the reader let more than the buffer pile up.
    pub fn frame_stats(&self) -> teleop_topics::SubscriberStats {
        self.frames.stats()
    }

    fn safe(&mut self) -> Result<(), HilError> {
        Ok(())
    }

    fn accept(&self, s: &MocapSample) -> Result<BodyPose, Invalid> {
        validate::all_finite(s.position.iter().chain(s.quaternion.iter()))?;
        let [w, x, y, z] = s.quaternion;
        let q = Quaternion::new(w, x, y, z);
        if (q.norm() - 1.0).abs() > self.tolerance {
            return Err(Invalid::OutOfRange);
        }
        if let Some((frame, delivered)) = self.last
            && (s.frame <= frame || s.header.t_ns < delivered)
        {
            return Err(Invalid::NonMonotonic);
        }
        if s.t_capture_ns > s.header.t_ns {
            return Err(Invalid::NonMonotonic);
        }
        Ok(BodyPose {
            name: self.name,
            position: Vector3::from(s.position),
            attitude: UnitQuaternion::from_quaternion(q).to_rotation_matrix(),
        })
    }
}

hil_lifecycle!(MocapOverTopics);

impl MotionCapture for MocapOverTopics {
    /// The next unread frame, validated (see the type's documentation), or
    /// `Ok(None)` if none is left; no valid frame for longer than the
    /// timeout is `Timeout` (`Disconnected` if none ever arrived).
    fn read(&mut self, time: f64, period: f64) -> Result<Option<MocapFrameInfo>, HilError> {
        readable(&self.life)?;
        validate::cycle(time, period)?;
        self.clock.check(time)?;
        let now = t_ns(time);
        let first = *self.first_read.get_or_insert(now);
        let Some(s) = self.frames.receive().map_err(HilError::Receive)? else {
            return match self.last {
                Some((_, t)) if now.saturating_sub(t) > self.timeout_ns => {
                    Err(HilError::Stale(self.frames.name()))
                }
                None if now.saturating_sub(first) > self.timeout_ns => {
                    Err(HilError::NoSample(self.frames.name()))
                }
                _ => Ok(None),
            };
        };
        let restarts = self.frames.stats().restarts;
        if restarts != self.restarts {
            self.restarts = restarts;
            self.last = None;
        }
        let pose = self.accept(&s).map_err(|why| HilError::BadSample {
            topic: self.frames.name(),
            why,
        })?;
        self.bodies[0] = pose;
        self.has_frame = true;
        self.last = Some((s.frame, s.header.t_ns));
        Ok(Some(MocapFrameInfo {
            frame: s.frame,
            t: seconds(s.t_capture_ns),
            bodies: 1,
        }))
    }

    fn bodies(&self) -> &[BodyPose] {
        if self.has_frame { &self.bodies } else { &[] }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hil::testutil::nodes;
    use crate::{Error, ErrorKind, Lifecycle};

    const T0: f64 = 3000.0;
    const LATENCY: f64 = 0.2;

    /// Frame `k` of a 100 Hz system, delivered `LATENCY` after capture.
    fn frame(k: u64) -> (u64, MocapSample) {
        let capture = T0 + k as f64 * 0.01;
        let s = MocapSample {
            frame: k,
            t_capture_ns: t_ns(capture),
            position: [k as f64 * 0.01, 0.0, -1.0],
            quaternion: [1.0, 0.0, 0.0, 0.0],
            ..MocapSample::default()
        };
        (t_ns(capture + LATENCY), s)
    }

    #[test]
    fn a_slow_reader_drains_every_frame_in_order() {
        let (dev_node, plant) = nodes("mocap-drain");
        let config = HilMocapConfig {
            body: "hummingbird".to_owned(),
            ..HilMocapConfig::default()
        };
        let mut m = MocapOverTopics::new(&dev_node, &config).unwrap();
        let mut p = plant.publisher(&streams::UAV_MOCAP).unwrap();
        assert_eq!(m.read(T0, 0.02).unwrap_err().kind(), ErrorKind::NotActive);
        m.configure().unwrap();
        assert_eq!(m.read(T0 + LATENCY, 0.02).unwrap(), None);
        assert!(m.bodies().is_empty());
        let mut seen = Vec::new();
        // Five 50 Hz ticks, two 100 Hz frames delivered before each.
        for tick in 0..5u64 {
            for k in 2 * tick + 1..=2 * tick + 2 {
                let (at, s) = frame(k);
                p.publish(at, s).unwrap();
            }
            let time = T0 + LATENCY + (2 * tick + 2) as f64 * 0.01;
            while let Some(info) = m.read(time, 0.02).unwrap() {
                assert_eq!(info.bodies, 1);
                assert!((info.t - (time - LATENCY)).abs() <= 0.011);
                seen.push(info.frame);
            }
        }
        assert_eq!(seen, (1..=10).collect::<Vec<_>>());
        let b = m.body("hummingbird").unwrap();
        assert!((b.position.x - 0.1).abs() < 1e-12);
        assert!(m.body("uav").is_none());
        assert_eq!(m.frame_stats().gaps, 0);
    }

    #[test]
    fn duplicated_backwards_and_malformed_frames_are_refused() {
        let (dev_node, plant) = nodes("mocap-bad");
        let mut m = MocapOverTopics::new(&dev_node, &HilMocapConfig::default()).unwrap();
        let mut p = plant.publisher(&streams::UAV_MOCAP).unwrap();
        m.configure().unwrap();
        m.activate().unwrap();
        let (at5, f5) = frame(5);
        let time = seconds(at5) + 0.01;
        let nan = MocapSample {
            position: [f64::NAN, 0.0, 0.0],
            ..frame(7).1
        };
        let skewed = MocapSample {
            quaternion: [0.9, 0.0, 0.0, 0.0],
            ..frame(7).1
        };
        let future = MocapSample {
            t_capture_ns: at5 + 10,
            ..frame(7).1
        };
        let sent = [
            (at5, f5, None),
            (at5, f5, Some(ErrorKind::OutOfRange)), // duplicate
            (at5 + 1, frame(4).1, Some(ErrorKind::OutOfRange)), // backwards
            (at5 + 2, nan, Some(ErrorKind::Malformed)),
            (at5 + 3, skewed, Some(ErrorKind::OutOfRange)),
            (at5 + 4, future, Some(ErrorKind::OutOfRange)), // captured after delivery
            (at5 + 5, frame(6).1, None),
        ];
        for (at, s, _) in &sent {
            p.publish(*at, *s).unwrap();
        }
        for (_, s, expect) in &sent {
            let r = m.read(time, 0.02);
            match expect {
                None => assert_eq!(r.unwrap().unwrap().frame, s.frame),
                Some(kind) => {
                    let e = r.unwrap_err();
                    assert_eq!(e.kind(), *kind, "frame {s:?}");
                    assert!(e.to_string().contains("uav/mocap"), "{e}");
                    let kept = m.body("uav").unwrap().position.x;
                    assert!((kept - 0.05).abs() < 1e-12, "the last accepted frame stays");
                }
            }
        }
        assert_eq!(m.read(time, 0.02).unwrap(), None);
    }

    #[test]
    fn silence_is_a_timeout_naming_the_topic() {
        let (dev_node, plant) = nodes("mocap-silent");
        let mut m = MocapOverTopics::new(&dev_node, &HilMocapConfig::default()).unwrap();
        let mut p = plant.publisher(&streams::UAV_MOCAP).unwrap();
        m.configure().unwrap();
        assert_eq!(m.read(T0, 0.02).unwrap(), None);
        assert_eq!(m.read(T0 + 0.09, 0.02).unwrap(), None);
        let e = m.read(T0 + 0.11, 0.02).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Disconnected);
        assert!(e.to_string().contains("uav/mocap"), "{e}");
        let (at, s) = frame(1);
        p.publish(at, s).unwrap();
        let delivered = seconds(at);
        assert!(m.read(delivered, 0.02).unwrap().is_some());
        assert_eq!(m.read(delivered + 0.09, 0.02).unwrap(), None);
        assert_eq!(
            m.read(delivered + 0.11, 0.02).unwrap_err().kind(),
            ErrorKind::Timeout
        );
    }

    /// The plant restarted: a new `uav/mocap` publisher numbers its frames
    /// from 1 again. Its frames are taken at once; a frame counter that
    /// steps back within one publisher is still refused.
    #[test]
    fn a_restarted_publisher_is_a_new_frame_counter() {
        let (dev_node, plant) = nodes("mocap-restart");
        let mut m = MocapOverTopics::new(&dev_node, &HilMocapConfig::default()).unwrap();
        m.configure().unwrap();
        m.activate().unwrap();
        let mut p = plant.publisher(&streams::UAV_MOCAP).unwrap();
        for k in 1..=5 {
            let (at, s) = frame(k);
            p.publish(at, s).unwrap();
        }
        let time = seconds(frame(5).0) + 0.01;
        while m.read(time, 0.02).unwrap().is_some() {}
        drop(p);
        let mut q = plant.publisher(&streams::UAV_MOCAP).unwrap();
        for k in 1..=2 {
            let (at, s) = frame(k);
            q.publish(at + t_ns(1.0), s).unwrap();
        }
        let later = time + 1.0;
        assert_eq!(m.read(later, 0.02).unwrap().unwrap().frame, 1);
        assert_eq!(m.read(later, 0.02).unwrap().unwrap().frame, 2);
        let (at, s) = frame(1);
        q.publish(at + t_ns(1.0) + 1, s).unwrap();
        assert_eq!(
            m.read(later, 0.02).unwrap_err().kind(),
            ErrorKind::OutOfRange
        );
    }
}
