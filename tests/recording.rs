//! The recording: a short run is written to a `.rrd`, read back, and compared with the
//! solver's own values.

use crate::common;

use kcview::frame;
use kcview::record;
use kcview::run::Outcome;
use kcview::scenario;

/// A short elastic-bar run with `method`, written, read back and compared with the solver's
/// own final values; returns the last frame's fields.
fn round_trip(method: &str) -> std::collections::BTreeMap<String, Vec<f32>> {
    let overrides = [
        "end_time=10e-6",
        "output.interval=1e-6",
        "mesh.divisions=[2,2,40]",
        &format!("method=\"{method}\""),
    ]
    .map(String::from);
    let loaded = scenario::load("elastic-bar", &overrides).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bar.rrd");
    let summary = common::record_to(&loaded, &path);
    assert_eq!(summary.outcome, Outcome::Completed);
    // Frames at t = 0, 1, …, 9 µs and the final state at 10 µs.
    assert_eq!(summary.frames, 11);
    assert!(summary.bytes > 0 && summary.bytes == std::fs::metadata(&path).unwrap().len());

    let back = record::read_rrd(&path).unwrap();
    for entity in [
        "/world/points",
        "/world/fe_surface",
        "/world/rigid/wall_0",
        "/metrics/energy/kinetic",
        "/metrics/energy/internal",
        "/metrics/energy/balance_error",
        "/metrics/dt",
        "/scenario",
        "/run/metadata",
    ] {
        assert!(
            back.entity_paths.contains(entity),
            "missing {entity}: {:?}",
            back.entity_paths
        );
    }
    assert_eq!(back.frames.len(), 11);
    let steps: Vec<i64> = back.frames.iter().map(|f| f.step).collect();
    assert!(steps.windows(2).all(|w| w[0] < w[1]), "{steps:?}");

    // The same run without a recorder gives the solver's own final values.
    let (model, mut state) = loaded.build().unwrap();
    let (outcome, _) = common::run_to_end(&loaded, &model, &mut state, |_| {});
    assert_eq!(outcome, Outcome::Completed);
    let last = back.frames.last().unwrap();
    assert_eq!(last.step as u64, state.clock.step);
    let fragments = state.fragments(&model);
    let recorded = frame::fields(&model);
    assert_eq!(
        last.fields
            .keys()
            .collect::<std::collections::BTreeSet<_>>(),
        recorded
            .iter()
            .map(|f| f.name().to_string())
            .collect::<std::collections::BTreeSet<_>>()
            .iter()
            .collect(),
    );
    for field in recorded {
        assert_eq!(
            last.fields[field.name()],
            field.values(&model, &state, &fragments.of_point),
            "field {}",
            field.name()
        );
    }
    let positions: Vec<[f32; 3]> = state
        .motion
        .x
        .iter()
        .map(|x| [x.x as f32, x.y as f32, x.z as f32])
        .collect();
    assert_eq!(last.positions, positions);

    // The energy history ends with the solver's final kinetic energy.
    let kinetic = &back.scalars["/metrics/energy/kinetic"];
    let (step, value) = kinetic[kinetic.len() - 1];
    assert_eq!(step as u64, state.clock.step);
    assert_eq!(value, state.energies(&model).kinetic);
    last.fields.clone()
}

/// An FE run of the elastic bar (no RK points, no fracture, an elastic material) records only
/// what its scene has: no `R`, `support_radius`, `rk_neighbours`, `fragment`, `failure` or
/// `temperature`.
#[test]
fn recording_holds_the_layout_the_frames_and_the_solver_values() {
    let fields = round_trip("fe");
    let names: Vec<&str> = fields.keys().map(String::as_str).collect();
    assert_eq!(
        names,
        [
            "max_principal_stress",
            "plastic_strain",
            "pressure",
            "speed",
            "volume_ratio",
            "von_mises"
        ],
        "{names:?}"
    );
}

/// An RK run records which points are RK (R = 1), each point's support radius and its RK
/// neighbour count, equal to the solver's.
#[test]
fn rk_recording_marks_the_particles_with_their_supports() {
    let fields = round_trip("rk");
    assert!(fields["R"].iter().all(|&r| r == 1.0));
    assert!(fields["support_radius"].iter().all(|&a| a > 0.0));
    assert!(fields["rk_neighbours"].iter().all(|&n| n >= 4.0));
}

/// A coarse `rod-punch` recording holds the projectile's outline and its speed and travel
/// series, read back equal to the solver's: the speed starts at the striking 800 m/s and only
/// falls, the travel is the tip's displacement along the axis at the end.
#[test]
fn recording_holds_the_projectile() {
    let overrides = [
        "end_time=5e-6",
        "mesh.radial_divisions=4",
        "mesh.axial_divisions=8",
        "method=\"fe\"",
    ]
    .map(String::from);
    let loaded = scenario::load("rod-punch", &overrides).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("punch.rrd");
    let summary = common::record_to(&loaded, &path);
    assert_eq!(summary.outcome, Outcome::Completed);
    let back = record::read_rrd(&path).unwrap();
    assert!(
        back.entity_paths.contains("/world/rigid/projectile_0"),
        "{:?}",
        back.entity_paths
    );
    let speed = &back.scalars["/metrics/projectile_0/speed"];
    assert_eq!(speed[0].1, 800.0);
    assert!(speed.windows(2).all(|w| w[1].1 <= w[0].1), "{speed:?}");
    let (model, mut state) = loaded.build().unwrap();
    let (outcome, _) = common::run_to_end(&loaded, &model, &mut state, |_| {});
    assert_eq!(outcome, Outcome::Completed);
    let travel = back.scalars["/metrics/projectile_0/travel"]
        .last()
        .unwrap()
        .1;
    let p = &model.conditions.projectiles[0];
    let expected = (state.contact.projectiles[0].tip - p.tip).dot(&p.axis);
    assert!(
        (travel - expected).abs() <= 1e-12 * expected,
        "travel {travel} against {expected}"
    );
}

/// The fields constant by construction, which the recording logs once, static: `plastic_strain`
/// of an elastic material; in an RK run without triggers also `R`, `support_radius` and
/// `rk_neighbours` (with re-basing only `R`: the supports follow the material); none in a
/// coupled run that converts and fractures (`slab-perforation`, KCC).
#[test]
fn constant_fields_are_those_the_run_cannot_change() {
    let names = |name: &str, sets: &[&str]| -> Vec<&'static str> {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let loaded = scenario::load(name, &sets).unwrap();
        let (model, _) = loaded.build().unwrap();
        frame::constant_fields(&model)
            .into_iter()
            .map(|f| f.name())
            .collect()
    };
    assert_eq!(names("elastic-bar", &["method=\"fe\""]), ["plastic_strain"]);
    assert_eq!(
        names("elastic-bar", &["method=\"rk\""]),
        ["R", "plastic_strain", "support_radius", "rk_neighbours"]
    );
    assert_eq!(
        names("elastic-bar", &["method=\"rk\"", "solver.rebase=true"]),
        ["R", "plastic_strain"]
    );
    assert!(names("slab-perforation", &["mesh.divisions=[4,4,5]"]).is_empty());
}
