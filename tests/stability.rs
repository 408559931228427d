//! Stability where methods fail. A run that tangles stops and says where, when and why, with
//! the recording up to that point intact; and the `taylor-bar-600` crush (the copper rod at
//! 600 m/s) completes in fe and in coupled mode with an energy balance error below 3 %; and on
//! the penetration scenes (the concrete slab, the steel plate) fe without fracture tangles where
//! coupled completes.

mod common;

use std::process::Command;

use kcview::record;
use kcview::run::{self, Outcome};
use kcview::scenario;
use kcview::solver::Failure;
use kcview::study;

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

/// The overrides of `treatment`, then `sets`.
fn treated(treatment: study::Treatment, sets: &[&str]) -> Vec<String> {
    let mut overrides = treatment.overrides();
    overrides.extend(sets.iter().map(|s| s.to_string()));
    overrides
}

/// The slab of `slab-perforation` struck at `velocity` in `treatment`, with `sets`, on 2
/// threads.
fn slab(treatment: study::Treatment, velocity: f64, sets: &[&str]) -> study::SlabRun {
    let overrides = treated(treatment, sets);
    let stop = std::sync::atomic::AtomicBool::new(false);
    study::slab_run(velocity, 2, &overrides, &stop).unwrap()
}

/// The penetration scene at the 749 m/s of Hanchak's shot 1-0054 (measured residual velocity
/// 615 m/s), on the mesh `sets` gives: FE as users know it, without failure and erosion,
/// ends with a typed numerical failure (an inversion, or the step's collapse below 1/100 of
/// the first) before the projectile is through; coupled completes the perforation, the
/// fragments' masses add up to the body's to 1e-12 and the energy balance error stays below
/// 2 %; FE with erosion completes too, by turning crushed material into stress-free debris.
/// Returns the residual velocities of fe with erosion and of coupled.
fn assert_fe_tangles_where_coupled_completes(sets: &[&str]) -> (f64, f64) {
    let plain = slab(study::Treatment::FePlain, 749.0, sets);
    let (cause, time) = plain
        .failure
        .unwrap_or_else(|| panic!("fe without fracture did not fail: {plain}"));
    assert!(
        ["inverted point", "inverted element", "time-step collapse"].contains(&cause),
        "{plain}"
    );
    assert!(!plain.perforated && time > 0.0, "{plain}");
    let coupled = slab(study::Treatment::Coupled, 749.0, sets);
    assert!(
        coupled.failure.is_none() && coupled.decided && coupled.perforated,
        "{coupled}"
    );
    assert!((coupled.mass_kept - 1.0).abs() < 1e-12, "{coupled}");
    assert!(coupled.energy_error < 0.02, "{coupled}");
    let eroded = slab(study::Treatment::FeErosion, 749.0, sets);
    assert!(
        eroded.failure.is_none() && eroded.perforated && eroded.free_mass > 0.0,
        "{eroded}"
    );
    eprintln!("fe without fracture: {plain}\nfe with erosion: {eroded}\ncoupled: {coupled}");
    (eroded.residual, coupled.residual)
}

/// The penetration scene, coarse (12 × 12 × 15 elements; measured: fe without fracture
/// inverts at 216 µs, fe with erosion perforates at 617 m/s, coupled at 610 m/s).
#[test]
fn the_slab_tangles_fe_without_fracture_and_coupled_perforates_it() {
    assert_fe_tangles_where_coupled_completes(&["mesh.divisions=[12,12,15]"]);
}

/// The penetration scene at the scene's own resolution (24 × 24 × 30 elements). The residual
/// velocities beside the shot's 615 m/s are printed, not asserted: the slab's residual
/// velocity against the experiment is the slab study's (`kcview study slab`). Its three
/// runs took 746 s, 108 s and 70 s on 1 thread (about 10 minutes on 2 cores); run it with
/// `cargo test --release --test stability -- --ignored`.
#[test]
#[ignore = "about 10 minutes on 2 cores"]
fn the_full_slab_tangles_fe_without_fracture_and_coupled_perforates_it() {
    let (eroded, coupled) = assert_fe_tangles_where_coupled_completes(&[]);
    eprintln!("residual velocity against 615 m/s measured: fe with erosion {eroded:.0} m/s, coupled {coupled:.0} m/s");
}

