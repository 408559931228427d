//! Stability where methods fail (the `taylor-bar-600` scene): pure FE breaks down, and says
//! where, when and why, with the recording up to that point intact.

use std::process::Command;
use std::sync::{atomic::AtomicBool, Arc};

use kcview::record;
use kcview::run::{self, Outcome, RunOptions};
use kcview::scenario;
use kcview::solver::Failure;

/// Runs `taylor-bar-600` with one override on 2 threads, recording to `output`.
fn run(set: &str, output: &std::path::Path) -> run::RunSummary {
    let loaded = scenario::load("taylor-bar-600", &[set.to_string()]).unwrap();
    let options = RunOptions {
        threads: 2,
        output: output.to_path_buf(),
        live: false,
        progress: false,
    };
    run::run_scenario(&loaded, &options, Arc::new(AtomicBool::new(false))).unwrap()
}

/// The FE run stops with exit code 3 and a message naming the point, the time and the cause;
/// the recording holds every frame up to the failure (the last within one output interval of
/// it) and its energy series.
#[test]
fn fe_breaks_down_with_a_diagnostic_and_a_readable_recording() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fe.rrd");
    let out = Command::new(env!("CARGO_BIN_EXE_kcview"))
        .args(["scenario", "taylor-bar-600", "--method", "fe", "-o"])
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
    let summary = run("method=\"fe\"", &dir.path().join("again.rrd"));
    let (point, time) = match summary.outcome {
        Outcome::Failed(Failure::InvertedPoint { node, time, .. }) => (node, time),
        Outcome::Failed(Failure::InvertedElement { element, time, .. }) => (element, time),
        other => panic!("expected an inversion, got {other:?}"),
    };
    assert!(
        message.contains(&format!(" {point} ")),
        "{message} (point {point})"
    );
    assert!(time > 0.0 && time < 40e-6, "t = {time:e}");
    let back = record::read_rrd(&path).unwrap();
    let interval = 0.5e-6;
    let frames = back.frames.len();
    assert!(
        (frames as f64 - (time / interval).floor()).abs() <= 2.0,
        "{frames} frames for a failure at {time:e} s"
    );
    let total = &back.scalars["/metrics/energy/total"];
    assert!(total.last().unwrap().0 <= back.frames.last().unwrap().step);
}

/// The goal of the scene: the coupled run converts the distorted region and completes with an
/// energy balance error below 3 %. Not met yet: it lasts to 19.6 µs (FE 17.1 µs), where the
/// RK points on the axis at the wall go unstable (see the scenario file's notes). Run with
/// `cargo test --release --test stability -- --ignored`.
#[test]
#[ignore = "open goal: the coupled run still breaks down at 19.6 µs"]
fn coupled_converts_the_distorted_region_and_completes() {
    let dir = tempfile::tempdir().unwrap();
    let summary = run("method=\"coupled\"", &dir.path().join("coupled.rrd"));
    assert!(
        matches!(summary.outcome, Outcome::Completed),
        "{:?}",
        summary.outcome
    );
    assert!(
        summary.max_balance_error < 0.03,
        "energy balance error {:e}",
        summary.max_balance_error
    );
}
