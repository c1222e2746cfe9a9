//! The simulated sonar ring of a real-time run: every reading of
//! `wmr/sonar` (the plant's three forward sonars ray-cast in its world,
//! §5.1), at the sensors' own rate.

use serde::{Deserialize, Serialize};
use teleop_control::ParamError;
use teleop_topics::{Node, Subscriber, WmrSonarSample, streams};

use super::{HilError, HilOpenError, hil_lifecycle, positive, readable, seconds, t_ns};
use crate::lifecycle::LifecycleState;
use crate::traits::{RangeFinder, RangeLimits, RangeSample};
use crate::validate::{self, Invalid, Monotonic};

/// Sensors in the ring (§5.1: three at the front).
pub const SONARS: usize = 3;

/// Settings of [`RangesOverTopics`]; the limits default to the simulated
/// MaxBotix-class sensor's (`teleop_sim::sensor::RangefinderParams`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HilRangesConfig {
    /// Closest measurable range, m.
    pub min_range: f64,
    /// Farthest measurable range, m.
    pub max_range: f64,
    /// No reading newer than this before `read`'s time is an error of kind
    /// `Timeout`, s (0.25 s: five missed 20 Hz readings).
    pub timeout: f64,
}

impl Default for HilRangesConfig {
    fn default() -> Self {
        let p = teleop_sim::sensor::RangefinderParams::default();
        Self {
            min_range: p.min_range,
            max_range: p.max_range,
            timeout: 0.25,
        }
    }
}

impl HilRangesConfig {
    /// Checks every field; names the first bad one.
    pub fn validate(&self) -> Result<(), ParamError> {
        if !(self.min_range.is_finite() && self.min_range >= 0.0) {
            return Err(ParamError::new("min_range", "must be finite and >= 0"));
        }
        positive("max_range", self.max_range)?;
        if self.max_range <= self.min_range {
            return Err(ParamError::new("max_range", "must be > min_range"));
        }
        positive("timeout", self.timeout)?;
        Ok(())
    }
}

/// The plant's sonars behind [`RangeFinder`]: `read` takes every reading
/// published since the last call (the newest wins), refusing a non-finite
/// or out-of-span range and a measurement time that goes backwards.
#[derive(Debug)]
pub struct RangesOverTopics {
    config: HilRangesConfig,
    timeout_ns: u64,
    sonar: Subscriber<WmrSonarSample>,
    life: LifecycleState,
    clock: Monotonic,
    samples: [Option<RangeSample>; SONARS],
    last_ns: Option<u64>,
    refused: Option<HilError>,
}

impl RangesOverTopics {
    /// A sonar ring on `node`'s `wmr/sonar`.
    pub fn new(node: &Node, config: &HilRangesConfig) -> Result<Self, HilOpenError> {
        config.validate()?;
        Ok(Self {
            config: *config,
            timeout_ns: t_ns(config.timeout),
            sonar: node.subscriber(&streams::WMR_SONAR)?,
            life: LifecycleState::new(),
            clock: Monotonic::new(),
            samples: [None; SONARS],
            last_ns: None,
            refused: None,
        })
    }

    fn accept(&self, s: &WmrSonarSample) -> Result<[Option<RangeSample>; SONARS], Invalid> {
        if self.last_ns.is_some_and(|last| s.t_measured_ns < last) {
            return Err(Invalid::NonMonotonic);
        }
        let mut out = [None; SONARS];
        for (i, o) in out.iter_mut().enumerate() {
            *o = Some(RangeSample {
                t: seconds(s.t_measured_ns),
                range: validate::in_range(
                    s.ranges[i],
                    self.config.min_range,
                    self.config.max_range,
                )?,
                echo: s.echoes & (1 << i) != 0,
            });
        }
        Ok(out)
    }

    fn safe(&mut self) -> Result<(), HilError> {
        Ok(())
    }
}

hil_lifecycle!(RangesOverTopics);