/// The built-in `plate-punch` (a rigid ogive through a plate of 4340 steel at 800 m/s) in
/// `treatment`, with `sets`, on 2 threads, without a recording: the summary's outcome, the
/// mass of all fragments over the body's, the energy balance error and how far the
/// projectile's tip is past the plate's back face (z = 0) at the end, in nose lengths.
fn plate(treatment: study::Treatment, sets: &[&str]) -> (Outcome, f64, f64, f64) {
    let loaded = scenario::load("plate-punch", &treated(treatment, sets)).unwrap();
    let done = run::run_unrecorded(&loaded, 2, |_, _, _| true).unwrap();
    let (model, state) = (&done.model, &done.state);
    let body: f64 = model.mass.iter().sum();
    let kept: f64 = state.fragments(model).list.iter().map(|f| f.mass).sum();
    let past = -state.contact.projectiles[0].tip.z / model.conditions.projectiles[0].nose_length();
    (done.outcome, kept / body, done.max_balance_error, past)
}

/// The metal scene of the contrast on the mesh `sets` gives: fe without failure and erosion
/// inverts under the nose before the projectile is through (its tip less than a nose length
/// past the back face at z = 0); fe with erosion and coupled complete with the projectile
/// through, the fragments' masses adding up to the body's to 1e-12 and the energy balance
/// error below 2 %.
fn assert_the_plate_tangles_fe_without_fracture(sets: &[&str]) {
    let (outcome, _, _, past) = plate(study::Treatment::FePlain, sets);
    assert!(
        matches!(
            outcome,
            Outcome::Failed(Failure::InvertedPoint { .. } | Failure::InvertedElement { .. })
        ),
        "{outcome:?}"
    );
    assert!(
        past < 1.0,
        "the tip {past} nose lengths past the back face before the failure"
    );
    for treatment in [study::Treatment::FeErosion, study::Treatment::Coupled] {
        let (outcome, kept, energy, past) = plate(treatment, sets);
        let name = treatment.name();
        assert!(matches!(outcome, Outcome::Completed), "{name}: {outcome:?}");
        assert!((kept - 1.0).abs() < 1e-12, "{name}: mass kept {kept}");
        assert!(energy < 0.02, "{name}: energy balance error {energy:e}");
        assert!(
            past > 1.0,
            "{name}: tip {past} nose lengths past the back face"
        );
    }
}

/// The plate coarse (14 × 14 × 6 elements; measured: fe without fracture inverts at 15.6 µs,
/// coupled completes with an energy balance error of 2.4e-4).
#[test]
fn a_coarse_plate_tangles_fe_without_fracture_and_coupled_pierces_it() {
    assert_the_plate_tangles_fe_without_fracture(&["mesh.divisions=[14,14,6]"]);
}

/// The plate at the scene's resolution (20 × 20 × 8 elements; measured: fe without fracture
/// inverts at 9.4 µs, coupled completes with an energy balance error of 2.6e-4).
#[test]
fn the_plate_tangles_fe_without_fracture_and_coupled_pierces_it() {
    assert_the_plate_tangles_fe_without_fracture(&[]);
}

/// The plate refined (30 × 30 × 12 elements; measured: fe without fracture inverts at 5.8 µs,
/// coupled completes in 1,542 steps with an energy balance error of 1.9e-4). About 2 minutes
/// on 2 cores; run it with `cargo test --release --test stability -- --ignored`.
#[test]
#[ignore = "about 2 minutes on 2 cores"]
fn a_fine_plate_tangles_fe_without_fracture_and_coupled_pierces_it() {
    assert_the_plate_tangles_fe_without_fracture(&["mesh.divisions=[30,30,12]"]);
}
