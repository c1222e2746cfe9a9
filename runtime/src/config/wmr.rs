//! The run configuration of a WMR scenario (ch. 3, §5.1): the same rt part
//! (`[rt]`, `[threads.*]`, `[backends]`, `[transport]`, `[faults]`) over
//! the scenario's own file (`scenarios/wmr_*.toml`), so a WMR scenario
//! runs unchanged in `teleop sim` and `teleop run`.

use teleop_control::wmr::WmrMode;
use teleop_drivers::traits::BaseMode;
use teleop_sim::scenario::config::invalid;
use teleop_sim::scenario::wmr::teleop::Config as WmrScenario;
use teleop_sim::scenario::{self, ScenarioInfo};

use super::{ConfigError, RT_DEFAULT, RtPart, RunConfig, parse, period, split, typed};

/// The scenario a run runs when neither `--scenario` nor `rt.scenario`
/// names one: the UAV teleoperation of Fig. 5.18.
pub const DEFAULT_SCENARIO: &str = "uav_teleop";

/// A whole WMR run's configuration.
#[derive(Debug, Clone)]
pub struct WmrRunConfig {
    /// The scenario's name (`rt.scenario`).
    pub name: String,
    /// The real-time part.
    pub rt: RtPart,
    /// The scenario (mode, gains, robot, world, sonars, link, checks).
    pub scenario: WmrScenario,
    /// The merged TOML, as the run used it.
    pub merged: String,
}

/// Either kind of run.
#[derive(Debug, Clone)]
pub enum AnyRunConfig {
    /// A UAV teleoperation (Fig. 5.16-5.18).
    Uav(RunConfig),
    /// A WMR tele-driving run (Fig. 5.1-5.15).
    Wmr(WmrRunConfig),
}

/// The scenario `name` of `teleop sim --list`, or an error listing them.
pub fn scenario_named(name: &str) -> Result<&'static ScenarioInfo, ConfigError> {
    scenario::find(name).map_err(|_| {
        let names: Vec<&str> = scenario::all().iter().map(|s| s.name).collect();
        ConfigError(format!(
            "`rt.scenario`: unknown scenario `{name}` (one of: {})",
            names.join(", ")
        ))
    })
}

/// Whether the scenario runs the WMR roles.
fn is_wmr(info: &ScenarioInfo) -> bool {
    info.name.starts_with("wmr_")
}

/// The scenario `user`'s file names in `[rt] scenario`, if any.
fn named_in(user: Option<&str>) -> Result<Option<String>, ConfigError> {
    let Some(u) = user else { return Ok(None) };
    let t = parse(u, "your file")?;
    match t.get("rt").and_then(|r| r.get("scenario")) {
        None => Ok(None),
        Some(toml::Value::String(s)) => Ok(Some(s.clone())),
        Some(v) => Err(ConfigError(format!(
            "`rt.scenario`: {v} is not a scenario name (a string)"
        ))),
    }
}

/// `[rt] scenario = "NAME"` as a TOML file to merge last.
fn naming(name: &str) -> String {
    format!("[rt]\nscenario = {:?}\n", name)
}

impl AnyRunConfig {
    /// The run `user` describes, of the scenario `cli` names (`--scenario`,
    /// over the file's `rt.scenario`, over [`DEFAULT_SCENARIO`]).
    pub fn load(user: Option<&str>, cli: Option<&str>) -> Result<Self, ConfigError> {
        let name = match cli {
            Some(n) => n.to_owned(),
            None => named_in(user)?.unwrap_or_else(|| DEFAULT_SCENARIO.to_owned()),
        };
        let info = scenario_named(&name)?;
        // The user's file with the chosen name in it (so `--scenario` wins
        // and the merged TOML records what ran).
        let mut table = match user {
            Some(u) => parse(u, "your file")?,
            None => toml::Table::new(),
        };
        super::merge(&mut table, parse(&naming(&name), "the scenario's name")?);
        let user = toml::to_string(&table).map_err(|e| ConfigError(e.to_string()))?;
        if is_wmr(info) {
            WmrRunConfig::load(info, Some(&user)).map(Self::Wmr)
        } else {
            RunConfig::load_scenario(info.default_config, Some(&user)).map(Self::Uav)
        }
    }

