//! The slave's flight stack (50 Hz, §5.2): every new motion-capture frame
//! into the latency-compensating estimator, the newest desired trajectory
//! from the virtual-environment loop, the backstepping law (4.15), and the
//! command out through the UAV driver.
//!
//! The tick's logic is [`Flight`] (`teleop_roles`, run by the simulator
//! too); this loop does the I/O around it, converting the frames and
//! samples to the core's inputs and its outputs to the command and a
//! sample,
//! and publishes the tick's inputs on `flight/inputs` so a recording can
//! replay it (`teleop replay`).

use teleop_control::uav::DesiredTrajectory;
use teleop_drivers::traits::{MotionCapture, Uav};
use teleop_drivers::{Error as _, ErrorKind};
use teleop_roles::Nanos;
use teleop_roles::received::Received;
use teleop_roles::uav::flight::{Desired, FlightEstimate, MAX_FRAMES, MocapEnd, MocapFrame};
use teleop_roles::uav::{Flight, FlightInputs as CoreInputs};
use teleop_topics::{
    FLIGHT_MAX_FRAMES, FlightInputs, Publisher, Subscriber, UavEstimateSample, VpState, mocap_end,
};

use super::core_frames::CoreFrames;
use super::{arr, v3};

const _: () = assert!(FLIGHT_MAX_FRAMES == MAX_FRAMES);

/// A motion-capture frame of the vehicle (capture time `t` in seconds of
/// the loop's clock) as the core reads it.
pub fn mocap_frame(
    t: f64,
    position: nalgebra::Vector3<f64>,
    attitude: nalgebra::Rotation3<f64>,
) -> MocapFrame {
    MocapFrame {
        t: Nanos::from_secs(t),
        position,
        attitude,
    }
}

/// A `vp/state` sample as the core reads it.
pub fn desired(v: &VpState) -> Desired {
    Desired {
        t: Nanos(v.header.t_ns),
        trajectory: DesiredTrajectory {
            x: v3(&v.x),
            v: v3(&v.v),
            a: v3(&v.a),
            j: v3(&v.j),
        },
        landed: v.landed != 0,
        placed: v.placed != 0,
        origin_t: Nanos(v.origin_t_ns),
    }
}

/// The core's estimate as the `uav/estimate` sample (header left to the
/// publisher).
pub fn uav_estimate_sample(e: &FlightEstimate) -> UavEstimateSample {
    UavEstimateSample {
        position: arr(&e.position),
        velocity: arr(&e.velocity),
        valid: u32::from(e.valid),
        saturated: u32::from(e.saturated),
        thrust: e.command.thrust,
        rates: arr(&e.command.body_rates),
        bad_inputs: e.bad_inputs,
        origin_t_ns: e.origin_t.0,
        ..Default::default()
    }
}

/// How the reads ended, as `flight/inputs` records it.
pub fn mocap_end_code(end: MocapEnd) -> u32 {
    match end {
        MocapEnd::Drained => mocap_end::NONE,
        MocapEnd::Timeout => mocap_end::TIMEOUT,
        MocapEnd::Refused => mocap_end::REFUSED,
    }
}

/// What the flight loop counted: its core's counts and the writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FlightCounts {
    /// The core's counts (frames, refusals, blind and lost ticks).
    pub core: teleop_roles::uav::flight::FlightCounts,
    /// Commands the vehicle's driver refused.
    pub write_errors: u64,
}

/// The topics of a [`FlightLoop`].
pub struct FlightPorts {
    /// The desired trajectory (`vp/state`).
    pub vp_in: Subscriber<VpState>,
    /// The estimate and command of each tick (`uav/estimate`).
    pub estimate_out: Publisher<UavEstimateSample>,
    /// The inputs of each tick (`flight/inputs`, for viewing).
    pub inputs_out: Publisher<FlightInputs>,
    /// Each tick's core inputs and outputs (`core/flight`).
    pub frames: CoreFrames<Flight>,
}

/// The flight loop over a vehicle `U` and a motion-capture system `M`.
pub struct FlightLoop<U: Uav, M: MotionCapture> {
    uav: U,
    mocap: M,
    body: &'static str,
    core: Flight,
    ports: FlightPorts,
    t0: f64,
    write_errors: u64,
}

