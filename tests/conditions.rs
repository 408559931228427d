//! Loads and kinematic conditions in a run: pressure on a face set, prescribed velocity with
//! a load curve, fixed nodes, and the external work they do in the energy balance.

use crate::common;

use kcview::run::Outcome;
use kcview::scenario;
use kcview::solver::{Model, State};
use kcview::Vec3;

/// A 10 mm elastic steel cube of 3 × 3 × 3 elements, run for 20 µs.
fn block() -> String {
    common::steel_block(20e-6, [0.01; 3], [3, 3, 3])
}

fn run(text: &str) -> (Model, State, f64) {
    let loaded = scenario::parse(text, "test scenario", "test", &[]).unwrap();
    let (model, mut state) = loaded.build().unwrap();
    let (outcome, error) = common::run_to_end(&loaded, &model, &mut state, |_| {});
    assert_eq!(outcome, Outcome::Completed);
    (model, state, error)
}

/// A free block with a constant pressure p on one face gains the momentum p A t (to 1e-4:
/// the loaded face's area changes only by the elastic strain, ~ p/E = 5e-6), and the work of
/// the pressure balances the energy to 1 %.
#[test]
fn pressure_on_a_free_block() {
    let p = 1e6;
    let text = format!(
        "{}\n[[condition]]\ntype = \"pressure\"\nfaces = {{ plane = \"x\", at = 0.01 }}\npressure = {p}\n",
        block()
    );
    let (model, state, max_error) = run(&text);
    // The leapfrog velocities live at t − ½Δt, where the impulse is p A (t − ½Δt).
    let momentum: Vec3 = (0..model.points())
        .map(|i| model.mass[i] * state.motion.v[i])
        .sum();
    let expected = -p * 1e-4 * (state.clock.time - 0.5 * state.clock.dt_prev);
    assert!(
        (momentum.x / expected - 1.0).abs() < 1e-4,
        "momentum {momentum:?} vs {expected:e}"
    );
    assert!(momentum.y.abs() < 1e-9 * expected.abs() && momentum.z.abs() < 1e-9 * expected.abs());
    let e = state.energies(&model);
    assert!(e.external_work > 0.0);
    println!("energy balance error {max_error:.3e}");
    assert!(max_error < 0.01, "energy balance error {max_error:e}");
}

/// A block fixed at z = 0 and pulled at z = L with a velocity ramped to 1 m/s over 5 µs: the
/// driven nodes follow the curve (their displacement is its integral, ½·5 µs·1 m/s + (t − 5 µs)·1 m/s),
/// the fixed nodes do not move, and the work of the condition balances the energy to 1 %.
#[test]
fn prescribed_velocity_with_load_curve_and_fixed_nodes() {
    let text = format!(
        "{}\n[[condition]]\ntype = \"fixed\"\nnodes = {{ plane = \"z\", at = 0.0 }}\n\n[[condition]]\ntype = \"velocity\"\nnodes = {{ plane = \"z\", at = 0.01 }}\nvelocity = {{ z = 1.0 }}\ncurve = [[0.0, 0.0], [5e-6, 1.0]]\n",
        block()
    );
    let (model, state, max_error) = run(&text);
    let t = state.clock.time;
    let expected = 0.5 * 5e-6 + (t - 5e-6);
    // The positions integrate the velocity with the midpoint rule, exact on each linear piece
    // of the curve; only the step across the kink at 5 µs errs, by at most slope · Δt² / 8.
    let tolerance = (1.0 / 5e-6) * state.clock.dt_first.max(state.clock.dt).powi(2) / 8.0;
    for i in model.mesh.select_nodes(|x| (x.z - 0.01).abs() < 1e-12) {
        let u = state.motion.x[i] - model.mesh.nodes[i];
        assert!(
            (u.z - expected).abs() < tolerance,
            "node {i}: uz = {:e}, expected {expected:e} ± {tolerance:e}",
            u.z
        );
        assert!((state.motion.v[i].z - 1.0).abs() < 1e-12);
    }
    for i in model.mesh.select_nodes(|x| x.z.abs() < 1e-12) {
        assert_eq!(state.motion.x[i], model.mesh.nodes[i]);
    }
    let e = state.energies(&model);
    assert!(e.external_work > 0.0);
    println!("energy balance error {max_error:.3e}");
    assert!(max_error < 0.01, "energy balance error {max_error:e}");
}

