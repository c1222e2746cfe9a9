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

/// No motion-capture frame for this long after the last one and the
/// vehicle is lost: the estimate is dropped (the virtual point stops), the
/// estimator starts over from the next frame as at start-up, and no
/// command is sent, so the vehicle's own failsafe flies it (levels and
/// lands) \[s\] (0.5 s: 50 frames at 100 Hz, the other loops' timeouts).
pub const FRAME_TIMEOUT: f64 = 0.5;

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
    /// Ticks without a command because the motion capture was lost
    /// (silent for [`FRAME_TIMEOUT`] after a frame): the vehicle's own
    /// failsafe flew.
    pub lost_ticks: u64,
    /// Commands that carried a saturation flag.
    pub saturated: u64,
}

/// What one tick produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightTick {
    /// The command to write to the vehicle (`None`: write nothing, the
    /// vehicle is lost and its own failsafe takes over).
    pub command: Option<UavCommand>,
    /// The estimate to publish (header left to the publisher).
    pub estimate: UavEstimateSample,
}

/// The estimator and the backstepping law, stepped by [`tick`](Self::tick).
pub struct FlightCore {
    estimator: MocapEstimator,
    /// The estimator as built, for a start over after a loss.
    pristine: MocapEstimator,
    /// Frames refused by estimators dropped after a loss.
    rejected_before: u64,
    /// Tick time of the newest frame (`None`: none since the start or the
    /// last loss).
    last_frame_t: Option<f64>,
    /// The vehicle was lost (frames stopped) and no frame came since.
    lost: bool,
    controller: Backstepping,
    desired: DesiredTrajectory,
    desired_t: f64,
    landed: bool,
    placed: bool,
    hold: Option<Vector3<f64>>,
    origin_t_ns: u64,
    counts: FlightCoreCounts,
}

impl FlightCore {
    /// The core started at `t0` (seconds): it holds the vehicle where its
    /// first estimate puts it until a trajectory of a placed virtual point
    /// arrives.
    pub fn new(
        backstepping: BacksteppingParams,
        estimator: EstimatorParams,
        t0: f64,
    ) -> Result<Self, teleop_control::ParamError> {
        let estimator = MocapEstimator::new(estimator)?;
        Ok(Self {
            estimator,
            pristine: estimator,
            rejected_before: 0,
            last_frame_t: None,
            lost: false,
            controller: Backstepping::new(backstepping, backstepping.hover_thrust())?,
            desired: DesiredTrajectory::hold(Vector3::zeros()),
            desired_t: t0,
            landed: false,
            placed: false,
            hold: None,
            origin_t_ns: 0,
            counts: FlightCoreCounts::default(),
        })
    }

