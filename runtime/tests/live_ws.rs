//! `teleop run --live`: a real WebSocket client (Python's `websockets`,
//! from PyPI, installed with pip if missing) connects to the run's
//! Foxglove server with the SDK's subprotocol `foxglove.sdk.v1`, reads
//! `serverInfo` and `advertise`, subscribes to two channels and decodes
//! the binary `MessageData` frames (opcode 1, subscription id u32 LE, log
//! time u64 LE, JSON payload). The channels are checked against the MCAP
//! file the same run wrote (Python's `mcap` reader), and the streamed
//! messages against its messages, byte for byte. A client that stops
//! reading must not hold the recorder up: the SDK drops that client's
//! oldest messages while another client's stream stays complete. A port
//! already taken stops the run before any loop, with exit 2 naming it.
//!
//! Nothing here asserts a duration: the checks are on what the clients
//! and the recording received.

mod common;

use common::{output_text as text, teleop};
use std::net::{SocketAddr, TcpListener};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn scratch(name: &str) -> PathBuf {
    common::scratch("live", name)
}

/// A loopback port free a moment ago (the kernel's choice).
fn free_addr() -> SocketAddr {
    let l = TcpListener::bind("127.0.0.1:0").unwrap();
    l.local_addr().unwrap()
}

fn start_run(ns: &str, dir: &Path, duration: &str, extra: &[&str]) -> Child {
    Command::new(teleop())
        .args(["run", "--duration", duration, "--namespace", ns, "--out"])
        .arg(dir.join("out"))
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Wait with a generous bound (a hung process fails the test instead of
/// hanging CI).
fn finish(mut c: Child, what: &str) -> Output {
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        if c.try_wait().unwrap().is_some() {
            return c.wait_with_output().unwrap();
        }
        if Instant::now() > deadline {
            let _ = c.kill();
            panic!("{what} did not end within 120 s");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn run_python(py: &str, script: &str, args: &[&str]) -> serde_json::Value {
    let out = Command::new(py)
        .args(["-c", script])
        .args(args)
        .output()
        .unwrap();
    assert!(out.status.success(), "python client: {}", text(&out));
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("client output is not JSON ({e}): {}", text(&out)))
}

/// The Foxglove WebSocket client: `URI TOPICS SECONDS [STALL]`.
/// Connects (retrying while the run starts), keeps `serverInfo` and every
/// advertised channel, subscribes to the comma-separated `TOPICS` (ids
/// 1, 2, …), then for `SECONDS` after the first message decodes each
/// `MessageData` frame: per topic the count, log-time span, whether every
/// payload is a JSON object whose `header.t_ns` is the frame's log time,
/// whether log times increase, the largest `header.seq` step and the
/// samples missing between the first and last `seq`, and every (log
/// time, payload) pair. With `STALL` (a number of
/// seconds), a second connection made with a 4 KiB receive buffer
/// subscribes to every channel and reads nothing for `STALL` s after
/// the first client's first message, then drains what it is sent; its
/// per-topic missing samples show whether messages were dropped.
const CLIENT_PY: &str = r#"
import json, math, socket, struct, sys, time, base64, os
from websockets.sync.client import connect
from websockets.exceptions import ConnectionClosed

uri, want, secs = sys.argv[1], sys.argv[2].split(","), float(sys.argv[3])
stall = float(sys.argv[4]) if len(sys.argv) > 4 else None
deadline = time.monotonic() + 60
ws = None
while ws is None:
    try:
        ws = connect(uri, subprotocols=["foxglove.sdk.v1"], open_timeout=2, max_size=None)
    except (OSError, TimeoutError) as e:
        if time.monotonic() > deadline:
            raise
        time.sleep(0.05)

report = {"subprotocol": ws.subprotocol, "server_info": None, "channels": {}, "topics": {}}
by_sub = {}

def new_topic():
    return {"count": 0, "first": None, "last": None, "json_ok": True, "t_ns_is_log": True,
            "increasing": True, "finite": True, "max_seq_step": 0, "missing": 0, "last_seq": None,
            "messages": []}

def take(t, log_time, payload, keep):
    t["count"] += 1
    if t["last"] is not None and log_time <= t["last"]:
        t["increasing"] = False
    t["first"] = log_time if t["first"] is None else t["first"]
    t["last"] = log_time
    try:
        v = json.loads(payload)
    except Exception:
        t["json_ok"] = False
        return
    if not isinstance(v, dict):
        t["json_ok"] = False
        return
    h = v.get("header", {})
    if h.get("t_ns") != log_time:
        t["t_ns_is_log"] = False
    seq = h.get("seq")
    if isinstance(seq, int):
        if t["last_seq"] is not None:
            t["max_seq_step"] = max(t["max_seq_step"], seq - t["last_seq"])
            t["missing"] += max(0, seq - t["last_seq"] - 1)
        t["last_seq"] = seq
    for k, x in v.items():
        if isinstance(x, list) and any(isinstance(e, (int, float)) and not math.isfinite(e) for e in x):
            t["finite"] = False
        if isinstance(x, float) and not math.isfinite(x):
            t["finite"] = False
    if keep:
        t["messages"].append([log_time, payload.decode()])

def frame(ws_bytes):
    # A client frame: FIN + text, masked (RFC 6455 5.3).
    mask = os.urandom(4)
    n = len(ws_bytes)
    head = bytes([0x81])
    if n < 126:
        head += bytes([0x80 | n])
    else:
        head += bytes([0x80 | 126]) + struct.pack(">H", n)
    return head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(ws_bytes))

stalled = None
def open_stalled(channel_ids):
    # A raw WebSocket connection with a tiny receive buffer that
    # subscribes to everything and then does not read.
    host, port = uri[len("ws://"):].split(":")
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    s.connect((host, int(port)))
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall((f"GET / HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\n"
               f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
               f"Sec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n").encode())
    buf = b""
    while b"\r\n\r\n" not in buf:
        buf += s.recv(1)
    assert buf.startswith(b"HTTP/1.1 101"), buf
    subs = [{"id": 100 + i, "channelId": c} for i, c in enumerate(channel_ids)]
    s.sendall(frame(json.dumps({"op": "subscribe", "subscriptions": subs}).encode()))
    return s, {100 + i: c for i, c in enumerate(channel_ids)}

def drain_stalled(s, subs, topic_of):
    # Read frames until the server closes; decode MessageData.
    s.settimeout(10)
    data = b""
    topics = {}
    def recv(n):
        nonlocal data
        while len(data) < n:
            chunk = s.recv(65536)
            if not chunk:
                raise EOFError
            data += chunk
        out, data = data[:n], data[n:]
        return out
    try:
        while True:
            b0, b1 = recv(2)
            n = b1 & 0x7F
            if n == 126:
                n = struct.unpack(">H", recv(2))[0]
            elif n == 127:
                n = struct.unpack(">Q", recv(8))[0]
            payload = recv(n)
            if b0 & 0x0F == 2 and payload[0] == 1:
                sub, log_time = struct.unpack_from("<IQ", payload, 1)
                topic = topic_of[subs[sub]]
                take(topics.setdefault(topic, new_topic()), log_time, payload[13:], False)
            elif b0 & 0x0F == 8:
                break
    except (EOFError, socket.timeout, ConnectionError):
        pass
    for t in topics.values():
        t.pop("messages")
    return topics

t_first = None
t_stall = None
next_sub = 1
topic_of = {}
while time.monotonic() < deadline:
    now = time.monotonic()
    if t_first is not None and now > t_first + secs:
        break
    if stall is not None and stalled is None and t_first is not None and len(topic_of) >= 5:
        stalled = open_stalled(sorted(topic_of))
        t_stall = now
    try:
        m = ws.recv(timeout=0.5)
    except TimeoutError:
        continue
    except ConnectionClosed:
        break
    if isinstance(m, str):
        j = json.loads(m)
        op = j.get("op")
        if op == "serverInfo":
            report["server_info"] = j
        elif op == "advertise":
            subs = []
            for c in j["channels"]:
                topic_of[c["id"]] = c["topic"]
                report["channels"][c["topic"]] = {
                    "id": c["id"], "encoding": c.get("encoding"),
                    "schemaName": c.get("schemaName"),
                    "schemaEncoding": c.get("schemaEncoding"), "schema": c.get("schema")}
                if c["topic"] in want:
                    by_sub[next_sub] = c["topic"]
                    subs.append({"id": next_sub, "channelId": c["id"]})
                    next_sub += 1
            if subs:
                ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
        continue
    if len(m) >= 13 and m[0] == 1:
        sub, log_time = struct.unpack_from("<IQ", m, 1)
        topic = by_sub.get(sub)
        if topic is None:
            report["unknown_subscription"] = sub
            continue
        if t_first is None:
            t_first = time.monotonic()
        take(report["topics"].setdefault(topic, new_topic()), log_time, m[13:], True)
ws.close()
if stalled is not None:
    s, subs = stalled
    while time.monotonic() < t_stall + stall:
        time.sleep(0.1)
    report["stalled"] = drain_stalled(s, subs, topic_of)
print(json.dumps(report))
"#;

/// Every channel of an MCAP file (topic → schema name, schema encoding,
/// schema text, message encoding) and its messages (log time, JSON text).
const MCAP_PY: &str = r#"
import json, sys
from mcap.reader import make_reader
out = {}
with open(sys.argv[1], "rb") as f:
    for schema, channel, message in make_reader(f).iter_messages(log_time_order=False):
        if schema is None:
            continue  # core/ROLE: binary core frames for replay, never viewed live
        t = out.setdefault(channel.topic, {
            "schemaName": schema.name, "schemaEncoding": schema.encoding,
            "schema": schema.data.decode(), "encoding": channel.message_encoding,
            "messages": {}})
        t["messages"][str(message.log_time)] = message.data.decode()
print(json.dumps(out))
"#;

const TOPICS: [(&str, &str); 5] = [
    ("haptic/state", "teleop.HapticState"),
    ("master/state", "teleop.MasterState"),
    ("uav/truth", "teleop.UavTruth"),
    ("vp/state", "teleop.VpState"),
    ("diag/loops", "teleop.LoopDiag"),
];

/// Count, log-time span and rate of a topic the client received.
fn rate(t: &serde_json::Value) -> (u64, f64, f64) {
    let n = t["count"].as_u64().unwrap_or(0);
    let span = (t["last"].as_u64().unwrap_or(0) - t["first"].as_u64().unwrap_or(0)) as f64 * 1e-9;
    let hz = if span > 0.0 {
        (n.saturating_sub(1)) as f64 / span
    } else {
        0.0
    };
    (n, span, hz)
}

/// `vp/state` samples the recorder itself lost (it wakes on each one, so
/// normally 0), from the run's summary.
fn recorder_vp_gaps(dir: &Path) -> u64 {
    let path = dir.join("out/summary.json");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let s: serde_json::Value = serde_json::from_str(&text).unwrap();
    let g = s["figures"]["recorder_gaps_vp_state"].as_f64();
    g.unwrap_or_else(|| panic!("no recorder_gaps_vp_state in {}", path.display())) as u64
}

fn check_stream(r: &serde_json::Value, topic: &str) {
    let t = &r["topics"][topic];
    assert!(t.is_object(), "no messages on `{topic}`: {}", r["channels"]);
    let (n, span, hz) = rate(t);
    eprintln!("live client: {topic}: {n} messages over {span:.2} s of log time ({hz:.0} Hz)");
    assert!(n >= 20, "{topic}: only {n} messages");
    assert_eq!(
        t["json_ok"], true,
        "{topic}: a payload is not a JSON object"
    );
    assert_eq!(
        t["t_ns_is_log"], true,
        "{topic}: log time is not header.t_ns"
    );
    assert_eq!(t["increasing"], true, "{topic}: log time did not increase");
    assert_eq!(t["finite"], true, "{topic}: a non-finite number");
}

#[test]
fn live_view_streams_the_recorded_channels_to_a_websocket_client() {
    let _one = common::one_run_at_a_time();
    let py = common::python_with(&[("websockets", "websockets"), ("mcap", "mcap")]);
    let dir = scratch("stream");
    let file = dir.join("run.mcap");
    let addr = free_addr().to_string();
    let ns = format!("live{}", std::process::id());
    let run = start_run(
        &ns,
        &dir,
        "6s",
        &["--live-addr", &addr, "--mcap", file.to_str().unwrap()],
    );
    let uri = format!("ws://{addr}");
    let r = run_python(py, CLIENT_PY, &[&uri, "vp/state,uav/truth", "2.5"]);
    let out = finish(run, "teleop run --live");
    // Exit 1 (a failing check on a noisy machine) still streams and records.
    assert!(out.status.code().is_some_and(|c| c <= 1), "{}", text(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&format!("live view on {uri}")),
        "{}",
        text(&out)
    );

    assert_eq!(r["subprotocol"], "foxglove.sdk.v1");
    let info = &r["server_info"];
    assert_eq!(info["op"], "serverInfo", "no serverInfo: {r}");
    assert_eq!(info["name"], "teleop");
    // Exactly the recorded channels, with the MCAP file's schema names,
    // encodings and schema bytes.
    let mcap = run_python(py, MCAP_PY, &[file.to_str().unwrap()]);
    let channels = r["channels"].as_object().unwrap();
    let names: Vec<&str> = TOPICS.iter().map(|(t, _)| *t).collect();
    for (topic, schema) in TOPICS {
        let c = &r["channels"][topic];
        assert!(c.is_object(), "`{topic}` not advertised: {channels:?}");
        assert_eq!(c["encoding"], "json", "{topic}");
        assert_eq!(c["schemaName"], schema, "{topic}");
        assert_eq!(c["schemaEncoding"], "jsonschema", "{topic}");
        let s: serde_json::Value = serde_json::from_str(c["schema"].as_str().unwrap()).unwrap();
        assert!(s["properties"].is_object(), "{topic}: schema {s}");
        let m = &mcap[topic];
        for k in ["schemaName", "schemaEncoding", "schema", "encoding"] {
            assert_eq!(c[k], m[k], "{topic}: `{k}` differs from the MCAP file's");
        }
    }
    for topic in channels.keys() {
        assert!(
            names.contains(&topic.as_str()) || mcap.get(topic).is_some(),
            "`{topic}` is advertised but not recorded"
        );
    }
    for topic in ["vp/state", "uav/truth"] {
        check_stream(&r, topic);
        // Each streamed message is the recorded one, byte for byte.
        let recorded = &mcap[topic]["messages"];
        for m in r["topics"][topic]["messages"].as_array().unwrap() {
            let t = m[0].as_u64().unwrap().to_string();
            assert_eq!(
                recorded[&t], m[1],
                "{topic} at {t}: streamed message differs from the recorded one"
            );
        }
    }
    // Every vp/state sample the recorder had reached the client.
    let missing = r["topics"]["vp/state"]["missing"].as_u64().unwrap();
    let lost = recorder_vp_gaps(&dir);
    assert!(
        missing <= lost,
        "vp/state: client missed {missing}, recorder lost {lost}"
    );
    assert!(
        r.get("unknown_subscription").is_none(),
        "a frame for a subscription never made: {r}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_client_that_stops_reading_never_holds_up_the_recorder() {
    let _one = common::one_run_at_a_time();
    let py = common::python_with(&[("websockets", "websockets")]);
    let dir = scratch("stall");
    let addr = free_addr().to_string();
    let ns = format!("livestall{}", std::process::id());
    // No --mcap: the live view alone.
    // 14 s unread at ~1300 messages/s overflows its queue (4096) and the
    // socket buffers between.
    let run = start_run(&ns, &dir, "20s", &["--live-addr", &addr]);
    let uri = format!("ws://{addr}");
    let r = run_python(py, CLIENT_PY, &[&uri, "vp/state", "14", "14"]);
    let out = finish(run, "teleop run --live");
    assert!(out.status.code().is_some_and(|c| c <= 1), "{}", text(&out));
    check_stream(&r, "vp/state");
    // The reading client saw every vp/state sample the recorder had
    // while the other one stalled: the recorder never waited on it.
    let lost = recorder_vp_gaps(&dir);
    let missing = r["topics"]["vp/state"]["missing"].as_u64().unwrap();
    eprintln!("reading client missed {missing} vp/state samples, the recorder lost {lost}");
    assert!(
        missing <= lost,
        "vp/state: client missed {missing}, recorder lost {lost}"
    );
    let stalled = &r["stalled"];
    assert!(stalled.is_object(), "the stalled client never ran: {r}");
    for (topic, t) in stalled.as_object().unwrap() {
        let (n, span, hz) = rate(t);
        eprintln!(
            "stalled client: {topic}: {n} messages over {span:.2} s, {hz:.0} Hz, {} missing, largest seq step {}",
            t["missing"], t["max_seq_step"]
        );
    }
    // The stalled client lost vp/state samples the recorder had passed
    // on (its queue dropped the oldest), and got newer ones after.
    let vp = &stalled["vp/state"];
    assert!(vp.is_object(), "stalled client got no vp/state: {r}");
    let dropped = vp["missing"].as_u64().unwrap_or(0);
    assert!(
        dropped > lost,
        "the stalled client missed {dropped} vp/state samples, the recorder lost {lost}: was it stalled? {vp}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_port_in_use_stops_the_run_before_any_loop_with_exit_2() {
    let _one = common::one_run_at_a_time();
    let taken = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap().to_string();
    let dir = scratch("inuse");
    let ns = format!("liveinuse{}", std::process::id());
    let run = start_run(&ns, &dir, "5s", &["--live-addr", &addr]);
    let out = finish(run, "teleop run --live-addr (taken)");
    assert_eq!(out.status.code(), Some(2), "{}", text(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(&format!("{addr} is in use")), "{}", text(&out));
    assert!(!err.contains("panicked"), "{}", text(&out));
    // Stopped before the loops: no report was written.
    assert!(!dir.join("out").exists(), "a report was written");
    drop(taken);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A `--live` WMR run: the robot's streams, its trace rows and its 3-D
/// view reach a client as they happen (the WMR's `--mcap` file is written
/// after the run, so there is no file to compare with here; the 3-D view
/// is compared with the truth stream it draws).
#[test]
fn a_wmr_run_streams_its_robot_trace_and_scene_live() {
    let _one = common::one_run_at_a_time();
    let py = common::python_with(&[("websockets", "websockets")]);
    let dir = scratch("wmr");
    let addr = free_addr().to_string();
    let ns = format!("livewmr{}", std::process::id());
    let run = start_run(
        &ns,
        &dir,
        "6s",
        &[
            "--scenario",
            "wmr_fig5_12_kin_heading_short",
            "--live-addr",
            &addr,
        ],
    );
    let uri = format!("ws://{addr}");
    let r = run_python(
        py,
        CLIENT_PY,
        &[&uri, "wmr/truth,wmr/slave,/tf,/scene,trace", "2.5"],
    );
    let out = finish(run, "teleop run --scenario wmr_* --live");
    // A 6 s run of a 130 s route: checks of the whole route may fail
    // (exit 1); the stream is what is tested here.
    assert!(out.status.code().is_some_and(|c| c <= 1), "{}", text(&out));
    for (topic, schema) in [
        ("wmr/truth", "teleop.WmrTruth"),
        ("wmr/master", "teleop.WmrMasterBooks"),
        ("wmr/slave", "teleop.WmrSlaveBooks"),
        ("diag/loops", "teleop.LoopDiag"),
        ("trace", "teleop.TraceRow"),
        ("/tf", "foxglove.FrameTransforms"),
        ("/scene", "foxglove.SceneUpdate"),
    ] {
        let c = &r["channels"][topic];
        assert_eq!(c["schemaName"], schema, "`{topic}`: {}", r["channels"]);
    }
    for topic in ["wmr/truth", "wmr/slave"] {
        check_stream(&r, topic);
    }
    let msgs = |topic: &str| -> Vec<serde_json::Value> {
        r["topics"][topic]["messages"]
            .as_array()
            .unwrap_or_else(|| panic!("no `{topic}` messages: {}", r["topics"]))
            .iter()
            .map(|m| serde_json::from_str(m[1].as_str().unwrap()).unwrap())
            .collect()
    };
    // The 3-D view draws the robot where the truth stream put it: every
    // `/tf` pose is one of the truth samples' (x, y).
    let truth: Vec<[f64; 2]> = msgs("wmr/truth")
        .iter()
        .map(|t| {
            [
                t["pose"][0].as_f64().unwrap(),
                t["pose"][1].as_f64().unwrap(),
            ]
        })
        .collect();
    let tf = msgs("/tf");
    assert!(tf.len() >= 50, "only {} /tf messages in 2.5 s", tf.len());
    for m in &tf {
        let tr = &m["transforms"][0];
        assert_eq!(tr["child_frame_id"], "wmr", "{m}");
        let x = tr["translation"]["x"].as_f64().unwrap();
        let y = tr["translation"]["y"].as_f64().unwrap();
        assert!(
            truth
                .iter()
                .any(|p| (p[0] - x).abs() < 1e-12 && (p[1] - y).abs() < 1e-12),
            "/tf pose ({x}, {y}) is no wmr/truth sample's"
        );
    }
    // Obstacles, body and sonar rays in the scene; the trace's rows with
    // the robot's columns.
    let ids: std::collections::BTreeSet<String> = msgs("/scene")
        .iter()
        .flat_map(|s| s["entities"].as_array().cloned().unwrap_or_default())
        .filter_map(|e| e["id"].as_str().map(str::to_owned))
        .collect();
    for id in ["obstacles", "wmr", "sonar"] {
        assert!(ids.contains(id), "no `{id}` entity in /scene: {ids:?}");
    }
    let rows = msgs("trace");
    assert!(rows.len() >= 20, "only {} trace rows", rows.len());
    assert!(
        rows.iter()
            .any(|row| row["x"].is_f64() && row["phi"].is_f64())
    );
    let _ = std::fs::remove_dir_all(&dir);
}