    /// The scenario's own duration (`run.duration`) \[s\].
    pub fn duration(&self) -> f64 {
        match self {
            Self::Uav(c) => c.scenario.run.duration,
            Self::Wmr(c) => c.scenario.run.duration,
        }
    }

    /// The rt part.
    pub fn rt_mut(&mut self) -> &mut RtPart {
        match self {
            Self::Uav(c) => &mut c.rt,
            Self::Wmr(c) => &mut c.rt,
        }
    }

    /// Every value checked again (after a command-line override).
    pub fn validate(&self) -> Result<(), ConfigError> {
        match self {
            Self::Uav(c) => c.validate(),
            Self::Wmr(c) => c.validate(),
        }
    }
}

/// The mode as a scenario file spells it.
fn mode_name(m: WmrMode) -> &'static str {
    match m {
        WmrMode::DynamicHeading => "dynamic_heading",
        WmrMode::DynamicRate => "dynamic_rate",
        WmrMode::KinematicHeading => "kinematic_heading",
        WmrMode::KinematicRate => "kinematic_rate",
    }
}

/// The documented default of a run of scenario `name`, as `teleop config
/// --default --scenario NAME` prints it: the scenario's file, then the rt
/// part naming it.
pub fn default_text_of(name: &str) -> Result<String, ConfigError> {
    let info = scenario_named(name)?;
    let rt = RT_DEFAULT.replace(
        &format!("scenario = {DEFAULT_SCENARIO:?}"),
        &format!("scenario = {name:?}"),
    );
    Ok(format!(
        "{}\n# ---- the real-time part ----\n\n{rt}",
        info.default_config
    ))
}

impl WmrRunConfig {
    /// The WMR scenario `info` with the rt defaults and `user` merged over
    /// it, checked.
    pub fn load(info: &ScenarioInfo, user: Option<&str>) -> Result<Self, ConfigError> {
        let (rt, table, merged) = split(info.default_config, user)?;
        let mut scenario: WmrScenario = typed(table)?;
        scenario.run.validate()?;
        // The rt books pair samples of three processes' clocks: the same
        // slack as the UAV's storage check (`rt.storage_tolerance`), never
        // less than the scenario's own.
        scenario.checks.passivity_tolerance = scenario
            .checks
            .passivity_tolerance
            .max(rt.rt.storage_tolerance);
        let cfg = Self {
            name: info.name.to_owned(),
            rt,
            scenario,
            merged,
        };
        cfg.validate()?;
        Ok(cfg)
    }

