//! The flight loop's tick as a pure function of its state and inputs
//! (Drake style): [`FlightCore::tick`] takes the clock, the vehicle's
//! motion-capture frames and the desired trajectory as read, and returns
//! the command (4.15) and the `uav/estimate` sample.
//! [`FlightLoop`](super::flight::FlightLoop) calls it with what its
//! drivers and topics gave; `teleop replay` calls it with what a
//! recording holds, so both run the very same code.
//!
//! The order of operations is the simulator's `FlightRig::control`:
//! frames into the latency-compensating estimator, the newest desired
//! trajectory, the backstepping law, the command back into the
//! estimator's prediction.

use nalgebra::{Rotation3, Vector3};
use teleop_control::uav::{
    Backstepping, BacksteppingParams, DesiredTrajectory, EstimatorParams, MocapEstimator,
};
use teleop_drivers::traits::UavCommand;
use teleop_topics::{UavEstimateSample, VpState, all_finite};

use super::{arr, secs, v3};

/// A desired trajectory older than this is not followed: the UAV holds
/// where it is (the slave's safe state) \[s\].
pub const DESIRED_TIMEOUT: f64 = 0.5;

/// One motion-capture frame of the vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MocapFrame {
    /// Capture time \[s\].
    pub t: f64,
    /// Position (NED) \[m\].
    pub position: Vector3<f64>,
    /// Attitude (body to NED).
    pub attitude: Rotation3<f64>,
}

/// How a tick's motion-capture reads ended after its frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MocapEnd {
    /// No frame left (or the frame slots were full).
    #[default]
    Drained,
    /// The driver timed out or is disconnected: before the first frame
    /// that is start-up (the system's latency), after it a bad frame.
    Timeout,
    /// The driver refused a frame (malformed, out of order, ...).
    Refused,
}

/// What the core counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FlightCoreCounts {
    /// Motion-capture frames given to the estimator.
    pub frames: u64,
    /// Frames the driver refused (or lost after the first).
    pub bad_frames: u64,
    /// Ticks with no estimate yet (hover thrust held).
    pub blind_ticks: u64,
    /// Ticks whose desired trajectory was stale or non-finite (the UAV
    /// held its position).
    pub bad_desired: u64,
    /// Commands that carried a saturation flag.
    pub saturated: u64,
}

/// What one tick produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightTick {
    /// The command to write to the vehicle.
    pub command: UavCommand,
    /// The estimate to publish (header left to the publisher).
    pub estimate: UavEstimateSample,
}

/// The estimator and the backstepping law, stepped by [`tick`](Self::tick).
pub struct FlightCore {
    estimator: MocapEstimator,
    controller: Backstepping,
    desired: DesiredTrajectory,
    desired_t: f64,
    landed: bool,
    hold: Option<Vector3<f64>>,
    origin_t_ns: u64,
    counts: FlightCoreCounts,
}

impl FlightCore {
    /// The core holding `start` until the first trajectory arrives,
    /// started at `t0` (seconds).
    pub fn new(
        backstepping: BacksteppingParams,
        estimator: EstimatorParams,
        start: Vector3<f64>,
        t0: f64,
    ) -> Result<Self, teleop_control::ParamError> {
        Ok(Self {
            estimator: MocapEstimator::new(estimator)?,
            controller: Backstepping::new(backstepping, backstepping.hover_thrust())?,
            desired: DesiredTrajectory::hold(start),
            desired_t: t0,
            landed: false,
            hold: None,
            origin_t_ns: 0,
            counts: FlightCoreCounts::default(),
        })
    }

