//! Re-based RK points (`docs/method.md#rebasing`): the patch tests on a block re-based after a
//! large homogeneous deformation and on a re-based transition zone, a block carried through
//! the inversion of its original octants, its lowest modes against FE on the deformed nodes,
//! and what re-basing must not change (a run that never reaches the tolerance, the results
//! for 1 and 2 threads, the energy balance).

// Index loops over nodes and components read like the formulas they check.
#![allow(clippy::needless_range_loop)]

use crate::common::*;
use kcview::rebase::Integration;
use kcview::solver::{compute_forces, Controls, Failure, Model, State};

/// The built-in scenario `name` with the overrides `sets`.
fn built_in(name: &str, sets: &[&str]) -> kcview::scenario::Loaded {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    kcview::scenario::load(name, &sets).unwrap()
}

/// The built-in slab perforation with the overrides `sets`, run to its end, which it must
/// reach: the model, the final state and the largest energy balance error.
fn completed_slab(sets: &[&str]) -> (Model, State, f64) {
    let loaded = built_in("slab-perforation", sets);
    let (model, mut state) = loaded.build().unwrap();
    let (outcome, error) = run_to_end(&loaded, &model, &mut state, |_| {});
    assert!(
        matches!(outcome, kcview::run::Outcome::Completed),
        "{outcome:?}"
    );
    (model, state, error)
}

/// Both ways of integrating re-based points.
const INTEGRATIONS: [Integration; 2] = [Integration::StressPoints, Integration::SmoothingDomains];

/// `model` with its re-based points integrated as `integration` says.
fn integrated(mut model: Model, integration: Integration) -> Model {
    model.rk.as_mut().unwrap().rebase_integration = integration;
    model
}
use kcview::{Mat3, Vec3};

