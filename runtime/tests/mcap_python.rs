//! MCAP recordings of `teleop sim` and `teleop run`, opened with Python's
//! `mcap` reader (PyPI package `mcap`, installed into the tests' Python
//! virtual environment if missing: `common::python_with`): the channels,
//! their JSON Schemas, message counts, JSON that decodes, log times that
//! never step back per channel, and the metadata (config, git revision).
//! The 3-D channels parse strictly as Foxglove's own published message
//! definitions (`foxglove-schemas-protobuf`). A recording to a full disk
//! (`/dev/full`) ends with an error naming the file.

mod common;

use common::{output_text as text, teleop};
use std::path::{Path, PathBuf};
use std::process::Command;

fn scratch(name: &str) -> PathBuf {
    common::scratch("mcap", name)
}

/// Python 3 with the `mcap` package.
fn python_with_mcap() -> &'static str {
    common::python_with(&[("mcap.reader", "mcap")])
}

/// Parses every `/tf` and `/scene` message into Foxglove's own published
/// message definitions (PyPI `foxglove-schemas-protobuf`, the schemas
/// Foxglove's 3-D panel reads) with protobuf's strict JSON parser: an
/// unknown field name, a wrong type or a wrong nesting is an error. The
/// one translation: Foxglove's JSON encoding writes times and durations as
/// `{sec, nsec}`, protobuf's JSON mapping as RFC 3339 and `"Ns"` strings.
/// Prints the messages parsed per channel.
const FOXGLOVE_PY: &str = r#"
import datetime, json, sys
from mcap.reader import make_reader
from google.protobuf import json_format
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

def protobuf_times(v, key=None):
    if isinstance(v, dict):
        if set(v) == {"sec", "nsec"}:
            s, n = v["sec"], v["nsec"]
            if key == "lifetime":
                return f"{s}.{n:09d}s"
            t = datetime.datetime.fromtimestamp(s, datetime.timezone.utc)
            return t.strftime("%Y-%m-%dT%H:%M:%S") + f".{n:09d}Z"
        return {k: protobuf_times(x, k) for k, x in v.items()}
    if isinstance(v, list):
        return [protobuf_times(x, key) for x in v]
    return v

types = {"foxglove.FrameTransforms": FrameTransforms, "foxglove.SceneUpdate": SceneUpdate}
counts = {}
for schema, channel, message in make_reader(open(sys.argv[1], "rb")).iter_messages():
    if schema is not None and schema.name in types:
        d = protobuf_times(json.loads(message.data))
        try:
            json_format.ParseDict(d, types[schema.name](), ignore_unknown_fields=False)
        except json_format.ParseError as e:
            sys.exit(f"{channel.topic} at {message.log_time}: {e}")
        counts[channel.topic] = counts.get(channel.topic, 0) + 1
print(json.dumps(counts))
"#;

/// [`FOXGLOVE_PY`] on `path`.
fn foxglove_check(path: &Path) -> std::process::Output {
    let py = common::python_with(&[
        ("mcap.reader", "mcap"),
        ("foxglove_schemas_protobuf", "foxglove-schemas-protobuf"),
    ]);
    Command::new(py)
        .args(["-c", FOXGLOVE_PY])
        .arg(path)
        .output()
        .unwrap()
}

/// Every 3-D message of `path` is a valid Foxglove message (see
/// [`FOXGLOVE_PY`]); there are some on both channels.
fn check_foxglove_decodes(path: &Path) {
    let out = foxglove_check(path);
    assert!(
        out.status.success(),
        "a 3-D message of {} is no Foxglove message: {}",
        path.display(),
        text(&out)
    );
    let counts: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for topic in ["/tf", "/scene"] {
        assert!(
            counts[topic].as_u64().unwrap_or(0) > 0,
            "no {topic} parsed: {counts}"
        );
    }
}

