//! The slave's flight stack (§4.2, §5.2, 50 Hz): one tick is the new
//! motion-capture frames into the latency-compensating estimator, the
//! newest desired trajectory of the virtual environment, the backstepping
//! law (4.15)-(4.17), and the command back into the estimator's
//! prediction.

use nalgebra::{Rotation3, Vector3};
use teleop_control::uav::{
    Backstepping, BacksteppingParams, DesiredTrajectory, EstimatorParams, MocapEstimator,
    UavCommand,
};

use super::virtual_environment::{UavEstimate, VeState};
use crate::received::Received;
use crate::time::Nanos;

/// A desired trajectory older than this is not followed: the UAV holds
/// where it is (the slave's safe state) (0.5 s).
pub const DESIRED_TIMEOUT: Nanos = Nanos(500_000_000);

/// No motion-capture frame for this long after the last one and the
/// vehicle is lost: the estimate is dropped (the virtual point stops), the
/// estimator starts over from the next frame as at start-up, and no
/// command is sent, so the vehicle's own failsafe flies it (levels and
/// lands) (0.5 s: 50 frames at 100 Hz, the other roles' timeouts).
pub const FRAME_TIMEOUT: Nanos = Nanos(500_000_000);

/// The motion-capture frames one tick takes at most (more wait a tick).
pub const MAX_FRAMES: usize = 8;

/// One motion-capture frame of the vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MocapFrame {
    /// Capture time.
    pub t: Nanos,
    /// Position (NED) \[m\].
    pub position: Vector3<f64>,
    /// Attitude (body to NED).
    pub attitude: Rotation3<f64>,
}

impl Default for MocapFrame {
    fn default() -> Self {
        Self {
            t: Nanos::ZERO,
            position: Vector3::zeros(),
            attitude: Rotation3::identity(),
        }
    }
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

/// The desired trajectory (4.28) as the flight role reads it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Desired {
    /// When the virtual environment computed it.
    pub t: Nanos,
    /// `x_d` and its derivatives.
    pub trajectory: DesiredTrajectory,
    /// The landed trajectory: motors idle.
    pub landed: bool,
    /// Of a virtual point placed at the vehicle (else not followed).
    pub placed: bool,
    /// The device-reading time of the `q(k)` behind it.
    pub origin_t: Nanos,
}

impl VeState {
    /// This state as the flight role reads it, computed at `t`.
    pub fn desired_at(&self, t: Nanos) -> Desired {
        Desired {
            t,
            trajectory: self.desired,
            landed: self.landed,
            placed: self.placed,
            origin_t: self.origin_t,
        }
    }
}

/// The inputs of one flight tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FlightInputs {
    /// Time since the last tick (the law's step).
    pub dt: Nanos,
    /// The new motion-capture frames, oldest first.
    pub frames: Received<MocapFrame, MAX_FRAMES>,
    /// How reading them ended.
    pub end: MocapEnd,
    /// The desired trajectory read this tick (`None`: nothing new, the
    /// last is kept).
    pub desired: Option<Desired>,
}

/// The estimate and command of a flight tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FlightEstimate {
    /// Position (NED) \[m\] (zero if not `valid`).
    pub position: Vector3<f64>,
    /// Velocity \[m/s\] (zero if not `valid`).
    pub velocity: Vector3<f64>,
    /// The estimator has a frame.
    pub valid: bool,
    /// The command carried a saturation flag.
    pub saturated: bool,
    /// The command (zero if none was sent).
    pub command: UavCommand,
    /// Bad frames and bad desired trajectories so far.
    pub bad_inputs: u64,
    /// The device-reading time of the `q(k)` behind the trajectory.
    pub origin_t: Nanos,
}

impl FlightEstimate {
    /// This estimate as the virtual environment reads it, made at `t`.
    pub fn at(&self, t: Nanos) -> UavEstimate {
        UavEstimate {
            t,
            position: self.position,
            velocity: self.velocity,
            valid: self.valid,
        }
    }
}

/// What one flight tick produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightOutputs {
    /// The command to write to the vehicle (`None`: write nothing, the
    /// vehicle is lost and its own failsafe takes over).
    pub command: Option<UavCommand>,
    /// The estimate to publish.
    pub estimate: FlightEstimate,
}

/// What the flight role counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FlightCounts {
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

