//! Verification against analytic and published results: the elastic bar on a rigid wall, the
//! Taylor bar, objectivity, and determinism across thread counts.

// Index loops over nodes and components read like the formulas they check.
#![allow(clippy::needless_range_loop)]

use crate::common;

use crate::common::run_to_end;
use kcview::material::{Hardening, Material, Plastic};
use kcview::run::Outcome;
use kcview::scenario;
use kcview::solver::{self, State};
use kcview::{Mat3, Vec3};

/// The elastic bar (ν = 0, so exactly one-dimensional) strikes a rigid wall at v0 = 10 m/s,
/// with `overrides`. Returns the ratios to the analytic values (c0 = √(E/ρ)) of the wave's
/// arrival at the middle (L/(2 c0)), the stress plateau behind it (ρ c0 v0), the contact time
/// (2L/c0) and the rebound velocity (+v0), and the energy balance error.
fn elastic_bar(overrides: &[&str]) -> [f64; 5] {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let loaded = scenario::load("elastic-bar", &overrides).unwrap();
    let (model, mut state) = loaded.build().unwrap();
    // The analytic values follow from the scenario's own parameters.
    let elastic = *model.materials[0].elastic();
    let (rho, e) = (elastic.density, elastic.youngs_modulus);
    let (lo, hi) = model.mesh.bounds();
    let length = hi.z - lo.z;
    let v0 = -state.motion.v[0].z;
    assert_eq!(elastic.poisson_ratio, 0.0, "the analytic values need ν = 0");
    let c0 = f64::sqrt(e / rho);
    let plateau = rho * c0 * v0;
    let middle = (0..model.points())
        .min_by(|&a, &b| {
            let d = |i: usize| (model.mesh.nodes[i] - Vec3::new(0.005, 0.005, 0.05)).norm();
            d(a).total_cmp(&d(b))
        })
        .unwrap();
    let mut arrival = None;
    let mut window = Vec::new();
    // The contact ends with the last step in which the wall pushes on the bar.
    let mut release = None;
    let (outcome, max_error) = run_to_end(&loaded, &model, &mut state, |s| {
        let p = -s.points.stress[middle][(2, 2)];
        if arrival.is_none() && p > 0.5 * plateau {
            arrival = Some(s.clock.time);
        }
        if s.clock.time > 0.7 * length / c0 && s.clock.time < 1.3 * length / c0 {
            window.push(p);
        }
        if s.contact.wall_forces[0].z > 0.0 {
            release = Some(s.clock.time);
        }
    });
    assert_eq!(outcome, Outcome::Completed);
    let arrival = arrival.expect("the wave reaches the middle");
    let mean = window.iter().sum::<f64>() / window.len() as f64;
    let release = release.expect("the bar touches the wall");
    let momentum: f64 = (0..model.points())
        .map(|i| model.mass[i] * state.motion.v[i].z)
        .sum();
    let mass: f64 = model.mass.iter().sum();
    let ratios = [
        arrival / (0.5 * length / c0),
        mean / plateau,
        release / (2.0 * length / c0),
        momentum / mass / v0,
        max_error,
    ];
    println!(
        "elastic bar {overrides:?}: arrival {:.4}, plateau {:.4}, contact {:.4}, rebound {:.4} (ratios to analytic); energy error {max_error:.2e}",
        ratios[0], ratios[1], ratios[2], ratios[3]
    );
    ratios
}

/// FE elastic bar: arrival, plateau, contact time and rebound each within 2 % of the analytic
/// values; energy balance error below 1 %.
#[test]
fn elastic_bar_on_rigid_wall() {
    let [arrival, plateau, contact, rebound, error] = elastic_bar(&[]);
    for (what, ratio) in [
        ("arrival", arrival),
        ("plateau", plateau),
        ("contact time", contact),
        ("rebound", rebound),
    ] {
        assert!((ratio - 1.0).abs() < 0.02, "{what}: {ratio} of analytic");
    }
    assert!(error < 0.01, "energy balance error {error:e}");
}

