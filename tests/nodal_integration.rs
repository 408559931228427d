//! Verification of the stabilized nodal integration for FE points (`docs/method.md#stabilization`):
//! patch tests, zero-energy modes and spurious low-energy modes against 2 × 2 × 2-Gauss FE.

// Index loops over nodes and components read like the formulas they check.
#![allow(clippy::needless_range_loop)]

use crate::common::*;
use kcview::solver::Controls;
use kcview::{Mat3, Vec3};

/// The state after moving the reference configuration by the linear field u = A X in one
/// step of unit length.
fn after_linear_field(model: &kcview::solver::Model, a: Mat3) -> kcview::solver::State {
    let mut state = kcview::solver::State::new(model, vec![Vec3::zeros(); model.points()]).unwrap();
    for i in 0..model.points() {
        let u = a * model.mesh.nodes[i];
        state.motion.x[i] += u;
        state.motion.v[i] = u;
    }
    state.sync_coefficients(model).unwrap();
    kcview::solver::compute_forces(model, &mut state, 1.0).unwrap();
    state
}

/// The constant-strain patch test on `model`: F = 1 + A at every point, a uniform stress and no
/// stabilization stress, each to 1e-10 relative.
fn assert_constant_strain(model: &kcview::solver::Model, label: &str) {
    let a = 100.0 * small_gradient();
    let state = after_linear_field(model, a);
    assert_uniform(&state, Mat3::identity() + a, a.norm(), label);
}

/// Exactly six zero eigenvalues (|λ| < 1e-8 λ_max) of the linearized stiffness of `model`, the
/// seventh above 1e-3 λ_max.
fn assert_six_zero_modes(model: &kcview::solver::Model, label: &str) {
    let (values, _) = modes(&stiffness(model), &model.mass);
    let max = values[values.len() - 1];
    let zero = values.iter().filter(|v| v.abs() < 1e-8 * max).count();
    assert_eq!(zero, 6, "{label}: {:?}", &values[..8]);
    assert!(
        values[6] > 1e-3 * max,
        "{label}: 7th {:e}, max {max:e}",
        values[6]
    );
}

/// A linear displacement field gives the same deformation gradient at every point and in
/// every sub-cell, hence a uniform stress and no stabilization stress (to 1e-10 relative).
#[test]
fn patch_test_constant_strain() {
    for distortion in [0.0, 0.15] {
        let model = elastic_model(block(5, distortion, 7), Controls::default().stabilization);
        assert_constant_strain(&model, &format!("distortion {distortion}"));
    }
}

/// The internal force of a linear field, and the uniform first Piola–Kirchhoff stress it
/// carries: forces on the unknowns the stencils act on (nodal values for FE points, RK
/// coefficients f_d = Λᵀ f_u for RK points).
fn linear_field_forces(model: &kcview::solver::Model) -> (Vec<Vec3>, Mat3) {
    let state = after_linear_field(model, small_gradient());
    let f = state.points.work[0].def_grad;
    let piola = f.determinant() * state.points.stress[0] * f.try_inverse().unwrap().transpose();
    let nodal: Vec<Vec3> = state.motion.force.iter().map(|f| -f).collect();
    let forces = match state
        .approximation
        .stencils
        .as_ref()
        .and_then(|s| s.rk.as_ref())
    {
        Some(rk) => {
            let mut coefficient = vec![Vec3::zeros(); nodal.len()];
            rk.map.apply_transposed(&nodal, &mut coefficient);
            coefficient
        }
        None => nodal,
    };
    (forces, piola)
}

/// Each of `internal` equals `boundary` to 1e-10 of the largest.
fn assert_galerkin(internal: &[Vec3], boundary: &[Vec3], label: &str) {
    let scale = boundary.iter().map(|b| b.norm()).fold(0.0, f64::max);
    for i in 0..internal.len() {
        let err = (internal[i] - boundary[i]).norm() / scale;
        assert!(err < 1e-10, "{label}: node {i}: error {err:e}");
    }
}

/// Galerkin patch test: for a linear field the internal force at every node equals the
/// boundary integral ∮ N_J P n dA of the (uniform) first Piola–Kirchhoff stress, to 1e-10 of
/// the largest nodal force. Direct nodal derivatives fail this; smoothed ones must not.
#[test]
fn galerkin_patch_test() {
    for distortion in [0.0, 0.15] {
        let model = elastic_model(block(5, distortion, 11), Controls::default().stabilization);
        let (internal, piola) = linear_field_forces(&model);
        let mut boundary = vec![Vec3::zeros(); model.points()];
        let g = 1.0 / 3f64.sqrt();
        for face in model.mesh.boundary_faces() {
            let x = face.map(|i| model.mesh.nodes[i]);
            for (s, t) in [(-g, -g), (g, -g), (g, g), (-g, g)] {
                let n = [
                    0.25 * (1.0 - s) * (1.0 - t),
                    0.25 * (1.0 + s) * (1.0 - t),
                    0.25 * (1.0 + s) * (1.0 + t),
                    0.25 * (1.0 - s) * (1.0 + t),
                ];
                let dxs = 0.25
                    * (-(1.0 - t) * x[0] + (1.0 - t) * x[1] + (1.0 + t) * x[2] - (1.0 + t) * x[3]);
                let dxt = 0.25
                    * (-(1.0 - s) * x[0] - (1.0 + s) * x[1] + (1.0 + s) * x[2] + (1.0 - s) * x[3]);
                let area_normal = dxs.cross(&dxt);
                for (k, &i) in face.iter().enumerate() {
                    boundary[i] += n[k] * (piola * area_normal);
                }
            }
        }
        assert_galerkin(&internal, &boundary, &format!("distortion {distortion}"));
    }
}

