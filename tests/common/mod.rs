//! Helpers shared by the verification tests.
#![allow(dead_code, clippy::needless_range_loop)]

use std::sync::atomic::AtomicBool;

use kcview::bc::Conditions;
use kcview::material::{Elastic, Material};
use kcview::mesh::Mesh;
use kcview::run::{drive, Event, Outcome, RunOptions, RunSummary, Schedule};
use kcview::scenario::Loaded;
use kcview::solver::{self, Controls, Model, State};
use kcview::{Mat3, Vec3};

/// Steel-like elastic constants used by the linear tests.
pub const ELASTIC: Elastic = Elastic {
    density: 7850.0,
    youngs_modulus: 200e9,
    poisson_ratio: 0.3,
};

/// A scenario for an elastic steel block (the constants of [`ELASTIC`]) of the given size and
/// divisions, with no conditions.
pub fn steel_block(end_time: f64, size: [f64; 3], divisions: [usize; 3]) -> String {
    format!(
        r#"
end_time = {end_time:e}
[mesh]
type = "block"
size = {size:?}
divisions = {divisions:?}
material = "steel"
[[material]]
name = "steel"
model = "elastic"
density = {:e}
youngs_modulus = {:e}
poisson_ratio = {:?}
"#,
        ELASTIC.density, ELASTIC.youngs_modulus, ELASTIC.poisson_ratio
    )
}

/// A deterministic pseudo-random sequence in [-1, 1) (SplitMix64).
pub struct Noise(u64);