/// RK elastic bar: plateau and rebound within 3 % of the analytic values, energy balance error
/// below 1 %; the arrival and the contact time within 3 % too.
#[test]
fn rk_elastic_bar_on_rigid_wall() {
    let [arrival, plateau, contact, rebound, error] = elastic_bar(&["method=\"rk\""]);
    for (what, ratio) in [
        ("arrival", arrival),
        ("plateau", plateau),
        ("contact time", contact),
        ("rebound", rebound),
    ] {
        assert!((ratio - 1.0).abs() < 0.03, "{what}: {ratio} of analytic");
    }
    assert!(error < 0.01, "energy balance error {error:e}");
}

/// Runs the Taylor bar (Kamoulakos) with `overrides`; returns the final length and the
/// mushroom radius (largest radius, at the impact face) in m, and the energy balance error.
fn taylor_bar(overrides: &[&str]) -> (f64, f64, f64) {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let loaded = scenario::load("taylor-bar", &overrides).unwrap();
    let (model, mut state) = loaded.build().unwrap();
    let initial_kinetic = state.energies(&model).kinetic;
    assert!(
        (initial_kinetic / 59.95 - 1.0).abs() < 1e-3,
        "initial kinetic energy {initial_kinetic} J"
    );
    let (outcome, max_error) = run_to_end(&loaded, &model, &mut state, |_| {});
    assert_eq!(outcome, Outcome::Completed);
    let (length, radius) = common::taylor_bar_shape(&state);
    let peak = (0..model.points())
        .map(|i| state.variable(&model, i, "plastic_strain").unwrap())
        .fold(0.0, f64::max);
    println!(
        "taylor bar {overrides:?}: final length {:.3} mm, mushroom radius {:.3} mm, peak plastic strain {peak:.3}, steps {}, energy error {max_error:.2e}",
        length * 1e3,
        radius * 1e3,
        state.clock.step
    );
    (length, radius, max_error)
}

/// FE Taylor bar: final length 21.4 mm ± 2 % and mushroom radius 7.0 mm ± 5 % (published
/// 21.26–21.66 mm, 6.9–7.2 mm), energy balance error below 1 %, on 6 × 60 divisions, the
/// suite's version (measured: 21.767 mm, 6.698 mm; the radius converges from below).
#[test]
fn taylor_bar_final_shape() {
    let (length, radius, error) =
        taylor_bar(&["mesh.radial_divisions=6", "mesh.axial_divisions=60"]);
    common::assert_taylor_bar_bands(length, radius, error, (0.02, 0.05));
}

/// The bands of [`taylor_bar_final_shape`] at the default resolution, 10 × 100 (measured:
/// 21.622 mm, 6.842 mm, on the quarter model that equals the whole rod). About 1 minute on 2
/// cores by itself (227 s beside the other tests, the suite's longest run before it was
/// ignored); run it with `cargo test --release --test suite verification::taylor_bar_final
/// -- --ignored`.
#[test]
#[ignore = "1 minute on 2 cores"]
fn taylor_bar_final_shape_at_10_by_100() {
    let (length, radius, error) = taylor_bar(&[]);
    common::assert_taylor_bar_bands(length, radius, error, (0.02, 0.05));
}

/// The RK Taylor bar on `radial` × `axial` divisions: final length 21.4 mm ± 3 % and
/// mushroom radius 7.0 mm ± 6 %, energy balance error below 1 %.
fn assert_rk_taylor_bar(radial: usize, axial: usize) {
    let (length, radius, error) = taylor_bar(&[
        "method=\"rk\"",
        &format!("mesh.radial_divisions={radial}"),
        &format!("mesh.axial_divisions={axial}"),
    ]);
    common::assert_rk_taylor_bar_bands(length, radius, error);
}