    /// Every value checked before a thread starts, with its key's path.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.rt.validate()?;
        self.rt.faults.of_loops(&super::faults::WMR_LOOPS, "WMR")?;
        let s = &self.scenario;
        let base = &self.rt.backends.base;
        if s.mode.is_dynamic() && base.check_mode(BaseMode::Dynamic).is_err() {
            return Err(ConfigError(format!(
                "`backends.base.kind`: {:?} takes velocity commands (ν, ω) only, but scenario `{}` runs the dynamic mode `mode = {:?}` (force, torque): run a kinematic scenario (`mode = \"kinematic_heading\"` or `\"kinematic_rate\"`, e.g. wmr_fig5_12_kin_heading_short) or `kind = \"sim\"`",
                base.kind(),
                self.name,
                mode_name(s.mode),
            )));
        }
        period("loops.master", s.loops.master)?;
        period("loops.slave", s.loops.slave)?;
        let v = |section: &str, r: Result<(), teleop_control::ParamError>| {
            r.map_err(|e| ConfigError::from(invalid(section, e)))
        };
        v("scaling", s.scaling.validate())?;
        v("joystick", s.joystick.validate())?;
        v("sonar", s.sonar.validate())?;
        v("link.master_to_slave", s.link.master_to_slave.validate())?;
        v("link.slave_to_master", s.link.slave_to_master.validate())?;
        // The robot steps on the device plant's grid (the plant thread).
        let ratio = s.loops.slave / s.loops.master;
        if (ratio - ratio.round()).abs() > 1e-9 || ratio < 1.0 {
            return Err(ConfigError(format!(
                "`loops.slave`: {} s must be a whole multiple of loops.master ({} s): the plant steps the robot on the device's grid",
                s.loops.slave, s.loops.master
            )));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use teleop_drivers::hil::{HilBaseConfig, HilRangesConfig};
    use teleop_drivers::select::{BaseBackend, SonarBackend};

    fn wmr(user: &str, scenario: &str) -> Result<WmrRunConfig, String> {
        match AnyRunConfig::load(Some(user), Some(scenario)) {
            Ok(AnyRunConfig::Wmr(w)) => Ok(w),
            Ok(AnyRunConfig::Uav(_)) => panic!("not a WMR run"),
            Err(e) => Err(e.to_string()),
        }
    }

    const PIONEER: &str = "[backends.base]\nkind = \"pioneer\"\nport = \"/dev/ttyUSB0\"\n";
    const RING: &str = "[backends.sonar]\nkind = \"pioneer\"\n";

    #[test]
    fn the_wmr_backends_default_to_sim_and_old_files_still_load() {
        let w = wmr("", "wmr_fig5_6_eight_short").unwrap();
        assert_eq!(
            w.rt.backends.base,
            BaseBackend::Sim(HilBaseConfig::default())
        );
        assert_eq!(
            w.rt.backends.sonar,
            SonarBackend::Sim(HilRangesConfig::default())
        );
        // A file written before `kind` existed: still the sim backends.
        let w = wmr(
            "[backends.base]\ntimeout = 0.05\n[backends.sonar]\nmax_range = 5.0\n",
            "wmr_fig5_6_eight_short",
        )
        .unwrap();
        let (BaseBackend::Sim(b), SonarBackend::Sim(s)) =
            (&w.rt.backends.base, &w.rt.backends.sonar)
        else {
            panic!("{:?}", w.rt.backends)
        };
        assert_eq!((b.timeout, b.max_force), (0.05, 150.0));
        assert_eq!((s.max_range, s.min_range), (5.0, 0.15));
        let e = wmr(
            "[backends.base]\ntimeout = -1.0\n",
            "wmr_fig5_6_eight_short",
        )
        .unwrap_err();
        assert!(e.contains("`backends.base.timeout`"), "{e}");
        let e = wmr(
            "[backends.sonar]\nmin_range = 7.0\n",
            "wmr_fig5_6_eight_short",
        )
        .unwrap_err();
        assert!(e.contains("`backends.sonar.max_range`"), "{e}");
    }

    #[test]
    fn a_pioneer_base_parses_for_kinematic_scenarios() {
        let w = wmr(
            &format!("{PIONEER}baud = 19200\nmax_nu = 0.5\n{RING}sensors = [[6], [3, 4], [1]]\n"),
            "wmr_fig5_12_kin_heading_short",
        )
        .unwrap();
        let BaseBackend::Pioneer {
            port,
            baud,
            max_nu,
            silence,
            ..
        } = &w.rt.backends.base
        else {
            panic!("{:?}", w.rt.backends.base)
        };
        assert_eq!(
            (port.as_str(), *baud, *max_nu, *silence),
            ("/dev/ttyUSB0", 19200, Some(0.5), None)
        );
        let SonarBackend::Pioneer { sensors, .. } = &w.rt.backends.sonar else {
            panic!("{:?}", w.rt.backends.sonar)
        };
        assert_eq!(sensors.as_ref().unwrap()[1], vec![3, 4]);
        // The defaults: 9600 baud.
        let w = wmr(&format!("{PIONEER}{RING}"), "wmr_fig5_14_kin_rate_short").unwrap();
        assert!(matches!(
            w.rt.backends.base,
            BaseBackend::Pioneer { baud: 9600, .. }
        ));
        let e = wmr(
            &format!("{PIONEER}prot = 1\n{RING}"),
            "wmr_fig5_12_kin_heading_short",
        )
        .unwrap_err();
        assert!(e.contains("prot"), "{e}");
        let e = wmr(
            "[backends.base]\nkind = \"pioneer\"\n",
            "wmr_fig5_12_kin_heading_short",
        )
        .unwrap_err();
        assert!(e.contains("backends.base") && e.contains("port"), "{e}");
        #[cfg(feature = "real")]
        {
            let e = wmr(
                &format!("{PIONEER}max_nu = 3.0\n{RING}"),
                "wmr_fig5_12_kin_heading_short",
            )
            .unwrap_err();
            assert!(e.contains("`backends.base.max_nu`"), "{e}");
            let e = wmr(
                &format!("{PIONEER}{RING}sensors = [[5], [], [2]]\n"),
                "wmr_fig5_12_kin_heading_short",
            )
            .unwrap_err();
            assert!(e.contains("`backends.sonar.sensors`"), "{e}");
        }
    }

    #[test]
    fn a_pioneer_in_a_dynamic_mode_or_with_the_wrong_ring_is_refused() {
        for (scenario, mode) in [
            ("wmr_fig5_6_eight_short", "dynamic_heading"),
            ("wmr_fig5_9_rate_short", "dynamic_rate"),
        ] {
            let e = wmr(&format!("{PIONEER}{RING}"), scenario).unwrap_err();
            assert!(
                e.contains("`backends.base.kind`")
                    && e.contains("\"pioneer\"")
                    && e.contains(scenario)
                    && e.contains(mode),
                "{e}"
            );
        }
        let e = wmr(RING, "wmr_fig5_12_kin_heading_short").unwrap_err();
        assert!(
            e.contains("`backends.sonar.kind`")
                && e.contains("needs [backends.base] kind = \"pioneer\""),
            "{e}"
        );
        let e = wmr(PIONEER, "wmr_fig5_12_kin_heading_short").unwrap_err();
        assert!(
            e.contains("`backends.sonar.kind`") && e.contains("the plant's sonars"),
            "{e}"
        );
    }

    #[test]
    fn a_wmr_scenario_loads_by_name_and_by_file() {
        let c = AnyRunConfig::load(None, Some("wmr_fig5_6_eight_short")).unwrap();
        let AnyRunConfig::Wmr(w) = &c else {
            panic!("not a WMR run")
        };
        assert_eq!(w.name, "wmr_fig5_6_eight_short");
        assert_eq!(w.scenario.loops.slave, 0.002);
        let c = AnyRunConfig::load(Some("[rt]\nscenario = \"wmr_fig5_4_pspm\"\n"), None).unwrap();
        assert!(matches!(c, AnyRunConfig::Wmr(_)));
        let c = AnyRunConfig::load(Some("[rt]\nseed = 3\n"), Some("wmr_fig5_4_pspm")).unwrap();
        assert!(matches!(c, AnyRunConfig::Wmr(ref w) if w.rt.rt.seed == 3));
        assert!(matches!(
            AnyRunConfig::load(None, None).unwrap(),
            AnyRunConfig::Uav(_)
        ));
        let e = AnyRunConfig::load(None, Some("wmr_nope"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("rt.scenario") && e.contains("wmr_fig5_3_pspm"),
            "{e}"
        );
        let e = AnyRunConfig::load(Some("[loops]\nslave = 0.0015\n"), Some("wmr_fig5_3_pspm"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("loops.slave"), "{e}");
        // The printed default of a WMR run is itself a valid run file.
        let text = default_text_of("wmr_fig5_11_corner").unwrap();
        assert!(matches!(
            AnyRunConfig::load(Some(&text), None).unwrap(),
            AnyRunConfig::Wmr(_)
        ));
    }

    #[test]
    fn a_stall_must_name_a_loop_of_the_run() {
        let stall =
            |l: &str| format!("[faults]\nstall = [{{ loop = {l:?}, at = 1.0, ms = 20.0 }}]\n");
        let wmr = Some("wmr_fig5_12_kin_heading_short");
        assert!(AnyRunConfig::load(Some(&stall("slave")), wmr).is_ok());
        let e = AnyRunConfig::load(Some(&stall("flight")), wmr)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("faults.stall[0].loop") && e.contains("WMR"),
            "{e}"
        );
        let e = AnyRunConfig::load(Some(&stall("slave")), None)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("faults.stall[0].loop") && e.contains("UAV"),
            "{e}"
        );
    }
}