    /// One tick at `t` after `dt` seconds: `frames` (oldest first) into
    /// the estimator, `end` how reading them ended, `desired` the
    /// `vp/state` sample read this tick (`None`: nothing new, the last is
    /// kept). A non-finite trajectory is refused and one older than
    /// [`DESIRED_TIMEOUT`] is not followed: the UAV holds where it is.
    /// Allocation-free.
    pub fn tick(
        &mut self,
        t: f64,
        dt: f64,
        frames: &[MocapFrame],
        end: MocapEnd,
        desired: Option<&VpState>,
    ) -> FlightTick {
        for f in frames {
            self.estimator.frame(f.t, &f.position, &f.attitude);
            self.counts.frames += 1;
        }
        match end {
            // No frame yet: the system's latency has not elapsed since
            // start-up (blind ticks hold hover, counted there).
            MocapEnd::Timeout if self.counts.frames == 0 => {}
            MocapEnd::Timeout | MocapEnd::Refused => self.counts.bad_frames += 1,
            MocapEnd::Drained => {}
        }
        if let Some(v) = desired {
            self.read_desired(t, v);
        }
        let estimate = self.estimator.estimate(t);
        let (thrust, rates, saturated) = match estimate {
            Some(_) if self.landed => {
                let idle = self.controller.params().lambda_min;
                (idle, Vector3::zeros(), false)
            }
            Some(state) => {
                let desired = if t - self.desired_t <= DESIRED_TIMEOUT {
                    self.hold = None;
                    self.desired
                } else {
                    // Safe state: hold where the UAV is.
                    self.counts.bad_desired += 1;
                    DesiredTrajectory::hold(*self.hold.get_or_insert(state.position))
                };
                let c = self.controller.step(dt, &state, &desired);
                (c.thrust, c.body_rates, !c.flags.is_empty())
            }
            None => {
                self.counts.blind_ticks += 1;
                self.controller.hover();
                (self.controller.thrust(), Vector3::zeros(), false)
            }
        };
        self.counts.saturated += u64::from(saturated);
        self.estimator.command(t, thrust, &rates);
        let (position, velocity, valid) = match estimate {
            Some(s) => (s.position, s.velocity, 1),
            None => (Vector3::zeros(), Vector3::zeros(), 0),
        };
        FlightTick {
            command: UavCommand { thrust, rates },
            estimate: UavEstimateSample {
                position: arr(&position),
                velocity: arr(&velocity),
                valid,
                saturated: u32::from(saturated),
                thrust,
                rates: arr(&rates),
                bad_inputs: self.counts.bad_frames + self.counts.bad_desired,
                origin_t_ns: self.origin_t_ns,
                ..Default::default()
            },
        }
    }

    fn read_desired(&mut self, t: f64, v: &VpState) {
        if [&v.x, &v.v, &v.a, &v.j].iter().all(|a| all_finite(&a[..])) {
            self.desired = DesiredTrajectory {
                x: v3(&v.x),
                v: v3(&v.v),
                a: v3(&v.a),
                j: v3(&v.j),
            };
            self.desired_t = secs(v.header.t_ns).min(t);
            self.landed = v.landed != 0;
            self.origin_t_ns = v.origin_t_ns;
        } else {
            self.counts.bad_desired += 1;
        }
    }

    /// The counts so far.
    pub fn counts(&self) -> FlightCoreCounts {
        self.counts
    }

    /// Frames the estimator refused.
    pub fn estimator_rejected(&self) -> u64 {
        self.estimator.rejected()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use teleop_sim::scenario::uav::teleop::{TELEOP, load_config};
    use teleop_topics::Header;

    /// `uav_teleop`'s flight stack hovering at the start, a frame each
    /// tick; at tick 20 `bad` is the trajectory read (or nothing). The
    /// commands of every tick and the counts.
    fn fly(bad: Option<VpState>) -> (Vec<UavCommand>, FlightCoreCounts) {
        let cfg = load_config(TELEOP, None).unwrap();
        let start = Vector3::from(cfg.start);
        let mut core = FlightCore::new(cfg.backstepping, cfg.estimator, start, 0.0).unwrap();
        let dt = cfg.loops.backstepping;
        let mut commands = Vec::new();
        for k in 1..=40u64 {
            let t = k as f64 * dt;
            let frame = MocapFrame {
                t,
                position: start,
                attitude: Rotation3::identity(),
            };
            let desired = (k == 20).then_some(bad).flatten();
            let out = core.tick(t, dt, &[frame], MocapEnd::Drained, desired.as_ref());
            commands.push(out.command);
        }
        (commands, core.counts())
    }

    /// A non-finite trajectory is refused and counted, and the UAV flies
    /// on exactly as if none had come (it holds where it is).
    #[test]
    fn a_nan_trajectory_is_refused_and_the_uav_holds() {
        let (none, ok) = fly(None);
        let nan = VpState {
            header: Header { seq: 1, t_ns: 0 },
            x: [f64::NAN, 0.0, -1.0],
            ..Default::default()
        };
        let (refused, counts) = fly(Some(nan));
        // Without any trajectory the ticks past DESIRED_TIMEOUT count as
        // stale (and hold) in both runs; the NaN one adds exactly one.
        assert_eq!(counts.bad_desired, ok.bad_desired + 1, "{counts:?}");
        assert_eq!(refused, none);
        assert!(refused.iter().all(|c| c.thrust.is_finite()));
    }
}
