//! One-way latency the Zenoh hop adds to a link packet, on loopback, with
//! mutual TLS, against UDP loopback measured the same way in the same run
//! (the machine's own floor).
//!
//! ```sh
//! cargo run --release --features zenoh --example zenoh_hop -- [N]
//! ```
//!
//! Two `ZenohTransport`s in one process (one listens, one connects) on
//! `tls/127.0.0.1`, configured exactly as `teleop run --link zenoh`
//! configures them; 72-byte frames every 5 ms (the link's send period),
//! the sender's `CLOCK_MONOTONIC` inside the frame; the receiver
//! busy-polls its inbox. Certificates come from `scripts/make-certs.sh` in
//! a temporary directory. Figures, not checks: see bench/README.md.

#[cfg(feature = "zenoh")]
fn main() {
    use std::net::UdpSocket;
    use std::time::{Duration, Instant};

    use teleop_runtime::config::RunConfig;
    use teleop_runtime::link::Transport;
    use teleop_runtime::link::zenoh::ZenohTransport;

    fn now_ns() -> u64 {
        let mut ts = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: a valid timespec to write.
        unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
        ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
    }
    fn pct(v: &mut [u64], p: f64) -> f64 {
        v.sort_unstable();
        v[((v.len() - 1) as f64 * p).round() as usize] as f64 / 1e3
    }

    let n: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(2000);
    let dir = std::env::temp_dir().join(format!("teleop-zenoh-hop-{}", std::process::id()));
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../scripts/make-certs.sh");
    for name in ["a", "b"] {
        let ok = std::process::Command::new("bash")
            .arg(script)
            .arg(&dir)
            .arg(name)
            .output()
            .is_ok_and(|o| o.status.success());
        assert!(ok, "make-certs.sh failed (openssl?)");
    }
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free port");
    let ep = vec![format!("tls/127.0.0.1:{port}")];
    let base = RunConfig::load(None)
        .expect("default config")
        .rt
        .transport
        .zenoh;
    let side = |name: &str, connect: &[String], listen: &[String]| {
        let mut z = base.clone();
        z.ca = dir.join("ca.pem").to_string_lossy().into_owned();
        z.cert = dir
            .join(format!("{name}.pem"))
            .to_string_lossy()
            .into_owned();
        z.key = dir
            .join(format!("{name}.key"))
            .to_string_lossy()
            .into_owned();
        z.connect = connect.to_vec();
        z.listen = listen.to_vec();
        z
    };
    let mut rx = ZenohTransport::open(&side("a", &[], &ep), "hop/back", "hop/fwd").expect("listen");
    let mut tx =
        ZenohTransport::open(&side("b", &ep, &[]), "hop/fwd", "hop/back").expect("connect");
    assert!(
        tx.wait_for_peer(Duration::from_secs(10)),
        "peers did not meet"
    );

    let udp_rx = UdpSocket::bind("127.0.0.1:0").expect("udp");
    udp_rx.set_nonblocking(true).expect("udp");
    let udp_tx = UdpSocket::bind("127.0.0.1:0").expect("udp");
    udp_tx
        .connect(udp_rx.local_addr().expect("udp"))
        .expect("udp");

    let (mut zenoh, mut udp, mut lost) = (Vec::new(), Vec::new(), 0);
    let warmup = 100;
    for k in 0..n + warmup {
        let mut frame = [0u8; 72];
        let t = now_ns();
        frame[..8].copy_from_slice(&t.to_le_bytes());
        let _ = tx.send(0.0, &frame);
        let until = Instant::now() + Duration::from_millis(100);
        let mut got = None;
        while Instant::now() < until {
            if let Some(f) = rx.receive(0.0) {
                got = Some((now_ns(), f));
                break;
            }
            std::hint::spin_loop();
        }
        match got {
            Some((arrive, f)) if k >= warmup => {
                let sent = u64::from_le_bytes(f.as_bytes()[..8].try_into().expect("8 bytes"));
                zenoh.push(arrive - sent);
            }
            Some(_) => {}
            None => lost += 1,
        }
        let t = now_ns();
        let _ = udp_tx.send(&t.to_le_bytes());
        let mut buf = [0u8; 72];
        loop {
            if let Ok(8) = udp_rx.recv(&mut buf) {
                if k >= warmup {
                    udp.push(now_ns() - u64::from_le_bytes(buf[..8].try_into().expect("8")));
                }
                break;
            }
            std::hint::spin_loop();
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let _ = std::fs::remove_dir_all(&dir);
    println!(
        "one-way latency on loopback, {} frames of 72 bytes every 5 ms, busy-polled (µs):",
        zenoh.len()
    );
    println!("| path | p50 | p90 | p99 | max |\n|---|---|---|---|---|");
    for (name, v) in [
        ("UDP loopback (baseline)", &mut udp),
        ("Zenoh TLS hop", &mut zenoh),
    ] {
        let max = *v.iter().max().unwrap_or(&0) as f64 / 1e3;
        println!(
            "| {name} | {:.1} | {:.1} | {:.1} | {max:.1} |",
            pct(v, 0.5),
            pct(v, 0.9),
            pct(v, 0.99)
        );
    }
    println!("Zenoh frames not seen within 100 ms: {lost}");
}

#[cfg(not(feature = "zenoh"))]
fn main() {
    eprintln!("build with --features zenoh");
    std::process::exit(2);
}
