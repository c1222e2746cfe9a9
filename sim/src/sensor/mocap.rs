//! Motion capture (Vicon, ch. 5.2): poses sampled at a fixed rate, with
//! Gaussian noise, delivered after a fixed latency (the thesis: 100 Hz,
//! 200 ms).

use nalgebra::{Rotation3, Vector3};
use serde::{Deserialize, Serialize};
use teleop_control::ParamError;
use teleop_control::error::{finite, non_negative, positive};

use super::error::SensorError;
use super::schedule::{Schedule, TIME_TOLERANCE};
use crate::plant::so3;
use crate::rng::Rng;

/// Parameters of [`Mocap`].
///
/// Defaults: 100 Hz and 200 ms latency (ch. 5.2, both "limited by the
/// PC"); 0.5 mm position noise per axis (typical Vicon marker jitter in a
/// lab volume); 2 mrad attitude noise per axis (0.5 mm × √2 over a ~0.3 m
/// marker baseline, the Hummingbird's frame); first frame at `t = 0`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MocapParams {
    /// Frame rate, Hz.
    pub rate: f64,
    /// Delay from capture to availability, s.
    pub latency: f64,
    /// Standard deviation of the position noise per axis, m.
    pub position_sigma: f64,
    /// Standard deviation of the attitude noise per body axis, rad.
    pub attitude_sigma: f64,
    /// Time of frame 0, s.
    pub phase: f64,
}

impl Default for MocapParams {
    fn default() -> Self {
        Self {
            rate: 100.0,
            latency: 0.2,
            position_sigma: 0.5e-3,
            attitude_sigma: 2e-3,
            phase: 0.0,
        }
    }
}

impl MocapParams {
    /// Checks every field; names the first bad one.
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("mocap.rate", self.rate)?;
        non_negative("mocap.latency", self.latency)?;
        non_negative("mocap.position_sigma", self.position_sigma)?;
        non_negative("mocap.attitude_sigma", self.attitude_sigma)?;
        finite("mocap.phase", self.phase)?;
        // The ring buffer holds latency × rate frames: keep it sane.
        if self.latency * self.rate > 1e6 {
            return Err(ParamError::new(
                "mocap.latency",
                "latency × rate must be <= 1e6 frames",
            ));
        }
        Ok(())
    }

    /// Ring-buffer capacity: every frame still in flight (captured less than
    /// `latency` ago, at most `⌈latency · rate⌉ + 1`) plus the newest
    /// available one.
    pub fn capacity(&self) -> usize {
        (self.latency * self.rate).ceil() as usize + 2
    }
}

/// A rigid-body pose in the inertial frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Position, m.
    pub position: Vector3<f64>,
    /// Attitude (body w.r.t. inertial).
    pub attitude: Rotation3<f64>,
}

impl Default for Pose {
    fn default() -> Self {
        Self {
            position: Vector3::zeros(),
            attitude: Rotation3::identity(),
        }
    }
}

/// One sample of the simulated motion-capture system: the frame with its
/// number and its capture and availability times (the flight core reads
/// it as a `teleop_roles::uav::flight::MocapFrame`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MocapSample {
    /// Frame number (index in the schedule; skipped numbers are lost frames).
    pub frame: u64,
    /// When the pose was captured, s.
    pub t_capture: f64,
    /// When the frame becomes available to consumers: `t_capture + latency`.
    pub t_available: f64,
    /// Measured position, m.
    pub position: Vector3<f64>,
    /// Measured attitude.
    pub attitude: Rotation3<f64>,
}

/// The motion-capture system.
#[derive(Debug, Clone, PartialEq)]
pub struct Mocap {
    params: MocapParams,
    rng: Rng,
    schedule: Schedule,
    ring: Vec<MocapSample>,
    /// Index of the slot the next frame is written to.
    head: usize,
    len: usize,
    captured: u64,
    rejected: u64,
}

