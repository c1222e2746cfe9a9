//! What the process-level tests of `teleop run` share: a scratch
//! directory, the binary, waiting for a child with a bound, the report's
//! JSON and its checks.
#![allow(dead_code)] // each test binary uses its own subset

use std::path::{Path, PathBuf};
use std::process::{Child, ExitStatus};
use std::time::{Duration, Instant};

/// The `teleop` binary under test (and, once per test process, core
/// dumps allowed for the children that run it: see [`allow_core_dumps`]).
pub fn teleop() -> &'static str {
    static CORES: std::sync::Once = std::sync::Once::new();
    CORES.call_once(allow_core_dumps);
    env!("CARGO_BIN_EXE_teleop")
}

/// A fresh directory `teleop-<what>-<pid>-<name>` under the temp dir.
pub fn scratch(what: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("teleop-{what}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Wait for `c` at most `secs` (a hung process fails the test instead of
/// hanging CI); its status and what a failure message needs: how it ended
/// (its signal by name when it was killed, and where its core file is),
/// the last lines of its stdout and stderr.
pub fn finish(mut c: Child, what: &str, secs: u64) -> (ExitStatus, String) {
    let deadline = Instant::now() + Duration::from_secs(secs);
    let pid = c.id();
    loop {
        if let Some(status) = c.try_wait().unwrap() {
            let out = c.wait_with_output().unwrap();
            let text = format!(
                "{what}: {}\n--- stdout (last {TAIL} lines)\n{}\n--- stderr (last {TAIL} lines)\n{}",
                ended(status, Some(pid)),
                tail(&out.stdout),
                tail(&out.stderr)
            );
            return (status, text);
        }
        if Instant::now() > deadline {
            let _ = c.kill();
            let out = c.wait_with_output().unwrap();
            panic!(
                "{what} did not end within {secs} s\n--- stderr (last {TAIL} lines)\n{}",
                tail(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Lines of a child's output kept in a failure message.
const TAIL: usize = 40;

fn tail(bytes: &[u8]) -> String {
    let text = String::from_utf8_lossy(bytes);
    let lines: Vec<&str> = text.lines().collect();
    lines[lines.len().saturating_sub(TAIL)..].join("\n")
}

/// How a child ended: its exit code, or its signal by name and where the
/// kernel put its core file (`/proc/sys/kernel/core_pattern`).
fn ended(status: ExitStatus, pid: Option<u32>) -> String {
    use std::os::unix::process::ExitStatusExt;
    let Some(sig) = status.signal() else {
        return status.to_string();
    };
    // SAFETY: strsignal returns a pointer to a static or thread-local
    // string, valid until the next call on this thread; copied at once.
    let name = unsafe { std::ffi::CStr::from_ptr(libc::strsignal(sig)) }
        .to_string_lossy()
        .into_owned();
    let pattern = std::fs::read_to_string("/proc/sys/kernel/core_pattern").unwrap_or_default();
    let pattern = pattern.trim();
    let core = if !status.core_dumped() {
        "no core file was written (is `ulimit -c` 0?)".to_owned()
    } else if let Some(handler) = pattern.strip_prefix('|') {
        format!("core dumped to the handler `{handler}` (e.g. `coredumpctl list`)")
    } else {
        let cwd = std::env::current_dir().unwrap_or_default();
        let pid = pid.map_or("<pid>".to_owned(), |p| p.to_string());
        let file = pattern.replace("%p", &pid);
        let uses_pid = std::fs::read_to_string("/proc/sys/kernel/core_uses_pid")
            .is_ok_and(|s| s.trim() == "1");
        let file = if uses_pid && !pattern.contains("%p") {
            format!("{file}.{pid}")
        } else {
            file
        };
        format!("core dumped: {}", cwd.join(file).display())
    };
    format!("killed by signal {sig} ({name}); {core}")
}

/// Let this process's children write core files (`RLIMIT_CORE` raised
/// to its hard limit, unlimited for root), so a crash in a process-level
/// test leaves its core.
pub fn allow_core_dumps() {
    let mut limit = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: a plain struct passed by pointer for the calls' duration.
    unsafe {
        if libc::getrlimit(libc::RLIMIT_CORE, &mut limit) == 0 {
            limit.rlim_cur = limit.rlim_max;
            libc::setrlimit(libc::RLIMIT_CORE, &limit);
        }
    }
}

/// `dir/` holds a CA (`ca.pem`, made on first use) and a certificate
/// `name` signed by it (`name.pem`, `name.key`), by
/// `scripts/make-certs.sh`: (CA, certificate, key) paths.
pub fn make_cert(dir: &Path, name: &str) -> (String, String, String) {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scripts/make-certs.sh");
    let out = std::process::Command::new("bash")
        .arg(&script)
        .arg(dir)
        .arg(name)
        .output()
        .expect("bash and openssl");
    assert!(out.status.success(), "{}", output_text(&out));
    let p = |f: String| dir.join(f).to_string_lossy().into_owned();
    (
        p("ca.pem".into()),
        p(format!("{name}.pem")),
        p(format!("{name}.key")),
    )
}

/// A report file as JSON.
pub fn json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

/// The check `name` of a `summary.json`.
pub fn check<'a>(summary: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    summary["checks"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == name)
        .unwrap_or_else(|| panic!("no check {name} in {summary}"))
}

/// Assert that every check in `names` passed (`log` explains a failure).
pub fn passed(summary: &serde_json::Value, names: &[&str], log: &str) {
    for name in names {
        let c = check(summary, name);
        assert_eq!(c["passed"], true, "{name}: {c}\n{log}");
    }
}

/// The checks of a `[link_cut]` run: the energy bound, storage and
/// deficit (Th. 4.2 i, (4.39), Algorithm 1), clearance, and each step of
/// the link loss: hold after T_hold, land after T_land, no automatic
/// re-engagement, the operator's re-engage.
pub const LINK_CUT_CHECKS: [&str; 9] = [
    "passivity_margin_J",
    "storage_margin_J",
    "pspm_deficit_J",
    "vp_min_clearance_m",
    "watchdog_trip_delay_s",
    "vp_speed_while_holding_mps",
    "landed_after_t_land",
    "vp_speed_before_reengage_mps",
    "reengaged_after_button",
];

/// The checks of a WMR scenario that a run of a few seconds can pass
/// (the route's, cruising's and coordination's need the whole route): the
/// master ports' and storage bounds (Th. 3.1-3.4 i), (3.19), (3.39)-(3.42)),
/// the PSPM deficit (Algorithm 1), the clearance and the device travel.
pub const WMR_SHORT_CHECKS: [&str; 6] = [
    "port1_margin_J",
    "port2_margin_J",
    "storage_margin_J",
    "pspm_deficit_J",
    "min_distance_to_obstacles_m",
    "device_travel_used",
];

/// The count at `path` of a report's JSON (a number in it indexes an
/// array).
pub fn count(v: &serde_json::Value, path: &[&str]) -> u64 {
    path.iter()
        .fold(v, |x, k| match k.parse::<usize>() {
            Ok(i) => &x[i],
            Err(_) => &x[*k],
        })
        .as_u64()
        .unwrap_or_else(|| panic!("no {path:?} in {v}"))
}

/// A finished command's status (its signal and core file when it was
/// killed) and the last lines of its output, for a failure message.
pub fn output_text(o: &std::process::Output) -> String {
    format!(
        "{}\n--- stdout (last {TAIL} lines)\n{}\n--- stderr (last {TAIL} lines)\n{}",
        ended(o.status, None),
        tail(&o.stdout),
        tail(&o.stderr)
    )
}

/// `teleop sim SCENARIO --seed SEED` for `seconds` (a `[run]` override
/// written into `dir`), its report under `dir/out`, recorded to `mcap`:
/// the finished process.
pub fn sim_recording(
    dir: &Path,
    scenario: &str,
    seed: u64,
    seconds: f64,
    mcap: &Path,
) -> std::process::Output {
    let cfg = dir.join("short.toml");
    std::fs::write(&cfg, format!("[run]\nduration = {seconds:?}\n")).unwrap();
    std::process::Command::new(teleop())
        .args(["sim", scenario, "--seed", &seed.to_string(), "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(dir.join("out"))
        .arg("--mcap")
        .arg(mcap)
        .output()
        .unwrap()
}

/// The tests' Python: a virtual environment of its own, the one `.ci/run`
/// makes, so PyPI packages install there even where the system's Python is
/// externally managed (PEP 668, as Debian's is). It is `$TELEOP_TEST_VENV`
/// if set (`.ci/run` exports it), else `<target dir>/ci-venv`.
pub fn test_venv() -> PathBuf {
    match std::env::var_os("TELEOP_TEST_VENV") {
        Some(dir) if !dir.is_empty() => PathBuf::from(dir),
        _ => Path::new(env!("CARGO_TARGET_TMPDIR"))
            .parent()
            .expect("CARGO_TARGET_TMPDIR is <target dir>/tmp")
            .join("ci-venv"),
    }
}

/// Runs `python` with `args`; `Err` with what it said unless it succeeded.
fn run_python(python: &Path, args: &[&str]) -> Result<(), String> {
    match std::process::Command::new(python).args(args).output() {
        Ok(o) if o.status.success() => Ok(()),
        Ok(o) => Err(output_text(&o)),
        Err(e) => Err(format!("cannot run {}: {e}", python.display())),
    }
}

/// The Python of [`test_venv`], with each `(module, package)` importable:
/// the venv is made with `python3 -m venv` if it has no working pip, and
/// the PyPI `package` installed with its pip where `module` is missing.
/// Panics with what to install if that is impossible. A lock file beside
/// the venv keeps tests running at once (threads or processes) from
/// making or installing into it together.
pub fn python_with(modules: &[(&str, &str)]) -> &'static str {
    let venv = test_venv();
    let python = venv.join("bin").join("python");
    let mut lock_path = venv.clone().into_os_string();
    lock_path.push(".lock");
    let lock_path = PathBuf::from(lock_path);
    if let Some(dir) = lock_path.parent() {
        std::fs::create_dir_all(dir).unwrap_or_else(|e| panic!("creating {}: {e}", dir.display()));
    }
    let lock = std::fs::File::create(&lock_path)
        .unwrap_or_else(|e| panic!("creating {}: {e}", lock_path.display()));
    lock.lock()
        .unwrap_or_else(|e| panic!("locking {}: {e}", lock_path.display()));

    if let Err(why) = run_python(&python, &["-m", "pip", "--version"]) {
        // A venv that `python3 -m venv` left half made (Debian without
        // python3-venv makes bin/python, then fails on ensurepip).
        if venv.join("pyvenv.cfg").is_file() {
            std::fs::remove_dir_all(&venv)
                .unwrap_or_else(|e| panic!("removing the broken venv {}: {e}", venv.display()));
        }
        let made = std::process::Command::new("python3")
            .args(["-m", "venv"])
            .arg(&venv)
            .output();
        let made = match &made {
            Ok(o) => output_text(o),
            Err(e) => {
                format!("cannot run python3 ({e}): install Python 3 (apt-get install python3)")
            }
        };
        if let Err(after) = run_python(&python, &["-m", "pip", "--version"]) {
            panic!(
                "this test needs a Python virtual environment at {} (`python3 -m venv`; on \
                 Debian the package python3-venv: apt-get install python3-venv), and making \
                 it failed.\nbefore: {why}\npython3 -m venv: {made}\nafter: {after}",
                venv.display()
            );
        }
    }

    for (module, package) in modules {
        let import = format!("import {module}");
        if run_python(&python, &["-c", &import]).is_ok() {
            continue;
        }
        let pip = run_python(
            &python,
            &[
                "-m",
                "pip",
                "install",
                "--quiet",
                "--disable-pip-version-check",
                package,
            ],
        );
        if let Err(why) = run_python(&python, &["-c", &import]) {
            panic!(
                "this test needs the PyPI package `{package}` in the venv {} (`{} -m pip \
                 install {package}`), and installing it failed:\npip: {}\nimport {module}: {why}",
                venv.display(),
                python.display(),
                pip.err().unwrap_or_else(|| "succeeded".into()),
            );
        }
    }
    drop(lock);

    static PYTHON: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    PYTHON.get_or_init(|| {
        python
            .to_str()
            .unwrap_or_else(|| panic!("the venv's path {} is not UTF-8", python.display()))
            .to_string()
    })
}

/// `teleop run --role ROLE` in iceoryx2 namespace `ns` with `config`, its
/// report in `dir/ROLE`, for `duration`; `at`: `--start-at` (the run's
/// scheduled start, shared by its processes).
pub fn start_role(
    role: &str,
    ns: &str,
    dir: &Path,
    config: &Path,
    duration: &str,
    at: Option<f64>,
) -> Child {
    let mut c = std::process::Command::new(teleop());
    c.args([
        "run",
        "--role",
        role,
        "--namespace",
        ns,
        "--duration",
        duration,
    ])
    .arg("--config")
    .arg(config)
    .arg("--out")
    .arg(dir.join(role));
    if let Some(at) = at {
        c.arg("--start-at").arg(format!("{at:.3}"));
    }
    c.stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}

/// Now on `CLOCK_REALTIME`, Unix seconds (what `--start-at` takes).
pub fn unix_now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64()
}

/// Sleep until Unix time `at` (at once if it passed).
pub fn sleep_until(at: f64) {
    let left = at - unix_now();
    if left > 0.0 {
        std::thread::sleep(Duration::from_secs_f64(left));
    }
}

/// A `trace.csv` (header `name [unit]`) as its columns by name.
pub struct Csv(std::collections::BTreeMap<String, Vec<f64>>);

impl Csv {
    /// Read `path`.
    pub fn read(path: &Path) -> Self {
        let text =
            std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let mut lines = text.lines();
        let names: Vec<String> = lines
            .next()
            .unwrap_or_default()
            .split(',')
            .map(|h| h.split(" [").next().unwrap_or(h).to_owned())
            .collect();
        let mut cols = vec![Vec::new(); names.len()];
        for line in lines {
            for (c, v) in cols.iter_mut().zip(line.split(',')) {
                c.push(v.parse::<f64>().unwrap_or(f64::NAN));
            }
        }
        Self(names.into_iter().zip(cols).collect())
    }

    /// Column `name`.
    pub fn col(&self, name: &str) -> &[f64] {
        self.0
            .get(name)
            .unwrap_or_else(|| panic!("no column {name}"))
    }

    /// Rows with `from <= t < to`.
    pub fn rows(&self, from: f64, to: f64) -> impl Iterator<Item = usize> + '_ {
        let t = self.col("t");
        (0..t.len()).filter(move |&i| t[i] >= from && t[i] < to)
    }

    /// The largest `|(c1, c2, c3)|` of the columns `prefix1..3` over the
    /// rows with `from <= t < to` (0 if none).
    pub fn max_norm3(&self, prefix: &str, from: f64, to: f64) -> f64 {
        self.rows(from, to)
            .map(|i| self.norm3(prefix, i))
            .fold(0.0, f64::max)
    }

    /// `|(c1, c2, c3)|` at row `i` of the three columns `prefix1..3`.
    pub fn norm3(&self, prefix: &str, i: usize) -> f64 {
        (1..=3)
            .map(|k| self.col(&format!("{prefix}{k}"))[i].powi(2))
            .sum::<f64>()
            .sqrt()
    }
}

/// One real-time run at a time within a test binary (hold the guard for
/// the run). Two runs at once put two sets of SCHED_FIFO loops on the
/// same CPUs at the same priorities, where a loop of one starves the
/// other's of equal rank (FIFO does not time-slice), which no deployment
/// does: a full-suite run on 2026-12-22 saw a master 51 ms late and a
/// storage shortfall of 1.5 mJ that way (`run_processes`, two of its runs
/// at once), and CI's `link_emulated` a master preempted inside its ticks
/// (which the books now charge exactly: `energy_stall.rs`, late writes).
pub fn one_run_at_a_time() -> std::sync::MutexGuard<'static, ()> {
    static ONE: std::sync::Mutex<()> = std::sync::Mutex::new(());
    ONE.lock().unwrap_or_else(|e| e.into_inner())
}