/// Stretch 3 along x with shear 1 (x gains y): the homogeneous deformation of the patch tests.
fn stretch_and_shear() -> Mat3 {
    Mat3::new(3.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
}

/// The state of `model` at rest after the homogeneous deformation x = F X, its points' F set
/// (no stress).
fn deformed(model: &Model, f: Mat3) -> State {
    let mut state = State::new(model, vec![Vec3::zeros(); model.points()]).unwrap();
    for i in 0..model.points() {
        state.motion.x[i] = f * model.mesh.nodes[i];
    }
    state.sync_coefficients(model).unwrap();
    compute_forces(model, &mut state, 0.0).unwrap();
    state
}

/// The fully converted points of a state.
fn converted(state: &State) -> Vec<usize> {
    let r = &state.conversion.coupling;
    (0..r.len()).filter(|&i| r[i] == 1.0).collect()
}

/// The patch tests on `model` re-based after [`stretch_and_shear`]: a further linear field
/// u = A x gives F = (1 + A) F_h at every point (1e-10 of |F|: the stencils act on positions
/// three times the reference ones, so the round-off of Σ x_J ⊗ g_IJ is relative to F, not to
/// A), a uniform stress and no stabilization stress (1e-10 relative), and the nodal forces of that uniform stress are those the model's
/// stencils before the reset give, Λ⁻ᵀ P ∮ Φ_J N dA (P the first Piola–Kirchhoff stress, Φ
/// the model's functions in the reference configuration, Λ the map before the reset), to
/// 1e-10 of the largest; the correction met its constraint without relaxing it.
fn assert_patch_tests_after_reset(model: &Model, label: &str) {
    let f_h = stretch_and_shear();
    let mut state = deformed(model, f_h);
    let before = state.approximation.rk_map().unwrap().map.clone();
    let points = converted(&state);
    state.rebase(model, &points).unwrap();
    let stencils = state.approximation.stencils.as_ref().unwrap();
    assert!(points.iter().all(|&i| stencils.basis(i).is_some()));
    let relaxation = state.conversion.rebasings.last().unwrap().relaxation;
    assert_eq!(relaxation, 0.0, "{label}: the constraint was relaxed");
    let a = 100.0 * small_gradient();
    for i in 0..model.points() {
        let u = a * state.motion.x[i];
        state.motion.x[i] += u;
        state.motion.v[i] = u;
    }
    state.sync_coefficients(model).unwrap();
    compute_forces(model, &mut state, 1.0).unwrap();
    let expected = (Mat3::identity() + a) * f_h;
    assert_uniform(&state, expected, expected.norm(), label);
    let sigma0 = state.points.stress[0];
    let piola = expected.determinant() * sigma0 * expected.try_inverse().unwrap().transpose();
    let boundary = boundary_forces(model, piola);
    let mut nodal = vec![Vec3::zeros(); model.points()];
    before.solve_transposed(&boundary, &mut nodal).unwrap();
    let scale = nodal.iter().map(|f| f.norm()).fold(0.0, f64::max);
    for i in 0..model.points() {
        let err = (-state.motion.force[i] - nodal[i]).norm() / scale;
        assert!(err < 1e-10, "{label}: node {i}: force error {err:e}");
    }
}

/// An RK block re-based after stretch 3 with shear 1 passes the patch test and the Galerkin
/// patch test, regular and distorted, in both integrations.
#[test]
fn rebased_block_passes_the_patch_tests() {
    for (distortion, integration) in [0.0, 0.15]
        .into_iter()
        .flat_map(|d| INTEGRATIONS.map(|i| (d, i)))
    {
        let model = elastic_model(block(5, distortion, 7), Controls::default().stabilization)
            .into_rk(kcview::rk::DEFAULT_SUPPORT)
            .unwrap();
        let model = integrated(model, integration);
        assert_patch_tests_after_reset(
            &model,
            &format!("rk, distortion {distortion}, {integration:?}"),
        );
    }
}

/// A transition zone (R = 0, 0 < R < 1 and R = 1 in one block, the R = 1 points re-based
/// after stretch 3 with shear 1) passes the patch test and the Galerkin patch test, regular
/// and distorted, in both integrations.
#[test]
fn rebased_transition_zone_passes_the_patch_tests() {
    for (distortion, integration) in [0.0, 0.15]
        .into_iter()
        .flat_map(|d| INTEGRATIONS.map(|i| (d, i)))
    {
        let mesh = block(5, distortion, 11);
        let (d1, d2) = (0.015, 0.03);
        let r: Vec<f64> = mesh
            .nodes
            .iter()
            .map(|x| ((d2 - x.norm()) / (d2 - d1)).clamp(0.0, 1.0))
            .collect();
        assert!(r.iter().filter(|&&v| v == 1.0).count() >= 4);
        assert!(r.iter().any(|&v| v > 0.0 && v < 1.0) && r.contains(&0.0));
        let model = elastic_model(mesh, Controls::default().stabilization)
            .into_coupled(kcview::rk::DEFAULT_SUPPORT, r)
            .unwrap();
        let model = integrated(model, integration);
        assert_patch_tests_after_reset(
            &model,
            &format!("coupled, distortion {distortion}, {integration:?}"),
        );
    }
}

/// After a deformation that is not homogeneous (x = X + κ (Y², Z², X²) / L, gradients up to
/// 0.6), the RK coefficients of the positions are no longer the nodal positions; a re-based
/// point's rows must still measure F_r = 1 at its reset (to 1e-10), in an RK block and in a
/// transition zone, regular and distorted, in both integrations.
#[test]
fn rebased_rows_measure_no_deformation_at_the_reset() {
    let cases = [(0.0, false), (0.15, false), (0.0, true), (0.15, true)];
    for ((distortion, zone), integration) in
        cases.into_iter().flat_map(|c| INTEGRATIONS.map(|i| (c, i)))
    {
        let mesh = block(5, distortion, 13);
        let rk = kcview::rk::DEFAULT_SUPPORT;
        let model = elastic_model(mesh.clone(), Controls::default().stabilization);
        let model = if zone {
            let r = mesh
                .nodes
                .iter()
                .map(|x| ((0.03 - x.norm()) / 0.015).clamp(0.0, 1.0))
                .collect();
            model.into_coupled(rk, r).unwrap()
        } else {
            model.into_rk(rk).unwrap()
        };
        let model = integrated(model, integration);
        let mut state = State::new(&model, vec![Vec3::zeros(); model.points()]).unwrap();
        let (kappa, length) = (0.3, 0.04);
        for i in 0..model.points() {
            let p = model.mesh.nodes[i];
            state.motion.x[i] = p + kappa * Vec3::new(p.y * p.y, p.z * p.z, p.x * p.x) / length;
        }
        state.sync_coefficients(&model).unwrap();
        let coefficients = &state.approximation.coefficients.as_ref().unwrap().x;
        let offset = (0..model.points())
            .map(|i| (coefficients[i] - state.motion.x[i]).norm())
            .fold(0.0, f64::max);
        assert!(
            offset > 1e-5,
            "the coefficients are the positions ({offset:e} m)"
        );
        compute_forces(&model, &mut state, 0.0).unwrap();
        let points = converted(&state);
        state.rebase(&model, &points).unwrap();
        compute_forces(&model, &mut state, 0.0).unwrap();
        let stencils = state.approximation.stencils.as_ref().unwrap();
        for &i in &points {
            let f_r = stencils.relative(i, &state.points.work[i].def_grad);
            let err = (f_r - Mat3::identity()).norm();
            assert!(
                err < 1e-10,
                "distortion {distortion}, zone {zone}, {integration:?}: point {i}: F_r error {err:e}"
            );
        }
    }
}

/// A free RK block of 4 × 4 × 4 nodes re-based, stress-free, after stretch 1.5 with shear 0.5
/// (a logarithmic stretch of 0.55, past the default tolerance: where a reset happens), and
/// re-based undeformed: its lowest ten non-rigid modes against 2 × 2 × 2-Gauss FE on the
/// deformed nodes, within 15 % and with the reference's shapes
/// ([`assert_no_spurious_modes_of`]), regular and distorted. (After stretch 3 with shear 1
/// the frequencies stay within 15 % but the tenth mode's shape reaches 1.28 of the band top:
/// `docs/decisions.md#rebasing`.) The default integration, stress points: smoothing domains
/// fail this test at every share of α tried, which is why they are not the default
/// (`docs/decisions.md#rebase-integration`).
#[test]
fn rebased_block_has_no_spurious_low_energy_modes() {
    let moderate = Mat3::new(1.5, 0.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0);
    for (f, distortion) in [
        (moderate, 0.0),
        (moderate, 0.15),
        (Mat3::identity(), 0.0),
        (Mat3::identity(), 0.15),
    ] {
        let model = elastic_model(block(4, distortion, 5), Controls::default().stabilization)
            .into_rk(kcview::rk::DEFAULT_SUPPORT)
            .unwrap();
        assert_eq!(
            model.rk.as_ref().unwrap().rebase_integration,
            Integration::StressPoints
        );
        let mut state = deformed(&model, f);
        let points = converted(&state);
        state.rebase(&model, &points).unwrap();
        let mut mesh = model.mesh.clone();
        mesh.nodes.clone_from(&state.motion.x);
        let reference = gauss_stiffness(&mesh, &ELASTIC);
        assert_no_spurious_modes_of(
            &stiffness_at(&model, &state),
            &reference,
            &model.mass,
            &format!("re-based after {f:?}, distortion {distortion}"),
        );
    }
}

/// A block of 9 × 9 × 3 nodes at spacing h = 10 mm whose centre column turns about z faster
/// than its rim: the vortex x = c + Q(θ(r)) (X − c), θ = θ₀ exp(−r²/r₀²), r₀ = 25 mm, θ₀ =
/// `turn` · t / `duration`. Returns the model (elastic RK, re-based past `strain` if given).
fn vortex_model(strain: Option<f64>) -> Model {
    vortex_model_integrated(strain, Integration::default())
}

/// [`vortex_model`] with its re-based points integrated as `integration` says.
fn vortex_model_integrated(strain: Option<f64>, integration: Integration) -> Model {
    let mesh = kcview::mesh::Mesh::block(Vec3::zeros(), Vec3::new(0.08, 0.08, 0.02), [8, 8, 2]);
    let mut model = elastic_model(mesh, Controls::default().stabilization)
        .into_rk(kcview::rk::DEFAULT_SUPPORT)
        .unwrap();
    model.rk.as_mut().unwrap().rebase_strain = strain;
    integrated(model, integration)
}

const VORTEX_TURN: f64 = 5.0;
const VORTEX_DURATION: f64 = 4e-4;
const VORTEX_R0: f64 = 0.025;

/// The vortex's position of X at time t, and its deformation gradient.
fn vortex(x: Vec3, t: f64) -> (Vec3, Mat3) {
    let c = Vec3::new(0.04, 0.04, 0.0);
    let d = Vec3::new(x.x - c.x, x.y - c.y, 0.0);
    let r2 = d.norm_squared();
    let theta = VORTEX_TURN * t / VORTEX_DURATION * (-r2 / (VORTEX_R0 * VORTEX_R0)).exp();
    let (s, co) = theta.sin_cos();
    let q = Mat3::new(co, -s, 0.0, s, co, 0.0, 0.0, 0.0, 1.0);
    let dq = Mat3::new(-s, -co, 0.0, co, -s, 0.0, 0.0, 0.0, 0.0);
    let grad_theta = d * (-2.0 * theta / (VORTEX_R0 * VORTEX_R0));
    let f = q + (dq * d) * grad_theta.transpose();
    (c + q * d + Vec3::new(0.0, 0.0, x.z), f)
}

/// Drives `model` through the vortex to `until` (the velocity of every node set each step to
/// what carries it onto the exact path, the forces ignored); returns the state or the
/// failure.
fn drive_vortex(model: &Model, until: f64) -> Result<State, Failure> {
    let mut state = State::new(model, vec![Vec3::zeros(); model.points()])?;
    while state.clock.time < until {
        let t = state.clock.time + state.clock.dt;
        for i in 0..model.points() {
            let target = vortex(model.mesh.nodes[i], t).0;
            state.motion.v[i] = (target - state.motion.x[i]) / state.clock.dt;
            state.motion.force[i] = Vec3::zeros();
        }
        kcview::solver::step(model, &mut state)?;
    }
    Ok(state)
}

/// The median over the points of |F − F_vortex| / |F_vortex| at the state's time.
fn median_error(model: &Model, state: &State) -> f64 {
    let mut errors: Vec<f64> = (0..model.points())
        .map(|i| {
            let f = vortex(model.mesh.nodes[i], state.clock.time).1;
            (state.points.work[i].def_grad - f).norm() / f.norm()
        })
        .collect();
    errors.sort_by(f64::total_cmp);
    errors[errors.len() / 2]
}

/// Driven through the vortex (5 rad at the centre), RK points on the reference
/// configuration stop when their octants invert (at about 3.4 rad); re-based points carry on
/// through the whole turn. Where both run (at 2.6e-4 s, 3.25 rad) the re-based points'
/// deformation gradients are as close to the vortex's as the reference configuration's: the
/// median relative error within 20 % of theirs (both are limited by the same resolution: the
/// turn varies by up to 1.1 rad over a spacing there). Both integrations.
#[test]
fn rebased_points_carry_on_where_the_octants_invert() {
    let reference = drive_vortex(&vortex_model(None), VORTEX_DURATION);
    let failure = reference.expect_err("the octants invert");
    assert!(
        matches!(failure, Failure::InvertedPoint { part: "octant", .. }),
        "{failure}"
    );
    let both = 2.6e-4;
    let off = median_error(
        &vortex_model(None),
        &drive_vortex(&vortex_model(None), both).unwrap(),
    );
    for integration in INTEGRATIONS {
        let model = vortex_model_integrated(Some(kcview::rebase::DEFAULT_STRAIN), integration);
        let state = drive_vortex(&model, VORTEX_DURATION).unwrap();
        let resets: usize = state.conversion.rebasings.iter().map(|r| r.points).sum();
        println!(
            "{integration:?}: without re-basing: {failure}; re-based: {} steps, {resets} resets in {} steps",
            state.clock.step,
            state.conversion.rebasings.len()
        );
        assert!(resets > model.points());
        let on = median_error(&model, &drive_vortex(&model, both).unwrap());
        println!(
            "{integration:?}: median F error at {both:e} s: {on:.3e} re-based, {off:.3e} without"
        );
        assert!(on <= 1.2 * off, "{integration:?}: {on:e} against {off:e}");
    }
}

/// Re-basing gives the same results for 1 and 2 threads, bit for bit, in both integrations.
#[test]
fn rebased_runs_are_deterministic_for_any_thread_count() {
    for integration in INTEGRATIONS {
        deterministic_for_any_thread_count(vortex_model_integrated(
            Some(kcview::rebase::DEFAULT_STRAIN),
            integration,
        ));
    }
}

fn deterministic_for_any_thread_count(model: Model) {
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| drive_vortex(&model, 0.5 * VORTEX_DURATION).unwrap())
    };
    let (one, two) = (run(1), run(2));
    assert!(!one.conversion.rebasings.is_empty());
    assert_eq!(one.clock.step, two.clock.step);
    for i in 0..model.points() {
        assert_eq!(one.motion.x[i], two.motion.x[i], "point {i}");
        assert_eq!(one.points.stress[i], two.points.stress[i], "point {i}");
        assert_eq!(
            one.points.work[i].def_grad, two.points.work[i].def_grad,
            "point {i}"
        );
    }
}