impl<U: Uav, M: MotionCapture> FlightLoop<U, M> {
    /// The loop around `core` (built by
    /// [`FlightRig::core`](teleop_sim::scenario::uav::rig::FlightRig::core),
    /// as the simulator's and replay's, started at `t0`) flying `uav` after
    /// the desired trajectory of `ports`, with `mocap`'s body `body` as the
    /// vehicle, holding it where it is until the first trajectory of a
    /// placed virtual point arrives.
    pub fn new(
        core: Flight,
        uav: U,
        mocap: M,
        body: &'static str,
        ports: FlightPorts,
        t0: f64,
    ) -> Self {
        Self {
            core,
            uav,
            mocap,
            body,
            ports,
            t0,
            write_errors: 0,
        }
    }

    /// One tick at `t` (seconds of `CLOCK_MONOTONIC`) after `dt` seconds.
    pub fn tick(&mut self, t: f64, dt: f64) {
        let mut inputs = FlightInputs {
            t,
            dt,
            t0: self.t0,
            ..Default::default()
        };
        let now = Nanos::from_secs(t);
        let (frames, end) = self.frames(t, dt, &mut inputs);
        let desired_in = self.ports.vp_in.latest().ok().flatten();
        let desired = desired_in.as_ref();
        if let Some(v) = desired {
            inputs.desired_read = 1;
            inputs.desired_t_ns = v.header.t_ns;
            inputs.desired_origin_t_ns = v.origin_t_ns;
            inputs.desired = [v.x, v.v, v.a, v.j];
            inputs.desired_landed = v.landed;
            inputs.desired_placed = v.placed;
        }
        let _ = self.ports.inputs_out.publish(now.0, inputs);
        let core_in = CoreInputs {
            dt: Nanos::from_secs(dt),
            frames,
            end,
            desired: desired.map(self::desired),
        };
        let out = self.core.tick(now, &core_in);
        self.ports.frames.publish(now, &core_in, &out);
        // Nothing written when the vehicle is lost: its failsafe flies.
        if let Some(c) = &out.command
            && self.uav.write(t, dt, c).is_err()
        {
            self.write_errors += 1;
        }
        let _ = self
            .ports
            .estimate_out
            .publish(now.0, uav_estimate_sample(&out.estimate));
    }

    /// The unread frames of the vehicle, oldest first, into the slots
    /// (more than the slots wait for the next tick), and how reading
    /// ended. A driver error ends the reads, so a driver that keeps
    /// failing cannot hold the loop here.
    fn frames(
        &mut self,
        t: f64,
        dt: f64,
        inputs: &mut FlightInputs,
    ) -> (Received<MocapFrame, MAX_FRAMES>, MocapEnd) {
        let mut frames = Received::new();
        let mut n = 0;
        let end = loop {
            if n == FLIGHT_MAX_FRAMES {
                break MocapEnd::Drained;
            }
            match self.mocap.read(t, dt) {
                Ok(Some(info)) => {
                    if let Some(b) = self.mocap.body(self.body) {
                        frames.push(mocap_frame(info.t, b.position, b.attitude));
                        inputs.frame_t[n] = info.t;
                        inputs.frame_position[n] = arr(&b.position);
                        inputs.frame_attitude[n].copy_from_slice(b.attitude.matrix().as_slice());
                        n += 1;
                    }
                }
                Ok(None) => break MocapEnd::Drained,
                Err(err) if matches!(err.kind(), ErrorKind::Timeout | ErrorKind::Disconnected) => {
                    break MocapEnd::Timeout;
                }
                Err(_) => break MocapEnd::Refused,
            }
        };
        inputs.n_frames = n as u32;
        inputs.mocap_end = mocap_end_code(end);
        (frames, end)
    }

    /// Motors to a safe state at the end of a run or on a stop: the
    /// vehicle's driver deactivated (see its documentation for what that
    /// commands).
    pub fn safe_stop(&mut self) {
        let _ = self.uav.deactivate();
        let _ = self.mocap.deactivate();
    }

    /// The counts so far.
    pub fn counts(&self) -> FlightCounts {
        FlightCounts {
            core: self.core.counts(),
            write_errors: self.write_errors,
        }
    }

    /// Frames the estimator refused.
    pub fn estimator_rejected(&self) -> u64 {
        self.core.estimator_rejected()
    }
}
