//! Reproducing-kernel (RK) particles: shape functions with a linear basis, supports,
//! a deterministic neighbour search, and the smoothed stencils that RK points use in the
//! nodal integration.
//!
//! The formulas of Wu, Magallanes, Choi & Crawford (J. Eng. Mech. 139 (2013) 525–536;
//! `docs/method.md#rk`), in the reference configuration (a Lagrangian kernel):
//!
//! φ_J(X) = C(X; X − X_J) φ_a(X − X_J),   C = Hᵀ(0) M⁻¹(X) H(X − X_J),
//! M(X) = Σ_J H(X − X_J) Hᵀ(X − X_J) φ_a(X − X_J),   H(Y) = [1, Y₁/s₁, Y₂/s₂, Y₃/s₃]ᵀ.
//!
//! The basis is scaled by the support s of the evaluation point so the moment matrix stays
//! well conditioned; this is a change of basis that leaves φ unchanged (H(0) = e₁ still).
//! With b = M⁻¹ H(0), φ_J = bᵀ H_J φ_aJ and
//!
//! ∂φ_J/∂X_i = b_{,i}ᵀ H_J φ_aJ + bᵀ H_{J,i} φ_aJ + bᵀ H_J φ_aJ,i,   b_{,i} = −M⁻¹ M_{,i} b.
//!
//! Kernel: the cubic B-spline φ = 2/3 − 4z² + 4z³ for z ≤ ½, 4/3 − 4z + 4z² − 4/3 z³ for
//! ½ < z ≤ 1, 0 beyond. The kernel is truncated at the body's boundary (it sees only the
//! body's nodes) and the moment matrix keeps linear reproduction there.
//!
//! # Supports: ellipsoids from the local spacing tensor
//!
//! z = √(Yᵀ A_J Y), A_J = (c² S_J²)⁻¹, S_J² the mean over the elements at node J of H Hᵀ, H the
//! element's three edges at J ([`supports`]). On a lattice of spacings hᵢ this is the
//! box-aligned ellipsoid of semi-axes c·hᵢ, and for equal spacings the sphere z = |Y| / a,
//! a = c·h, of Wu et al. (2013). Why not a sphere or a box-aligned ellipsoid: a sphere cannot
//! fit elements much longer than wide, and a box-aligned ellipsoid on a thin, turned ring
//! covers the radial neighbours and takes the diagonal from Λ
//! (`docs/decisions.md#supports`).
//!
//! # The normalized support c, by measurement
//!
//! c = 1.5 ([`DEFAULT_SUPPORT`]): of the supports compared on a free block
//! (`rk_no_spurious_low_energy_modes`), the only one whose low modes match FE's in frequency
//! and shape, regular and distorted, and the one whose highest frequency, hence time step, is
//! closest to FE's; larger supports are softer and cost more
//! (`docs/decisions.md#normalized-support`).
//!
//! # The Lagrangian kernel at large strain
//!
//! The kernel lives in the reference configuration, so the moment matrices never change and
//! cannot become singular as the body deforms; what large strain can spoil is the quality of
//! a reference-configuration approximation of a motion that has sheared it far. The RK Taylor
//! bar needs no re-basing of the reference configuration
//! (`docs/decisions.md#lagrangian-kernel`).
//!
//! A moment matrix that is singular or ill-conditioned (too few neighbours, e.g. a lone
//! particle) is an error ([`IllConditioned`]) naming the point, its neighbour count and the
//! condition estimate, never a NaN.

use nalgebra::{Matrix4, Vector4};

use crate::symmetry::Symmetry;
use crate::{Mat3, Vec3};

mod neighbours;
mod stencils;

pub use neighbours::{CellGrid, Neighbours};
pub use stencils::{
    boundary_integrals, nodal_value_rows, nodal_values, octant_face_points, point_values_bytes,
    smoothed_rows, smoothed_stencils, FacePoint, MapRow, PointRows, PointValues,
};

/// The cubic B-spline kernel and its derivative with respect to z.
pub fn cubic_spline(z: f64) -> (f64, f64) {
    if z <= 0.5 {
        (
            2.0 / 3.0 - 4.0 * z * z + 4.0 * z * z * z,
            -8.0 * z + 12.0 * z * z,
        )
    } else if z <= 1.0 {
        let w = 1.0 - z;
        (4.0 / 3.0 * w * w * w, -4.0 * w * w)
    } else {
        (0.0, 0.0)
    }
}