impl Mocap {
    /// A validated motion-capture system drawing noise from `rng` (fork it:
    /// `Rng::fork(seed, "mocap")`).
    pub fn new(params: MocapParams, rng: Rng) -> Result<Self, ParamError> {
        params.validate()?;
        let blank = MocapSample {
            frame: 0,
            t_capture: 0.0,
            t_available: 0.0,
            position: Vector3::zeros(),
            attitude: Rotation3::identity(),
        };
        Ok(Self {
            params,
            rng,
            schedule: Schedule::new(params.rate, params.phase),
            ring: vec![blank; params.capacity()],
            head: 0,
            len: 0,
            captured: 0,
            rejected: 0,
        })
    }

    /// Offer the true pose at time `t`. If a frame is due, capture it (with
    /// noise) and return its number; `Ok(None)` if none is due. A non-finite
    /// `t` or pose is refused (counted; a frame due now is lost, as when
    /// Vicon loses track).
    pub fn sample(&mut self, t: f64, pose: &Pose) -> Result<Option<u64>, SensorError> {
        if !t.is_finite() {
            self.rejected += 1;
            return Err(SensorError::NonFiniteTime);
        }
        let finite_pose = pose
            .position
            .iter()
            .chain(pose.attitude.matrix().iter())
            .all(|v| v.is_finite());
        let due = self.schedule.poll(t);
        if !finite_pose {
            self.rejected += 1;
            return Err(SensorError::NonFinitePose);
        }
        let Some(frame) = due else {
            return Ok(None);
        };
        let p = &self.params;
        let mut noise = Vector3::zeros();
        for i in 0..3 {
            noise[i] = self.rng.gaussian(p.position_sigma);
        }
        let mut tilt = Vector3::zeros();
        for i in 0..3 {
            tilt[i] = self.rng.gaussian(p.attitude_sigma);
        }
        self.ring[self.head] = MocapSample {
            frame,
            t_capture: t,
            t_available: t + p.latency,
            position: pose.position + noise,
            attitude: pose.attitude * so3::exp(&tilt),
        };
        self.head = (self.head + 1) % self.ring.len();
        self.len = (self.len + 1).min(self.ring.len());
        self.captured += 1;
        Ok(Some(frame))
    }

    /// The newest frame whose latency has elapsed at `t`
    /// (`t_available <= t`, within [`TIME_TOLERANCE`] so that a capture
    /// time plus latency that rounds a hair above a simulation tick still
    /// counts at that tick), if any.
    pub fn latest(&self, t: f64) -> Option<MocapSample> {
        let n = self.ring.len();
        (1..=self.len)
            .map(|back| self.ring[(self.head + n - back) % n])
            .find(|f| f.t_available <= t + TIME_TOLERANCE)
    }

    /// Frames captured so far.
    pub fn frames_captured(&self) -> u64 {
        self.captured
    }

    /// Samples refused so far.
    pub fn rejected_samples(&self) -> u64 {
        self.rejected
    }

    /// Ring-buffer capacity (fixed at construction).
    pub fn capacity(&self) -> usize {
        self.ring.len()
    }