/// Reads an MCAP file with Python's reader and prints one JSON report:
/// per topic the schema's name and encodings, the count, whether every
/// message decodes as a JSON object, whether log times never step back
/// (per publisher: `diag/loops` carries every loop's samples, told apart
/// by their `name`, each on its own clock tick), and the metadata records.
const CHECK_PY: &str = r#"
import json, sys
from mcap.reader import make_reader
topics = {}
with open(sys.argv[1], "rb") as f:
    r = make_reader(f)
    for schema, channel, message in r.iter_messages(log_time_order=False):
        if schema is None:
            # A schemaless binary channel (a core's tick frames, core/ROLE):
            # its encoding and count, and that each frame starts with its
            # log time (the tick's `now`, u64 little-endian).
            b = topics.setdefault(channel.topic, {
                "schema": None, "message_encoding": channel.message_encoding,
                "count": 0, "now_is_log": True,
            })
            b["count"] += 1
            if int.from_bytes(message.data[:8], "little") != message.log_time:
                b["now_is_log"] = False
            continue
        t = topics.setdefault(channel.topic, {
            "schema": schema.name, "schema_encoding": schema.encoding,
            "message_encoding": channel.message_encoding, "count": 0,
            "decodes": True, "monotonic": True, "last": {}, "publish_is_log": True,
            "schema_ok": True,
        })
        if t["count"] == 0:
            s = json.loads(schema.data)
            t["schema_ok"] = s.get("type") == "object" and bool(s.get("properties"))
            t["keys"] = sorted(s.get("properties", {}).keys())
        t["count"] += 1
        v = None
        try:
            v = json.loads(message.data)
            if not isinstance(v, dict) or sorted(v.keys()) != t["keys"]:
                t["decodes"] = False
        except Exception:
            t["decodes"] = False
        who = v.get("name", "") if isinstance(v, dict) else ""
        if message.log_time < t["last"].get(who, -1):
            t["monotonic"] = False
        t["last"][who] = message.log_time
        if message.publish_time != message.log_time:
            t["publish_is_log"] = False
    meta = {m.name: dict(m.metadata) for m in r.iter_metadata()}
for t in topics.values():
    t.pop("keys", None)
    if "last" in t:
        t["publishers"] = len(t.pop("last"))
print(json.dumps({"topics": topics, "metadata": meta}))
"#;

fn read_with_python(path: &Path) -> serde_json::Value {
    let py = python_with_mcap();
    let out = Command::new(py)
        .args(["-c", CHECK_PY])
        .arg(path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "python mcap reader on {}: {}",
        path.display(),
        text(&out)
    );
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("reader output is not JSON ({e}): {}", text(&out)))
}

/// Reads the 3-D channels (`/tf`, `/scene`) with Python's reader and
/// prints one JSON report: the schema names, the message counts, the
/// `(parent, child)` frame pairs seen, whether every transform has a
/// timestamp, frame ids, a translation and a normalized rotation
/// quaternion, and per scene entity id its frame and primitive counts.
const CHECK_3D_PY: &str = r#"
import json, math, sys
from mcap.reader import make_reader
out = {"schemas": {}, "counts": {}, "pairs": [], "transforms_ok": True, "entities": {}, "first_tf": None}
def num(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)
with open(sys.argv[1], "rb") as f:
    r = make_reader(f)
    for schema, channel, message in r.iter_messages(topics=["/tf", "/scene"]):
        t = channel.topic
        out["schemas"][t] = [schema.name, schema.encoding, channel.message_encoding]
        out["counts"][t] = out["counts"].get(t, 0) + 1
        v = json.loads(message.data)
        if t == "/tf":
            if out["first_tf"] is None:
                out["first_tf"] = v
            for tr in v["transforms"]:
                ts, tl, q = tr["timestamp"], tr["translation"], tr["rotation"]
                ok = (isinstance(ts["sec"], int) and isinstance(ts["nsec"], int)
                      and 0 <= ts["nsec"] < 10**9
                      and ts["sec"] * 10**9 + ts["nsec"] == message.log_time
                      and all(num(tl[k]) for k in "xyz")
                      and all(num(q[k]) for k in "xyzw")
                      and abs(math.sqrt(sum(q[k] ** 2 for k in "xyzw")) - 1.0) < 1e-9
                      and isinstance(tr["parent_frame_id"], str)
                      and isinstance(tr["child_frame_id"], str))
                if not ok:
                    out["transforms_ok"] = False
                p = [tr["parent_frame_id"], tr["child_frame_id"]]
                if p not in out["pairs"]:
                    out["pairs"].append(p)
        else:
            for e in v["entities"]:
                out["entities"][e["id"]] = {
                    "frame_id": e["frame_id"],
                    "frame_locked": e["frame_locked"],
                    **{k: len(e[k]) for k in ["spheres", "cubes", "cylinders", "lines", "arrows"]},
                }
print(json.dumps(out))
"#;

