//! Stability where methods fail. A run that tangles stops and says where, when and why, with
//! the recording up to that point intact; the `taylor-bar-600` crush (the copper rod at
//! 600 m/s) completes in fe and in coupled mode with an energy balance error below 3 % (both
//! ignored, minutes each); a crushed octant resists (`rod-punch`); and on the penetration
//! scenes (the concrete slab, the steel plate) fe without fracture crawls where coupled
//! completes.

use crate::common;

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

/// FE completes the crush: 40 µs, the rod shortened to about 29 % of its length. It takes
/// about 2¼ minutes on 2 cores by itself (406 s beside the other tests, the suite's longest
/// run before it was ignored); run it with
/// `cargo test --release --test suite stability::fe_completes -- --ignored`.
#[test]
#[ignore = "2¼ minutes on 2 cores"]
fn fe_completes_the_crush_at_600_m_s() {
    assert_completes("method=\"fe\"");
}

/// The goal of the scene: the coupled run converts the distorted region (about 79 % of the
/// points end as RK) and completes with an energy balance error below 3 %. It takes 116,000
/// steps, about 7 minutes on 2 cores; run it with
/// `cargo test --release --test suite stability::coupled_converts -- --ignored`.
#[test]
#[ignore = "7 minutes on 2 cores"]
fn coupled_converts_the_distorted_region_and_completes() {
    assert_completes("method=\"coupled\"");
}