/// RK Taylor bar: the bands of [`assert_rk_taylor_bar`] on 4 × 40 divisions, the suite's
/// version (measured 21.837 mm, 6.676 mm).
#[test]
fn rk_taylor_bar_final_shape() {
    assert_rk_taylor_bar(4, 40);
}

/// RK Taylor bar: the bands of [`assert_rk_taylor_bar`] on 6 × 60 divisions (a twentieth of
/// the default's cost; the radius grows with resolution, 6.725 mm here, 6.815 mm at 8 × 80
/// and 6.884 mm at the default 10 × 100; `kcview study accuracy` runs them all). It took 301 s
/// beside the other tests; run it with
/// `cargo test --release --test suite verification::rk_taylor -- --ignored`.
#[test]
#[ignore = "5 minutes beside other tests"]
fn rk_taylor_bar_final_shape_at_6_by_60() {
    assert_rk_taylor_bar(6, 60);
}

/// Re-based RK Taylor bar (`solver.rebase = true`, the default tolerance): the bands of
/// [`rk_taylor_bar_final_shape_at_6_by_60`] on the same mesh, 21.4 mm ± 3 % and 7.0 mm ± 6 %,
/// energy balance error below 1 % (the suite checks the same bands at 4 × 40 in
/// tests/rebase.rs).
#[test]
#[ignore = "2 minutes on 2 cores"]
fn rebased_rk_taylor_bar_final_shape() {
    let (length, radius, error) = taylor_bar(&[
        "method=\"rk\"",
        "mesh.radial_divisions=6",
        "mesh.axial_divisions=60",
        "solver.rebase=true",
    ]);
    common::assert_rk_taylor_bar_bands(length, radius, error);
}

/// Objectivity: a block carrying a uniform stress σ₀ turned rigidly by 90° about a skew axis
/// in 200 steps ends with exactly the rotated stress R σ₀ Rᵀ (to 1e-8 relative) and no
/// stabilization stress: a rigid rotation creates no new stress.
#[test]
fn rigid_rotation_creates_no_stress() {
    let model = common::elastic_model(common::block(4, 0.1, 9), 1.0);
    let mut state = State::new(&model, vec![Vec3::zeros(); model.points()]).unwrap();
    let sigma0 = Mat3::new(50e6, 20e6, -10e6, 20e6, -30e6, 5e6, -10e6, 5e6, 10e6);
    state.points.stress.iter_mut().for_each(|s| *s = sigma0);
    let axis = nalgebra::Unit::new_normalize(Vec3::new(1.0, 2.0, 3.0));
    let steps = 200;
    let dt = 1e-6;
    let rotation = |k: usize| {
        nalgebra::Rotation3::from_axis_angle(
            &axis,
            std::f64::consts::FRAC_PI_2 * k as f64 / steps as f64,
        )
    };
    for k in 1..=steps {
        let r = rotation(k);
        for i in 0..model.points() {
            let x = r * model.mesh.nodes[i];
            state.motion.v[i] = (x - state.motion.x[i]) / dt;
            state.motion.x[i] = x;
        }
        solver::compute_forces(&model, &mut state, dt).unwrap();
    }
    let r = rotation(steps).into_inner();
    let expected = r * sigma0 * r.transpose();
    for i in 0..model.points() {
        let err = (state.points.stress[i] - expected).norm() / sigma0.norm();
        assert!(err < 1e-8, "point {i}: error {err:e}");
    }
    let tau = common::largest_stabilization_stress(&state);
    assert!(
        tau < 1e-8 * sigma0.norm(),
        "stabilization stress {tau:e} Pa"
    );
}

