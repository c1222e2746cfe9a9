//! The `teleop-bench` command line refuses bad input before it measures
//! anything: exit code 2 and a message naming what was wrong. (This test
//! also makes `cargo test` build the binary, which `.ci/run` then runs for
//! the quick benchmark without a second build.)

use std::process::{Command, Output};

fn bench(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_teleop-bench"))
        .args(args)
        .output()
        .expect("teleop-bench runs")
}

fn refused(args: &[&str], names: &str) {
    let out = bench(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
    assert!(
        stderr.contains(names),
        "{args:?}: {stderr:?} lacks {names:?}"
    );
}

#[test]
fn print_config_is_the_documented_defaults() {
    let out = bench(&["--print-config"]);
    assert!(out.status.success());
    let documented = include_str!("../bench.toml");
    assert_eq!(String::from_utf8_lossy(&out.stdout), documented);
}

#[test]
fn an_unknown_part_is_refused_by_name() {
    refused(&["--parts", "jitter,latency"], "unknown part `latency`");
}

#[test]
fn a_bad_injection_is_refused() {
    refused(&["--inject", "stall=abc"], "stall");
}

#[test]
fn a_config_with_a_bad_key_is_refused_naming_it() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("bench-cli");
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[jitter]\nperiod_us = -5\n").unwrap();
    refused(&["--config", bad.to_str().unwrap()], "period_us");
    refused(&["--config", "/nonexistent/bench.toml"], "cannot read");
}