/// The estimator and the backstepping law (4.15), stepped by
/// [`tick`](Self::tick).
pub struct Flight {
    estimator: MocapEstimator,
    /// The estimator as built, for a start over after a loss.
    pristine: MocapEstimator,
    /// Frames refused by estimators dropped after a loss.
    rejected_before: u64,
    /// Tick time of the newest frame (`None`: none since the start or the
    /// last loss).
    last_frame_t: Option<Nanos>,
    /// The vehicle was lost (frames stopped) and no frame came since.
    lost: bool,
    controller: Backstepping,
    desired: DesiredTrajectory,
    desired_t: Nanos,
    landed: bool,
    placed: bool,
    hold: Option<Vector3<f64>>,
    origin_t: Nanos,
    counts: FlightCounts,
}

impl Flight {
    /// The flight role started at `t0`: it holds the vehicle where its
    /// first estimate puts it until a trajectory of a placed virtual point
    /// arrives.
    pub fn new(
        backstepping: BacksteppingParams,
        estimator: EstimatorParams,
        t0: Nanos,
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
            origin_t: Nanos::ZERO,
            counts: FlightCounts::default(),
        })
    }

    /// One tick at `now`. A non-finite trajectory is refused and one older
    /// than [`DESIRED_TIMEOUT`], or of a virtual point not placed at the
    /// vehicle, is not followed: the UAV holds where it is. No frame for
    /// [`FRAME_TIMEOUT`]: no command (see there). Allocation-free.
    pub fn tick(&mut self, now: Nanos, inputs: &FlightInputs) -> FlightOutputs {
        let t = now.secs();
        for f in inputs.frames.as_slice() {
            self.estimator.frame(f.t.secs(), &f.position, &f.attitude);
            self.counts.frames += 1;
            self.last_frame_t = Some(now);
            self.lost = false;
        }
        if self
            .last_frame_t
            .is_some_and(|tf| now.since(tf) > FRAME_TIMEOUT)
        {
            // Lost: start over from the next frame (no velocity spike from
            // the jump to wherever the vehicle is then).
            self.rejected_before += self.estimator.rejected();
            self.estimator = self.pristine;
            self.last_frame_t = None;
            self.lost = true;
        }
        match inputs.end {
            // No frame yet: the system's latency has not elapsed since
            // start-up (blind ticks hold hover, counted there).
            MocapEnd::Timeout if self.counts.frames == 0 => {}
            MocapEnd::Timeout | MocapEnd::Refused => self.counts.bad_frames += 1,
            MocapEnd::Drained => {}
        }
        if let Some(d) = &inputs.desired {
            self.read_desired(now, d);
        }
        let estimate = self.estimator.estimate(t);
        let command = match estimate {
            Some(_) if self.landed => Some(UavCommand {
                thrust: self.controller.params().lambda_min,
                ..UavCommand::default()
            }),
            Some(state) => {
                let fresh = now.since(self.desired_t) <= DESIRED_TIMEOUT;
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
                Some(self.controller.step(inputs.dt.secs(), &state, &desired))
            }
            None if self.lost => {
                self.counts.lost_ticks += 1;
                None
            }
            None => {
                self.counts.blind_ticks += 1;
                self.controller.hover();
                Some(UavCommand {
                    thrust: self.controller.thrust(),
                    ..UavCommand::default()
                })
            }
        };
        let c = command.unwrap_or_default();
        let saturated = !c.flags.is_empty();
        self.counts.saturated += u64::from(saturated);
        if command.is_some() {
            self.estimator.command(t, c.thrust, &c.body_rates);
        }
        let (position, velocity, valid) = match estimate {
            Some(s) => (s.position, s.velocity, true),
            None => (Vector3::zeros(), Vector3::zeros(), false),
        };
        FlightOutputs {
            command,
            estimate: FlightEstimate {
                position,
                velocity,
                valid,
                saturated,
                command: c,
                bad_inputs: self.counts.bad_frames + self.counts.bad_desired,
                origin_t: self.origin_t,
            },
        }
    }

    fn read_desired(&mut self, now: Nanos, d: &Desired) {
        let tr = &d.trajectory;
        if [&tr.x, &tr.v, &tr.a, &tr.j]
            .iter()
            .all(|a| a.iter().all(|v| v.is_finite()))
        {
            self.desired = *tr;
            self.desired_t = d.t.min(now);
            self.landed = d.landed;
            self.placed = d.placed;
            self.origin_t = d.origin_t;
        } else {
            self.counts.bad_desired += 1;
        }
    }

    /// The counts so far.
    pub fn counts(&self) -> FlightCounts {
        self.counts
    }

    /// Frames the estimator refused (over every start over).
    pub fn estimator_rejected(&self) -> u64 {
        self.rejected_before + self.estimator.rejected()
    }
}