/// A kernel support: the ellipsoid {Y : Yᵀ A Y < 1}, so z = √(Yᵀ A Y); for the sphere of
/// radius a of Wu et al. (2013), A = 1/a².
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Support {
    /// The metric A (1/m²).
    pub metric: Mat3,
    /// Half-extents of the ellipsoid along the axes, √((A⁻¹)ᵢᵢ) (m).
    pub reach: Vec3,
    /// Its largest semi-axis (m).
    pub radius: f64,
    /// Its smallest semi-axis (m).
    pub thinnest: f64,
}

impl Support {
    /// The ellipsoid {Y : Yᵀ T⁻¹ Y < 1} of the symmetric positive definite tensor T (m²);
    /// `None` if T is not positive definite.
    pub fn from_tensor(t: Mat3) -> Option<Support> {
        let t = 0.5 * (t + t.transpose());
        let eigen = t.symmetric_eigen();
        if !eigen.eigenvalues.iter().all(|v| v.is_finite() && *v > 0.0) {
            return None;
        }
        let inverse = eigen.eigenvectors
            * Mat3::from_diagonal(&eigen.eigenvalues.map(|v| 1.0 / v))
            * eigen.eigenvectors.transpose();
        Some(Support {
            metric: 0.5 * (inverse + inverse.transpose()),
            reach: Vec3::from_fn(|i, _| t[(i, i)].sqrt()),
            radius: eigen.eigenvalues.max().sqrt(),
            thinnest: eigen.eigenvalues.min().sqrt(),
        })
    }

    /// The sphere of radius `a`.
    pub fn sphere(a: f64) -> Support {
        Support {
            metric: Mat3::identity() / (a * a),
            reach: Vec3::repeat(a),
            radius: a,
            thinnest: a,
        }
    }

    /// The support's mirror image across the planes `image` ([`Symmetry::tensor`]): the
    /// metric M A M, the same reach and semi-axes.
    pub fn mirrored(&self, image: u8) -> Support {
        Support {
            metric: Symmetry::tensor(image, &self.metric),
            ..*self
        }
    }

    /// z = √(Yᵀ A Y).
    pub fn z(&self, y: Vec3) -> f64 {
        // |·| only absorbs round-off below zero; a NaN stays NaN and is no neighbour.
        y.dot(&(self.metric * y)).abs().sqrt()
    }
}

/// The kernel φ_a(Y) and its gradient ∇_Y φ_a for the support `a`: the cubic B-spline of
/// z = √(Yᵀ A Y) (|Y|/a for a sphere, as in Wu et al. 2013).
pub fn kernel(y: Vec3, a: &Support) -> (f64, Vec3) {
    let ay = a.metric * y;
    let z = y.dot(&ay).abs().sqrt();
    let (w, dw_dz) = cubic_spline(z);
    let gradient = if z > 0.0 && w > 0.0 {
        ay * (dw_dz / z)
    } else {
        Vec3::zeros()
    };
    (w, gradient)
}

/// Default normalized support c (a = c·h); measured in `docs/decisions.md#normalized-support`.
pub const DEFAULT_SUPPORT: f64 = 1.5;

/// The support of every node: the ellipsoid of c² S², S² = mean over the elements at the node
/// of H Hᵀ, H the matrix of the element's three edges at the node (the local nodal spacing
/// tensor). On a lattice of spacings hᵢ this is the box-aligned ellipsoid of semi-axes c·hᵢ;
/// on a mesh of thin or turned elements the ellipsoid turns and stretches with them. A node
/// whose edges do not span space (a node in no element) is an error: it has no neighbours.
pub fn supports(mesh: &crate::mesh::Mesh, c: f64) -> Result<Vec<Support>, IllConditioned> {
    supports_of(mesh, c, &Symmetry::default())
}