/// A free elastic RK block of 5 × 5 × 5 nodes set stretching along x at up to 20 m/s, run
/// for 30 µs (about two periods of its lowest mode): returns the state.
fn stretching_block(strain: Option<f64>, integration: Integration) -> (Model, State) {
    let mut model = elastic_model(block(5, 0.1, 3), Controls::default().stabilization)
        .into_rk(kcview::rk::DEFAULT_SUPPORT)
        .unwrap();
    model.rk.as_mut().unwrap().rebase_strain = strain;
    let model = integrated(model, integration);
    let velocity = model
        .mesh
        .nodes
        .iter()
        .map(|x| Vec3::new(20.0 * (x.x - 0.02) / 0.02, 0.0, 0.0))
        .collect();
    let mut state = State::new(&model, velocity).unwrap();
    while state.clock.time < 30e-6 {
        kcview::solver::step(&model, &mut state).unwrap();
    }
    (model, state)
}

/// A run whose tolerance is never reached equals the same run with re-basing off, bit for
/// bit.
#[test]
fn a_tolerance_never_reached_changes_nothing() {
    let (_, off) = stretching_block(None, Integration::default());
    let (_, on) = stretching_block(Some(10.0), Integration::default());
    assert!(on.conversion.rebasings.is_empty());
    assert_eq!(off.clock.step, on.clock.step);
    for i in 0..off.motion.x.len() {
        assert_eq!(off.motion.x[i], on.motion.x[i], "point {i}");
        assert_eq!(off.motion.v[i], on.motion.v[i], "point {i}");
        assert_eq!(off.points.stress[i], on.points.stress[i], "point {i}");
    }
}