/// The numerically linearized stiffness of a free 4 × 4 × 4-node block has exactly six zero
/// eigenvalues (|λ| < 1e-8 λ_max: the rigid-body modes); the seventh is clearly separated
/// (> 1e-3 λ_max; the lowest elastic mode of this block sits near 1e-2 λ_max).
#[test]
fn free_block_has_six_zero_modes() {
    for distortion in [0.0, 0.15] {
        let model = elastic_model(block(4, distortion, 3), Controls::default().stabilization);
        assert_six_zero_modes(&model, &format!("distortion {distortion}"));
    }
}

/// No spurious low-energy modes of `model`, a free block, on its reference configuration
/// (see [`assert_no_spurious_modes_of`]).
fn assert_no_spurious_modes(model: &kcview::solver::Model, label: &str) -> Vec<f64> {
    let reference = gauss_stiffness(&model.mesh, &ELASTIC);
    assert_no_spurious_modes_of(&stiffness(model), &reference, &model.mass, label)
}

/// FE points: no spurious low-energy modes, regular and distorted (see
/// [`assert_no_spurious_modes`]).
#[test]
fn no_spurious_low_energy_modes() {
    for distortion in [0.0, 0.15] {
        let model = elastic_model(block(4, distortion, 5), Controls::default().stabilization);
        assert_no_spurious_modes(&model, &format!("distortion {distortion}"));
    }
}

/// The elastic model of `block` with every point an RK particle of normalized support c.
fn rk_model(mesh: kcview::mesh::Mesh, c: f64) -> kcview::solver::Model {
    elastic_model(mesh, Controls::default().stabilization)
        .into_rk(c)
        .unwrap()
}

/// RK points: a linear displacement field gives the same deformation gradient at every point,
/// a uniform stress and no stabilization stress (1e-10), for the default support and 2,
/// regular and distorted.
#[test]
fn rk_patch_test_constant_strain() {
    for c in [kcview::rk::DEFAULT_SUPPORT, 2.0] {
        for distortion in [0.0, 0.15] {
            let model = rk_model(block(5, distortion, 7), c);
            assert_constant_strain(&model, &format!("c {c}, distortion {distortion}"));
        }
    }
}

/// RK Galerkin patch test: for a linear field the force on every RK coefficient equals
/// P ∮ φ_J n dA to 1e-10 of the largest (the integration constraint that direct nodal RK
/// derivatives break), regular and distorted.
#[test]
fn rk_galerkin_patch_test() {
    for distortion in [0.0, 0.15] {
        let model = rk_model(block(5, distortion, 11), kcview::rk::DEFAULT_SUPPORT);
        assert_coupled_galerkin(&model, &format!("distortion {distortion}"));
    }
}

/// The Galerkin patch test of a model with RK (or coupled) points: for a linear field the
/// force on every coefficient equals P ∮ Φ_J n dA, Φ_J the coupled functions of the model's
/// coupling field, to 1e-10 of the largest.
fn assert_coupled_galerkin(model: &kcview::solver::Model, label: &str) {
    let (internal, piola) = linear_field_forces(model);
    assert_galerkin(&internal, &boundary_forces(model, piola), label);
}

/// A free 4 × 4 × 4-node RK block has exactly six zero-energy modes (|λ| < 1e-8 λ_max), the
/// seventh clearly separated (> 1e-3 λ_max), for the default support and 2, regular and
/// distorted.
#[test]
fn rk_free_block_has_six_zero_modes() {
    for c in [kcview::rk::DEFAULT_SUPPORT, 2.0] {
        for distortion in [0.0, 0.15] {
            let model = rk_model(block(4, distortion, 3), c);
            assert_six_zero_modes(&model, &format!("c {c}, distortion {distortion}"));
        }
    }
}

/// RK points with mass lumped on nodal values: no spurious low-energy modes (see
/// [`assert_no_spurious_modes`]) at the default support, regular and distorted. (At c = 2 the
/// frequencies are within 16 % but the tenth mode's shape is 18 % above the reference band:
/// one reason for the default; see [`kcview::rk`].)
#[test]
fn rk_no_spurious_low_energy_modes() {
    let c = kcview::rk::DEFAULT_SUPPORT;
    for distortion in [0.0, 0.15] {
        let model = rk_model(block(4, distortion, 5), c);
        let ratios = assert_no_spurious_modes(&model, &format!("c {c}, distortion {distortion}"));
        println!("c {c}, distortion {distortion}: ω/ω_ref {ratios:.3?}");
    }
}