/// [`supports`] in a symmetric model: at a node on a symmetry plane the spacing tensor is
/// averaged with its mirror image, as the whole body's node sees the mirrored elements too
/// ([`crate::symmetry`]).
pub fn supports_of(
    mesh: &crate::mesh::Mesh,
    c: f64,
    symmetry: &Symmetry,
) -> Result<Vec<Support>, IllConditioned> {
    supports_at(mesh, &mesh.nodes, c, symmetry, &mesh.node_elements())
}

/// [`supports_of`] with the mesh's nodes at `positions`: the supports of the current spacing,
/// from the edges of the elements as they are now (`adjacent`: the mesh's
/// [`crate::mesh::Mesh::node_elements`]). An element that has inverted still has edges, so
/// this holds wherever the nodes have not met.
pub fn supports_at(
    mesh: &crate::mesh::Mesh,
    positions: &[Vec3],
    c: f64,
    symmetry: &Symmetry,
    adjacent: &[Vec<(usize, usize)>],
) -> Result<Vec<Support>, IllConditioned> {
    use crate::mesh::HEX_CORNERS;
    adjacent
        .iter()
        .enumerate()
        .map(|(j, adjacent)| {
            let mut tensor = Mat3::zeros();
            for &(e, a) in adjacent {
                for b in 0..8 {
                    let differing = (0..3)
                        .filter(|&i| HEX_CORNERS[a][i] != HEX_CORNERS[b][i])
                        .count();
                    if differing == 1 {
                        let edge = positions[mesh.hexes[e][b]] - positions[j];
                        tensor += edge * edge.transpose();
                    }
                }
            }
            let mut tensor = tensor * (c * c / adjacent.len().max(1) as f64);
            Symmetry::average(symmetry.planes_of(j), &mut tensor);
            Support::from_tensor(tensor).ok_or(IllConditioned {
                point: positions[j],
                neighbours: 0,
                condition: f64::INFINITY,
            })
        })
        .collect()
}

/// The moment matrix at a point is singular or too ill-conditioned to invert.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("RK moment matrix at ({:.4e}, {:.4e}, {:.4e}) is ill-conditioned (condition {condition:.2e}, {neighbours} neighbours): too few neighbours within the supports", point.x, point.y, point.z)]
pub struct IllConditioned {
    /// Where the shape functions were asked for.
    pub point: Vec3,
    /// Neighbours with a non-zero kernel.
    pub neighbours: usize,
    /// The 1-norm condition estimate ‖M‖₁ ‖M⁻¹‖₁ (infinite if singular).
    pub condition: f64,
}

/// Largest moment-matrix condition number accepted.
pub const MAX_CONDITION: f64 = 1e10;

/// RK shape functions φ_J(x) and gradients ∇φ_J(x) at `x`, for candidate neighbours
/// `(position X_J, support a_J)`; `scale` is the basis scaling per axis (the evaluation
/// point's support reach). Candidates outside their support get φ = 0. Fills `phi` and `grad` (same
/// length as `candidates`).
pub fn shape_functions(
    x: Vec3,
    scale: Vec3,
    candidates: &[(Vec3, Support)],
    phi: &mut Vec<f64>,
    grad: &mut Vec<Vec3>,
) -> Result<(), IllConditioned> {
    let candidate = |k: usize| (candidates[k].0, &candidates[k].1);
    evaluate(x, scale, candidates.len(), candidate, phi, Some(grad))
}