/// Energy across resets: the stretching block re-based whenever its strain since the last
/// basis passes 0.02 % (many resets) keeps its energy balance within that of the same run
/// without re-basing, or within 1 % of the initial energy, in both integrations.
#[test]
fn energy_balance_holds_across_resets() {
    let error = |(model, state): (Model, State)| {
        let e = state.energies(&model);
        (
            e.defect().abs() / e.initial,
            state.conversion.rebasings.len(),
        )
    };
    let (without, _) = error(stretching_block(None, Integration::default()));
    for integration in INTEGRATIONS {
        let (with, resets) = error(stretching_block(Some(0.0002), integration));
        println!(
            "{integration:?}: energy error {with:.3e} with {resets} re-basing steps, {without:.3e} without"
        );
        assert!(resets >= 5, "{integration:?}: {resets} re-basing steps");
        assert!(
            with <= without.max(0.01),
            "{integration:?}: {with:e} against {without:e}"
        );
    }
}

/// The RK Taylor bar at 4 × 40 (227 m/s, to 80 µs) re-based at the default tolerance
/// completes with its energy balance within 1 %, its final length and footprint radius within
/// the bands of the RK Taylor bar's verification (published 21.4 mm ± 3 %, 7.0 mm ± 6 %), and
/// its resets show in the summary, the events and the `resets` field. Before re-based rows
/// were composed with Λ, this run stopped at 8.6 µs with an inverted point.
#[test]
fn the_rebased_rk_taylor_bar_completes_and_records_its_resets() {
    let dir = tempfile::tempdir().unwrap();
    let loaded = built_in(
        "taylor-bar",
        &[
            "method=\"rk\"",
            "mesh.radial_divisions=4",
            "mesh.axial_divisions=40",
            "solver.rebase=true",
        ],
    );
    let path = dir.path().join("rebased.rrd");
    let s = record_to(&loaded, &path);
    assert!(
        matches!(s.outcome, kcview::run::Outcome::Completed),
        "{:?}",
        s.outcome
    );
    let kcview::run::RebasingSummary {
        steps,
        resets,
        seconds,
        ..
    } = s.rebasing.unwrap();
    println!(
        "re-based: {steps} re-basing steps, {resets} point resets, {:.1} µs per point",
        1e6 * seconds / resets as f64
    );
    assert!(steps > 0 && resets > 0);
    let read = kcview::record::read_rrd(&path).unwrap();
    let last = read.frames.last().unwrap();
    let length = last
        .positions
        .iter()
        .map(|x| f64::from(x[2]))
        .fold(f64::MIN, f64::max);
    let radius = last
        .positions
        .iter()
        .map(|x| f64::from(x[0]).hypot(f64::from(x[1])))
        .fold(0.0, f64::max);
    println!(
        "final length {:.3} mm, footprint radius {:.3} mm",
        length * 1e3,
        radius * 1e3
    );
    assert_rk_taylor_bar_bands(length, radius, s.max_balance_error);
    let events = &read.texts["/events"];
    assert_eq!(
        events
            .iter()
            .filter(|(_, t)| t.contains("re-based"))
            .count(),
        steps
    );
    assert!(
        last.fields["resets"].iter().all(|&r| r >= 1.0),
        "every point of the rod is re-based"
    );
}

