//! Both directions of a mutual-TLS Zenoh link at full rate, in two
//! processes on loopback: the test that catches zenoh-link-tls 1.10.2's
//! unsound `UnsafeCell` (zenoh issue #2557; fixed by the patched copy in
//! `third_party/zenoh-link-tls`).
//!
//! What it catches: upstream hands one `TlsStream` to a reading and a
//! writing task at once. Each read runs rustls's `process_new_packets`,
//! which parks `Err(HandshakeNotComplete)` in the connection's state while
//! it decrypts; a write on another tokio worker calls `check_error` on the
//! same state at the same time. Seen as: a write refused with "handshake
//! not complete" (the link closes and Zenoh reconnects), or a torn read of
//! the state whose derived `Clone` meets an impossible discriminant and
//! traps (`SIGILL` in `rustls::Error::clone`, the core dump of the issue),
//! or any other corruption of rustls's buffers. The teleoperation's own
//! 1 kHz packets both ways hit it about once a minute; here each side
//! sends as fast as Zenoh takes frames and reads everything that comes, so
//! the race window opens thousands of times a second.
//!
//! Failing: any child that dies by a signal, exits non-zero, loses its
//! peer once it met it (a link closed under it), or stops receiving. With
//! upstream's crate (drop the `[patch.crates-io]` line of the workspace
//! `Cargo.toml`) this test fails: see the closing note of the issue and
//! `third_party/zenoh-link-tls/PATCH.md` for the counts.
//!
//! The child is this test binary run again with `STRESS_SIDE` set (the
//! `stress_side` test does nothing without it), so no other binary is
//! built for it.
#![cfg(feature = "zenoh")]

mod common;

use std::net::TcpListener;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use teleop_runtime::config::{RunConfig, ZenohSection};
use teleop_runtime::link::Transport;
use teleop_runtime::link::zenoh::ZenohTransport;

/// Rounds of two fresh processes each (a new TLS session each round).
const ROUNDS: usize = 3;
/// How long both sides send at full rate in one round.
const BLAST: Duration = Duration::from_secs(6);
/// How long a side keeps its session after its blast.
const LINGER: Duration = Duration::from_secs(1);
/// The child's environment: `listen` or `connect`, and its settings.
const SIDE: &str = "STRESS_SIDE";
const ENDPOINT: &str = "STRESS_ENDPOINT";
const CERTS: &str = "STRESS_CERTS";
const ROBOT: &str = "STRESS_ROBOT";

/// One side of the link, in a child process: meet the peer, then send and
/// receive as fast as possible for [`BLAST`], watching the peer count.
/// Prints one `stress:` line with its counts. Does nothing in the parent.
#[test]
fn stress_side() {
    let Ok(side) = std::env::var(SIDE) else {
        return;
    };
    let env = |k: &str| std::env::var(k).unwrap_or_else(|_| panic!("{k} unset"));
    let (endpoint, certs, robot) = (env(ENDPOINT), env(CERTS), env(ROBOT));
    let name = if side == "listen" { "slave" } else { "master" };
    let mut z: ZenohSection = RunConfig::load(None).unwrap().rt.transport.zenoh;
    let certs = Path::new(&certs);
    z.ca = certs.join("ca.pem").to_string_lossy().into_owned();
    z.cert = certs
        .join(format!("{name}.pem"))
        .to_string_lossy()
        .into_owned();
    z.key = certs
        .join(format!("{name}.key"))
        .to_string_lossy()
        .into_owned();
    z.robot = robot;
    let (out, inn) = if side == "listen" {
        z.listen = vec![endpoint];
        ("down", "up")
    } else {
        z.connect = vec![endpoint];
        ("up", "down")
    };
    let key = |d: &str| teleop_runtime::link::zenoh::key(&z, d);
    let mut t = ZenohTransport::open(&z, &key(out), &key(inn)).expect("open");
    assert!(t.wait_for_peer(Duration::from_secs(60)), "no peer");
    let (mut sent, mut refused, mut received, mut lost_peer) = (0u64, 0u64, 0u64, 0u64);
    let mut frame = [0u8; 72];
    let start = Instant::now();
    let mut next_look = start;
    while start.elapsed() < BLAST {
        for _ in 0..32 {
            frame[..8].copy_from_slice(&sent.to_le_bytes());
            match t.send(0.0, &frame) {
                Ok(()) => sent += 1,
                Err(_) => refused += 1,
            }
        }
        while t.receive(0.0).is_some() {
            received += 1;
        }
        if Instant::now() >= next_look {
            // A peer count of zero after the meeting: the link under the
            // session was closed (by a refused write or a read error).
            if t.peers() == 0 {
                lost_peer += 1;
                eprintln!("stress: no peer at {:?}", start.elapsed());
            }
            next_look += Duration::from_millis(5);
        }
    }
    // Stay until the peer, which met us a little later, has ended its
    // blast too: leaving now would look like a lost link to it.
    std::thread::sleep(LINGER);
    println!(
        "stress: side={side} sent={sent} refused={refused} received={received} lost_peer={lost_peer}"
    );
}

fn spawn_side(side: &str, endpoint: &str, certs: &Path, robot: &str) -> Child {
    Command::new(std::env::current_exe().unwrap())
        .args(["--exact", "stress_side", "--nocapture", "--test-threads=1"])
        .env(SIDE, side)
        .env(ENDPOINT, endpoint)
        .env(CERTS, certs)
        .env(ROBOT, robot)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// The counts a child printed, by name.
fn counts(log: &str) -> Option<Vec<(String, u64)>> {
    // The harness prints `test stress_side ... ` on the same line.
    let line = log
        .lines()
        .find_map(|l| Some(&l[l.find("stress: ")? + 8..]))?;
    Some(
        line.split_whitespace()
            .filter_map(|kv| kv.split_once('='))
            .filter_map(|(k, v)| Some((k.to_owned(), v.parse().ok()?)))
            .collect(),
    )
}

#[test]
fn a_mutual_tls_link_survives_both_directions_at_full_rate() {
    common::allow_core_dumps();
    let dir = common::scratch("zenoh-stress", "tls");
    let certs = dir.join("lab");
    for name in ["slave", "master"] {
        common::make_cert(&certs, name);
    }
    let mut failures = Vec::new();
    let mut summary = String::new();
    for round in 0..ROUNDS {
        let port = TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let endpoint = format!("tls/127.0.0.1:{port}");
        let robot = format!("stress{}r{round}", std::process::id());
        let listen = spawn_side("listen", &endpoint, &certs, &robot);
        let connect = spawn_side("connect", &endpoint, &certs, &robot);
        for (child, side) in [(listen, "listen"), (connect, "connect")] {
            let what = format!("round {round} {side}");
            let (status, text) = common::finish(child, &what, 120);
            let c = counts(&text).unwrap_or_default();
            let get = |k: &str| c.iter().find(|(n, _)| n == k).map(|(_, v)| *v);
            summary.push_str(&format!("{what}: {status}, {c:?}\n"));
            let broken = !status.success()
                || get("lost_peer") != Some(0)
                || get("received").is_none_or(|r| r < 1000);
            if broken {
                failures.push(text);
            }
        }
    }
    eprintln!("{summary}");
    assert!(
        failures.is_empty(),
        "{} of {} processes broke the link or died:\n{summary}\n{}",
        failures.len(),
        2 * ROUNDS,
        failures.join("\n")
    );
}