/// `rod-punch` (a rigid ogive at 800 m/s through a free copper rod, quarter model) at its own
/// resolution completes in fe and in coupled mode with an energy balance error below 1e-3, the
/// projectile's tip through the rod's far end (z = 0). The point at the centre of the struck
/// face lies on both symmetry planes, so its nodal domain is one octant, which the nose
/// crushes while the point's plane-averaged F measures expansion; with the octant's
/// stabilization pressure capped at the flow stress (no `CRUSHED_SUBCELL` exception) the
/// octant inverted within 6 µs in both methods. Measured: fe 5,032 steps, energy balance error
/// 9.4e-6; coupled 3,845 steps, 1.1e-5, 59 % of the points RK.
#[test]
fn the_rod_punch_completes_when_its_crushed_octant_resists() {
    for method in ["fe", "coupled"] {
        let sets = vec![format!("method=\"{method}\"")];
        let loaded = scenario::load("rod-punch", &sets).unwrap();
        let done = run::run_unrecorded(&loaded, 2, |_, _, _| true).unwrap();
        assert!(
            matches!(done.outcome, Outcome::Completed),
            "{method}: {:?}",
            done.outcome
        );
        let energy = done.max_balance_error;
        assert!(energy < 1e-3, "{method}: energy balance error {energy:e}");
        let tip = done.state.contact.projectiles[0].tip.z;
        assert!(tip < 0.0, "{method}: tip at z = {tip:e} m");
    }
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

/// How much smaller than coupled's the smallest step of fe without fracture is at least on the
/// penetration scenes (measured: 11 to 17 times).
const CRAWL: f64 = 5.0;

/// Asserts that a run of fe without fracture crawls where coupled does not: it ends at its end
/// or at the collapse of its step below 1/100 of the first (a typed failure; never a tangle),
/// with a smallest step below 1/[`CRAWL`] of coupled's `coupled_step`.
fn assert_crawls(outcome: Option<&str>, smallest_step: f64, coupled_step: f64, run: &str) {
    assert!(
        outcome.is_none_or(|cause| cause == "time-step collapse"),
        "{run}"
    );
    assert!(
        smallest_step * CRAWL < coupled_step,
        "smallest step {smallest_step:.3} of the first against coupled's {coupled_step:.3}: {run}"
    );
}

/// The penetration scene at the 749 m/s of Hanchak's shot 1-0054 (measured residual velocity
/// 615 m/s), on the mesh `sets` gives: coupled completes the perforation, the fragments' masses
/// add up to the body's to 1e-12 and the energy balance error stays below 2 %; FE with erosion
/// completes too, by turning crushed material into stress-free debris; FE as users know it,
/// without failure and erosion, does not tangle (its crushed octants resist,
/// `CRUSHED_SUBCELL`) but crawls ([`assert_crawls`]) and takes more than twice coupled's steps.
/// Returns the residual velocities of fe without fracture, fe with erosion and coupled.
fn assert_fe_crawls_where_coupled_completes(sets: &[&str]) -> (f64, f64, f64) {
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
    let plain = slab(study::Treatment::FePlain, 749.0, sets);
    let run = format!("fe without fracture: {plain}");
    assert_crawls(
        plain.failure.map(|f| f.0),
        plain.smallest_step,
        coupled.smallest_step,
        &run,
    );
    assert!(plain.steps > 2 * coupled.steps, "{run}; coupled: {coupled}");
    eprintln!("{run}\nfe with erosion: {eroded}\ncoupled: {coupled}");
    (plain.residual, eroded.residual, coupled.residual)
}

/// The penetration scene, coarse (12 × 12 × 15 elements; measured: fe without fracture
/// perforates at 357 m/s in 6,530 steps, its smallest step 0.035 of the first; fe with erosion
/// perforates at 617 m/s, coupled at 610 m/s).
#[test]
fn the_slab_makes_fe_without_fracture_crawl_and_coupled_perforates_it() {
    assert_fe_crawls_where_coupled_completes(&["mesh.divisions=[12,12,15]"]);
}

/// The penetration scene at the scene's own resolution (24 × 24 × 30 elements). The residual
/// velocities beside the shot's 615 m/s are printed, not asserted: the slab's residual
/// velocity against the experiment is the slab study's (`kcview study slab`). Measured: fe
/// without fracture perforates at 315 m/s in 35,980 steps, fe with erosion at 660 m/s in 610,
/// coupled at 680 m/s in 560; about 35 minutes on 2 cores; run it with
/// `cargo test --release --test suite stability::the_full_slab -- --ignored`.
#[test]
#[ignore = "about 35 minutes on 2 cores"]
fn the_full_slab_makes_fe_without_fracture_crawl_and_coupled_perforates_it() {
    let (plain, eroded, coupled) = assert_fe_crawls_where_coupled_completes(&[]);
    eprintln!("residual velocity against 615 m/s measured: fe without fracture {plain:.0} m/s, fe with erosion {eroded:.0} m/s, coupled {coupled:.0} m/s");
}

/// A `plate-punch` run: how it ended, the mass of all fragments over the body's, the energy
/// balance error, how far the projectile's tip is past the plate's back face (z = 0) at the
/// end, in nose lengths, and the smallest step over the first.
struct Plate {
    outcome: Outcome,
    kept: f64,
    energy: f64,
    past: f64,
    smallest_step: f64,
}

/// The built-in `plate-punch` (a rigid ogive through a plate of 4340 steel at 800 m/s) in
/// `treatment`, with `sets`, on 2 threads, without a recording.
fn plate(treatment: study::Treatment, sets: &[&str]) -> Plate {
    let loaded = scenario::load("plate-punch", &treated(treatment, sets)).unwrap();
    let done = run::run_unrecorded(&loaded, 2, |_, _, _| true).unwrap();
    let (model, state) = (&done.model, &done.state);
    let body: f64 = model.mass.iter().sum();
    let kept: f64 = state.fragments(model).list.iter().map(|f| f.mass).sum();
    let nose = model.conditions.projectiles[0].nose_length();
    Plate {
        outcome: done.outcome,
        kept: kept / body,
        energy: done.max_balance_error,
        past: -state.contact.projectiles[0].tip.z / nose,
        smallest_step: state.clock.dt_smallest.0 / state.clock.dt_first,
    }
}

/// The metal scene of the contrast on the mesh `sets` gives: fe with erosion and coupled
/// complete with the projectile through (its tip more than a nose length past the back face),
/// the fragments' masses adding up to the body's to 1e-12 and the energy balance error below
/// 2 %; fe without failure and erosion crawls ([`assert_crawls`]).
fn assert_the_plate_makes_fe_without_fracture_crawl(sets: &[&str]) {
    let mut coupled_step = 0.0;
    for treatment in [study::Treatment::FeErosion, study::Treatment::Coupled] {
        let run = plate(treatment, sets);
        let name = treatment.name();
        let outcome = &run.outcome;
        assert!(matches!(outcome, Outcome::Completed), "{name}: {outcome:?}");
        assert!(
            (run.kept - 1.0).abs() < 1e-12,
            "{name}: mass kept {}",
            run.kept
        );
        assert!(
            run.energy < 0.02,
            "{name}: energy balance error {:e}",
            run.energy
        );
        assert!(
            run.past > 1.0,
            "{name}: tip {} nose lengths past the back face",
            run.past
        );
        coupled_step = run.smallest_step;
    }
    let plain = plate(study::Treatment::FePlain, sets);
    let cause = match &plain.outcome {
        Outcome::Failed(failure) => Some(failure.cause()),
        _ => None,
    };
    let run = format!("fe without fracture: {:?}", plain.outcome);
    assert_crawls(cause, plain.smallest_step, coupled_step, &run);
}

/// The plate coarse (14 × 14 × 6 elements; measured: fe without fracture reaches the collapse
/// limit at 55.8 µs, the tip 32 mm past the back face, in 7,627 steps; coupled completes in 844
/// steps, its smallest step 0.171 of the first).
#[test]
fn a_coarse_plate_makes_fe_without_fracture_crawl_and_coupled_pierces_it() {
    assert_the_plate_makes_fe_without_fracture_crawl(&["mesh.divisions=[14,14,6]"]);
}

/// The plate at the scene's resolution (20 × 20 × 8 elements; measured: fe without fracture
/// completes in 13,697 steps, its smallest step 0.013 of the first; coupled in 849 steps,
/// 0.225). About 4 minutes on 2 cores; run it with
/// `cargo test --release --test suite stability::the_plate_makes -- --ignored`.
#[test]
#[ignore = "about 4 minutes on 2 cores"]
fn the_plate_makes_fe_without_fracture_crawl_and_coupled_pierces_it() {
    assert_the_plate_makes_fe_without_fracture_crawl(&[]);
}

/// The plate refined (30 × 30 × 12 elements; measured: fe without fracture reaches the
/// collapse limit at 36.1 µs). About 10 minutes on 2 cores; run it with
/// `cargo test --release --test suite stability::a_fine_plate -- --ignored`.
#[test]
#[ignore = "about 10 minutes on 2 cores"]
fn a_fine_plate_makes_fe_without_fracture_crawl_and_coupled_pierces_it() {
    assert_the_plate_makes_fe_without_fracture_crawl(&["mesh.divisions=[30,30,12]"]);
}
