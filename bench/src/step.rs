//! Part 3: the cost of one step of each control law, in nanoseconds and as
//! a fraction of its loop's period, with the allocations counted.
//!
//! Each law runs `batches × batch` steps on realistic, varying inputs
//! (precomputed, so the timed loop only steps); the clock is read once per
//! batch and the batch time over `batch` is one sample, so the clock's own
//! cost does not count. The percentiles are over batches: p50 is the code's
//! cost, p99 and max show the host's preemptions.

use std::f64::consts::TAU;

use nalgebra::{Rotation3, Vector2, Vector3};
use serde::{Deserialize, Serialize};
use teleop_control::master::{HapticMaster, HapticParams};
use teleop_control::pspm::{Pspm, PspmParams};
use teleop_control::uav::{
    Backstepping, BacksteppingParams, DesiredTrajectory, EstimatorParams, FigureEight,
    MocapEstimator, UavState, figure_eight,
};
use teleop_control::virtual_point::{Obstacle, Obstacles, VirtualPoint, VirtualPointParams};
use teleop_control::wmr::{
    WmrMaster, WmrMasterParams, WmrMeasurement, WmrMode, WmrScaling, WmrSlave, WmrSlaveParams,
};
use teleop_rt::{Clock, MonotonicClock, RtSettings, apply};

use crate::config::StepConfig;
use crate::stats::Percentiles;
use teleop_alloc_count as alloc;

/// Precomputed inputs per law (cycled through).
const INPUTS: usize = 1024;

/// One law's cost.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepResult {
    /// The law.
    pub name: String,
    /// The loop it runs in.
    pub loop_name: String,
    /// That loop's period \[µs\].
    pub period_us: u64,
    /// Cost of one step \[ns\] (batch averages).
    pub cost: Percentiles,
    /// p50 over the period.
    pub fraction_p50: f64,
    /// p99 over the period.
    pub fraction_p99: f64,
    /// Steps timed.
    pub steps: u64,
    /// Allocations during the timed steps (None: the counting allocator is
    /// not installed, nothing is known).
    pub allocations: Option<u64>,
}

/// The whole part.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepReport {
    /// Steps per batch.
    pub batch: u64,
    /// Every law.
    pub laws: Vec<StepResult>,
    /// How the measuring thread was set up.
    pub pinned: Result<usize, String>,
}

fn measure<F: FnMut(usize)>(
    name: &str,
    loop_name: &str,
    period_us: u64,
    cfg: &StepConfig,
    batches: u64,
    mut step: F,
) -> StepResult {
    let clock = MonotonicClock::new();
    let batch = cfg.batch.max(1);
    // Warm up caches and branch predictors (and any lazy state).
    for i in 0..(batch as usize * 4) {
        step(i % INPUTS);
    }
    let mut samples = Vec::with_capacity(batches as usize);
    let counting = alloc::installed();
    let before = alloc::process_allocations();
    let mut i = 0usize;
    for _ in 0..batches {
        let t0 = clock.now();
        for _ in 0..batch {
            step(i % INPUTS);
            i += 1;
        }
        let t1 = clock.now();
        samples.push((t1 - t0) / batch);
    }
    let allocations = alloc::process_allocations() - before;
    let cost = Percentiles::of(&mut samples);
    let period_ns = period_us as f64 * 1e3;
    StepResult {
        name: name.into(),
        loop_name: loop_name.into(),
        period_us,
        fraction_p50: cost.p50 as f64 / period_ns,
        fraction_p99: cost.p99 as f64 / period_ns,
        cost,
        steps: batches * batch,
        allocations: counting.then_some(allocations),
    }
}

/// A hand moving the device tip: `(q, q̇)` at sample `i` of a 2 s cycle,
/// 3 cm amplitude.
fn hand(i: usize, dt: f64) -> (Vector3<f64>, Vector3<f64>) {
    let w = TAU / 2.0;
    let t = i as f64 * dt;
    let q = Vector3::new(
        0.03 * (w * t).sin(),
        0.02 * (2.0 * w * t).sin(),
        0.01 * (w * t).cos(),
    );
    let qd = Vector3::new(
        0.03 * w * (w * t).cos(),
        0.04 * w * (2.0 * w * t).cos(),
        -0.01 * w * (w * t).sin(),
    );
    (q, qd)
}