/// The Taylor bar with `method` (4,896 points, so the fixed-chunk sums split, 10 µs) gives
/// bit-identical positions, velocities, RK coefficients, stresses, histories and energies on
/// 1 thread and on each of `threads`.
fn assert_thread_independent(method: &str, threads: &[usize]) {
    let mut overrides = [
        "end_time=10e-6",
        "mesh.radial_divisions=10",
        "mesh.axial_divisions=50",
        &format!("method=\"{method}\""),
    ]
    .map(String::from)
    .to_vec();
    if method == "coupled" {
        overrides.push(TRIGGER.to_string());
    }
    assert_scenario_thread_independent("taylor-bar", &overrides, 4096, threads);
}

/// The scenario `name` with `overrides` (more than `points` points) gives bit-identical
/// positions, velocities, RK coefficients, stresses, histories, energies, conversions, links
/// and fragments on 1 thread and on each of `threads`.
fn assert_scenario_thread_independent(
    name: &str,
    overrides: &[String],
    points: usize,
    threads: &[usize],
) {
    let loaded = scenario::load(name, overrides).unwrap();
    let method = loaded.scenario.method.name();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let (model, mut state) = loaded.build().unwrap();
            assert!(model.points() > points);
            let (outcome, _) = run_to_end(&loaded, &model, &mut state, |_| {});
            assert_eq!(outcome, Outcome::Completed);
            let e = state.energies(&model);
            let energies =
                [e.kinetic, e.internal, e.stabilization, e.viscous, e.contact].map(f64::to_bits);
            let fragments = state.fragments(&model).of_point;
            (state, (energies, fragments))
        })
    };
    let bits = |v: &[Vec3]| {
        v.iter()
            .flat_map(|x| x.iter().map(|c| c.to_bits()).collect::<Vec<_>>())
            .collect::<Vec<_>>()
    };
    let sbits = |v: &[Mat3]| {
        v.iter()
            .flat_map(|m| m.iter().map(|c| c.to_bits()).collect::<Vec<_>>())
            .collect::<Vec<_>>()
    };
    let (a, ea) = run(1);
    assert!(a.clock.step > 100);
    if a.fracture.is_some() {
        assert!(
            ea.1.iter().any(|&f| f != 0),
            "the body breaks within the run"
        );
    }
    if method == "coupled" {
        assert!(
            !a.conversion.events.is_empty(),
            "the trigger fires within the run"
        );
    }
    for &threads in threads {
        let (b, eb) = run(threads);
        assert_eq!(
            (a.clock.step, a.clock.time.to_bits()),
            (b.clock.step, b.clock.time.to_bits()),
            "{threads} threads"
        );
        assert_eq!(
            bits(&a.motion.x),
            bits(&b.motion.x),
            "{threads} threads: positions"
        );
        assert_eq!(
            bits(&a.motion.v),
            bits(&b.motion.v),
            "{threads} threads: velocities"
        );
        let coefficients = |s: &State| {
            s.approximation
                .coefficients
                .as_ref()
                .map(|c| (bits(&c.x), bits(&c.v), c.iterations))
        };
        assert_eq!(
            a.conversion
                .coupling
                .iter()
                .map(|r| r.to_bits())
                .collect::<Vec<_>>(),
            b.conversion
                .coupling
                .iter()
                .map(|r| r.to_bits())
                .collect::<Vec<_>>(),
            "{threads} threads: coupling field"
        );
        assert_eq!(
            a.conversion.events, b.conversion.events,
            "{threads} threads: conversions"
        );
        assert_eq!(
            coefficients(&a),
            coefficients(&b),
            "{threads} threads: RK coefficients"
        );
        assert_eq!(
            sbits(&a.points.stress),
            sbits(&b.points.stress),
            "{threads} threads: stresses"
        );
        assert_eq!(
            sbits(&a.points.subcell_stress),
            sbits(&b.points.subcell_stress),
            "{threads} threads: sub-cell stresses"
        );
        assert_eq!(
            a.points
                .history
                .iter()
                .map(|h| h.to_bits())
                .collect::<Vec<_>>(),
            b.points
                .history
                .iter()
                .map(|h| h.to_bits())
                .collect::<Vec<_>>(),
            "{threads} threads: histories"
        );
        assert_eq!(ea.0, eb.0, "{threads} threads: energies");
        assert_eq!(ea.1, eb.1, "{threads} threads: fragments");
        assert_eq!(a.fracture, b.fracture, "{threads} threads: links");
    }
}