fn read_3d_with_python(path: &Path) -> serde_json::Value {
    let out = Command::new(python_with_mcap())
        .args(["-c", CHECK_3D_PY])
        .arg(path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "python 3-D check on {}: {}",
        path.display(),
        text(&out)
    );
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("reader output is not JSON ({e}): {}", text(&out)))
}

/// The 3-D channels of a UAV recording of `seconds` seconds: Foxglove's
/// schema names, `world → ned → uav / virtual_point`, about 50 Hz, the
/// obstacle (μ and d spheres) and the virtual point in the scene. A
/// real-time run (`rt`) may lose rows to a late recorder: at most 50 Hz
/// and at least half of it there.
fn check_uav_3d(path: &Path, seconds: f64, rt: bool) {
    check_foxglove_decodes(path);
    let r = read_3d_with_python(path);
    assert_eq!(
        r["schemas"]["/tf"],
        serde_json::json!(["foxglove.FrameTransforms", "jsonschema", "json"]),
        "{r}"
    );
    assert_eq!(
        r["schemas"]["/scene"],
        serde_json::json!(["foxglove.SceneUpdate", "jsonschema", "json"]),
        "{r}"
    );
    assert_eq!(r["transforms_ok"], true, "{r}");
    for pair in [["world", "ned"], ["ned", "uav"], ["ned", "virtual_point"]] {
        assert!(
            r["pairs"]
                .as_array()
                .unwrap()
                .contains(&serde_json::json!(pair)),
            "no {pair:?} transform: {r}"
        );
    }
    let tf = r["counts"]["/tf"].as_f64().unwrap_or(0.0);
    let want = 50.0 * seconds;
    let ok = if rt {
        tf >= 0.5 * want && tf <= want + 2.0
    } else {
        (tf - want).abs() <= 2.0
    };
    assert!(ok, "{tf} /tf messages in {seconds} s (50 Hz expected)");
    let world_ned = &r["first_tf"]["transforms"][0];
    assert_eq!(world_ned["child_frame_id"], "ned");
    assert_eq!(world_ned["rotation"]["x"], 1.0, "180° about x: {world_ned}");
    let obs = &r["entities"]["obstacles"];
    assert_eq!(obs["frame_id"], "ned", "{r}");
    // uav_teleop's one obstacle: its μ and d spheres.
    assert_eq!(obs["spheres"], 2, "{r}");
    assert_eq!(r["entities"]["virtual_point"]["frame_id"], "virtual_point");
    assert_eq!(r["entities"]["virtual_point"]["frame_locked"], true);
    assert_eq!(r["entities"]["uav"]["frame_id"], "uav");
}

fn check_topic(report: &serde_json::Value, topic: &str, schema: &str) {
    let t = &report["topics"][topic];
    assert!(t.is_object(), "no channel `{topic}` in {report}");
    assert_eq!(t["schema"], schema, "{topic}");
    assert_eq!(t["schema_encoding"], "jsonschema", "{topic}");
    assert_eq!(t["message_encoding"], "json", "{topic}");
    assert!(t["count"].as_u64().unwrap_or(0) > 0, "{topic}: no messages");
    assert_eq!(
        t["schema_ok"], true,
        "{topic}: schema is not an object schema"
    );
    assert_eq!(
        t["decodes"], true,
        "{topic}: a message is not its schema's JSON object"
    );
    assert_eq!(t["monotonic"], true, "{topic}: log time stepped back");
    assert_eq!(t["publish_is_log"], true, "{topic}");
}

fn check_provenance(report: &serde_json::Value) {
    let meta = &report["metadata"];
    let rev = meta["git"]["revision"].as_str().unwrap_or("");
    assert!(
        rev == "unknown" || (rev.len() == 40 && rev.chars().all(|c| c.is_ascii_hexdigit())),
        "git revision `{rev}`"
    );
    let toml = meta["config"]["toml"].as_str().unwrap_or("");
    assert!(toml.contains('['), "config metadata is no TOML: `{toml}`");
}