/// The UAV near a figure-8 point: the measured state lags the trajectory
/// by 5 cm and tilts a little.
fn flight(i: usize, dt: f64) -> (UavState, DesiredTrajectory) {
    let f = FigureEight::default();
    let t = i as f64 * dt;
    let d = figure_eight(&f, t);
    let s = UavState {
        position: d.x + Vector3::new(0.05 * (t).sin(), -0.03, 0.02),
        velocity: d.v * 0.9,
        attitude: Rotation3::from_euler_angles(0.05 * (3.0 * t).sin(), -0.04, 0.1 * t),
    };
    (s, d)
}

fn uav_obstacles() -> VirtualPointParams {
    let mut obstacles = Obstacles::new();
    // The uav_teleop scenario's obstacle, and a second one to the north.
    let _ = obstacles.push(Obstacle {
        center: [0.0, 1.5, -1.0],
        mu: 0.3,
        d: 0.8,
        k: 0.02,
    });
    let _ = obstacles.push(Obstacle {
        center: [1.5, 0.0, -1.0],
        mu: 0.3,
        d: 0.8,
        k: 0.02,
    });
    VirtualPointParams {
        eta: 10.0,
        obstacles,
        ..Default::default()
    }
}

/// A mocap estimator that has seen 1 s of 100 Hz frames (200 ms late) and
/// 50 Hz commands, as in flight.
fn warm_estimator() -> Option<MocapEstimator> {
    let mut est = MocapEstimator::new(EstimatorParams::default()).ok()?;
    let hover = BacksteppingParams::default().hover_thrust();
    for k in 0..100 {
        let t = k as f64 * 0.01;
        if k % 2 == 0 {
            est.command(t, hover, &Vector3::new(0.01, -0.02, 0.0));
        }
        if t >= 0.2 {
            let (s, _) = flight(k, 0.01);
            est.frame(t - 0.2, &s.position, &s.attitude);
        }
    }
    Some(est)
}

/// Runs the part on a thread pinned to `cfg.cpu` (normal scheduler).
pub fn run(cfg: &StepConfig, quick: bool) -> StepReport {
    let batch = cfg.batch;
    let cfg = cfg.clone();
    let handle = std::thread::Builder::new()
        .name("bench-step".into())
        .spawn(move || {
            let settings = RtSettings {
                cpu: Some(cfg.cpu),
                ..RtSettings::unprivileged("bench-step")
            };
            let pinned = match apply(&settings) {
                Ok(r) if r.all_applied() => Ok(cfg.cpu),
                Ok(r) => Err(r
                    .refusals()
                    .map(|x| x.to_string())
                    .collect::<Vec<_>>()
                    .join("; ")),
                Err(e) => Err(e.to_string()),
            };
            StepReport {
                batch: cfg.batch,
                laws: laws(&cfg, cfg.batches.pick(quick)),
                pinned,
            }
        });
    match handle.map(|h| h.join()) {
        Ok(Ok(r)) => r,
        _ => StepReport {
            batch,
            laws: Vec::new(),
            pinned: Err("the measuring thread failed".into()),
        },
    }
}

