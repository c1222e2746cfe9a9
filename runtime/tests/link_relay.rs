//! The link between the loops, through real iceoryx2: a loop's packets
//! → relay (wire format v2) → transport → relay → the receiving loop's
//! decoder (and, for sessions, the slave's core). On simulated time, so
//! every figure is exact; sessions come from the seed.

use teleop_link::wire::{Direction, Reason, SampleKind, WIRE_LEN, encode};
use teleop_runtime::link::session::seeded;
use teleop_runtime::link::{
    ChannelTransport, EchoSource, LinkReceiver, Outbound, Relay, SendError, Transport,
    TransportStats,
};
use teleop_sim::channel::{ChannelParams, LinkStream};
use teleop_topics::{DownSample, LinkEcho, UpSample, WireFrame, open_node, streams};

/// The master's and the slave's sessions in these tests.
fn master_session() -> u64 {
    seeded(1, "master")
}
fn slave_session() -> u64 {
    seeded(1, "slave")
}

/// An up sample of the master's session, no echo.
fn up(q: [f64; 3]) -> UpSample {
    UpSample {
        link: LinkEcho {
            session: master_session(),
            ..LinkEcho::default()
        },
        q,
        ..Default::default()
    }
}

fn namespace(test: &str) -> String {
    format!("teleop-test-{}-{test}", std::process::id())
}

fn params(toml: &str) -> ChannelParams {
    toml::from_str(toml).unwrap()
}

fn ns(t: f64) -> u64 {
    (t * 1e9).round() as u64
}

#[test]
fn packets_cross_the_emulated_link_after_their_delay_and_decode() {
    let ns_ = namespace("relay-delay");
    let node = open_node(&ns_, "t").unwrap();
    let mut master_out = node.publisher(&streams::MASTER_TO_SLAVE).unwrap();
    let transport = ChannelTransport::new(
        params(
            "send_period = 0.005\ndelay = { kind = \"constant\", delay = 0.15 }\nloss = { kind = \"none\" }\nduplicate_probability = 0.0",
        ),
        Direction::Up.rng(1),
    )
    .unwrap();
    let mut relay = Relay::new(
        "master_to_slave",
        Some(node.subscriber(&streams::MASTER_TO_SLAVE).unwrap()),
        transport,
        Some(node.publisher(&streams::SLAVE_FROM_MASTER).unwrap()),
    );
    let mut slave_in = LinkReceiver::new(
        node.subscriber(&streams::SLAVE_FROM_MASTER).unwrap(),
        Direction::Up,
        SampleKind::Position,
        slave_session(),
    );
    // Ten packets 5 ms apart from t = 1 s; the relay runs every 1 ms.
    let mut got = Vec::new();
    for k in 0..400u64 {
        let t = 1.0 + k as f64 * 1e-3;
        if k % 5 == 0 && k < 50 {
            let q = [k as f64 * 1e-3, 0.0, 0.0];
            master_out.publish(ns(t), up(q)).unwrap();
        }
        relay.pump(t);
        while let Some(r) = slave_in.receive() {
            got.push((t, r.packet));
        }
    }
    assert_eq!(got.len(), 10, "every packet arrives once");
    for (i, (t_arrive, p)) in got.iter().enumerate() {
        assert_eq!(p.session, master_session());
        assert_eq!(p.seq, i as u64 + 1, "in order, the sender's numbers");
        let sent = p.t_ns as f64 * 1e-9;
        let delay = t_arrive - sent;
        assert!((0.15 - 1e-9..0.1515).contains(&delay), "delay {delay}");
        assert_eq!(p.sample[0], (i * 5) as f64 * 1e-3);
    }
    let s = relay.stats();
    assert_eq!(
        (s.taken, s.sent, s.delivered, s.transport.lost),
        (10, 10, 10, 0)
    );
    assert_eq!(slave_in.counts().rejected.total(), 0);
}

