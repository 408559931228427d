//! The scenes: every built-in scenario runs, and the concrete cylinder peaks at its strength at
//! every discretization of the mesh-dependence chart of Wu et al. (2013;
//! `docs/method.md#references`).

use kcview::scenario;
use kcview::solver;
use kcview::study::{self, CYLINDER_CHART_A, CYLINDER_CHART_B};

/// Every built-in scenario loads, builds and takes five steps without a failure.
#[test]
fn every_built_in_scenario_runs_a_few_steps() {
    for (name, _) in scenario::BUILT_IN {
        let loaded = scenario::load(name, &[]).unwrap();
        let (model, mut state) = loaded.build().unwrap();
        for _ in 0..5 {
            solver::step(&model, &mut state).unwrap_or_else(|f| panic!("{name}: {f}"));
        }
        assert!(state.clock.time > 0.0, "{name}");
    }
}

/// Chart (b) of the cylinder study: at b1 = 0.62 every discretization peaks within 5 % of
/// f′c = 45.4 MPa, in a quasi-static response (kinetic energy below 1 % of the internal
/// energy at the peak, the base carrying the platen's load to 2 %). The runs stop at 3 ms, a
/// strain of 0.00205, past the peak (about 0.0015) and the collapse after it.
#[test]
fn cylinder_peaks_at_its_strength_at_every_discretization() {
    for (n, _) in CYLINDER_CHART_A {
        let run = study::cylinder_run(n, (CYLINDER_CHART_B, false), 2, &["end_time=3e-3".into()])
            .unwrap();
        assert_eq!(run.outcome, kcview::run::Outcome::Completed, "{n}");
        let k = run.peak();
        let (strain, stress) = run.curve[k];
        println!(
            "cylinder {n} × {}: peak {:.3} MPa at strain {strain:.5}, kinetic/internal {:.2e}, base/platen {:.4}, energy error {:.1e}",
            4 * n,
            stress / 1e6,
            run.kinetic_ratio[k],
            run.equilibrium[k],
            run.energy_error
        );
        assert!(
            k + 1 < run.curve.len(),
            "{n}: the stress still rises at the end"
        );
        assert!(
            (stress / run.strength - 1.0).abs() < 0.05,
            "{n}: peak {stress} Pa"
        );
        assert!(run.kinetic_ratio[k] < 0.01, "{n}: not quasi-static");
        assert!(
            (run.equilibrium[k] - 1.0).abs() < 0.02,
            "{n}: base/platen {}",
            run.equilibrium[k]
        );
    }
}

/// Kalthoff–Winkler: the first point to fail is at the notch tip (within 1.5 mm, on the far
/// side of the struck strip) between 20 and 30 µs, after the shear wave has reached the tip
/// (50 mm at c_s = 3.0 mm/µs: 16.5 µs); the crack angle `kcview study kalthoff` reads from
/// the recording (its `failure` field: failed, eroded or freed) equals the one from the
/// solver's own state, to 1e-4°; the crack follows its stress, within 5° of the mean direction
/// across the largest principal stress of its points in the annulus as they failed (measured
/// 4.5°: 61.2° against 65.7°, at 99b4d4a 2.2°; without crack tracking about 11° there); and it
/// is the experiment's 70° within 10° (measured 61.2° at 40 µs: both margins are small).
#[test]
fn kalthoff_winkler_cracks_from_the_notch_tip() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("kw.rrd");
    let loaded = scenario::load("kalthoff-winkler", &["end_time=40e-6".into()]).unwrap();
    let tip = study::notch_tip(&loaded).unwrap();
    let options = kcview::run::RunOptions {
        threads: 2,
        output: rrd.clone(),
        live: false,
        progress: false,
        vtu: None,
    };
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    kcview::run::run_scenario(&loaded, &options, stop).unwrap();
    let (model, mut state) = loaded.build().unwrap();
    while state.clock.time < 40e-6 * (1.0 - 1e-12) {
        state.clock.dt = state.clock.dt.min(40e-6 - state.clock.time);
        solver::step(&model, &mut state).unwrap();
    }
    let links = state.fracture.as_ref().unwrap();
    let first = links.events.first().expect("a point fails");
    let at = model.mesh.nodes[first.point];
    println!(
        "first failure at {:.1} µs at ({:.1}, {:.1}) mm",
        first.time * 1e6,
        at.x * 1e3,
        at.y * 1e3
    );
    assert!(
        (20e-6..30e-6).contains(&first.time),
        "first failure at {}",
        first.time
    );
    assert!((at - tip).xy().norm() < 1.5e-3 && at.y > tip.y, "{at:?}");
    let solver_angle = study::crack_direction(
        (0..model.points()).map(|i| (model.mesh.nodes[i], links.failed[i] || links.eroded[i])),
        tip,
    )
    .unwrap();
    let read = kcview::record::read_rrd(&rrd).unwrap();
    let recorded = study::crack_angle(&read, tip).unwrap();
    println!("crack at 40 µs: {solver_angle:?}");
    assert_eq!(recorded.points, solver_angle.points);
    assert!((recorded.degrees - solver_angle.degrees).abs() < 1e-4);
    let mut normals = kcview::Mat3::zeros();
    let mut tracked = 0;
    for &(k, n) in &links.cracks {
        let r = (model.mesh.nodes[k] - tip).xy().norm();
        if (study::CRACK_NEAR..=study::CRACK_FAR).contains(&r) {
            normals += n * n.transpose();
            tracked += 1;
        }
    }
    assert!(tracked > 0, "no tracked crack point in the annulus");
    let eigen = normals.symmetric_eigen();
    let n = eigen.eigenvectors.column(eigen.eigenvalues.imax());
    // The crack runs across its normal, towards +y.
    let stress = n[0].atan2(-n[1]).to_degrees().rem_euclid(180.0);
    println!("the stress asks for {stress:.2}°");
    assert!(
        (recorded.degrees - stress).abs() < 5.0,
        "crack at {:.2}°, its stress at {stress:.2}°",
        recorded.degrees
    );
    assert!(
        (recorded.degrees - 70.0).abs() <= 10.0,
        "crack at {:.2}°",
        recorded.degrees
    );
}