/// Determinism of fracture (failures, dead elements, cut links, fragments) through
/// conversion: the coupled bar pulled apart on 1 and 2 threads is bit-identical.
#[test]
fn coupled_fracture_one_and_two_threads_are_bit_identical() {
    let overrides = ["method=\"coupled\"".to_string()];
    assert_scenario_thread_independent("bar-pull-apart", &overrides, 1000, &[2]);
}

/// An `rk` model gives up its FE stencils once its state is built (every row is the state's
/// own; the model then holds fewer bytes), and nothing needed them: the `rk` bar of
/// `bar-pull-apart` (which breaks, so its stencils are rebuilt as links go) stepped 60 times
/// from the built state with the released model, from a state built anew from the released
/// model, and from a state of the same model that keeps its FE stencils (the scenario's FE
/// model turned into RK) is bit-identical in positions, velocities, stresses and links.
#[test]
fn an_rk_model_runs_the_same_without_its_fe_stencils() {
    let loaded = scenario::load("bar-pull-apart", &["method=\"rk\"".to_string()]).unwrap();
    let (model, mut built) = loaded.build().unwrap();
    assert!(model.all_rk());
    assert!(model.integration.subcells.nodes.is_empty());
    let fe = scenario::load("bar-pull-apart", &["method=\"fe\"".to_string()]).unwrap();
    let kept = (fe.build().unwrap().0)
        .into_rk(loaded.scenario.solver.rk_support)
        .unwrap();
    assert!(
        kept.bytes() > model.bytes(),
        "{} against {}",
        kept.bytes(),
        model.bytes()
    );
    let v = built.motion.v.clone();
    let mut anew = State::new(&model, v.clone()).unwrap();
    let mut reference = State::new(&kept, v).unwrap();
    for _ in 0..60 {
        solver::step(&model, &mut built).unwrap();
        solver::step(&model, &mut anew).unwrap();
        solver::step(&kept, &mut reference).unwrap();
    }
    let bits = |s: &State| {
        let m = &s.motion;
        let mut b: Vec<u64> =
            m.x.iter()
                .chain(&m.v)
                .flat_map(|p| p.iter().map(|c| c.to_bits()).collect::<Vec<_>>())
                .collect();
        b.extend(
            s.points
                .stress
                .iter()
                .flat_map(|t| t.iter().map(|c| c.to_bits()).collect::<Vec<_>>()),
        );
        b
    };
    assert!(bits(&built) == bits(&reference));
    assert!(bits(&anew) == bits(&reference));
    assert_eq!(built.fracture, reference.fracture);
    assert_eq!(anew.fracture, reference.fracture);
    assert!(built.fracture.as_ref().unwrap().failed.iter().any(|&f| f));
}

/// Determinism of debris contact: the coarse slab (12 × 12 × 15) struck at 749 m/s with
/// debris contact, to 0.15 ms (about 140 steps; 39 points are free debris by 0.1 ms), on 1 and
/// 2 threads is bit-identical.
#[test]
fn debris_contact_one_and_two_threads_are_bit_identical() {
    let overrides = [
        "mesh.divisions=[12,12,15]",
        "condition.2.velocity=[0.0,0.0,-749.0]",
        "end_time=0.15e-3",
        "fracture.debris_contact=true",
    ]
    .map(str::to_string);
    assert_scenario_thread_independent("slab-perforation", &overrides, 2000, &[2]);
}