#[test]
fn a_cut_drops_what_is_sent_inside_it_and_counts_it() {
    let ns_ = namespace("relay-cut");
    let node = open_node(&ns_, "t").unwrap();
    let mut master_out = node.publisher(&streams::MASTER_TO_SLAVE).unwrap();
    let mut relay = Relay::new(
        "master_to_slave",
        Some(node.subscriber(&streams::MASTER_TO_SLAVE).unwrap()),
        ChannelTransport::new(
            params("delay = { kind = \"constant\", delay = 0.0 }\nloss = { kind = \"none\" }\nduplicate_probability = 0.0"),
            Direction::Up.rng(1),
        )
        .unwrap(),
        Some(node.publisher(&streams::SLAVE_FROM_MASTER).unwrap()),
    );
    relay.set_cut(2.0, 3.0);
    let mut slave_in = LinkReceiver::new(
        node.subscriber(&streams::SLAVE_FROM_MASTER).unwrap(),
        Direction::Up,
        SampleKind::Position,
        slave_session(),
    );
    let mut seqs = Vec::new();
    for k in 0..40 {
        let t = 1.0 + f64::from(k) * 0.1;
        master_out.publish(ns(t), up([0.0; 3])).unwrap();
        relay.pump(t + 1e-3);
        while let Some(r) = slave_in.receive() {
            seqs.push(r.packet.seq);
        }
    }
    // Sent at 2.0, 2.1, ... 2.9 (seqs 11-20) are cut.
    assert_eq!(relay.stats().cut, 10);
    assert_eq!(seqs.len(), 30);
    assert!(seqs.iter().all(|s| !(11..=20).contains(s)), "{seqs:?}");
}

/// A network that delivers what a test scripts: hostile or broken frames.
struct Scripted(Vec<Vec<u8>>);

impl Transport for Scripted {
    fn send(&mut self, _: f64, _: &[u8]) -> Result<(), SendError> {
        Ok(())
    }
    fn receive(&mut self, _: f64) -> Option<WireFrame> {
        if self.0.is_empty() {
            return None;
        }
        WireFrame::from_bytes(&self.0.remove(0))
    }
    fn stats(&self) -> TransportStats {
        TransportStats::default()
    }
}

/// `frames` delivered by a scripted network to the slave's relay at 1 s:
/// the slave's receiver, ready to read them.
fn delivered(node: &teleop_topics::Node, frames: Vec<Vec<u8>>) -> LinkReceiver {
    let mut relay = Relay::<UpSample, _>::new(
        "scripted",
        None,
        Scripted(frames),
        Some(node.publisher(&streams::SLAVE_FROM_MASTER).unwrap()),
    );
    let slave_in = LinkReceiver::new(
        node.subscriber(&streams::SLAVE_FROM_MASTER).unwrap(),
        Direction::Up,
        SampleKind::Position,
        slave_session(),
    );
    relay.pump(1.0);
    slave_in
}

