//! Each new or tightened check of the scenarios can fail on the fault it
//! names: the default run (seed 1) passes it, the same run with the fault
//! injected through its configuration fails it. The bounds and where they
//! come from are in `docs/sim-checks.md`.

use std::collections::HashMap;

use teleop_sim::scenario;
use teleop_sim::summary::{Check, Summary};

fn run(name: &str, overrides: Option<&str>) -> Summary {
    scenario::find(name)
        .unwrap()
        .run(overrides, 1, &mut |_| {})
        .unwrap()
        .summary
}

fn check<'a>(s: &'a Summary, name: &str) -> &'a Check {
    s.check(name)
        .unwrap_or_else(|| panic!("{}: no check `{name}`", s.scenario))
}

const NO_PSPM: &str = "[master]\nuse_pspm = false\n[slave]\nuse_pspm = false\n";
/// The force limit cut to 0.2 N with empty reservoirs: the springs "store"
/// energy the human never paid for and no reservoir covers it.
const STARVED_WMR: &str = "[master]\nforce_limit = 0.2\nreservoir = [ \
    { energy_ceiling = 0.0001, initial_energy = 0.0, dissipation_safety = 0.9 }, \
    { energy_ceiling = 0.0001, initial_energy = 0.0, dissipation_safety = 0.9 } ]\n";
const STARVED_UAV: &str = "[master]\nforce_limit = 0.2\n\
    [master.reservoir]\nenergy_ceiling = 0.0001\ninitial_energy = 0.0\n";

/// (scenario, check, fault override, what the fault is).
const CASES: &[(&str, &str, &str, &str)] = &[
    (
        "wmr_fig5_3_pspm",
        "pspm_deficit_J",
        STARVED_WMR,
        "force limit 0.2 N, empty reservoirs",
    ),
    (
        "wmr_fig5_3_pspm",
        "storage_margin_J",
        STARVED_WMR,
        "force limit 0.2 N, empty reservoirs",
    ),
    (
        "uav_teleop",
        "pspm_deficit_J",
        STARVED_UAV,
        "force limit 0.2 N, empty reservoir",
    ),
    (
        "uav_teleop",
        "storage_margin_J",
        "[master]\nuse_pspm = false\n",
        "PSPM off (the delayed coupling's leak: -0.044 J at seed 1)",
    ),
    (
        "wmr_fig5_3_pspm",
        "disturbance_decay_ratio",
        NO_PSPM,
        "PSPM off",
    ),
    (
        "wmr_fig5_4_pspm",
        "disturbance_decay_ratio",
        NO_PSPM,
        "PSPM off",
    ),
    (
        "wmr_fig5_4_pspm",
        "forward_coordination_rms_m",
        NO_PSPM,
        "PSPM off",
    ),
    (
        "wmr_fig5_3_pspm",
        "forward_coordination_rms_m",
        "[joystick]\ncoulomb = [0.2, 0.06]\nstiction = [0.2, 0.06]\n[slave]\nb_nu = 30.0\n",
        "q1 friction 0.2 N and b_nu mis-set to 30 N s/m",
    ),
    (
        "wmr_fig5_3_pspm",
        "steer_coordination_rms_m",
        "[joystick]\ncoulomb = [0.0, 0.15]\nstiction = [0.0, 0.15]\n[slave]\nb_omega = 2.0\n",
        "q2 friction 0.15 N and b_omega mis-set to 2 N m s/rad",
    ),
    (
        "wmr_fig5_4_pspm",
        "steer_coordination_rms_m",
        "[slave]\nk_omega_kinematic = 0.3\n",
        "k_omega mis-set",
    ),
    (
        "wmr_fig5_1_no_pspm",
        "device_travel_used",
        "[joystick]\ntravel = [inf, inf]\n",
        "end stops removed",
    ),
    (
        "wmr_fig5_1_no_pspm",
        "storage_margin_J",
        "[master]\ndamping = [2.0, 2.0]\n",
        "the crate's device damping",
    ),
    (
        "wmr_fig5_1_no_pspm",
        "max_q_after_release_m",
        "[master]\ndamping = [2.0, 2.0]\n",
        "the crate's device damping",
    ),
    (
        "wmr_fig5_6_eight_short",
        "cruise_force_rel_error",
        "[master]\nforce_limit = 0.6\n",
        "force limit 0.6 N",
    ),
    (
        "wmr_fig5_9_rate_short",
        "cruise_force_rel_error",
        "[master]\nforce_limit = 0.6\n",
        "force limit 0.6 N",
    ),
    (
        "wmr_fig5_14_kin_rate_short",
        "turn_rate_force_rel_error",
        "[master]\nforce_limit = 0.6\n",
        "force limit 0.6 N",
    ),
    (
        "wmr_fig5_6_eight_short",
        "steer_coordination_rms_m",
        "[joystick]\ncoulomb = [0.0, 0.15]\nstiction = [0.0, 0.15]\n",
        "q2 friction 2.5x",
    ),
    (
        "wmr_fig5_12_kin_heading_short",
        "forward_coordination_rms_m",
        "[joystick]\ncoulomb = [0.2, 0.06]\nstiction = [0.2, 0.06]\n\
         [wmr_kinematic]\nmax_linear_speed = 0.01\n",
        "q1 friction 0.2 N and a 1 cm/s speed limit",
    ),
    (
        "uav_teleop",
        "uav_tracking_error_m",
        "[quadrotor]\ntrue_mass = 0.73\n",
        "3 % heavier UAV",
    ),
    (
        "uav_figure_eight",
        "tracking_error_after_settle_m",
        "[quadrotor]\ntrue_mass = 0.73\n",
        "3 % heavier UAV",
    ),
    (
        "uav_teleop",
        "uav_min_clearance_m",
        "[wind]\nmean = [0.0, 1.5, 0.0]\n",
        "a steady 1.5 N wind pushing the UAV east into the obstacle",
    ),
    (
        "uav_teleop",
        "free_flight_force_rel_error",
        "[master]\nforce_limit = 0.45\n",
        "force limit 0.45 N",
    ),
    (
        "uav_teleop",
        "contact_force_rel_error",
        "[master]\nforce_limit = 0.45\n",
        "force limit 0.45 N",
    ),
];