/// On a coarse slab (14 × 14 × 18) struck at 381 m/s (coupled, re-based), the points re-based at the
/// crater's wall are few at a time, and meeting the integration constraint exactly there made
/// their point rows up to 30 times steeper than their supports (1/‖g‖ down to 0.03 h, and the
/// time step with it, `docs/decisions.md#rebase-relaxation`). The correction relaxes the
/// constraint where it would make a row steeper than 1/([`STEEPEST_ROW`] h): by 0.2 ms some
/// re-basing has been relaxed, and every re-based point's rows, point and sub-cells, act over
/// at least [`STEEPEST_ROW`] of its support length h. (Measured: 22 re-basings, 302 points,
/// 2 of them relaxed. The test struck at 749 m/s until the DIF was held past its rate limits,
/// after which no point is re-based there by 0.2 ms; it ran on 12 × 12 × 15 until the time
/// step took the bulk viscosity's linear term always, after which that slab relaxes no
/// re-basing by 0.2 ms at 301–1058 m/s, nor by 0.4 ms at 301–606 m/s.)
///
/// [`STEEPEST_ROW`]: kcview::rebase::STEEPEST_ROW
#[test]
fn rebased_rows_at_a_crater_wall_stay_within_the_steepest_row() {
    let (model, state, _) = completed_slab(&[
        "mesh.divisions=[14,14,18]",
        "solver.rebase=true",
        "condition.2.velocity=[0.0,0.0,-381.0]",
        "end_time=2e-4",
    ]);
    let rebasings = &state.conversion.rebasings;
    let relaxed = rebasings.iter().filter(|r| r.relaxation > 0.0).count();
    println!("{} re-basings, {relaxed} relaxed", rebasings.len());
    assert!(relaxed > 0, "no re-basing was relaxed");
    let c = model.rk.as_ref().unwrap().normalized_support;
    let bases = state
        .approximation
        .stencils
        .as_ref()
        .unwrap()
        .bases
        .as_ref();
    let mut checked = 0;
    for (i, basis) in bases.unwrap().iter().enumerate() {
        if let Some(b) = basis {
            let h = b.support.thinnest / c;
            assert!(
                b.gradient_length >= kcview::rebase::STEEPEST_ROW * h * (1.0 - 1e-12),
                "point {i}: 1/‖g‖ = {:.3} h",
                b.gradient_length / h
            );
            checked += 1;
        }
    }
    assert!(checked > 0);
}