    /// The parameters.
    pub fn params(&self) -> &MocapParams {
        &self.params
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noiseless() -> MocapParams {
        MocapParams {
            position_sigma: 0.0,
            attitude_sigma: 0.0,
            ..MocapParams::default()
        }
    }

    fn pose_at(t: f64) -> Pose {
        Pose {
            position: Vector3::new(t, 2.0 * t, -1.0),
            attitude: Rotation3::from_axis_angle(&Vector3::z_axis(), 0.3 * t),
        }
    }

    #[test]
    fn defaults_validate_and_bad_fields_are_named() {
        MocapParams::default().validate().unwrap();
        let p = MocapParams {
            rate: 0.0,
            ..MocapParams::default()
        };
        assert_eq!(p.validate().unwrap_err().field, "mocap.rate");
        let p = MocapParams {
            latency: -0.1,
            ..MocapParams::default()
        };
        assert_eq!(p.validate().unwrap_err().field, "mocap.latency");
    }

    #[test]
    fn rate_and_latency_are_exact() {
        let mut m = Mocap::new(noiseless(), Rng::new(1)).unwrap();
        assert_eq!(m.capacity(), 22);
        let dt = 0.001;
        let mut captured = Vec::new();
        for i in 0..=2000 {
            let t = i as f64 * dt;
            if let Some(k) = m.sample(t, &pose_at(t)).unwrap() {
                captured.push((k, t));
            }
            // What a consumer sees at t is the frame captured ≥ 200 ms ago.
            match m.latest(t) {
                None => assert!(t < 0.2 - 1e-9, "t={t}"),
                Some(f) => {
                    assert!(t - f.t_capture >= 0.2 - 1e-9);
                    assert!(t - f.t_capture < 0.2 + 0.01 - 1e-9, "t={t}");
                    assert_eq!(f.position, pose_at(f.t_capture).position);
                }
            }
        }
        // 2 s at 100 Hz, both ends included.
        assert_eq!(captured.len(), 201);
        assert_eq!(m.frames_captured(), 201);
        for (j, (k, t)) in captured.iter().enumerate() {
            assert_eq!(*k, j as u64);
            assert!((t - 0.01 * j as f64).abs() < 1e-9);
        }
        // Exactly latency later, not a hair earlier.
        let mut m = Mocap::new(noiseless(), Rng::new(1)).unwrap();
        for i in 0..=500 {
            let t = i as f64 * dt;
            m.sample(t, &pose_at(t)).unwrap();
        }
        let (_, t50) = captured[50];
        assert_eq!(m.latest(t50 + 0.2).unwrap().frame, 50);
        assert_eq!(m.latest(t50 + 0.2 - 1e-6).unwrap().frame, 49);
    }

    #[test]
    fn noise_statistics_match_the_parameters() {
        let p = MocapParams::default();
        let mut m = Mocap::new(p, Rng::fork(3, "mocap")).unwrap();
        let truth = pose_at(0.0);
        let n = 20_000;
        let (mut s, mut s2, mut a2) = (Vector3::zeros(), Vector3::zeros(), 0.0);
        for i in 0..n {
            let t = i as f64 * 0.01;
            m.sample(t, &truth).unwrap().unwrap();
            let f = m.latest(t + 0.2).unwrap();
            assert_eq!(f.frame, i as u64);
            let e = f.position - truth.position;
            s += e;
            s2 += e.component_mul(&e);
            let r = truth.attitude.inverse() * f.attitude;
            a2 += r.scaled_axis().norm_squared();
        }
        let n = n as f64;
        for i in 0..3 {
            assert!((s[i] / n).abs() < 3.0 * 0.5e-3 / n.sqrt() * 1.5);
            let sd = (s2[i] / n).sqrt();
            assert!((sd / 0.5e-3 - 1.0).abs() < 0.03, "axis {i}: {sd}");
        }
        // E‖θ‖² = 3 σ² for the per-axis tilt.
        let sd = (a2 / (3.0 * n)).sqrt();
        assert!((sd / 2e-3 - 1.0).abs() < 0.03, "{sd}");
    }

    #[test]
    fn non_finite_pose_is_rejected_and_loses_its_frame() {
        let mut m = Mocap::new(noiseless(), Rng::new(1)).unwrap();
        m.sample(0.0, &pose_at(0.0)).unwrap();
        let bad = Pose {
            position: Vector3::new(f64::NAN, 0.0, 0.0),
            ..Pose::default()
        };
        assert_eq!(m.sample(0.01, &bad), Err(SensorError::NonFinitePose));
        assert_eq!(
            m.sample(f64::NAN, &pose_at(0.0)),
            Err(SensorError::NonFiniteTime)
        );
        assert_eq!(m.sample(0.02, &pose_at(0.02)).unwrap(), Some(2));
        assert_eq!(m.rejected_samples(), 2);
        assert_eq!(m.frames_captured(), 2);
        assert_eq!(m.latest(0.22).unwrap().frame, 2);
        assert_eq!(m.latest(0.215).unwrap().frame, 0);
        assert_eq!(m.latest(f64::NAN), None);
    }
}