/// [`shape_functions`] for candidates given by index, the gradients only when `grad` is
/// given (the stencils need values only: they integrate Φ n over octant faces). Kernel values
/// and gradients are kept in `phi` and `grad` until the correction turns them into φ and ∇φ,
/// so a call allocates nothing once the buffers have grown.
fn evaluate<'s>(
    x: Vec3,
    scale: Vec3,
    count: usize,
    candidate: impl Fn(usize) -> (Vec3, &'s Support),
    phi: &mut Vec<f64>,
    mut grad: Option<&mut Vec<Vec3>>,
) -> Result<(), IllConditioned> {
    let basis = |y: Vec3| Vector4::new(1.0, y.x / scale.x, y.y / scale.y, y.z / scale.z);
    let basis_derivative = |i: usize| {
        let mut e = Vector4::zeros();
        e[i + 1] = 1.0 / scale[i];
        e
    };
    let mut m = Matrix4::zeros();
    let mut dm = [Matrix4::zeros(); 3];
    phi.clear();
    if let Some(grad) = grad.as_deref_mut() {
        grad.clear();
    }
    let mut neighbours = 0;
    for k in 0..count {
        let (xj, a) = candidate(k);
        let y = x - xj;
        let (w, dw) = kernel(y, a);
        phi.push(w);
        if let Some(grad) = grad.as_deref_mut() {
            grad.push(dw);
        }
        if w == 0.0 {
            continue;
        }
        neighbours += 1;
        let h = basis(y);
        let hh = h * h.transpose();
        m += hh * w;
        if grad.is_some() {
            for i in 0..3 {
                let hi = basis_derivative(i);
                dm[i] += (hi * h.transpose() + h * hi.transpose()) * w + hh * dw[i];
            }
        }
    }
    let norm1 = |a: &Matrix4<f64>| {
        (0..4)
            .map(|c| a.column(c).iter().map(|v| v.abs()).sum::<f64>())
            .fold(0.0, f64::max)
    };
    let inverse = m.try_inverse();
    let condition = inverse.map_or(f64::INFINITY, |inv| norm1(&m) * norm1(&inv));
    let Some(inverse) = inverse.filter(|_| condition.is_finite() && condition < MAX_CONDITION)
    else {
        return Err(IllConditioned {
            point: x,
            neighbours,
            condition,
        });
    };
    let b = inverse * Vector4::new(1.0, 0.0, 0.0, 0.0);
    let db: [Vector4<f64>; 3] = std::array::from_fn(|i| -(inverse * (dm[i] * b)));
    for k in 0..count {
        let w = phi[k];
        if w == 0.0 {
            continue;
        }
        let h = basis(x - candidate(k).0);
        let c = b.dot(&h);
        phi[k] = c * w;
        if let Some(grad) = grad.as_deref_mut() {
            let dw = grad[k];
            grad[k] = Vec3::from_fn(|i, _| {
                db[i].dot(&h) * w + b.dot(&basis_derivative(i)) * w + c * dw[i]
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A lattice of n³ points at spacing h, optionally moved by up to ± jitter·h.
    fn lattice(n: usize, h: f64, jitter: f64) -> Vec<Vec3> {
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        let mut noise = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        };
        let mut out = Vec::new();
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    let base = Vec3::new(i as f64, j as f64, k as f64) * h;
                    out.push(base + Vec3::new(noise(), noise(), noise()) * (jitter * h));
                }
            }
        }
        out
    }

    #[test]
    fn kernel_is_continuous_and_compact() {
        for z in [0.5, 1.0] {
            let below = cubic_spline(z - 1e-12);
            let above = cubic_spline(z + 1e-12);
            assert!((below.0 - above.0).abs() < 1e-10 && (below.1 - above.1).abs() < 1e-9);
        }
        assert_eq!(cubic_spline(1.5), (0.0, 0.0));
    }

    /// A block of n³ nodes at spacing h whose nodes are moved by up to ± jitter·h.
    fn jittered_block(n: usize, h: f64, jitter: f64) -> crate::mesh::Mesh {
        let e = (n - 1) as f64;
        let mut mesh = crate::mesh::Mesh::block(Vec3::zeros(), Vec3::repeat(e * h), [n - 1; 3]);
        for (x, p) in mesh.nodes.iter_mut().zip(lattice(n, h, jitter)) {
            *x += p - x.map(|c| (c / h).round() * h);
        }
        mesh
    }

    /// The four reproducing conditions Σφ = 1, Σφ X = x, Σ∇φ = 0, Σ X ⊗ ∇φ = 1 hold to 1e-10
    /// at interior, edge and corner nodes and between nodes, on a regular lattice and on one
    /// perturbed by 20 % of h, with the default support and with c = 2.
    #[test]
    fn reproducing_conditions() {
        let (n, h) = (6, 0.01);
        for c in [DEFAULT_SUPPORT, 2.0] {
            for jitter in [0.0, 0.2] {
                let mesh = jittered_block(n, h, jitter);
                let support = supports(&mesh, c).unwrap();
                let neighbours = Neighbours::new(&mesh.nodes, &support);
                let id = |i: usize, j: usize, k: usize| i + n * (j + n * k);
                let (mid, last) = (n / 2, n - 1);
                let probes = [
                    id(mid, mid, mid),    // interior
                    id(mid, 0, 0),        // edge
                    id(0, 0, 0),          // corner
                    id(last, last, last), // opposite corner
                    id(0, mid, last),     // edge
                ];
                let points = probes.iter().map(|&p| (p, mesh.nodes[p])).chain([
                    (id(mid, mid, mid), Vec3::new(2.37, 2.61, 1.18) * h),
                    (id(0, 0, 0), Vec3::new(0.12, 0.31, 0.2) * h),
                ]);
                let (mut near, mut phi, mut grad) = (Vec::new(), Vec::new(), Vec::new());
                for (p, x) in points {
                    let label = format!("c {c}, jitter {jitter}, near node {p}, x {x:?}");
                    neighbours
                        .shape_functions(
                            x,
                            support[p].reach,
                            |_| true,
                            &mut near,
                            &mut phi,
                            &mut grad,
                        )
                        .unwrap();
                    let sum: f64 = phi.iter().sum();
                    let first: Vec3 = near
                        .iter()
                        .zip(&phi)
                        .map(|(&j, f)| mesh.nodes[j] * *f)
                        .sum();
                    let grad_sum: Vec3 = grad.iter().sum();
                    let mut identity = Mat3::zeros();
                    for (&j, g) in near.iter().zip(&grad) {
                        identity += mesh.nodes[j] * g.transpose();
                    }
                    assert!((sum - 1.0).abs() < 1e-10, "{label}: Σφ = {sum}");
                    assert!(
                        (first - x).norm() < 1e-10 * h,
                        "{label}: Σφ X − x = {:e}",
                        (first - x).norm()
                    );
                    assert!(grad_sum.norm() * h < 1e-10, "{label}: Σ∇φ = {grad_sum:?}");
                    assert!(
                        (identity - Mat3::identity()).norm() < 1e-10,
                        "{label}: Σ X⊗∇φ − 1 = {:e}",
                        (identity - Mat3::identity()).norm()
                    );
                }
            }
        }
    }

    /// On an anisotropic block the supports are the box-aligned ellipsoids of semi-axes c
    /// times each axis's spacing; on a block turned by 30° about z they turn with it.
    #[test]
    fn supports_follow_the_local_spacing() {
        let mut mesh =
            crate::mesh::Mesh::block(Vec3::zeros(), Vec3::new(0.01, 0.01, 0.1), [2, 2, 200]);
        let semi_axes = Vec3::new(7.5e-3, 7.5e-3, 7.5e-4);
        for a in supports(&mesh, 1.5).unwrap() {
            assert!((a.reach - semi_axes).norm() < 1e-15);
            let expected = Mat3::from_diagonal(&semi_axes.map(|s| 1.0 / (s * s)));
            assert!((a.metric - expected).norm() < 1e-9 * expected.norm());
            assert!((a.radius - 7.5e-3).abs() < 1e-15);
        }
        let turn = nalgebra::Rotation3::from_axis_angle(&Vec3::z_axis(), 0.5);
        for x in &mut mesh.nodes {
            *x = turn * *x;
        }
        let r = turn.into_inner();
        for a in supports(&mesh, 1.5).unwrap() {
            for i in 0..3 {
                let axis = r.column(i).into_owned();
                let z = a.z(axis * semi_axes[i]);
                assert!((z - 1.0).abs() < 1e-12, "axis {i}: z = {z}");
            }
        }
    }

    /// Gradients match central differences of the shape functions (1e-6 relative).
    #[test]
    fn gradients_match_finite_differences() {
        let h = 0.01;
        let nodes = lattice(5, h, 0.2);
        let support = Support::sphere(2.0 * h);
        let candidates: Vec<(Vec3, Support)> = nodes.iter().map(|&x| (x, support)).collect();
        let x = Vec3::new(2.3, 1.7, 2.1) * h;
        let (mut phi, mut grad) = (Vec::new(), Vec::new());
        shape_functions(x, support.reach, &candidates, &mut phi, &mut grad).unwrap();
        let (mut plus, mut minus, mut unused) = (Vec::new(), Vec::new(), Vec::new());
        let step = 1e-6 * h;
        let scale = grad.iter().map(|g| g.norm()).fold(0.0, f64::max);
        for i in 0..3 {
            let mut e = Vec3::zeros();
            e[i] = step;
            shape_functions(x + e, support.reach, &candidates, &mut plus, &mut unused).unwrap();
            shape_functions(x - e, support.reach, &candidates, &mut minus, &mut unused).unwrap();
            for j in 0..candidates.len() {
                let fd = (plus[j] - minus[j]) / (2.0 * step);
                assert!(
                    (fd - grad[j][i]).abs() < 1e-6 * scale,
                    "node {j}, axis {i}: {fd} vs {}",
                    grad[j][i]
                );
            }
        }
    }

    /// A lone particle or too few neighbours is a handled error, never a NaN.
    #[test]
    fn too_few_neighbours_is_an_error() {
        let (mut phi, mut grad) = (Vec::new(), Vec::new());
        let one = Support::sphere(1.0);
        let lone = [(Vec3::zeros(), one)];
        let err =
            shape_functions(Vec3::zeros(), one.reach, &lone, &mut phi, &mut grad).unwrap_err();
        assert_eq!(err.neighbours, 1);
        let line: Vec<(Vec3, Support)> = (0..5)
            .map(|i| (Vec3::new(i as f64 * 0.3, 0.0, 0.0), one))
            .collect();
        let err = shape_functions(
            Vec3::new(0.6, 0.0, 0.0),
            one.reach,
            &line,
            &mut phi,
            &mut grad,
        )
        .unwrap_err();
        assert_eq!(err.neighbours, 5);
    }

    /// Smoothed RK stencils on a distorted 5³-node block (supports 2h): every point and
    /// sub-cell stencil reproduces a linear field's gradient to 1e-10, the octant faces enclose
    /// the octant volumes (∮ X·n dA / 3 = Vₖ to 1e-12), and the integration constraint
    /// Σ_I V_I g_IJ = ∮_∂Ω φ_J n dA holds to 1e-10: interior faces cancel.
    #[test]
    fn smoothed_stencils_reproduce_linear_fields_and_meet_the_integration_constraint() {
        let h = 0.01;
        let mut mesh = crate::mesh::Mesh::block(Vec3::zeros(), Vec3::repeat(4.0 * h), [4, 4, 4]);
        let nodes = lattice(5, h, 0.15);
        for (x, p) in mesh.nodes.iter_mut().zip(&nodes) {
            *x = *p;
        }
        let ni = crate::nodal_integration::NodalIntegration::fe(&mesh).unwrap();
        let support = vec![Support::sphere(2.0 * h); mesh.nodes.len()];
        let (points, subcells) = smoothed_stencils(&mesh, &ni, &support, None).unwrap();
        let a = Mat3::new(0.3, -0.1, 0.2, 0.05, -0.4, 0.1, 0.2, 0.3, 0.25);
        let reproduce = |row: &[(usize, Vec3)]| {
            let mut m = Mat3::zeros();
            for &(j, g) in row {
                m += (a * mesh.nodes[j]) * g.transpose();
            }
            (m - a).norm() / a.norm()
        };
        for (i, row) in points.iter().enumerate() {
            assert!(reproduce(row) < 1e-10, "point {i}: {:e}", reproduce(row));
        }
        for (k, row) in subcells.iter().enumerate() {
            assert!(reproduce(row) < 1e-10, "sub-cell {k}: {:e}", reproduce(row));
        }
        for (i, adjacent) in mesh.node_elements().iter().enumerate() {
            for (slot, &(e, c)) in adjacent.iter().enumerate() {
                let hex = mesh.hexes[e].map(|n| mesh.nodes[n]);
                let enclosed: f64 = octant_face_points(&hex, c)
                    .iter()
                    .map(|fp| fp.position.dot(&fp.normal_area) / 3.0)
                    .sum();
                let vk = ni.subcell_volume[ni.subcell_offsets[i] + slot];
                assert!(
                    (enclosed - vk).abs() < 1e-12 * vk,
                    "octant ({e}, {c}): {enclosed} vs {vk}"
                );
            }
        }
        // The boundary integral of φ_J n with the same face points, over the octant faces that
        // lie on the body's boundary.
        let n = mesh.nodes.len();
        let mut interior = vec![Vec3::zeros(); n];
        for (i, row) in points.iter().enumerate() {
            for &(j, g) in row {
                interior[j] += g * ni.volume[i];
            }
        }
        let boundary = boundary_integrals(&mesh, &support, None).unwrap();
        let scale = boundary.iter().map(|b| b.norm()).fold(0.0, f64::max);
        for j in 0..n {
            assert!(
                (interior[j] - boundary[j]).norm() < 1e-10 * scale,
                "node {j}"
            );
        }
    }

    /// A conversion front crossing a distorted 6³-node block in four steps (R raised node by
    /// node along x, through ramp values to 1): the rows summed from kept face values are the
    /// rows evaluated afresh, to the bit, at every step; values are kept while an element is
    /// converting, and none is left once every R is 1.
    #[test]
    fn kept_face_values_give_the_rows_evaluated_afresh() {
        let h = 0.01;
        let mut mesh = crate::mesh::Mesh::block(Vec3::zeros(), Vec3::repeat(5.0 * h), [5, 5, 5]);
        for (x, p) in mesh.nodes.iter_mut().zip(lattice(6, h, 0.15)) {
            *x = p;
        }
        let ni = crate::nodal_integration::NodalIntegration::fe(&mesh).unwrap();
        let support = supports(&mesh, DEFAULT_SUPPORT).unwrap();
        let neighbours = Neighbours::new(&mesh.nodes, &support);
        let adjacent = mesh.node_elements();
        let all: Vec<usize> = (0..mesh.nodes.len()).collect();
        let mut kept = vec![PointValues::new(); all.len()];
        let mut coupling = vec![0.0; all.len()];
        let mut ever_kept = false;
        for front in [1.5, 2.5, 3.5, 7.0] {
            for (r, x) in coupling.iter_mut().zip(&mesh.nodes) {
                *r = (front - x.x / h).clamp(0.0, 1.0).max(*r);
            }
            let rows = |kept: Option<&mut [PointValues]>| {
                let (c, n) = (Some(&coupling[..]), Some(&neighbours));
                smoothed_rows(
                    &mesh, &adjacent, &ni, &support, n, c, None, &all, None, kept,
                )
                .unwrap()
            };
            let fresh = rows(None);
            let summed = rows(Some(&mut kept));
            for (i, (a, b)) in fresh.iter().zip(&summed).enumerate() {
                assert_eq!(a.point, b.point, "front {front}, point {i}");
                assert_eq!(a.cells, b.cells, "front {front}, point {i}'s octants");
            }
            ever_kept |= kept.iter().any(|v| !v.is_empty());
        }
        assert!(ever_kept, "no values were kept while the front crossed");
        assert!(
            kept.iter().all(Vec::is_empty),
            "values left with every R at 1"
        );
    }

    /// The grid finds exactly the nodes a brute-force search finds, in increasing order, for
    /// anisotropic supports of different sizes.
    #[test]
    fn neighbours_match_brute_force() {
        let nodes = lattice(7, 1.0, 0.3);
        let support: Vec<Support> = (0..nodes.len())
            .map(|j| {
                let s = Vec3::new(1.2 + 0.1 * (j % 5) as f64, 1.5, 0.9 + 0.2 * (j % 3) as f64);
                let turn = nalgebra::Rotation3::from_euler_angles(0.3 * j as f64, 0.2, 0.1);
                let t = turn * Mat3::from_diagonal(&s.component_mul(&s)) * turn.inverse();
                Support::from_tensor(t).unwrap()
            })
            .collect();
        let neighbours = Neighbours::new(&nodes, &support);
        let mut near = Vec::new();
        for x in [
            Vec3::new(3.1, 2.9, 3.2),
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(6.2, 0.1, 5.9),
        ] {
            neighbours.covering(x, &mut near);
            let brute: Vec<usize> = (0..nodes.len())
                .filter(|&j| support[j].z(x - nodes[j]) < 1.0)
                .collect();
            assert!(!brute.is_empty());
            assert_eq!(near, brute);
        }
    }
}