#[test]
fn sim_recording_opens_with_python_mcap() {
    let dir = scratch("sim");
    let file = dir.join("sim.mcap");
    let out = common::sim_recording(&dir, "uav_teleop", 1, 2.0, &file);
    // Exit 1 (a failing check) still writes the recording.
    assert!(out.status.code().is_some_and(|c| c <= 1), "{}", text(&out));
    let r = read_with_python(&file);
    check_topic(&r, "trace", "teleop.TraceRow");
    // The run's inputs, for replay: one message per 1 ms step.
    check_topic(&r, "sim/inputs", "teleop.SimInputs");
    assert_eq!(r["topics"]["sim/inputs"]["count"], 2000);
    assert_eq!(r["metadata"]["tape"]["dt"], "0.001");
    // Each core's tick frames (teleop sim --mcap records them), read by
    // the Python reader too: 1 kHz, 100 Hz, 50 Hz over 2 s.
    for (role, ticks) in [
        ("haptic_master", 2000),
        ("virtual_environment", 200),
        ("flight", 100),
    ] {
        let t = &r["topics"][format!("core/{role}")];
        assert_eq!(t["message_encoding"], "teleop.core-frame.v1", "{role}: {t}");
        assert_eq!(t["count"], ticks, "{role}: {t}");
        assert_eq!(t["now_is_log"], true, "{role}: {t}");
    }
    let rows = r["topics"]["trace"]["count"].as_u64().unwrap();
    let csv = std::fs::read_to_string(dir.join("out/uav_teleop/trace.csv")).unwrap();
    assert_eq!(
        rows as usize,
        csv.lines().count() - 1,
        "one message per row"
    );
    check_provenance(&r);
    assert!(
        r["metadata"]["config"]["toml"]
            .as_str()
            .unwrap()
            .contains("duration = 2.0")
    );
    let summary: serde_json::Value =
        serde_json::from_str(r["metadata"]["summary"]["json"].as_str().unwrap()).unwrap();
    assert!(summary["checks"].is_array(), "{summary}");
    assert_eq!(r["metadata"]["scenario"]["name"], "uav_teleop");
    check_uav_3d(&file, 2.0, false);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A WMR recording's 3-D view: `world → wmr`, the walls of the corner
/// scenario as boxes in `world`, three sonar rays in `wmr`.
#[test]
fn sim_wmr_recording_has_the_3d_view() {
    let dir = scratch("wmr");
    let file = dir.join("wmr.mcap");
    let out = common::sim_recording(&dir, "wmr_fig5_11_corner", 1, 2.0, &file);
    assert!(out.status.code().is_some_and(|c| c <= 1), "{}", text(&out));
    check_foxglove_decodes(&file);
    let r = read_3d_with_python(&file);
    assert_eq!(r["schemas"]["/tf"][0], "foxglove.FrameTransforms", "{r}");
    assert_eq!(r["schemas"]["/scene"][0], "foxglove.SceneUpdate", "{r}");
    assert_eq!(r["transforms_ok"], true, "{r}");
    assert_eq!(r["pairs"], serde_json::json!([["world", "wmr"]]), "{r}");
    let sonar = &r["entities"]["sonar"];
    assert_eq!(sonar["frame_id"], "wmr", "{r}");
    assert_eq!(sonar["lines"], 1, "{r}");
    // The corner: two walls.
    assert_eq!(r["entities"]["obstacles"]["cubes"], 2, "{r}");
    assert_eq!(r["entities"]["obstacles"]["frame_id"], "world", "{r}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Linux's `/dev/full` fails every write with ENOSPC; missing, the test
/// fails saying so rather than pass without writing anything.
#[cfg(target_os = "linux")]
#[test]
fn sim_recording_to_a_full_disk_names_the_file() {
    assert!(
        Path::new("/dev/full").exists(),
        "this test records to /dev/full, which is missing: create it with \
         `mknod -m 666 /dev/full c 1 7`"
    );
    let dir = scratch("full");
    let cfg = dir.join("short.toml");
    std::fs::write(&cfg, "[run]\nduration = 2.0\n").unwrap();
    let out = Command::new(teleop())
        .args(["sim", "uav_teleop", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(dir.join("out"))
        .args(["--mcap", "/dev/full"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", text(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/dev/full"), "{}", text(&out));
    assert!(!err.contains("panicked"), "{}", text(&out));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn run_recording_opens_with_python_mcap() {
    let _one = common::one_run_at_a_time();
    let dir = scratch("run");
    let file = dir.join("run.mcap");
    let ns = format!("mcap{}", std::process::id());
    let out = Command::new(teleop())
        .args(["run", "--duration", "3s", "--namespace", &ns, "--out"])
        .arg(dir.join("out"))
        .arg("--mcap")
        .arg(&file)
        .output()
        .unwrap();
    // Exit 1 (a failing check on a noisy machine) still writes the file.
    assert!(out.status.code().is_some_and(|c| c <= 1), "{}", text(&out));
    let r = read_with_python(&file);
    for (topic, schema) in [
        ("haptic/state", "teleop.HapticState"),
        ("master/state", "teleop.MasterState"),
        ("master/inputs", "teleop.MasterInputs"),
        ("uav/truth", "teleop.UavTruth"),
        ("uav/estimate", "teleop.UavEstimate"),
        ("vp/state", "teleop.VpState"),
        ("vp/inputs", "teleop.VpInputs"),
        ("flight/inputs", "teleop.FlightInputs"),
        ("diag/loops", "teleop.LoopDiag"),
        ("trace", "teleop.TraceRow"),
        ("/tf", "foxglove.FrameTransforms"),
        ("/scene", "foxglove.SceneUpdate"),
    ] {
        check_topic(&r, topic, schema);
    }
    check_uav_3d(&file, 3.0, true);
    assert_eq!(r["metadata"]["scenario"]["name"], "uav_teleop_rt");
    assert!(r["metadata"]["figures"]["json"].is_string());
    // 3 s of a 1 kHz master: far more than a few hundred samples.
    let master = r["topics"]["master/state"]["count"].as_u64().unwrap();
    assert!(master > 500, "master/state: {master} messages");
    // The plant, master, virtual-point and flight loops each report.
    let loops = r["topics"]["diag/loops"]["publishers"].as_u64().unwrap();
    assert_eq!(loops, 4, "diag/loops publishers");
    check_provenance(&r);
    assert_eq!(r["metadata"]["run"]["namespace"], ns.as_str());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A recording that hits the file-size limit mid-run (`ulimit -f`, with
/// SIGXFSZ ignored so the write fails with EFBIG like a full disk): the
/// MCAP file ends with a message naming the file, nothing panics, the
/// trace and report are kept (here the same limit then also stops the
/// PNG of the report, which is said too), and the
/// loops run to the end of the run (the process cannot end before it).
#[cfg(target_os = "linux")]
#[test]
fn run_recording_write_error_stops_the_recorder_not_the_loops() {
    let _one = common::one_run_at_a_time();
    let dir = scratch("efbig");
    let file = dir.join("big.mcap");
    let ns = format!("mcapbig{}", std::process::id());
    let start = std::time::Instant::now();
    let out = Command::new("/bin/sh")
        .arg("-c")
        .arg(r#"trap '' XFSZ; ulimit -f 400; exec "$0" "$@""#)
        .arg(teleop())
        .args(["run", "--duration", "2s", "--namespace", &ns, "--out"])
        .arg(dir.join("out"))
        .arg("--mcap")
        .arg(&file)
        .output()
        .unwrap();
    let elapsed = start.elapsed();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out));
    assert!(
        err.contains(&format!("MCAP file {}", file.display())),
        "{}",
        text(&out)
    );
    assert!(
        err.contains("MCAP recording stopped, the loops and the report go on"),
        "{}",
        text(&out)
    );
    assert!(!err.contains("panicked"), "{}", text(&out));
    // The limit (400 blocks: 200 kB, or 400 kB where a block is 1 KiB) is
    // reached well within the first second; the process still waited for
    // the loops' end.
    let written = std::fs::metadata(&file).map(|m| m.len()).unwrap_or(0);
    assert!(written > 0 && written <= 400 * 1024, "{written} bytes");
    assert!(elapsed.as_secs_f64() >= 2.0, "ended after {elapsed:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The strict Foxglove check can fail: a transform whose `translation` is
/// misspelt is refused, naming the field.
#[test]
fn a_misnamed_field_is_no_foxglove_message() {
    let dir = scratch("foxglove-bad");
    let file = dir.join("bad.mcap");
    let mut f = teleop_runtime::record::mcap::McapFile::create(&file).unwrap();
    let schema = serde_json::json!({"type": "object"});
    let ch = f
        .add_json_channel("/tf", "foxglove.FrameTransforms", &schema)
        .unwrap();
    let msg = r#"{"transforms":[{"timestamp":{"sec":1,"nsec":0},"parent_frame_id":"world","child_frame_id":"ned","translate":{"x":0,"y":0,"z":0},"rotation":{"x":1,"y":0,"z":0,"w":0}}]}"#;
    f.write(ch, 0, 1_000_000_000, msg.as_bytes()).unwrap();
    f.finish().unwrap();
    let out = foxglove_check(&file);
    assert!(!out.status.success(), "{}", text(&out));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("no field named \"translate\""),
        "{}",
        text(&out)
    );
    let _ = std::fs::remove_dir_all(&dir);
}
