//! Fig. 5.17: autonomous figure-8 tracking by backstepping, and its robust
//! variant (mass error plus wind, §4.2.2).

use serde::Deserialize;
use teleop_control::uav::{FigureEight, figure_eight};
use teleop_roles::Nanos;
use teleop_roles::uav::flight::Desired;

use super::rig::{FlightConfig, FlightRig};
use crate::figure::Panel;
use crate::scenario::common::{RunConfig, Variant, max_after, rms_after, schedule};
use crate::scenario::{FigureSpec, Outcome, Progress, ScenarioError, config};
use crate::summary::Summary;
use crate::tape::{Deck, Tape};
use crate::trace::Trace;

/// `[loops]` periods [s].
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
struct Loops {
    plant: f64,
    backstepping: f64,
}

/// `[checks]`: the stated bounds.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
struct Checks {
    /// Time after which the transient is over [s].
    settle_time: f64,
    /// Bound on ‖x − x_d‖ after `settle_time` [m].
    max_error_after_settle: f64,
    /// Bound on ‖x − x_d‖ at the very end, as a fraction of the error at
    /// `settle_time / 4` (exponential decay from the start offset); `0`
    /// disables the check.
    decay_ratio: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct Config {
    run: RunConfig,
    loops: Loops,
    trajectory: FigureEight,
    quadrotor: crate::plant::QuadrotorParams,
    wind: crate::plant::WindParams,
    mocap: crate::sensor::MocapParams,
    estimator: teleop_control::uav::EstimatorParams,
    backstepping: teleop_control::uav::BacksteppingParams,
    checks: Checks,
}

impl Config {
    /// The flight-stack sections as one [`FlightConfig`].
    fn flight(&self) -> FlightConfig {
        FlightConfig {
            quadrotor: self.quadrotor,
            wind: self.wind,
            mocap: self.mocap,
            estimator: self.estimator,
            backstepping: self.backstepping,
        }
    }
}

/// Default configuration of `uav_figure_eight`.
pub const FIGURE_EIGHT: &str = include_str!("../../../../scenarios/uav_figure_eight.toml");
/// Default configuration of `uav_robust`.
pub const ROBUST: &str = include_str!("../../../../scenarios/uav_robust.toml");

pub(super) const UAV_FIGURE_EIGHT: Variant = Variant {
    name: "uav_figure_eight",
    description: "Fig. 5.17: autonomous figure-8, hover start",
    default: FIGURE_EIGHT,
};

pub(super) const UAV_ROBUST: Variant = Variant {
    name: "uav_robust",
    description: "Figure-8 with 5 % mass error and wind (§4.2.2)",
    default: ROBUST,
};

/// Run `uav_figure_eight` (its inputs recorded in [`Outcome::tape`]).
pub fn run_figure_eight(
    o: Option<&str>,
    seed: u64,
    p: Progress<'_>,
) -> Result<Outcome, ScenarioError> {
    run(&UAV_FIGURE_EIGHT, o, seed, p, None)
}

/// Run `uav_robust` (its inputs recorded in [`Outcome::tape`]).
pub fn run_robust(o: Option<&str>, seed: u64, p: Progress<'_>) -> Result<Outcome, ScenarioError> {
    run(&UAV_ROBUST, o, seed, p, None)
}

/// The lockstep run: the exogenous inputs (motion capture, wind) from the
/// seeded models, recorded, or from `tape`.
pub(super) fn run(
    v: &Variant,
    overrides: Option<&str>,
    seed: u64,
    progress: Progress<'_>,
    tape: Option<&Tape>,
) -> Result<Outcome, ScenarioError> {
    let (name, description) = (v.name, v.description);
    let cfg: Config = config::load(v.default, overrides)?;
    cfg.run.validate()?;
    let reference = cfg.trajectory;
    let (mut ls, [plant_id, bs_id]) = schedule([
        ("plant", cfg.loops.plant),
        ("backstepping", cfg.loops.backstepping),
    ])?;
    // The thesis: "starts from hovering state and tries to follow the
    // trajectory after 0 sec": hover at x_d(0).
    let start = figure_eight(&reference, 0.0).x;
    let mut rig = FlightRig::new(&cfg.flight(), start, seed)?;
    let mut deck = tape.map_or_else(|| Deck::record(cfg.loops.plant), Deck::play);
    let mut trace = Trace::new(&[
        ("t", "s"),
        ("x1", "m"),
        ("x2", "m"),
        ("x3", "m"),
        ("xd1", "m"),
        ("xd2", "m"),
        ("xd3", "m"),
        ("altitude", "m"),
        ("altitude_d", "m"),
        ("error", "m"),
        ("thrust", "N"),
        ("w1", "rad/s"),
        ("w2", "rad/s"),
        ("w3", "rad/s"),
        ("wind1", "N"),
        ("wind2", "N"),
    ]);
    let dt_plant = cfg.loops.plant;
    let bs_period = Nanos::from_secs(cfg.loops.backstepping);
    let record_every = (cfg.run.record_period / dt_plant).round().max(1.0) as u64;
    let steps = (cfg.run.duration / dt_plant).round() as u64;
    for i in 0..steps {
        deck.step(i)?;
        let (t_ns, due) = ls.tick();
        let now = Nanos(t_ns);
        let t = now.secs();
        rig.sense(t, &mut deck);
        if due.is_due(bs_id) {
            // The reference, fresh at every tick, of a placed virtual
            // point (the flight role follows it).
            let desired = Desired {
                t: now,
                trajectory: figure_eight(&reference, t),
                landed: false,
                placed: true,
                origin_t: now,
            };
            rig.control(now, bs_period, Some(desired));
        }
        if i % record_every == 0 {
            let s = rig.quad.state();
            let d = figure_eight(&reference, t).x;
            let w = rig.disturbance();
            let c = rig.command;
            trace.push(&[
                t,
                s.position.x,
                s.position.y,
                s.position.z,
                d.x,
                d.y,
                d.z,
                -s.position.z,
                -d.z,
                (s.position - d).norm(),
                c.thrust,
                c.body_rates.x,
                c.body_rates.y,
                c.body_rates.z,
                w.x,
                w.y,
            ]);
            progress(i as f64 / steps as f64);
        }
        if due.is_due(plant_id) {
            rig.advance(dt_plant, &mut deck)?;
        }
    }
    progress(1.0);
    let t = trace.column("t").unwrap_or_default();
    let err = trace.column("error").unwrap_or_default();
    let mut summary = Summary {
        scenario: name.into(),
        description: description.into(),
        seed,
        duration: cfg.run.duration,
        ..Default::default()
    };
    let settle = cfg.checks.settle_time;
    summary.at_most(
        "tracking_error_after_settle_m",
        "Th. 4.1 (exponential) / §4.2.2 (ultimately bounded) [bound: 2-3x the value \
         measured at seed 1, see the scenario TOML]",
        max_after(&t, &err, settle),
        cfg.checks.max_error_after_settle,
    );
    if cfg.checks.decay_ratio > 0.0 {
        let early = max_after(&t, &err, settle / 4.0);
        let late = max_after(&t, &err, cfg.run.duration - 2.0);
        summary.at_most(
            "error_decay_ratio",
            "Th. 4.1: e → 0 exponentially [bound: 2-3x the value measured at seed 1]",
            late / early,
            cfg.checks.decay_ratio,
        );
    }
    summary.figure("rms_error_after_settle_m", rms_after(&t, &err, settle));
    summary.figure("max_error_m", max_after(&t, &err, 0.0));
    summary.figure("saturated_commands", rig.flight.counts().saturated as f64);
    let robust = teleop_control::uav::robustness(
        &cfg.backstepping,
        cfg.backstepping.mass_estimate / cfg.quadrotor.true_mass - 1.0,
    );
    summary.at_least(
        "robustness_alpha_margin",
        "(4.23): α ≥ b e_m⁻¹ + b² e_m⁻¹² (2εb + k)/(4εγ) for the mass error [bound: theory]",
        cfg.backstepping.alpha - robust.alpha_required,
        0.0,
    );
    let figures = vec![
        FigureSpec::TimeSeries {
            file: "tracking.png".into(),
            title: format!("{name}: UAV trajectory tracking (cf. Fig. 5.17)"),
            panels: vec![
                Panel::new("x1 [m]", &[("x1", "x1"), ("xd1", "x_d,1")]),
                Panel::new("x2 [m]", &[("x2", "x2"), ("xd2", "x_d,2")]),
                Panel::new(
                    "altitude [m]",
                    &[("altitude", "-x3"), ("altitude_d", "-x_d,3")],
                ),
                Panel::new("||x - x_d|| [m]", &[("error", "tracking error")]),
                Panel::new("thrust [N]", &[("thrust", "lambda")]),
            ],
        },
        FigureSpec::Plane {
            file: "path.png".into(),
            title: format!("{name}: path (x1, x2)"),
            axes: ("x1 (north) [m]".into(), "x2 (east) [m]".into()),
            paths: vec![
                ("x_d".into(), "xd1".into(), "xd2".into()),
                ("UAV".into(), "x1".into(), "x2".into()),
            ],
            shapes: vec![],
        },
    ];
    Ok(Outcome {
        trace,
        summary,
        figures,
        tape: deck.finish(steps)?,
        cores: Vec::new(),
    })
}