/// Determinism of crack tracking: the Kalthoff–Winkler plate to 30 µs (its crack grows from
/// 24 µs) on 1 and 2 threads is bit-identical, its cracks' normals too.
#[test]
fn tracked_crack_one_and_two_threads_are_bit_identical() {
    let overrides = ["end_time=30e-6".to_string()];
    assert_scenario_thread_independent("kalthoff-winkler", &overrides, 20_000, &[2]);
}

/// Determinism of FE points: 1, 2 and 3 threads are bit-identical.
#[test]
fn one_two_and_three_threads_are_bit_identical() {
    assert_thread_independent("fe", &[2, 3]);
}

/// Determinism of RK points (neighbour lists, stencils and the nodal-value solves included):
/// 1 and 2 threads are bit-identical.
#[test]
fn rk_one_and_two_threads_are_bit_identical() {
    assert_thread_independent("rk", &[2]);
}

/// Determinism of the FE → RK conversion (triggers, zones, rebuilt stencils): 1 and 2 threads
/// are bit-identical, the coupling field and the conversions included.
#[test]
fn coupled_one_and_two_threads_are_bit_identical() {
    assert_thread_independent("coupled", &[2]);
}

/// The trigger of the coupled Taylor-bar tests: effective plastic strain 0.5.
const TRIGGER: &str = "trigger=[{variable=\"plastic_strain\", threshold=0.5}]";

/// The coupled Taylor bar (trigger on ε̄ᵖ ≥ 0.5) on `radial` × `axial` divisions: final
/// length 21.4 mm ± 3 %, energy balance error below 1 %, and the trigger converts part, not
/// all, of the bar.
fn assert_coupled_taylor_bar(radial: usize, axial: usize) {
    let overrides = [
        "method=\"coupled\"".to_string(),
        TRIGGER.to_string(),
        format!("mesh.radial_divisions={radial}"),
        format!("mesh.axial_divisions={axial}"),
    ];
    let loaded = scenario::load("taylor-bar", &overrides).unwrap();
    let (model, mut state) = loaded.build().unwrap();
    let (outcome, error) = run_to_end(&loaded, &model, &mut state, |_| {});
    assert_eq!(outcome, Outcome::Completed);
    let length = state.motion.x.iter().map(|x| x.z).fold(f64::MIN, f64::max);
    let converted = state
        .conversion
        .coupling
        .iter()
        .filter(|&&r| r == 1.0)
        .count() as f64
        / model.points() as f64;
    println!(
        "coupled taylor bar: final length {:.3} mm, {} conversions, {:.1} % of the points RK, energy error {error:.2e}",
        length * 1e3,
        state.conversion.events.len(),
        100.0 * converted
    );
    assert!(
        (length / 21.4e-3 - 1.0).abs() < 0.03,
        "final length {} mm",
        length * 1e3
    );
    assert!(error < 0.01, "energy balance error {error:e}");
    assert!(converted > 0.0 && converted < 1.0, "converted {converted}");
}

/// The coupled Taylor bar of [`assert_coupled_taylor_bar`] on 4 × 40 divisions, the suite's
/// version (measured 21.931 mm, 47.6 % of the points RK).
#[test]
fn coupled_taylor_bar_final_length() {
    assert_coupled_taylor_bar(4, 40);
}

/// The coupled Taylor bar of [`assert_coupled_taylor_bar`] on 6 × 60 divisions (the default
/// 10 × 100 and 8 × 80 are in `kcview study accuracy`). It took 114 s beside the other
/// tests; run it with `cargo test --release --test suite verification::coupled_taylor --
/// --ignored`.
#[test]
#[ignore = "2 minutes beside other tests"]
fn coupled_taylor_bar_final_length_at_6_by_60() {
    assert_coupled_taylor_bar(6, 60);
}