/// The coarse `rod-punch` (FE, 4 × 8 divisions) with `overrides`, run to its end: the model,
/// the state at the start and at the end, and the run's energy balance error.
fn coarse_punch(overrides: &[&str]) -> (Model, State, State, f64) {
    let sets: Vec<String> = [
        "method=\"fe\"",
        "mesh.radial_divisions=4",
        "mesh.axial_divisions=8",
    ]
    .iter()
    .chain(overrides)
    .map(|s| s.to_string())
    .collect();
    let loaded = scenario::load("rod-punch", &sets).unwrap();
    let (model, mut state) = loaded.build().unwrap();
    let start = state.clone();
    let (outcome, max_error) = common::run_to_end(&loaded, &model, &mut state, |_| {});
    assert_eq!(outcome, Outcome::Completed);
    (model, start, state, max_error)
}

/// The rod's momentum along z (kg m/s).
fn rod_momentum_z(model: &Model, state: &State) -> f64 {
    (0..model.points())
        .map(|i| model.mass[i] * state.motion.v[i].z)
        .sum()
}

/// The `rod-punch` projectile, coarse (4 × 8 divisions, 10 µs, FE): the contact impulses slow
/// the projectile by exactly what the rod gains, so the axial momentum of rod and projectile
/// is conserved to 1e-10 of the projectile's (the symmetry planes act across the axis only);
/// the energy the contact takes balances to 1 %; the projectile has slowed and the rod moves.
#[test]
fn a_rigid_projectile_conserves_axial_momentum_and_energy() {
    let (model, start, end, max_error) = coarse_punch(&["end_time=10e-6"]);
    let projectile = model.conditions.projectiles[0];
    let momentum = |s: &State| {
        rod_momentum_z(&model, s)
            + projectile.mass * s.contact.projectiles[0].speed * projectile.axis.z
    };
    let (before, after) = (momentum(&start), momentum(&end));
    let scale = projectile.mass * projectile.speed;
    assert!(
        (after - before).abs() < 1e-10 * scale,
        "axial momentum {before:e} → {after:e}"
    );
    let speed = end.contact.projectiles[0].speed;
    assert!(speed < projectile.speed, "speed {speed}");
    let rod = rod_momentum_z(&model, &end);
    assert!(rod < 0.0, "rod momentum {rod:e}");
    println!("projectile speed {speed:.2} m/s; energy balance error {max_error:.3e}");
    assert!(max_error < 0.01, "energy balance error {max_error:e}");
}

/// Fixed nodes in the projectile's path keep their prescribed (zero) velocity: the contact
/// leaves prescribed components alone. The coarse `rod-punch` with its struck face fixed, 2 µs:
/// the face's nodes have not moved, and the energy still balances to 1 %.
#[test]
fn a_rigid_projectile_leaves_prescribed_components_alone() {
    let (model, _, state, max_error) = coarse_punch(&[
        "end_time=2e-6",
        "condition=[{type=\"symmetry\", axis=\"x\"}, {type=\"symmetry\", axis=\"y\"}, \
         {type=\"fixed\", nodes={plane=\"z\", at=16e-3}}, {type=\"rigid-projectile\", \
         nose=\"ogive\", crh=3.0, radius=3e-3, length=30e-3, mass=0.02, \
         tip=[0.0, 0.0, 16.0001e-3], velocity=[0.0, 0.0, -800.0]}]",
    ]);
    let face: Vec<usize> = (0..model.points())
        .filter(|&i| (model.mesh.nodes[i].z - 16e-3).abs() < 1e-9)
        .collect();
    assert!(!face.is_empty());
    let travel = (state.contact.projectiles[0].tip - model.conditions.projectiles[0].tip).norm();
    assert!(
        travel > 1e-3,
        "the projectile went {travel:e} m into the face"
    );
    for &i in &face {
        assert_eq!(state.motion.x[i], model.mesh.nodes[i], "node {i} moved");
    }
    assert!(max_error < 0.01, "energy balance error {max_error:e}");
}
