//! The Zenoh link on loopback (127.0.0.1 only), with mutual TLS:
//! certificates made for the test by `scripts/make-certs.sh`, never
//! committed. Two sessions meet and carry a packet; a stranger whose
//! certificate the CA did not sign is refused; and `teleop run --role
//! master` / `--role slave` as separate processes teleoperate the UAV over
//! Zenoh through a link cut, with the energy bound held and every step of
//! the watchdog checked; and the wheeled robot's master and slave
//! processes teleoperate over Zenoh both ways.
#![cfg(feature = "zenoh")]

mod common;

use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::{LINK_CUT_CHECKS, finish, json, passed, teleop};

use teleop_runtime::config::{RunConfig, ZenohSection};
use teleop_runtime::link::Transport;
use teleop_runtime::link::zenoh::ZenohTransport;

fn scratch(name: &str) -> PathBuf {
    common::scratch("zenoh", name)
}

/// `dir/<ca>/` holds a CA and a certificate `name` signed by it.
fn cert(dir: &Path, ca: &str, name: &str) -> (String, String, String) {
    common::make_cert(&dir.join(ca), name)
}

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn section(
    (ca, cert, key): &(String, String, String),
    connect: &[String],
    listen: &[String],
) -> ZenohSection {
    let mut z = RunConfig::load(None).unwrap().rt.transport.zenoh;
    z.ca = ca.clone();
    z.cert = cert.clone();
    z.key = key.clone();
    z.connect = connect.to_vec();
    z.listen = listen.to_vec();
    z.robot = format!("it{}", std::process::id());
    z
}

