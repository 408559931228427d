//! Stability where methods fail. A run that tangles stops and says where, when and why, with
//! the recording up to that point intact; and the `taylor-bar-600` crush (the copper rod at
//! 600 m/s) completes in fe and in coupled mode with an energy balance error below 3 %.

mod common;

use std::process::Command;

use kcview::record;
use kcview::run::{self, Outcome};
use kcview::scenario;
use kcview::solver::Failure;

/// Runs the built-in scenario `name` with the overrides `sets` on 2 threads, recording to
/// `output`.
fn run(name: &str, sets: &[&str], output: &std::path::Path) -> run::RunSummary {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    common::record_to(&scenario::load(name, &sets).unwrap(), output)
}

/// Asserts that a `taylor-bar-600` run completes within the balance tolerance of 3 %.
fn assert_completes(set: &str) {
    let dir = tempfile::tempdir().unwrap();
    let summary = run("taylor-bar-600", &[set], &dir.path().join("run.rrd"));
    assert!(
        matches!(summary.outcome, Outcome::Completed),
        "{set}: {:?}",
        summary.outcome
    );
    assert!(
        summary.max_balance_error < 0.03,
        "{set}: energy balance error {:e}",
        summary.max_balance_error
    );
}

/// The elastic steel bar driven onto the wall at 3000 m/s (0.6 of its bar wave speed; the
/// elastic model has no trigger, so only FE applies) inverts within a few microseconds. The
/// run stops with exit code 3 and a message naming the point, the time and the cause; the
/// recording holds every frame up to the failure (the last within one output interval of it)
/// and its energy series.
#[test]
fn a_tangling_run_stops_with_a_diagnostic_and_a_readable_recording() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fe.rrd");
    let sets = [
        "condition.0.velocity=[0.0, 0.0, -3000.0]",
        "output.interval=0.1e-6",
    ];
    let out = Command::new(env!("CARGO_BIN_EXE_kcview"))
        .args(["scenario", "elastic-bar", "--method", "fe"])
        .args(sets.iter().flat_map(|s| ["--set", s]))
        .arg("-o")
        .arg(&path)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{stdout}\n{stderr}");
    let message = stdout
        .lines()
        .chain(stderr.lines())
        .find(|l| l.starts_with("numerical failure:"))
        .unwrap_or_else(|| panic!("no diagnostic in\n{stdout}\n{stderr}"));
    assert!(
        message.contains("inverted") && message.contains(" at t = "),
        "{message}"
    );
    let summary = run("elastic-bar", &sets, &dir.path().join("again.rrd"));
    let (point, time) = match summary.outcome {
        Outcome::Failed(Failure::InvertedPoint { node, time, .. }) => (node, time),
        Outcome::Failed(Failure::InvertedElement { element, time, .. }) => (element, time),
        other => panic!("expected an inversion, got {other:?}"),
    };
    assert!(
        message.contains(&format!(" {point} ")),
        "{message} (point {point})"
    );
    assert!(time > 0.0 && time < 60e-6, "t = {time:e}");
    let back = record::read_rrd(&path).unwrap();
    let interval = 0.1e-6;
    let frames = back.frames.len();
    assert!(
        (frames as f64 - (time / interval).floor()).abs() <= 2.0,
        "{frames} frames for a failure at {time:e} s"
    );
    let total = &back.scalars["/metrics/energy/total"];
    assert!(total.last().unwrap().0 <= back.frames.last().unwrap().step);
}

/// FE completes the crush: 40 µs, the rod shortened to about 29 % of its length.
#[test]
fn fe_completes_the_crush_at_600_m_s() {
    assert_completes("method=\"fe\"");
}

/// The goal of the scene: the coupled run converts the distorted region (about 79 % of the
/// points end as RK) and completes with an energy balance error below 3 %. It takes 116,000
/// steps, about 7 minutes on 2 cores; run it with
/// `cargo test --release --test stability -- --ignored`.
#[test]
#[ignore = "7 minutes on 2 cores"]
fn coupled_converts_the_distorted_region_and_completes() {
    assert_completes("method=\"coupled\"");
}