/// The W14 column under blast at a coarse resolution (6 elements per outstand, 50 along the
/// half height), coupled, to 1.5 ms: the web tears, points convert to RK where BCJ damage
/// triggers, fragments detach; every fragment's mass adds up to the body's to 1e-12, and the
/// energy balance error stays below 1e-3 (measured 3.4e-5).
#[test]
fn w14_column_blast_fragments_conserving_mass_and_energy() {
    let over: Vec<String> = [
        "mesh.divisions.outstand=6",
        "mesh.divisions.web_depth=12",
        "mesh.divisions.length=100",
        "end_time=1.5e-3",
    ]
    .map(String::from)
    .to_vec();
    let loaded = scenario::load("w14-column-blast", &over).unwrap();
    let done = kcview::run::run_unrecorded(&loaded, 2, |_, _, _| true).unwrap();
    assert_eq!(done.outcome, kcview::run::Outcome::Completed);
    let (model, state) = (&done.model, &done.state);
    let body: f64 = model.mass.iter().sum();
    let fragments = state.fragments(model);
    let mass: f64 = fragments.list.iter().map(|f| f.mass).sum();
    let detached = fragments.list.len() - 1;
    let converted = state
        .conversion
        .coupling
        .iter()
        .filter(|&&r| r == 1.0)
        .count();
    println!(
        "w14 coarse: {} fragments, fragment mass / body mass − 1 = {:.1e}, energy error {:.1e}, {converted} points RK",
        fragments.list.len(),
        mass / body - 1.0,
        done.max_balance_error
    );
    assert!(detached > 0, "no fragment detached");
    assert!(converted > 0, "no point converted");
    assert!((mass / body - 1.0).abs() < 1e-12, "{mass} against {body}");
    assert!(done.max_balance_error < 1e-3, "{}", done.max_balance_error);
}

/// The striking velocities of the coarse slab sweep (m/s).
const SLAB_VELOCITIES: [f64; 6] = [300.0, 450.0, 600.0, 750.0, 900.0, 1100.0];

/// The slab-perforation sweep at a coarse resolution (12 × 12 × 15 elements), 300–1100 m/s,
/// and two runs of bisection of the ballistic limit: every run decides (perforates or stops),
/// the residual velocity rises strictly with the striking velocity, the outcomes are ordered
/// (none perforates below one that stops), and the lowest velocity's outcome is the one the
/// Recht–Ipson fit through the faster sweep runs predicts (measured with the DIF held past its
/// rate limits: that fit gives v_bl = 251 m/s, and 300 m/s perforates at 190 m/s; bisection
/// puts the limit below 75 m/s, and 37.5 m/s stops; with the factors unbounded 279 m/s, 160 m/s
/// and 75–150 m/s; at 99b4d4a, before the symmetric models, 326 m/s, 300 m/s stopped, and
/// 300–338 m/s).
#[test]
fn slab_residual_velocity_rises_and_agrees_with_the_ballistic_limit() {
    let over = ["mesh.divisions=[12,12,15]".to_string()];
    let stop = std::sync::atomic::AtomicBool::new(false);
    let runs = study::slab_sweep(&SLAB_VELOCITIES, 2, 2, &over, &stop, |r| {
        println!("slab {r}")
    })
    .unwrap();
    assert_eq!(runs.len(), SLAB_VELOCITIES.len() + 2);
    for r in &runs {
        assert!(r.decided, "{} m/s: {}", r.striking, r.outcome);
        assert!(
            r.energy_error < 0.02,
            "{} m/s: {}",
            r.striking,
            r.energy_error
        );
    }
    if let Some((slower, faster)) = study::residual_drop(&runs) {
        panic!(
            "{} m/s: {} after {} m/s: {}",
            faster.striking, faster.residual, slower.striking, slower.residual
        );
    }
    assert!(study::outcomes_ordered(&runs));
    let lowest = SLAB_VELOCITIES[0];
    let faster: Vec<&study::SlabRun> = runs
        .iter()
        .filter(|r| SLAB_VELOCITIES[1..].contains(&r.striking))
        .collect();
    let (_, limit) = study::recht_ipson(&faster).expect("the faster runs perforate");
    let at_lowest = runs.iter().find(|r| r.striking == lowest).unwrap();
    println!(
        "Recht–Ipson limit through {}–{} m/s: {limit:.1} m/s; bracket {:?}",
        SLAB_VELOCITIES[1],
        SLAB_VELOCITIES[5],
        study::ballistic_bracket(&runs)
    );
    assert_eq!(at_lowest.perforated, lowest > limit, "limit {limit}");
}