#[test]
fn malformed_frames_are_refused_by_reason_and_never_reach_the_loop() {
    let ns_ = namespace("relay-hostile");
    let node = open_node(&ns_, "t").unwrap();
    let good = UpSample {
        header: teleop_topics::Header { seq: 5, t_ns: 10 },
        ..up([0.1, 0.2, 0.3])
    };
    let bytes = encode(&good.to_packet()).unwrap().to_vec();
    let mut truncated = bytes.clone();
    truncated.truncate(40);
    let mut flipped = bytes.clone();
    flipped[33] ^= 0x10;
    let mut version = bytes.clone();
    version[4] = 9;
    let mut wrong_way = DownSample {
        header: teleop_topics::Header { seq: 6, t_ns: 11 },
        link: LinkEcho {
            session: slave_session(),
            ..LinkEcho::default()
        },
        ..Default::default()
    }
    .to_packet();
    wrong_way.seq = 6;
    let wrong_way = encode(&wrong_way).unwrap().to_vec();
    // A teleop from before sessions: the same packet in wire format v1
    // (72 bytes, no session), and a v2 packet of session 0.
    let mut v1 = bytes[..8].to_vec();
    v1[4] = 1;
    v1.extend_from_slice(&bytes[16..72]); // seq .. energy
    v1.extend_from_slice(&bytes[104..108]); // flags
    let crc = teleop_link::wire::crc::crc32(&v1);
    v1.extend_from_slice(&crc.to_le_bytes());
    assert_eq!(v1.len(), 72);
    let mut session0 = bytes.clone();
    session0[8..16].fill(0);
    let crc = teleop_link::wire::crc::crc32(&session0[..WIRE_LEN - 4]);
    session0[WIRE_LEN - 4..].copy_from_slice(&crc.to_le_bytes());
    let frames = vec![
        truncated,
        flipped,
        version,
        wrong_way,
        vec![0u8; 0],
        b"GET / HTTP/1.1\r\n".to_vec(),
        v1,
        session0,
        bytes.clone(),
    ];
    let mut slave_in = delivered(&node, frames);
    let mut got = Vec::new();
    while let Some(r) = slave_in.receive() {
        got.push(r.packet);
    }
    assert_eq!(got.len(), 1, "only the valid packet");
    assert_eq!(got[0].seq, 5);
    let c = slave_in.counts();
    assert_eq!(c.frames, 9);
    assert_eq!(c.rejected.total(), 8);
    assert_eq!(c.rejected.get(Reason::Truncated), 2, "40 bytes, 0 bytes");
    assert_eq!(c.rejected.get(Reason::BadMagic), 1, "the HTTP request");
    assert_eq!(c.rejected.get(Reason::BadChecksum), 1);
    assert_eq!(c.rejected.get(Reason::WrongVersion), 2, "version 9 and v1");
    assert_eq!(c.rejected.get(Reason::ZeroSession), 1);
    assert_eq!(c.rejected.get(Reason::WrongDirection), 1);
    assert_eq!(WIRE_LEN, 112);
}

/// A restarted master through the whole receiving chain (relay →
/// decoder → the slave's core): the old master's packets, the new one's
/// (numbered from 1 again), then a packet of the old session replayed with
/// a number above them all, carrying the re-engage flag. The new session
/// is taken from its first packet, the switch stops the slave until the
/// operator re-engages, and the replay is refused: counted, and neither
/// its sample nor its flag used.
#[test]
fn a_replayed_packet_of_a_retired_session_is_refused() {
    use teleop_roles::Nanos;
    use teleop_roles::uav::{VeInputs, VirtualEnvironment};
    use teleop_runtime::config::RunConfig;
    use teleop_runtime::loops::virtual_point::up_packet;
    let ns_ = namespace("relay-replay");
    let node = open_node(&ns_, "t").unwrap();
    let old = seeded(1, "first master");
    let new = seeded(1, "second master");
    let packet = |session: u64, seq: u64, q: f64, flags: u32| {
        let u = UpSample {
            header: teleop_topics::Header { seq, t_ns: ns(1.0) },
            link: LinkEcho {
                session,
                ..LinkEcho::default()
            },
            q: [q, 0.0, 0.0],
            flags,
            ..Default::default()
        };
        encode(&u.to_packet()).unwrap().to_vec()
    };
    let reengage = teleop_link::wire::flags::REENGAGE;
    let frames = vec![
        packet(old, 100, 0.01, 0),
        packet(old, 101, 0.01, 0),
        packet(new, 1, 0.02, 0),
        packet(old, 102, -0.03, reengage),
        packet(new, 2, 0.02, 0),
    ];
    let mut slave_in = delivered(&node, frames);
    let cfg = RunConfig::load(None).unwrap();
    let mut core =
        VirtualEnvironment::new(&cfg.scenario.ve_settings(), Nanos::from_secs(1.0)).unwrap();
    let mut inputs = VeInputs::default();
    while let Some(r) = slave_in.receive() {
        let p = r.packet;
        inputs.packets.push(up_packet(
            p.session,
            p.seq,
            p.origin_t_ns,
            &p.sample,
            p.flags,
        ));
    }
    assert_eq!(
        inputs.packets.len(),
        5,
        "all five are well-formed v2 packets"
    );
    let tick = core.tick(Nanos::from_secs(1.01), &inputs);
    let c = core.counts();
    assert_eq!((c.received, c.accepted, c.rejected), (5, 4, 1), "{c:?}");
    let l = core.sessions();
    assert_eq!((l.gate().switches(), l.gate().refused()), (1, 1));
    assert_eq!(l.rows()[1].id, new);
    assert_eq!(l.rows()[1].before_first_accept, 0);
    assert_eq!(tick.echo, Some(4), "the new master's packet 2 is echoed");
    // Awaiting re-engage (code 3): the replay's flag was not taken.
    assert_eq!(
        tick.state.link_state,
        teleop_control::watchdog::LinkState::AwaitingReengage
    );
    assert_eq!(core.watchdog().trips(), 1);
}