fn laws(cfg: &StepConfig, batches: u64) -> Vec<StepResult> {
    let mut out = Vec::new();
    let m = |name: &str, lp: &str, us: u64, f: &mut dyn FnMut(usize)| {
        measure(name, lp, us, cfg, batches, f)
    };

    // PSPM on the 3-D master: observe every tick and a reception whose
    // set-position is outside the energy ellipsoid (modulation) every tick.
    let dt = 1e-3;
    let hands: Vec<_> = (0..INPUTS).map(|i| hand(i, dt)).collect();
    let ys: Vec<Vector3<f64>> = (0..INPUTS)
        .map(|i| hands[i].0 + Vector3::new(0.04 * ((i % 7) as f64 - 3.0), 0.03, -0.02))
        .collect();
    if let Ok(mut p) = Pspm::<3>::new(
        Vector3::repeat(40.0),
        Vector3::repeat(2.0),
        Vector3::repeat(20.0),
        PspmParams::default(),
        Vector3::zeros(),
    ) {
        let mut seq = 0u64;
        out.push(m(
            "PSPM observe + receive (3-D)",
            "haptic servo",
            1000,
            &mut |i| {
                seq += 1;
                let (q, qd) = &hands[i];
                p.observe(q, qd);
                let _ = std::hint::black_box(p.receive(seq, q, &ys[i], 0.0));
            },
        ));
    }

    if let Ok(mut master) = HapticMaster::new(HapticParams::default(), Vector3::zeros()) {
        out.push(m(
            "haptic master step (4.36)",
            "haptic servo",
            1000,
            &mut |i| {
                let (q, qd) = &hands[i];
                std::hint::black_box(master.step(dt, q, qd));
            },
        ));
    }

    // WMR: the dynamic heading mode (both PSPMs active on the master, the
    // heading PSPM on the slave).
    let sc = WmrScaling::default();
    let mode = WmrMode::DynamicHeading;
    if let Ok(mut wm) = WmrMaster::new(mode, WmrMasterParams::default(), &sc, Vector2::zeros()) {
        out.push(m(
            "WMR master step (3.6)",
            "WMR master servo",
            1000,
            &mut |i| {
                let (q, qd) = &hands[i];
                std::hint::black_box(wm.step(dt, &q.xy(), &qd.xy()));
            },
        ));
    }
    let meas: Vec<WmrMeasurement> = (0..INPUTS)
        .map(|i| {
            let t = i as f64 * 2e-3;
            WmrMeasurement {
                nu: 0.4 + 0.1 * (TAU * t).sin(),
                omega: 0.3 * (TAU * 0.5 * t).cos(),
                phi: 0.3 * (TAU * 0.5 * t).sin(),
            }
        })
        .collect();
    if let Ok(mut ws) = WmrSlave::new(mode, WmrSlaveParams::default(), &sc, &meas[0]) {
        out.push(m(
            "WMR slave step (3.8)",
            "WMR slave servo",
            2000,
            &mut |i| {
                let delta = Vector2::new(-2.0 * (i % 5) as f64, 0.1);
                std::hint::black_box(ws.step(2e-3, &meas[i], &delta));
            },
        ));
    }

    // UAV slave: the virtual point toward an obstacle, the backstepping law
    // and the estimator's 200 ms forward prediction.
    let vp_params = uav_obstacles();
    let qk: Vec<Vector3<f64>> = (0..INPUTS)
        .map(|i| Vector3::new(0.0, 0.03 + 0.005 * ((i % 11) as f64 / 10.0), 0.0))
        .collect();
    if let Ok(mut vp) = VirtualPoint::new(vp_params, Vector3::new(0.0, -1.0, -1.0)) {
        out.push(m(
            "virtual point step (4.25)",
            "virtual environment",
            10_000,
            &mut |i| {
                std::hint::black_box(vp.step(0.01, &qk[i]));
            },
        ));
    }
    let flights: Vec<_> = (0..INPUTS).map(|i| flight(i, 0.02)).collect();
    let bs_params = BacksteppingParams::default();
    if let Ok(mut bs) = Backstepping::new(bs_params, bs_params.hover_thrust()) {
        out.push(m(
            "backstepping step (4.15)",
            "backstepping",
            20_000,
            &mut |i| {
                let (s, d) = &flights[i];
                std::hint::black_box(bs.step(0.02, s, d));
            },
        ));
    }
    if let Some(est) = warm_estimator() {
        let last = est.last_capture().unwrap_or(0.0);
        out.push(m(
            "mocap estimator predict (200 ms)",
            "backstepping",
            20_000,
            &mut |i| {
                let now = last + 0.2 + (i % 10) as f64 * 1e-3;
                std::hint::black_box(est.estimate(now));
            },
        ));
    }

    // A whole UAV slave tick at 100 Hz: a mocap frame, the virtual point,
    // the estimate, the backstepping law, the command into the estimator's
    // history and the feedback (4.35) for the master.
    if let (Ok(mut vp), Ok(mut bs), Some(mut est)) = (
        VirtualPoint::new(vp_params, Vector3::new(0.0, -1.0, -1.0)),
        Backstepping::new(bs_params, bs_params.hover_thrust()),
        warm_estimator(),
    ) {
        let mut t = est.last_capture().unwrap_or(0.0) + 0.2;
        out.push(m(
            "UAV slave tick (VP + estimate + backstepping + feedback)",
            "virtual environment",
            10_000,
            &mut |i| {
                t += 0.01;
                let (s, _) = &flights[i];
                est.frame(t - 0.2, &s.position, &s.attitude);
                let out = vp.step(0.01, &qk[i]);
                let desired = out.trajectory();
                let state = est.estimate(t).unwrap_or(*s);
                let cmd = bs.step(0.02, &state, &desired);
                est.command(t, cmd.thrust, &cmd.body_rates);
                std::hint::black_box(vp.feedback(&state.velocity));
            },
        ));
    }
    out
}