/// Poll `t` until a frame arrives or `within` passes.
fn next_frame(t: &mut ZenohTransport, within: Duration) -> Option<Vec<u8>> {
    let until = Instant::now() + within;
    while Instant::now() < until {
        if let Some(f) = t.receive(0.0) {
            return Some(f.as_bytes().to_vec());
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    None
}

#[test]
fn sessions_meet_over_mutual_tls_and_a_stranger_is_refused() {
    let dir = scratch("mtls");
    let slave_id = cert(&dir, "lab", "slave");
    let master_id = cert(&dir, "lab", "master");
    let stranger = cert(&dir, "elsewhere", "master");
    let ep = vec![format!("tls/127.0.0.1:{}", free_port())];
    let up = "teleop/it/master_to_slave";
    let down = "teleop/it/slave_to_master";

    let mut slave = ZenohTransport::open(&section(&slave_id, &[], &ep), down, up).unwrap();
    // The stranger trusts the lab's CA (it would accept the slave), but its
    // own certificate is signed by another CA: the slave refuses it.
    let stranger_z = section(&(slave_id.0.clone(), stranger.1, stranger.2), &ep, &[]);
    let mut rogue = ZenohTransport::open(&stranger_z, up, down).unwrap();
    assert!(
        !rogue.wait_for_peer(Duration::from_secs(3)),
        "the slave accepted a certificate its CA did not sign"
    );
    assert_eq!(rogue.peers(), 0);
    let _ = rogue.send(0.0, &[0xAA; 72]);
    assert_eq!(
        next_frame(&mut slave, Duration::from_millis(500)),
        None,
        "a refused peer's frame arrived"
    );
    drop(rogue);

    // The lab's master is let in, and its frame crosses.
    let mut master = ZenohTransport::open(&section(&master_id, &ep, &[]), up, down).unwrap();
    assert!(
        master.wait_for_peer(Duration::from_secs(10)),
        "mTLS peers did not meet"
    );
    assert!(slave.wait_for_peer(Duration::from_secs(10)));
    let mut got = None;
    for _ in 0..50 {
        master.send(0.0, &[7; 72]).unwrap();
        got = next_frame(&mut slave, Duration::from_millis(100));
        if got.is_some() {
            break;
        }
    }
    assert_eq!(got.as_deref(), Some(&[7u8; 72][..]));
    slave.send(0.0, &[9; 72]).unwrap();
    assert_eq!(
        next_frame(&mut master, Duration::from_secs(5)).as_deref(),
        Some(&[9u8; 72][..])
    );
}

#[test]
fn a_master_refuses_a_slave_whose_certificate_is_not_the_labs() {
    let dir = scratch("impostor");
    let master_id = cert(&dir, "lab", "master");
    let impostor = cert(&dir, "elsewhere", "slave");
    let ep = vec![format!("tls/127.0.0.1:{}", free_port())];
    let up = "teleop/it2/master_to_slave";
    let down = "teleop/it2/slave_to_master";
    // The impostor listens with a certificate of another CA and trusts the
    // lab's CA so that the refusal is the master's.
    let imp = section(&(master_id.0.clone(), impostor.1, impostor.2), &[], &ep);
    let _impostor = ZenohTransport::open(&imp, down, up).unwrap();
    let master = ZenohTransport::open(&section(&master_id, &ep, &[]), up, down).unwrap();
    assert!(!master.wait_for_peer(Duration::from_secs(3)));
    assert_eq!(master.peers(), 0);
}

fn start(role: &str, ns: &str, dir: &Path, config: &Path, extra: &[String]) -> Child {
    Command::new(teleop())
        .args(["run", "--role", role, "--namespace", ns])
        .arg("--config")
        .arg(config)
        .arg("--out")
        .arg(dir.join(role))
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn config(dir: &Path, name: &str, id: &(String, String, String)) -> PathBuf {
    let base = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/uav_link_loss.toml"),
    )
    .unwrap();
    config_over(dir, name, id, &base)
}

/// `base` with this side's certificate, the test's robot name and a peer
/// timeout that covers a loaded host's start, as `dir/name.toml`.
fn config_over(dir: &Path, name: &str, id: &(String, String, String), base: &str) -> PathBuf {
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(
        &p,
        format!(
            "{base}\n[transport.zenoh]\nca = {:?}\ncert = {:?}\nkey = {:?}\nrobot = \"it{}\"\npeer_timeout_s = 20.0\n",
            id.0,
            id.1,
            id.2,
            std::process::id()
        ),
    )
    .unwrap();
    p
}

#[test]
fn master_and_slave_processes_teleoperate_over_zenoh_through_a_link_cut() {
    let _one = common::one_run_at_a_time();
    let dir = scratch("run");
    let ns = format!("teleop-zenoh-{}", std::process::id());
    let slave_cfg = config(&dir, "slave", &cert(&dir, "lab", "slave"));
    let master_cfg = config(&dir, "master", &cert(&dir, "lab", "master"));
    let port = free_port();
    // One time origin for every process: the operator's script and the
    // link cut (8-16 s) line up as in `teleop sim uav_link_loss`. 15 s
    // leaves time to start four processes and meet over TLS on a loaded
    // host (a start time already passed is refused, exit 2).
    let at = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64()
        + 15.0;
    let common = |extra: &[&str]| {
        let mut v = vec!["--start-at".to_owned(), format!("{at:.3}")];
        v.extend(extra.iter().map(|s| (*s).to_owned()));
        v
    };
    let recorder = start(
        "recorder",
        &ns,
        &dir,
        &slave_cfg,
        &common(&["--duration", "24.2s"]),
    );
    let plant = start(
        "plant",
        &ns,
        &dir,
        &slave_cfg,
        &common(&["--duration", "24s"]),
    );
    let listen = format!("tls/127.0.0.1:{port}");
    let slave = start(
        "slave",
        &ns,
        &dir,
        &slave_cfg,
        &common(&["--duration", "24s", "--link", "zenoh", "--listen", &listen]),
    );
    let master = start(
        "master",
        &ns,
        &dir,
        &master_cfg,
        &common(&["--duration", "24s", "--link", "zenoh", "--connect", &listen]),
    );
    let mut log = String::new();
    for (c, what) in [(plant, "plant"), (slave, "slave"), (master, "master")] {
        let (status, text) = finish(c, what, 180);
        log.push_str(&text);
        assert!(status.success(), "{log}");
    }
    let (_, text) = finish(recorder, "recorder", 180);
    log.push_str(&text);
    // The link closed the loop both ways over Zenoh, and the cut was cut.
    let m = json(&dir.join("master/loops.json"));
    let s = json(&dir.join("slave/loops.json"));
    let n = |v: &serde_json::Value, path: &[&str]| {
        let mut x = v;
        for k in path {
            x = &x[*k];
        }
        x.as_f64()
            .unwrap_or_else(|| panic!("{path:?} missing\n{log}"))
    };
    assert!(n(&m, &["counts", "master", "accepted"]) > 100.0, "{log}");
    assert!(
        n(&s, &["counts", "virtual_point", "accepted"]) > 100.0,
        "{log}"
    );
    assert!(
        n(&m, &["counts", "link", "relays", "master", "cut"]) > 1000.0,
        "{log}"
    );
    assert!(
        n(&s, &["counts", "link", "relays", "slave", "cut"]) > 500.0,
        "{log}"
    );
    for (v, side) in [(&m, "master"), (&s, "virtual_point")] {
        let refused = &v["counts"][side]["frames"]["refused"];
        assert_eq!(
            refused.as_object().map(|o| o.len()),
            Some(0),
            "{side}: {refused}\n{log}"
        );
    }
    // Every check of the scenario, from the recorder's trace.
    passed(
        &json(&dir.join("recorder/summary.json")),
        &LINK_CUT_CHECKS,
        &log,
    );
}

/// The WMR scenario over Zenoh: its own `[link]` model is the emulated
/// link's; over Zenoh the packets take the loopback's fate.
const WMR_SCENARIO: &str = "wmr_fig5_12_kin_heading_short";

/// Seconds of the WMR run over Zenoh.
const WMR_RUN: f64 = 6.0;

/// The WMR master (operator's host) and slave (robot's host) as separate
/// processes over Zenoh with mutual TLS, the plant beside the slave: each
/// side's relay carried the other's packets (sent by one relay, delivered
/// by the other to its loop), the loops accepted them, and no frame was
/// refused (one session each, the wire's kind the WMR's). Fails on a
/// relay wired to the UAV's topics (nothing sent or delivered), and on
/// a frame kind the receiver refuses (`refused` not empty).
///
/// Bounds: over loopback nothing is lost, so each side should accept
/// nearly every packet offered every 5 ms over the run's last ~5.5 s
/// (≈ 1100, measured: see the output); half of what the other side
/// sent is the bound (a loaded host's late wake-ups deliver packets in
/// bursts that the sequence gate may refuse as stale, not half of them).
#[test]
fn wmr_master_and_slave_processes_teleoperate_over_zenoh() {
    let _one = common::one_run_at_a_time();
    let dir = scratch("wmr");
    let ns = format!("teleop-zenoh-wmr-{}", std::process::id());
    let base =
        format!("[rt]\nscenario = \"{WMR_SCENARIO}\"\nseed = 1\n\n[run]\nduration = {WMR_RUN:?}\n");
    let slave_cfg = config_over(&dir, "slave", &cert(&dir, "lab", "slave"), &base);
    let master_cfg = config_over(&dir, "master", &cert(&dir, "lab", "master"), &base);
    let listen = format!("tls/127.0.0.1:{}", free_port());
    // 10 s to start three processes and meet over TLS on a loaded host.
    let at = common::unix_now() + 10.0;
    let args = |extra: &[&str]| {
        let mut v = vec![
            "--start-at".to_owned(),
            format!("{at:.3}"),
            "--duration".to_owned(),
            format!("{WMR_RUN}s"),
        ];
        v.extend(extra.iter().map(|s| (*s).to_owned()));
        v
    };
    let plant = start("plant", &ns, &dir, &slave_cfg, &args(&[]));
    let slave = start(
        "slave",
        &ns,
        &dir,
        &slave_cfg,
        &args(&["--link", "zenoh", "--listen", &listen]),
    );
    let master = start(
        "master",
        &ns,
        &dir,
        &master_cfg,
        &args(&["--link", "zenoh", "--connect", &listen]),
    );
    let mut log = String::new();
    for (c, what) in [(plant, "plant"), (slave, "slave"), (master, "master")] {
        let (status, text) = finish(c, what, 120);
        log.push_str(&text);
        assert!(status.success(), "{log}");
    }
    let m = json(&dir.join("master/loops.json"));
    let s = json(&dir.join("slave/loops.json"));
    let n = |v: &serde_json::Value, path: &[&str]| {
        path.iter()
            .fold(v, |x, k| &x[*k])
            .as_u64()
            .unwrap_or_else(|| panic!("{path:?} missing: {v}\n{log}"))
    };
    assert_eq!(m["counts"]["link"]["transport"], "zenoh", "{m}");
    assert_eq!(s["counts"]["link"]["transport"], "zenoh", "{s}");
    let mut seen = Vec::new();
    // (this side, its loop's key, its relay, the far side, its loop's key)
    for (v, side, far, far_side) in [(&m, "master", &s, "slave"), (&s, "slave", &m, "master")] {
        let relay = |v: &serde_json::Value, side: &str, k: &str| {
            n(v, &["counts", "link", "relays", side, k])
        };
        let far_sent = n(far, &["counts", far_side, "sent"]);
        let carried = relay(far, far_side, "sent");
        let delivered = relay(v, side, "delivered");
        let frames = n(v, &["counts", side, "frames", "frames"]);
        let accepted = n(v, &["counts", side, "accepted"]);
        assert!(
            carried > 0 && carried <= far_sent,
            "{far_side} relay sent {carried} of {far_sent}\n{log}"
        );
        assert!(
            delivered <= carried,
            "{side}: delivered {delivered} of {carried} sent\n{log}"
        );
        assert!(
            frames <= delivered && delivered <= frames + 10,
            "{side}: {v}"
        );
        assert!(
            2 * accepted >= far_sent,
            "{side} accepted {accepted} of {far_sent}\n{v}\n{log}"
        );
        let refused = &v["counts"][side]["frames"]["refused"];
        assert_eq!(refused, &serde_json::json!({}), "{side}: {refused}\n{log}");
        assert_eq!(v["counts"][side]["sessions"]["switches"], 0, "{side}: {v}");
        seen.push(format!(
            "{far_side} sent {far_sent}, its relay {carried}, {side}'s relay delivered {delivered}, {side} accepted {accepted}"
        ));
    }
    println!("WMR over Zenoh: {}", seen.join("; "));
}