    /// One tick at `t` after `dt` seconds: `frames` (oldest first) into
    /// the estimator, `end` how reading them ended, `desired` the
    /// `vp/state` sample read this tick (`None`: nothing new, the last is
    /// kept). A non-finite trajectory is refused and one older than
    /// [`DESIRED_TIMEOUT`], or of a virtual point not placed at the
    /// vehicle, is not followed: the UAV holds where it is. No frame for
    /// [`FRAME_TIMEOUT`]: no command (see there). Allocation-free.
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
            self.last_frame_t = Some(t);
            self.lost = false;
        }
        if self.last_frame_t.is_some_and(|tf| t - tf > FRAME_TIMEOUT) {
            // Lost: start over from the next frame (no velocity spike from
            // the jump to wherever the vehicle is then).
            self.rejected_before += self.estimator.rejected();
            self.estimator = self.pristine;
            self.last_frame_t = None;
            self.lost = true;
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
        let command = match estimate {
            Some(_) if self.landed => {
                let idle = self.controller.params().lambda_min;
                Some((idle, Vector3::zeros(), false))
            }
            Some(state) => {
                let fresh = t - self.desired_t <= DESIRED_TIMEOUT;
                if !fresh {
                    self.counts.bad_desired += 1;
                }
                let desired = if fresh && self.placed {
                    self.hold = None;
                    self.desired
                } else {
                    // Safe state: hold where the UAV is.
                    DesiredTrajectory::hold(*self.hold.get_or_insert(state.position))
                };
                let c = self.controller.step(dt, &state, &desired);
                Some((c.thrust, c.body_rates, !c.flags.is_empty()))
            }
            None if self.lost => {
                self.counts.lost_ticks += 1;
                None
            }
            None => {
                self.counts.blind_ticks += 1;
                self.controller.hover();
                Some((self.controller.thrust(), Vector3::zeros(), false))
            }
        };
        let (thrust, rates, saturated) = command.unwrap_or((0.0, Vector3::zeros(), false));
        self.counts.saturated += u64::from(saturated);
        if command.is_some() {
            self.estimator.command(t, thrust, &rates);
        }
        let (position, velocity, valid) = match estimate {
            Some(s) => (s.position, s.velocity, 1),
            None => (Vector3::zeros(), Vector3::zeros(), 0),
        };
        FlightTick {
            command: command.map(|_| UavCommand { thrust, rates }),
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
            self.placed = v.placed != 0;
            self.origin_t_ns = v.origin_t_ns;
        } else {
            self.counts.bad_desired += 1;
        }
    }

    /// The counts so far.
    pub fn counts(&self) -> FlightCoreCounts {
        self.counts
    }

    /// Frames the estimator refused (over every start over).
    pub fn estimator_rejected(&self) -> u64 {
        self.rejected_before + self.estimator.rejected()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::loops::nanos;
    use teleop_sim::scenario::uav::teleop::{TELEOP, load_config};
    use teleop_topics::Header;

    /// `uav_teleop`'s flight stack, the vehicle at the start seen by a
    /// frame each tick up to tick `frames_until` (then at `start + jump`
    /// from tick `jump_from`); at tick 20 `desired` is the trajectory read
    /// (or nothing). The ticks' outputs and the counts.
    fn fly_with(
        desired: Option<VpState>,
        frames_until: u64,
        jump_from: u64,
        jump: Vector3<f64>,
    ) -> (Vec<FlightTick>, FlightCoreCounts) {
        let cfg = load_config(TELEOP, None).unwrap();
        let start = Vector3::from(cfg.start);
        let mut core = FlightCore::new(cfg.backstepping, cfg.estimator, 0.0).unwrap();
        let dt = cfg.loops.backstepping;
        let mut ticks = Vec::new();
        for k in 1..=80u64 {
            let t = k as f64 * dt;
            let position = if k >= jump_from { start + jump } else { start };
            let frame = MocapFrame {
                t,
                position,
                attitude: Rotation3::identity(),
            };
            let seen = k <= frames_until || k >= jump_from;
            let frames = if seen { &[frame][..] } else { &[][..] };
            let d = (k == 20).then_some(desired).flatten();
            ticks.push(core.tick(t, dt, frames, MocapEnd::Drained, d.as_ref()));
        }
        (ticks, core.counts())
    }

    fn fly(desired: Option<VpState>) -> (Vec<Option<UavCommand>>, FlightCoreCounts) {
        let (ticks, counts) = fly_with(desired, u64::MAX, u64::MAX, Vector3::zeros());
        (ticks.iter().map(|t| t.command).collect(), counts)
    }

    /// A non-finite trajectory is refused and counted, and the UAV flies
    /// on exactly as if none had come (it holds where it is).
    #[test]
    fn a_nan_trajectory_is_refused_and_the_uav_holds() {
        let (none, ok) = fly(None);
        let nan = VpState {
            header: Header { seq: 1, t_ns: 0 },
            x: [f64::NAN, 0.0, -1.0],
            placed: 1,
            ..Default::default()
        };
        let (refused, counts) = fly(Some(nan));
        // Without any trajectory the ticks past DESIRED_TIMEOUT count as
        // stale (and hold) in both runs; the NaN one adds exactly one.
        assert_eq!(counts.bad_desired, ok.bad_desired + 1, "{counts:?}");
        assert_eq!(refused, none);
        assert!(
            refused
                .iter()
                .all(|c| c.is_some_and(|c| c.thrust.is_finite()))
        );
    }

    /// A trajectory 5 m away from a virtual point that is not placed (a
    /// slave just started, before its first estimate) is not followed: the
    /// commands are those of no trajectory at all; placed, the same
    /// trajectory moves the vehicle (the check fails on a flight loop that
    /// ignores `placed`).
    #[test]
    fn the_trajectory_of_an_unplaced_virtual_point_is_not_followed() {
        let (none, _) = fly(None);
        let away = |placed| VpState {
            header: Header {
                seq: 1,
                t_ns: nanos(20.0 * 0.02),
            },
            x: [0.0, 4.0, -1.0],
            placed,
            ..Default::default()
        };
        let (unplaced, _) = fly(Some(away(0)));
        assert_eq!(unplaced, none);
        let (placed, _) = fly(Some(away(1)));
        assert_ne!(placed, none);
    }

    /// Frames stop at tick 10: after FRAME_TIMEOUT the estimate is dropped
    /// and no command is written (the vehicle's own failsafe flies); frames
    /// come back at tick 50 from 2 m further east (a new vehicle): the
    /// estimator starts over there, at rest, without the velocity an α-β
    /// update across the jump gives (shown on an estimator that does not
    /// start over).
    #[test]
    fn a_silent_motion_capture_stops_the_commands_and_the_estimator_starts_over() {
        let jump = Vector3::new(0.0, 2.0, 0.0);
        let (ticks, counts) = fly_with(None, 10, 50, jump);
        // The last frame at tick 10 (0.2 s), lost 0.5 s later: tick 35
        // or 36 depending on round-off; those two are not asserted.
        let lost_at = 10 + (FRAME_TIMEOUT / 0.02).round() as usize;
        for (k, t) in ticks.iter().enumerate().map(|(i, t)| (i + 1, t)) {
            if k == lost_at || k == lost_at + 1 {
                continue;
            }
            let silent = k > lost_at && k < 50;
            assert_eq!(t.command.is_none(), silent, "tick {k}: {:?}", t.command);
            assert_eq!(t.estimate.valid == 0, silent, "tick {k}");
        }
        assert!(counts.lost_ticks >= 10, "{counts:?}");
        let after = ticks[49].estimate;
        assert!(
            (v3(&after.position) - Vector3::from(load_config(TELEOP, None).unwrap().start) - jump)
                .norm()
                < 1e-9,
            "{after:?}"
        );
        assert!(v3(&after.velocity).norm() < 1e-9, "{after:?}");
        let cfg = load_config(TELEOP, None).unwrap();
        let mut kept = MocapEstimator::new(cfg.estimator).unwrap();
        let start = Vector3::from(cfg.start);
        kept.frame(0.2, &start, &Rotation3::identity());
        kept.frame(1.0, &(start + jump), &Rotation3::identity());
        let spike = kept.estimate(1.0).unwrap().velocity.norm();
        assert!(
            spike > 0.05,
            "an estimator kept across the jump: {spike} m/s"
        );
    }
}
