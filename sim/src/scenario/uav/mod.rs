//! The UAV experiments of §5.2 (Fig. 5.17, 5.18) and their variants.

pub mod autonomous;
pub mod balance;
pub mod reengage;
pub mod rig;
pub mod teleop;
pub mod wire;

use super::ScenarioInfo;

/// The UAV scenarios.
pub static SCENARIOS: &[ScenarioInfo] = &[
    ScenarioInfo {
        name: "uav_teleop",
        figure: "Fig. 5.18",
        description: "haptic teleoperation toward a virtual obstacle, 0.25-0.35 s RTT, 90 % loss",
        default_config: teleop::TELEOP,
        run: teleop::run_teleop,
        replay: Some(|o, seed, tape, p| teleop::run(&teleop::UAV_TELEOP, o, seed, p, Some(tape))),
    },
    ScenarioInfo {
        name: "uav_link_loss",
        figure: "(link loss)",
        description: "teleoperation with the link cut: hold, land, deliberate re-engage",
        default_config: teleop::LINK_LOSS,
        run: teleop::run_link_loss,
        replay: Some(|o, seed, tape, p| {
            teleop::run(&teleop::UAV_LINK_LOSS, o, seed, p, Some(tape))
        }),
    },
    ScenarioInfo {
        name: "uav_figure_eight",
        figure: "Fig. 5.17",
        description: "autonomous figure-8 by backstepping through 200 ms Vicon latency",
        default_config: autonomous::FIGURE_EIGHT,
        run: autonomous::run_figure_eight,
        replay: Some(|o, seed, tape, p| {
            autonomous::run(&autonomous::UAV_FIGURE_EIGHT, o, seed, p, Some(tape))
        }),
    },
    ScenarioInfo {
        name: "uav_robust",
        figure: "§4.2.2",
        description: "figure-8 with 5 % mass error and wind: ultimately bounded error",
        default_config: autonomous::ROBUST,
        run: autonomous::run_robust,
        replay: Some(|o, seed, tape, p| {
            autonomous::run(&autonomous::UAV_ROBUST, o, seed, p, Some(tape))
        }),
    },
];