/// 2/ω_max of the assembled stiffness of `state` (nodal values, the lumped masses): the
/// central-difference stability limit of its linear motions.
fn stability_limit(model: &Model, state: &State) -> f64 {
    let k = stiffness_at(model, state);
    let n = 3 * model.points();
    let scaled = nalgebra::DMatrix::from_fn(n, n, |a, b| {
        k[(a, b)] / (model.mass[a / 3] * model.mass[b / 3]).sqrt()
    });
    let largest = scaled.symmetric_eigenvalues().max();
    2.0 / largest.sqrt()
}

/// The time step of a re-based block is within the stability limit 2/ω_max of its assembled
/// stiffness (nodal values, lumped masses; [`stability_limit`]), and so is the step of the
/// block before the reset: an RK block of 5 × 5 × 5 nodes deformed by x = X + κ (Y², Z², X²)/L
/// (L = 40 mm, gradients up to 2κ), regular and distorted, all its points re-based or only
/// those of one corner (re-based rows beside rows of the reference octants, on the same
/// columns). Measured (the step over the limit after the reset): 0.36–0.58, where the
/// re-based points' own rows alone gave 0.45–0.63; the column bound is what holds the slab
/// struck at 1058 m/s ([`a_rebased_slab_struck_at_1058_mps_keeps_its_energy`]).
#[test]
fn a_rebased_block_steps_within_its_stability_limit() {
    for (distortion, corner, kappa) in [
        (0.0, false, 0.0),
        (0.15, false, 0.3),
        (0.15, true, 0.3),
        (0.15, true, 0.6),
        (0.0, true, 0.8),
    ] {
        let label = format!("distortion {distortion}, corner only {corner}, κ {kappa}");
        let model = elastic_model(block(5, distortion, 13), Controls::default().stabilization)
            .into_rk(kcview::rk::DEFAULT_SUPPORT)
            .unwrap();
        let mut state = State::new(&model, vec![Vec3::zeros(); model.points()]).unwrap();
        let length = 0.04;
        for i in 0..model.points() {
            let p = model.mesh.nodes[i];
            state.motion.x[i] = p + kappa * Vec3::new(p.y * p.y, p.z * p.z, p.x * p.x) / length;
        }
        state.sync_coefficients(&model).unwrap();
        compute_forces(&model, &mut state, 0.0).unwrap();
        let (before, _) = kcview::solver::stable_time_step(&model, &state).unwrap();
        let limit = stability_limit(&model, &state);
        assert!(
            before <= limit,
            "{label}: before the reset {before:e} > {limit:e}"
        );
        let points: Vec<usize> = converted(&state)
            .into_iter()
            .filter(|&i| !corner || model.mesh.nodes[i].max() < 0.025)
            .collect();
        state.rebase(&model, &points).unwrap();
        compute_forces(&model, &mut state, 0.0).unwrap();
        let (after, limiter) = kcview::solver::stable_time_step(&model, &state).unwrap();
        let limit = stability_limit(&model, &state);
        println!("{label}: {:.3} of the limit ({limiter})", after / limit);
        assert!(after <= limit, "{label}: re-based {after:e} > {limit:e}");
    }
}

/// The slab struck at 1058 m/s, coupled and re-based, on the scene's mesh to 0.2 ms: it
/// completes with an energy balance error below 1 %. Without the column bound on re-based
/// points' steps ([`kcview::rebase::Basis::column_length`]) its step collapsed at 0.137 ms
/// after the balance had gone (error 0.94). Measured: 1,458 steps, error 1.6e-3, the
/// projectile at 963 m/s, 179 s on 1 thread.
#[test]
#[ignore = "3 minutes on 2 cores"]
fn a_rebased_slab_struck_at_1058_mps_keeps_its_energy() {
    let (_, state, error) = completed_slab(&[
        "solver.rebase=true",
        "condition.2.velocity=[0.0,0.0,-1058.0]",
        "end_time=2e-4",
    ]);
    println!("{} steps, energy balance error {error:e}", state.clock.step);
    assert!(error < 0.01, "energy balance error {error:e}");
}