/// A coupled run whose trigger never fires is the FE run, bit for bit: one code path.
#[test]
fn coupled_without_conversion_is_fe() {
    let base = [
        "end_time=10e-6",
        "mesh.radial_divisions=4",
        "mesh.axial_divisions=40",
    ];
    let run = |extra: &[&str]| {
        let overrides: Vec<String> = base.iter().chain(extra).map(|s| s.to_string()).collect();
        let loaded = scenario::load("taylor-bar", &overrides).unwrap();
        let (model, mut state) = loaded.build().unwrap();
        let (outcome, _) = run_to_end(&loaded, &model, &mut state, |_| {});
        assert_eq!(outcome, Outcome::Completed);
        state
    };
    let fe = run(&[]);
    let coupled = run(&[
        "method=\"coupled\"",
        "trigger=[{variable=\"plastic_strain\", threshold=1e9}]",
    ]);
    assert!(coupled.conversion.events.is_empty() && coupled.approximation.stencils.is_none());
    assert_eq!(fe.clock.step, coupled.clock.step);
    let bits = |s: &State| {
        s.motion
            .x
            .iter()
            .chain(&s.motion.v)
            .flat_map(|x| x.iter().map(|c| c.to_bits()).collect::<Vec<_>>())
            .chain(
                s.points
                    .stress
                    .iter()
                    .flat_map(|m| m.iter().map(|c| c.to_bits()).collect::<Vec<_>>()),
            )
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&fe), bits(&coupled));
}

/// Free elastic vibration (`docs/method.md#energy-balance`): a free block set vibrating in its
/// lowest axial mode with 1 % random velocity noise on top keeps its total energy (kinetic +
/// internal + stabilization + viscous) to 0.5 % over 20 periods, and the noise does not grow:
/// the kinetic energy never exceeds the initial total energy by more than that 0.5 %. For
/// `method`.
fn free_vibration(method: &str) {
    // Lowest axial mode of a free bar: u ∝ cos(π z / L), period 2L/c0, resolved by about 100
    // steps (leapfrog's energy oscillates by ~(ω Δt)²/8, here 0.05 %).
    let e = common::ELASTIC;
    let (length, c0) = (0.2, f64::sqrt(e.youngs_modulus / e.density));
    let period = 2.0 * length / c0;
    let text = common::steel_block(20.0 * period, [0.02, 0.02, length], [2, 2, 40]);
    let overrides = [format!("method=\"{method}\"")];
    let loaded = scenario::parse(&text, "free vibration", "vibration", &overrides).unwrap();
    let (model, _) = loaded.build().unwrap();
    let mut noise = common::Noise::new(17);
    let velocity: Vec<Vec3> = model
        .mesh
        .nodes
        .iter()
        .map(|x| {
            let mode = Vec3::new(0.0, 0.0, (std::f64::consts::PI * x.z / length).cos());
            mode + 0.01 * Vec3::new(noise.next(), noise.next(), noise.next())
        })
        .collect();
    let mut state = State::new(&model, velocity).unwrap();
    let initial = state.energies(&model).total();
    let mut max_kinetic: f64 = 0.0;
    let (outcome, error) = run_to_end(&loaded, &model, &mut state, |s| {
        max_kinetic = max_kinetic.max(s.energies(&model).kinetic);
    });
    assert_eq!(outcome, Outcome::Completed);
    println!(
        "free vibration, {method}: {} steps, energy error {error:.2e}, max kinetic / initial total {:.4}",
        state.clock.step,
        max_kinetic / initial
    );
    assert!(error < 0.005, "energy balance error {error:e}");
    assert!(
        max_kinetic < 1.005 * initial,
        "kinetic {max_kinetic} J vs initial total {initial} J"
    );
}

/// FE points: free vibration (see [`free_vibration`]).
#[test]
fn free_vibration_keeps_energy_and_noise_does_not_grow() {
    free_vibration("fe");
}

/// RK points: free vibration (see [`free_vibration`]); the classic nodal-integration
/// instability would show as growing noise.
#[test]
fn rk_free_vibration_keeps_energy_and_noise_does_not_grow() {
    free_vibration("rk");
}

