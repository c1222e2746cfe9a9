//! The WMR tele-driving experiments of §5.1 (Fig. 5.1-5.15).
//!
//! One engine (`teleop`) for the four modes of ch. 3; each scenario is a
//! documented default TOML in `scenarios/NAME.toml` (mode, link preset,
//! operator script or route, world, gains, checks).

pub mod driver;
pub mod robot;
pub mod teleop;

pub use teleop::cores;

use super::{Outcome, Progress, ScenarioError, ScenarioInfo};

macro_rules! wmr_scenarios {
    ($( $fn:ident, $name:literal, $fig:literal, $desc:literal; )*) => {
        $(
            #[doc = concat!("Run `", $name, "` (", $fig, "): ", $desc, " (its inputs recorded in [`Outcome::tape`]).")]
            pub fn $fn(o: Option<&str>, seed: u64, p: Progress<'_>) -> Result<Outcome, ScenarioError> {
                teleop::run(
                    $name,
                    concat!($fig, ": ", $desc),
                    include_str!(concat!("../../../../scenarios/", $name, ".toml")),
                    o,
                    seed,
                    p,
                    None,
                )
            }
        )*
        /// The WMR scenarios, in the order of the thesis.
        pub static SCENARIOS: &[ScenarioInfo] = &[
            $(
                ScenarioInfo {
                    name: $name,
                    figure: $fig,
                    description: $desc,
                    default_config: include_str!(concat!("../../../../scenarios/", $name, ".toml")),
                    run: $fn,
                    replay: Some(|o, seed, tape, p| {
                        teleop::run(
                            $name,
                            concat!($fig, ": ", $desc),
                            include_str!(concat!("../../../../scenarios/", $name, ".toml")),
                            o,
                            seed,
                            p,
                            Some(tape),
                        )
                    }),
                },
            )*
        ];
    };
}

wmr_scenarios! {
    run_fig5_1, "wmr_fig5_1_no_pspm", "Fig. 5.1",
        "dynamic (q1,nu)/(q2,phi') without PSPM, 0.25-0.35 s RTT, pull and release: unstable";
    run_fig5_2, "wmr_fig5_2_no_pspm", "Fig. 5.2",
        "kinematic (q1,nu)/(q2,phi) without PSPM, 0.25-0.35 s RTT, pull and release: unstable";
    run_fig5_3, "wmr_fig5_3_pspm", "Fig. 5.3",
        "dynamic (q1,nu)/(q2,phi') with PSPM, 0.25-0.35 s RTT, pull and release: stable, coordinated";
    run_fig5_4, "wmr_fig5_4_pspm", "Fig. 5.4",
        "kinematic (q1,nu)/(q2,phi) with PSPM, 0.25-0.35 s RTT, pull and release: stable, coordinated";
    run_fig5_6, "wmr_fig5_6_eight_short", "Fig. 5.6",
        "dynamic (q1,nu)/(q2,phi) around two obstacles in an '8', 0.25-0.35 s RTT";
    run_fig5_7, "wmr_fig5_7_eight_long", "Fig. 5.7",
        "dynamic (q1,nu)/(q2,phi) around two obstacles in an '8', 1-2 s RTT";
    run_fig5_8, "wmr_fig5_8_hard_contact", "Fig. 5.8",
        "dynamic (q1,nu)/(q2,phi) toward a wall: stopped by the sonar, force reflection, bounced back";
    run_fig5_9, "wmr_fig5_9_rate_short", "Fig. 5.9",
        "dynamic (q1,nu)/(q2,phi') around two obstacles in an '8', 0.25-0.35 s RTT";
    run_fig5_10, "wmr_fig5_10_rate_long", "Fig. 5.10",
        "dynamic (q1,nu)/(q2,phi') around two obstacles in an '8', 1-2 s RTT";
    run_fig5_11, "wmr_fig5_11_corner", "Fig. 5.11",
        "dynamic (q1,nu)/(q2,phi') along a wall into a corner: the sonar torque steers it clear";
    run_fig5_12, "wmr_fig5_12_kin_heading_short", "Fig. 5.12",
        "kinematic (q1,nu)/(q2,phi) around two obstacles in an '8', 0.25-0.35 s RTT";
    run_fig5_13, "wmr_fig5_13_kin_heading_long", "Fig. 5.13",
        "kinematic (q1,nu)/(q2,phi) around two obstacles in an '8', 1-2 s RTT";
    run_fig5_14, "wmr_fig5_14_kin_rate_short", "Fig. 5.14",
        "kinematic (q1,nu)/(q2,phi') around two obstacles in an '8', 0.25-0.35 s RTT";
    run_fig5_15, "wmr_fig5_15_kin_rate_long", "Fig. 5.15",
        "kinematic (q1,nu)/(q2,phi') around two obstacles in an '8', 1-2 s RTT";
}