impl RangeFinder for RangesOverTopics {
    fn limits(&self) -> RangeLimits {
        RangeLimits {
            min: self.config.min_range,
            max: self.config.max_range,
        }
    }

    /// `Ok(true)` when a new reading arrived; a refused one is an error
    /// (and leaves the previous reading in [`ranges`](Self::ranges)); no
    /// reading for `timeout` is `Timeout`, none ever `Disconnected`.
    fn read(&mut self, time: f64, period: f64) -> Result<bool, HilError> {
        readable(&self.life)?;
        validate::cycle(time, period)?;
        self.clock.check(time)?;
        let mut fresh = false;
        while let Some(s) = self.sonar.receive().map_err(HilError::Receive)? {
            match self.accept(&s) {
                Ok(r) => {
                    self.samples = r;
                    self.last_ns = Some(s.t_measured_ns);
                    self.refused = None;
                    fresh = true;
                }
                Err(why) => {
                    self.refused = Some(HilError::BadSample {
                        topic: self.sonar.name(),
                        why,
                    });
                }
            }
        }
        if let Some(e) = self.refused {
            return Err(e);
        }
        let Some(last) = self.last_ns else {
            return Err(HilError::NoSample(self.sonar.name()));
        };
        if !fresh && t_ns(time).saturating_sub(last) > self.timeout_ns {
            return Err(HilError::Stale(self.sonar.name()));
        }
        Ok(fresh)
    }

    fn ranges(&self) -> &[Option<RangeSample>] {
        &self.samples
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hil::testutil::nodes;
    use crate::{Error, ErrorKind, Lifecycle};

    const T0: f64 = 4000.0;
    const DT: f64 = 0.002;

    fn reading(t: f64, r: [f64; 3]) -> WmrSonarSample {
        WmrSonarSample {
            t_measured_ns: t_ns(t),
            ranges: r,
            echoes: 0b101,
            ..WmrSonarSample::default()
        }
    }

    #[test]
    fn every_reading_is_taken_bad_ones_refused_and_silence_is_an_error() {
        let (dev, plant) = nodes("wmr-sonar");
        let mut ring = RangesOverTopics::new(&dev, &HilRangesConfig::default()).unwrap();
        let mut sonar = plant.publisher(&streams::WMR_SONAR).unwrap();
        ring.configure().unwrap();
        ring.activate().unwrap();
        let e = ring.read(T0, DT).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Disconnected);
        assert!(e.to_string().contains("wmr/sonar"), "{e}");
        sonar
            .publish(t_ns(T0), reading(T0, [1.0, 2.0, 3.0]))
            .unwrap();
        assert!(ring.read(T0, DT).unwrap());
        let r: Vec<_> = ring.ranges().iter().map(|s| s.unwrap()).collect();
        assert_eq!((r[0].range, r[1].range, r[2].range), (1.0, 2.0, 3.0));
        assert_eq!((r[0].echo, r[1].echo, r[2].echo), (true, false, true));
        // Between readings: no new one, no error (the ring's own rate).
        assert!(!ring.read(T0 + 0.01, DT).unwrap());
        // Out of span: refused, the previous reading kept.
        sonar
            .publish(t_ns(T0 + 0.05), reading(T0 + 0.05, [1.0, 99.0, 3.0]))
            .unwrap();
        assert_eq!(
            ring.read(T0 + 0.05, DT).unwrap_err().kind(),
            ErrorKind::OutOfRange
        );
        assert_eq!(ring.ranges()[1].unwrap().range, 2.0);
        sonar
            .publish(t_ns(T0 + 0.1), reading(T0 + 0.1, [1.5, 2.5, 3.5]))
            .unwrap();
        assert!(ring.read(T0 + 0.1, DT).unwrap());
        // Silent for longer than the timeout (0.25 s): an error.
        assert_eq!(
            ring.read(T0 + 0.4, DT).unwrap_err().kind(),
            ErrorKind::Timeout
        );
    }
}