/// Johnson–Cook copper (Johnson & Cook 1983) in the Taylor bar: the run keeps
/// its energy balance (1 %), and adiabatic heating ties temperature to plastic strain at the
/// hottest point, ΔT = χ/(ρ c_v) ∫ σ_y dε̄ᵖ, so ΔT lies between χ σ_min ε̄ᵖ/(ρ c_v) and
/// χ σ_max ε̄ᵖ/(ρ c_v), with σ_min = A (1 − T*ᵐ) and σ_max = (A + B ε̄ᵖⁿ)(1 + C ln ε̇*_max).
#[test]
fn johnson_cook_taylor_bar_heats_adiabatically() {
    let builtin = scenario::BUILT_IN
        .iter()
        .find(|(n, _)| *n == "taylor-bar")
        .unwrap()
        .1;
    let start = builtin.find("[[material]]").unwrap();
    let end = builtin[start..].find("[[condition]]").unwrap() + start;
    let copper = r#"[[material]]
name = "copper"
model = "johnson-cook"
density = 8960.0
youngs_modulus = 124e9
poisson_ratio = 0.34
a = 90e6
b = 292e6
n = 0.31
c = 0.025
m = 1.09
melt_temperature = 1356.0
specific_heat = 383.0

"#;
    let text = format!("{}{copper}{}", &builtin[..start], &builtin[end..]);
    let overrides = [
        "end_time=30e-6",
        "mesh.radial_divisions=4",
        "mesh.axial_divisions=40",
    ]
    .map(String::from);
    let loaded = scenario::parse(&text, "johnson-cook taylor bar", "jc", &overrides).unwrap();
    let (model, mut state) = loaded.build().unwrap();
    // The largest plastic strain rate any return mapping used, sampled every step.
    let mut max_rate: f64 = 0.0;
    let (outcome, error) = run_to_end(&loaded, &model, &mut state, |s| {
        for i in 0..model.points() {
            max_rate = max_rate.max(s.variable(&model, i, "plastic_strain_rate").unwrap());
        }
    });
    assert_eq!(outcome, Outcome::Completed);
    assert!(error < 0.01, "energy balance error {error:e}");
    let (hottest, temperature) = (0..model.points())
        .map(|i| (i, state.variable(&model, i, "temperature").unwrap()))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    let strain = state.variable(&model, hottest, "plastic_strain").unwrap();
    let Material::Plastic(Plastic {
        elastic,
        hardening:
            Hardening::JohnsonCook {
                a,
                b,
                n,
                c,
                m,
                melt_temperature,
                room_temperature,
                reference_strain_rate,
                specific_heat,
                taylor_quinney,
            },
    }) = model.materials[0]
    else {
        panic!("the scenario's material is Johnson–Cook");
    };
    let (chi, rho, cv) = (taylor_quinney, elastic.density, specific_heat);
    let homologous = (temperature - room_temperature) / (melt_temperature - room_temperature);
    let sigma_min = a * (1.0 - homologous.powf(m));
    // Along the hottest point's path ε̄ᵖ and T only grow, so the final values bound the strain
    // and thermal factors; the rate factor is bounded by the largest rate of the run.
    let sigma_max =
        (a + b * strain.powf(n)) * (1.0 + c * (max_rate / reference_strain_rate).max(1.0).ln());
    let rise = temperature - loaded.scenario.initial_temperature;
    let (low, high) = (
        chi * sigma_min * strain / (rho * cv),
        chi * sigma_max * strain / (rho * cv),
    );
    println!("johnson-cook: hottest point ε̄ᵖ = {strain:.3}, ΔT = {rise:.1} K, bounds [{low:.1}, {high:.1}] K; energy error {error:.2e}");
    assert!(strain > 0.5, "the impact face flows: ε̄ᵖ = {strain}");
    assert!(
        rise >= low && rise <= high,
        "ΔT = {rise} K outside [{low}, {high}] K"
    );
}