#[test]
fn every_new_or_tightened_check_fails_on_its_fault() {
    let mut nominal: HashMap<&str, Summary> = HashMap::new();
    let mut bad = Vec::new();
    for &(name, check_name, fault, what) in CASES {
        let ok = nominal.entry(name).or_insert_with(|| run(name, None));
        let c = check(ok, check_name);
        if !c.passed {
            bad.push(format!("{name}: {check_name} fails without a fault: {c:?}"));
        }
        let f = run(name, Some(fault));
        let c = check(&f, check_name);
        println!(
            "{name} {check_name}: {} {} {} with {what}",
            c.value, c.relation, c.bound
        );
        if c.passed {
            bad.push(format!("{name}: {check_name} passes with {what}: {c:?}"));
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

/// The storage margin no longer adds PSPM's deficit back: with the
/// deficit added back, the starved run's margin would pass.
#[test]
fn the_storage_margin_does_not_hide_the_deficit() {
    let s = run("wmr_fig5_3_pspm", Some(STARVED_WMR));
    let margin = check(&s, "storage_margin_J");
    let deficit = check(&s, "pspm_deficit_J").value;
    assert!(!margin.passed && deficit > 0.0);
    assert!(margin.value + deficit >= 0.0, "{} {deficit}", margin.value);
}

/// The no-PSPM twins of Fig. 5.1-5.2 at the control crate's default gains
/// (device damping 2 N s/m, k0 = 20 N/m, b_nu = 60 N s/m, b_omega = 2 N m
/// s/rad): stable. The device stays well inside its travel and the loop
/// generates no energy; the scenario's own gains are what destabilise it.
#[test]
fn no_pspm_twins_at_the_crate_defaults_are_stable() {
    let defaults = "[master]\ndamping = [2.0, 2.0]\ncentring = [20.0, 20.0]\n\
                    coupling = [40.0, 40.0]\n\
                    [slave]\nb_nu = 60.0\nb_omega = 2.0\nk_omega = 3.0\nk_omega_kinematic = 1.5\n";
    for name in ["wmr_fig5_1_no_pspm", "wmr_fig5_2_no_pspm"] {
        for seed in 1..=4 {
            let s = scenario::find(name)
                .unwrap()
                .run(Some(defaults), seed, &mut |_| {})
                .unwrap()
                .summary;
            let q = check(&s, "max_q_after_release_m").value;
            let margin = check(&s, "storage_margin_J").value;
            println!("{name} seed {seed} at the crate defaults: max |q| {q} m, storage {margin} J");
            assert!(q < 0.03, "{name} seed {seed}: max |q| {q}");
            assert!(margin > -1e-9, "{name} seed {seed}: storage {margin}");
        }
    }
}
