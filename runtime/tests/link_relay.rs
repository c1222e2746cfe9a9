//! The link between the loops, through real iceoryx2: a loop's packets
//! → relay (wire format v1) → transport → relay → the receiving loop's
//! decoder. On simulated time, so every figure is exact.

use teleop_link::wire::{Direction, Reason, SampleKind, WIRE_LEN, encode};
use teleop_runtime::link::{
    ChannelTransport, LinkReceiver, Outbound, Relay, SendError, Transport, TransportStats,
};
use teleop_sim::channel::{ChannelParams, Direction as ChannelDirection};
use teleop_topics::{UpSample, WireFrame, open_node, streams};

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
        ChannelDirection::MasterToSlave.rng(1),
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
    );
    // Ten packets 5 ms apart from t = 1 s; the relay runs every 1 ms.
    let mut got = Vec::new();
    for k in 0..400u64 {
        let t = 1.0 + k as f64 * 1e-3;
        if k % 5 == 0 && k < 50 {
            let q = [k as f64 * 1e-3, 0.0, 0.0];
            master_out
                .publish(
                    ns(t),
                    UpSample {
                        q,
                        ..Default::default()
                    },
                )
                .unwrap();
        }
        relay.pump(t);
        while let Some(p) = slave_in.receive() {
            got.push((t, p));
        }
    }
    assert_eq!(got.len(), 10, "every packet arrives once");
    for (i, (t_arrive, p)) in got.iter().enumerate() {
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
            ChannelDirection::MasterToSlave.rng(1),
        )
        .unwrap(),
        Some(node.publisher(&streams::SLAVE_FROM_MASTER).unwrap()),
    );
    relay.set_cut(2.0, 3.0);
    let mut slave_in = LinkReceiver::new(
        node.subscriber(&streams::SLAVE_FROM_MASTER).unwrap(),
        Direction::Up,
        SampleKind::Position,
    );
    let mut seqs = Vec::new();
    for k in 0..40 {
        let t = 1.0 + f64::from(k) * 0.1;
        master_out.publish(ns(t), UpSample::default()).unwrap();
        relay.pump(t + 1e-3);
        while let Some(p) = slave_in.receive() {
            seqs.push(p.seq);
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

#[test]
fn malformed_frames_are_refused_by_reason_and_never_reach_the_loop() {
    let ns_ = namespace("relay-hostile");
    let node = open_node(&ns_, "t").unwrap();
    let good = UpSample {
        header: teleop_topics::Header { seq: 5, t_ns: 10 },
        q: [0.1, 0.2, 0.3],
        ..Default::default()
    };
    let bytes = encode(&good.to_packet()).unwrap().to_vec();
    let mut truncated = bytes.clone();
    truncated.truncate(40);
    let mut flipped = bytes.clone();
    flipped[33] ^= 0x10;
    let mut version = bytes.clone();
    version[4] = 9;
    let mut wrong_way = teleop_topics::DownSample {
        header: teleop_topics::Header { seq: 6, t_ns: 11 },
        ..Default::default()
    }
    .to_packet();
    wrong_way.seq = 6;
    let wrong_way = encode(&wrong_way).unwrap().to_vec();
    let frames = vec![
        truncated,
        flipped,
        version,
        wrong_way,
        vec![0u8; 0],
        b"GET / HTTP/1.1\r\n".to_vec(),
        bytes.clone(),
    ];
    let mut relay = Relay::<UpSample, _>::new(
        "hostile",
        None,
        Scripted(frames),
        Some(node.publisher(&streams::SLAVE_FROM_MASTER).unwrap()),
    );
    let mut slave_in = LinkReceiver::new(
        node.subscriber(&streams::SLAVE_FROM_MASTER).unwrap(),
        Direction::Up,
        SampleKind::Position,
    );
    relay.pump(1.0);
    let mut got = Vec::new();
    while let Some(p) = slave_in.receive() {
        got.push(p);
    }
    assert_eq!(got.len(), 1, "only the valid packet");
    assert_eq!(got[0].seq, 5);
    let c = slave_in.counts();
    assert_eq!(c.frames, 7);
    assert_eq!(c.rejected.total(), 6);
    assert_eq!(
        c.rejected.get(Reason::Truncated),
        3,
        "40 bytes, 0 bytes, 16 bytes"
    );
    assert_eq!(c.rejected.get(Reason::BadChecksum), 1);
    assert_eq!(c.rejected.get(Reason::WrongVersion), 1);
    assert_eq!(c.rejected.get(Reason::WrongDirection), 1);
    assert_eq!(WIRE_LEN, 72);
}
