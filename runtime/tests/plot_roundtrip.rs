//! `teleop plot FILE`: the figures drawn from a recording are the very
//! PNGs `teleop sim` drew in the same run (byte for byte), the trace read
//! back is the run's trace exactly, and a bad file is an error naming it
//! (exit 2, no panic).

mod common;

use common::{output_text as text, teleop};
use std::path::{Path, PathBuf};
use std::process::Command;

use teleop_runtime::record::mcap::McapFile;
use teleop_runtime::record::read::{ReadFailure, read};

fn scratch(name: &str) -> PathBuf {
    common::scratch("plot", name)
}

fn pngs(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "png"))
        .collect();
    v.sort();
    v
}

/// Record `scenario` for `seconds`, plot the recording, compare.
fn round_trip(scenario: &str, seconds: f64) {
    let dir = scratch(scenario);
    let file = dir.join("rec.mcap");
    let out = common::sim_recording(&dir, scenario, 1, seconds, &file);
    assert!(out.status.code().is_some_and(|c| c <= 1), "{}", text(&out));
    let plotted = dir.join("plot");
    let out = Command::new(teleop())
        .arg("plot")
        .arg(&file)
        .arg("--out")
        .arg(&plotted)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out));

    let drawn = pngs(&dir.join("out").join(scenario));
    let again = pngs(&plotted);
    assert!(!drawn.is_empty(), "teleop sim drew no figure");
    let names = |v: &[PathBuf]| -> Vec<String> {
        v.iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect()
    };
    assert_eq!(names(&drawn), names(&again));
    for (a, b) in drawn.iter().zip(&again) {
        let (x, y) = (std::fs::read(a).unwrap(), std::fs::read(b).unwrap());
        assert!(x == y, "{} and {} differ", a.display(), b.display());
    }

    // The trace itself: the same CSV bytes (every value exact).
    let rec = read(&file).unwrap();
    assert_eq!(rec.scenario, scenario);
    let csv = dir.join("again.csv");
    rec.trace.write_csv(&csv).unwrap();
    let original = std::fs::read(dir.join("out").join(scenario).join("trace.csv")).unwrap();
    assert!(
        std::fs::read(&csv).unwrap() == original,
        "trace.csv differs"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn uav_figures_from_the_recording_are_the_same_pngs() {
    round_trip("uav_teleop", 3.0);
}

#[test]
fn wmr_figures_from_the_recording_are_the_same_pngs() {
    round_trip("wmr_fig5_11_corner", 3.0);
}

fn plot_fails(file: &Path, why: &str) {
    let out = Command::new(teleop())
        .arg("plot")
        .arg(file)
        .arg("--out")
        .arg(std::env::temp_dir().join(format!("teleop-plot-{}-none", std::process::id())))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out));
    assert!(err.contains(&file.display().to_string()), "{}", text(&out));
    assert!(err.contains(why), "{}", text(&out));
    assert!(!err.contains("panicked"), "{}", text(&out));
}

#[test]
fn a_bad_recording_is_an_error_naming_the_file() {
    let dir = scratch("bad");
    plot_fails(&dir.join("missing.mcap"), "cannot read");
    let junk = dir.join("junk.mcap");
    std::fs::write(&junk, "not an mcap file at all").unwrap();
    plot_fails(&junk, "not an MCAP file");

    // A good MCAP file without a trace channel.
    let other = dir.join("other.mcap");
    let mut f = McapFile::create(&other).unwrap();
    let ch = f
        .add_json_channel("x", "X", &serde_json::json!({"type": "object"}))
        .unwrap();
    f.write(ch, 0, 1, b"{\"a\":1}").unwrap();
    f.finish().unwrap();
    plot_fails(&other, "no `trace` channel");
    assert_eq!(read(&other).unwrap_err().failure, ReadFailure::NoTrace);
    let _ = std::fs::remove_dir_all(&dir);
}