/// A coupling field with a transition zone around the corner X = 0 of a block of spacing
/// h = 0.01: R = 1 within 1.5 h, R = (3h − d)/(1.5 h) out to 3 h, 0 beyond (the d1/d2 rule
/// of `docs/method.md#conversion-zone` with d1 = 1.5 h, d2 = 2 d1). Asserts that all three
/// kinds of point occur.
fn transition_zone(mesh: &kcview::mesh::Mesh) -> Vec<f64> {
    let (d1, d2) = (0.015, 0.03);
    let r: Vec<f64> = mesh
        .nodes
        .iter()
        .map(|x| ((d2 - x.norm()) / (d2 - d1)).clamp(0.0, 1.0))
        .collect();
    assert!(r.contains(&1.0));
    assert!(r.iter().any(|&v| v > 0.0 && v < 1.0));
    assert!(r.contains(&0.0));
    r
}

/// The elastic model of `mesh` whose points blend FE and RK by [`transition_zone`].
fn coupled_model(mesh: kcview::mesh::Mesh) -> kcview::solver::Model {
    let r = transition_zone(&mesh);
    elastic_model(mesh, Controls::default().stabilization)
        .into_coupled(kcview::rk::DEFAULT_SUPPORT, r)
        .unwrap()
}

/// Coupled points across a transition zone (R = 0, 0 < R < 1 and R = 1 in one block): a
/// linear field gives the same deformation gradient everywhere, a uniform stress and no
/// stabilization stress (1e-10), regular and distorted.
#[test]
fn coupled_patch_test_constant_strain() {
    for distortion in [0.0, 0.15] {
        let model = coupled_model(block(5, distortion, 7));
        assert_constant_strain(&model, &format!("distortion {distortion}"));
    }
}

/// Coupled Galerkin patch test across a transition zone: the force on every coefficient equals
/// P ∮ Φ_J n dA, Φ_J = (1 − R) N_J + R φ_J, to 1e-10 of the largest, regular and distorted.
/// (Blending the FE and RK stencils point by point, g = (1 − R_I) g_FE + R_I g_RK, misses
/// the ∇R (φ_J − N_J) part of ∇Φ_J: on this regular block its Σ_I V_I g_IJ is off
/// ∮ Φ_J n dA by 8.2e-3 of the largest.)
#[test]
fn coupled_galerkin_patch_test() {
    for distortion in [0.0, 0.15] {
        let model = coupled_model(block(5, distortion, 11));
        assert_coupled_galerkin(&model, &format!("distortion {distortion}"));
    }
}

/// A free 4 × 4 × 4-node block with a transition zone has exactly six zero-energy modes and
/// no spurious low-energy modes, regular and distorted.
#[test]
fn coupled_block_has_six_zero_modes_and_no_spurious_ones() {
    for distortion in [0.0, 0.15] {
        let label = format!("coupled, distortion {distortion}");
        let model = coupled_model(block(4, distortion, 3));
        assert_six_zero_modes(&model, &label);
        let ratios = assert_no_spurious_modes(&model, &label);
        println!("{label}: ω/ω_ref {ratios:.3?}");
    }
}

/// A point whose row is the volume-weighted mean of its octants' rows takes its F from the
/// octants and sends its force tensor through their stencils (kcview's force loop); that is
/// the same discrete operator as applying and gathering its own row. Measured on a free block
/// with a random velocity field, one step each way: the velocities agree to round-off
/// (1e-12 of the largest).
#[test]
fn the_point_row_through_its_octants_is_the_same_operator() {
    let loaded = kcview::scenario::load(
        "elastic-bar",
        &["mesh.divisions=[3,3,6]".into(), "end_time=1e-6".into()],
    )
    .unwrap();
    let (model, mut state) = loaded.build().unwrap();
    let mut noise = Noise::new(3);
    for v in state.motion.v.iter_mut() {
        *v = Vec3::new(noise.next(), noise.next(), noise.next()) * 50.0;
    }
    let mut own_rows = model.clone();
    let ni = &mut own_rows.integration;
    assert!(
        ni.mean_rows.iter().all(|&m| m),
        "every FE point is a mean of its octants"
    );
    ni.store_point_rows();
    let mut again = state.clone();
    for _ in 0..3 {
        kcview::solver::step(&model, &mut state).unwrap();
        kcview::solver::step(&own_rows, &mut again).unwrap();
    }
    let scale = state.motion.v.iter().map(|v| v.norm()).fold(0.0, f64::max);
    let worst = state
        .motion
        .v
        .iter()
        .zip(&again.motion.v)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    assert!(worst <= 1e-12 * scale, "{worst:e} of {scale:e}");
}