/// Both directions of the emulated link on simulated time, the slave
/// echoing the newest `q(k)` it accepted: the master's round trips are
/// the two channel delays (0.10 s up, 0.15 s down) plus at most one relay
/// period (1 ms) of delivery lateness on each side, whatever the slave's
/// holding time (the echo's age takes it out), and one per echoed packet.
#[test]
fn the_master_measures_the_round_trip_from_the_slaves_echoes() {
    let ns_ = namespace("relay-rtt");
    let node = open_node(&ns_, "t").unwrap();
    let channel = |delay: f64, dir: Direction| {
        ChannelTransport::new(
            params(&format!(
                "send_period = 0.005\ndelay = {{ kind = \"constant\", delay = {delay} }}\nloss = {{ kind = \"none\" }}\nduplicate_probability = 0.0"
            )),
            dir.rng(1),
        )
        .unwrap()
    };
    let mut master_out = node.publisher(&streams::MASTER_TO_SLAVE).unwrap();
    let mut slave_out = node.publisher(&streams::SLAVE_TO_MASTER).unwrap();
    let mut relay_up = Relay::new(
        "master_to_slave",
        Some(node.subscriber(&streams::MASTER_TO_SLAVE).unwrap()),
        channel(0.10, Direction::Up),
        Some(node.publisher(&streams::SLAVE_FROM_MASTER).unwrap()),
    );
    let mut relay_down = Relay::new(
        "slave_to_master",
        Some(node.subscriber(&streams::SLAVE_TO_MASTER).unwrap()),
        channel(0.15, Direction::Down),
        Some(node.publisher(&streams::MASTER_FROM_SLAVE).unwrap()),
    );
    let mut slave_in = LinkReceiver::new(
        node.subscriber(&streams::SLAVE_FROM_MASTER).unwrap(),
        Direction::Up,
        SampleKind::Position,
        slave_session(),
    );
    let mut master_in = LinkReceiver::new(
        node.subscriber(&streams::MASTER_FROM_SLAVE).unwrap(),
        Direction::Down,
        SampleKind::Feedback,
        master_session(),
    );
    let mut echo = EchoSource::new();
    let mut sent_up = 0;
    for k in 0..2000u64 {
        let t = 1.0 + k as f64 * 1e-3;
        if k.is_multiple_of(5) && k < 1500 {
            master_out.publish(ns(t), up([0.0; 3])).unwrap();
            sent_up += 1;
        }
        relay_up.pump(t);
        while let Some(r) = slave_in.receive() {
            echo.accepted(&r.packet, r.received_ns);
        }
        // The slave sends every 7 ms: it holds each echo 0-6 ms.
        if k.is_multiple_of(7) {
            let d = DownSample {
                link: echo.link(slave_session(), ns(t)),
                ..Default::default()
            };
            slave_out.publish(ns(t), d).unwrap();
        }
        relay_down.pump(t);
        while master_in.receive().is_some() {}
    }
    let h = master_in.counts().round_trip;
    // Every 5 ms packet is echoed by the next 7 ms packet at most once:
    // about 5/7 of them carry a new echo.
    assert!(h.count() > sent_up / 2, "{} of {sent_up}", h.count());
    let (min, max) = (h.min() as f64 * 1e-9, h.max() as f64 * 1e-9);
    assert!(min >= 0.25 - 1e-6, "min {min}");
    assert!(max <= 0.25 + 2e-3 + 1e-6, "max {max}");
    // The slave measured nothing: the master's packets echo nothing.
    assert_eq!(slave_in.counts().round_trip.count(), 0);
}