impl Noise {
    pub fn new(seed: u64) -> Noise {
        Noise(seed)
    }
    pub fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// A unit-spaced block of `n × n × n` nodes; with `distortion` > 0 every node is moved by up
/// to ± distortion · h in each direction.
pub fn block(n: usize, distortion: f64, seed: u64) -> Mesh {
    let h = 0.01;
    let e = n - 1;
    let mut mesh = Mesh::block(Vec3::zeros(), Vec3::repeat(h * e as f64), [e, e, e]);
    let mut noise = Noise::new(seed);
    for x in &mut mesh.nodes {
        for c in 0..3 {
            x[c] += distortion * h * noise.next();
        }
    }
    mesh
}

/// An elastic model on `mesh` with no conditions, no bulk viscosity and stabilization `alpha`.
pub fn elastic_model(mesh: Mesh, alpha: f64) -> Model {
    let n = mesh.nodes.len();
    let controls = Controls {
        stabilization: alpha,
        bulk_linear: 0.0,
        bulk_quadratic: 0.0,
        end_time: 1.0,
        ..Controls::default()
    };
    Model::new(
        mesh,
        vec![Material::Elastic(ELASTIC)],
        vec![0; n],
        Conditions::default(),
        controls,
        293.0,
    )
    .expect("valid mesh")
}

/// The internal force f_int after moving the reference configuration by `u` in one step.
pub fn internal_force(model: &Model, u: &[Vec3]) -> Vec<Vec3> {
    let state = State::new(model, vec![Vec3::zeros(); model.points()]).expect("initial state");
    internal_force_from(model, &state, u)
}

/// The internal force f_int after moving the configuration of `base` by `u` in one step.
pub fn internal_force_from(model: &Model, base: &State, u: &[Vec3]) -> Vec<Vec3> {
    let mut state = base.clone();
    let dt = 1.0;
    for i in 0..model.points() {
        state.motion.x[i] = base.motion.x[i] + u[i];
        state.motion.v[i] = u[i] / dt;
    }
    state.sync_coefficients(model).expect("coefficients");
    solver::compute_forces(model, &mut state, dt).expect("forces");
    state.motion.force.iter().map(|f| -f).collect()
}

/// The stiffness K = ∂f_int/∂u at the reference configuration, by central differences.
pub fn stiffness(model: &Model) -> nalgebra::DMatrix<f64> {
    let state = State::new(model, vec![Vec3::zeros(); model.points()]).expect("initial state");
    stiffness_at(model, &state)
}

/// The stiffness K = ∂f_int/∂u at the configuration of `base`, by central differences.
pub fn stiffness_at(model: &Model, base: &State) -> nalgebra::DMatrix<f64> {
    let n = model.points();
    let (lo, hi) = model.mesh.bounds();
    let h = 1e-7 * (hi - lo).norm();
    let mut k = nalgebra::DMatrix::zeros(3 * n, 3 * n);
    let mut u = vec![Vec3::zeros(); n];
    for j in 0..3 * n {
        u[j / 3][j % 3] = h;
        let plus = internal_force_from(model, base, &u);
        u[j / 3][j % 3] = -h;
        let minus = internal_force_from(model, base, &u);
        u[j / 3][j % 3] = 0.0;
        for i in 0..n {
            for c in 0..3 {
                k[(3 * i + c, j)] = (plus[i][c] - minus[i][c]) / (2.0 * h);
            }
        }
    }
    0.5 * (&k + k.transpose())
}

/// The small-strain stiffness of 2 × 2 × 2-Gauss hex8 FE on the same mesh (the reference).
pub fn gauss_stiffness(mesh: &Mesh, e: &Elastic) -> nalgebra::DMatrix<f64> {
    let n = mesh.nodes.len();
    let (lambda, mu) = e.lame();
    let mut k = nalgebra::DMatrix::zeros(3 * n, 3 * n);
    let g = 1.0 / 3f64.sqrt();
    for hex in &mesh.hexes {
        let x = hex.map(|i| mesh.nodes[i]);
        for gp in kcview::mesh::HEX_CORNERS {
            let xi = gp.map(|c| c * g);
            let dn = kcview::fe::shape_gradients(xi);
            let jac = kcview::fe::jacobian(&x, &dn);
            let det = jac.determinant();
            let jit = jac.try_inverse().unwrap().transpose();
            let grads: Vec<Vec3> = dn.iter().map(|d| jit * d).collect();
            for a in 0..8 {
                for b in 0..8 {
                    let (ga, gb) = (grads[a], grads[b]);
                    // K_ab,ij = ∫ (λ g_a,i g_b,j + μ g_a,j g_b,i + μ δ_ij g_a·g_b) dV
                    for i in 0..3 {
                        for j in 0..3 {
                            let mut v = lambda * ga[i] * gb[j] + mu * ga[j] * gb[i];
                            if i == j {
                                v += mu * ga.dot(&gb);
                            }
                            k[(3 * hex[a] + i, 3 * hex[b] + j)] += v * det;
                        }
                    }
                }
            }
        }
    }
    k
}

/// Eigenvalues (ascending) and mass-normalized eigenvectors of M⁻¹K for a lumped mass M.
pub fn modes(k: &nalgebra::DMatrix<f64>, mass: &[f64]) -> (Vec<f64>, nalgebra::DMatrix<f64>) {
    let n = k.nrows();
    let s: Vec<f64> = (0..n).map(|j| 1.0 / mass[j / 3].sqrt()).collect();
    let a = nalgebra::DMatrix::from_fn(n, n, |i, j| k[(i, j)] * s[i] * s[j]);
    let eig = nalgebra::SymmetricEigen::new(0.5 * (&a + a.transpose()));
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
    let values = order.iter().map(|&i| eig.eigenvalues[i]).collect();
    let vectors = nalgebra::DMatrix::from_fn(n, n, |r, c| eig.eigenvectors[(r, order[c])] * s[r]);
    (values, vectors)
}

/// No spurious low-energy modes (`docs/decisions.md#small-strain-study`) of the stiffness `k`
/// of a free block of 4 × 4 × 4 nodes: its lowest ten non-rigid frequencies (stiffness on
/// nodal values, lumped nodal masses `mass`) lie within 15 % of those of `reference`
/// (2 × 2 × 2-Gauss FE on the same nodes and masses), and each of those modes has a reference
/// shape: its Rayleigh quotient under the reference stiffness gives a frequency no more than
/// 15 % above the top of the reference's lowest-ten band. A spurious (hourglass-like) mode is
/// one the reference finds far stiffer than that. Counting zero eigenvalues alone misses
/// unstabilized nodal integration, which passes that count and still has such soft modes.
/// Returns the frequency ratios.
pub fn assert_no_spurious_modes_of(
    k: &nalgebra::DMatrix<f64>,
    reference: &nalgebra::DMatrix<f64>,
    mass: &[f64],
    label: &str,
) -> Vec<f64> {
    let band = 6..16;
    let (values, vectors) = modes(k, mass);
    let (ref_values, _) = modes(reference, mass);
    let band_top = ref_values[band.end - 1].sqrt();
    let mut ratios = Vec::new();
    for m in band {
        let omega = values[m].sqrt();
        let omega_ref = ref_values[m].sqrt();
        let ratio = omega / omega_ref;
        let phi = vectors.column(m);
        let mass_norm: f64 = (0..phi.len()).map(|r| phi[r] * phi[r] * mass[r / 3]).sum();
        let rayleigh = (phi.transpose() * reference * phi)[(0, 0)] / mass_norm;
        let shape_ratio = rayleigh.sqrt() / band_top;
        println!(
            "{label} mode {m}: ω/ω_ref = {ratio:.3}, reference-stiffness frequency / band top = {shape_ratio:.3}"
        );
        assert!(
            (ratio - 1.0).abs() < 0.15,
            "{label}: mode {m}: ω/ω_ref = {ratio:.3}"
        );
        assert!(
            shape_ratio < 1.15,
            "{label}: mode {m}: {shape_ratio:.3} of the band top"
        );
        ratios.push(ratio);
    }
    ratios
}

/// A general linear map, small enough for the linear tests.
pub fn small_gradient() -> Mat3 {
    1e-4 * Mat3::new(1.0, 0.3, -0.2, 0.5, -0.7, 0.4, -0.1, 0.6, 0.9)
}

/// A uniform state: every point's F equals `expected` to 1e-10 of `scale`, every point's
/// stress equals point 0's to 1e-10 relative, and no sub-cell carries a stabilization stress
/// above 1e-10 of it.
pub fn assert_uniform(state: &State, expected: Mat3, scale: f64, label: &str) {
    let sigma0 = state.points.stress[0];
    for i in 0..state.points.stress.len() {
        let err = (state.points.work[i].def_grad - expected).norm() / scale;
        assert!(err < 1e-10, "{label}: point {i}: F error {err:e}");
        let s_err = (state.points.stress[i] - sigma0).norm() / sigma0.norm();
        assert!(s_err < 1e-10, "{label}: point {i}: stress error {s_err:e}");
    }
    let tau = largest_stabilization_stress(state);
    assert!(
        tau < 1e-10 * sigma0.norm(),
        "{label}: stabilization stress {tau:e}"
    );
}

/// The largest norm of a sub-cell stabilization stress (Pa).
pub fn largest_stabilization_stress(state: &State) -> f64 {
    state
        .points
        .subcell_stress
        .iter()
        .map(|t| t.norm())
        .fold(0.0, f64::max)
}

/// P ∮_∂Ω Φ_J n dA for every node J, Φ_J the coupled functions of the RK model's coupling
/// field: the nodal forces of the uniform first Piola–Kirchhoff stress P in the Galerkin
/// patch test.
pub fn boundary_forces(model: &Model, piola: Mat3) -> Vec<Vec3> {
    let rk = model.rk.as_ref().expect("an RK or coupled model");
    kcview::rk::boundary_integrals(&model.mesh, &rk.support, Some(&rk.coupling))
        .expect("boundary integrals")
        .iter()
        .map(|b| piola * b)
        .collect()
}

/// A Taylor bar's final length (its largest z) and mushroom radius (its largest distance from
/// the axis, at the impact face), in m.
pub fn taylor_bar_shape(state: &State) -> (f64, f64) {
    let x = &state.motion.x;
    (
        x.iter().map(|x| x.z).fold(f64::MIN, f64::max),
        x.iter().map(|x| x.x.hypot(x.y)).fold(0.0, f64::max),
    )
}

/// The Taylor bar against the published final length 21.4 mm (21.26–21.66) and mushroom
/// radius 7.0 mm (6.9–7.2), within the relative bands `(length_band, radius_band)`, and an
/// energy balance error below 1 % (lengths in m).
pub fn assert_taylor_bar_bands(length: f64, radius: f64, error: f64, bands: (f64, f64)) {
    assert!(
        (length / 21.4e-3 - 1.0).abs() < bands.0,
        "final length {} mm",
        length * 1e3
    );
    assert!(
        (radius / 7.0e-3 - 1.0).abs() < bands.1,
        "mushroom radius {} mm",
        radius * 1e3
    );
    assert!(error < 0.01, "energy balance error {error:e}");
}

/// [`assert_taylor_bar_bands`] with the RK Taylor bar's bands, ± 3 % and ± 6 %.
pub fn assert_rk_taylor_bar_bands(length: f64, radius: f64, error: f64) {
    assert_taylor_bar_bands(length, radius, error, (0.03, 0.06));
}

/// Runs a loaded scenario to its end without recording, sampling every step; calls
/// `on_sample` with the state and the run's energy balance error so far. Returns the outcome
/// and the run's energy balance error.
pub fn run_to_end(
    loaded: &Loaded,
    model: &Model,
    state: &mut State,
    mut on_sample: impl FnMut(&State),
) -> (Outcome, f64) {
    let schedule = Schedule {
        history_every: 1,
        ..Schedule::of(loaded)
    };
    let mut error = 0.0;
    let outcome = drive(
        model,
        state,
        &schedule,
        &AtomicBool::new(false),
        None,
        |event| {
            if let Event::Sample(s, _, balance) = event {
                error = balance.max_error();
                on_sample(s);
            }
        },
    );
    (outcome, error)
}

/// Runs a loaded scenario on 2 threads, recording to `path`, as `kcview scenario` does.
pub fn record_to(loaded: &Loaded, path: &std::path::Path) -> RunSummary {
    let options = RunOptions {
        threads: 2,
        output: path.to_path_buf(),
        live: false,
        progress: false,
        vtu: None,
    };
    kcview::run::run_scenario(
        loaded,
        &options,
        std::sync::Arc::new(AtomicBool::new(false)),
    )
    .unwrap()
}
