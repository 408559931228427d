//! Reproducing-kernel (RK) shape functions with a linear basis, and a deterministic
//! neighbour search (groundwork for RK points; not yet used by the solver).
//!
//! The seed's formulas (DESIGN §2.3), in the reference configuration:
//!
//! φ_J(X) = C(X; X − X_J) φ_a(X − X_J),   C = Hᵀ(0) M⁻¹(X) H(X − X_J),
//! M(X) = Σ_J H(X − X_J) Hᵀ(X − X_J) φ_a(X − X_J),   H(Y) = [1, Y₁/a, Y₂/a, Y₃/a]ᵀ.
//!
//! The basis is scaled by the support a of the evaluation point so the moment matrix stays
//! well conditioned; this is a change of basis that leaves φ unchanged (H(0) = e₁ still).
//! With b = M⁻¹ H(0), φ_J = bᵀ H_J φ_aJ and
//!
//! ∂φ_J/∂X_i = b_{,i}ᵀ H_J φ_aJ + bᵀ H_{J,i} φ_aJ + bᵀ H_J φ_aJ,i,   b_{,i} = −M⁻¹ M_{,i} b.
//!
//! Kernel: the cubic B-spline in z = |Y| / a_J (a_J the support of node J),
//! φ = 2/3 − 4z² + 4z³ for z ≤ ½, 4/3 − 4z + 4z² − 4/3 z³ for ½ < z ≤ 1, 0 beyond.
//! A moment matrix that is singular or ill-conditioned (too few neighbours) is an error, never
//! a NaN.

use nalgebra::{Matrix4, Vector4};

use crate::integration::StencilRows;
use crate::Vec3;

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
/// `(position X_J, support a_J)`; `scale` is the basis scaling length (the evaluation point's
/// support). Entries of candidates outside their support get φ = 0. Fills `phi` and `grad`
/// (same length as `candidates`).
pub fn shape_functions(
    x: Vec3,
    scale: f64,
    candidates: &[(Vec3, f64)],
    phi: &mut Vec<f64>,
    grad: &mut Vec<Vec3>,
) -> Result<(), IllConditioned> {
    let basis = |y: Vec3| Vector4::new(1.0, y.x / scale, y.y / scale, y.z / scale);
    let basis_derivative = |i: usize| {
        let mut e = Vector4::zeros();
        e[i + 1] = 1.0 / scale;
        e
    };
    let mut m = Matrix4::zeros();
    let mut dm = [Matrix4::zeros(); 3];
    let mut kernels = Vec::with_capacity(candidates.len());
    let mut neighbours = 0;
    for &(xj, a) in candidates {
        let y = x - xj;
        let r = y.norm();
        let (w, dw_dz) = cubic_spline(r / a);
        let dw = if r > 0.0 {
            y * (dw_dz / (a * r))
        } else {
            Vec3::zeros()
        };
        kernels.push((w, dw));
        if w == 0.0 {
            continue;
        }
        neighbours += 1;
        let h = basis(y);
        m += h * h.transpose() * w;
        for i in 0..3 {
            let hi = basis_derivative(i);
            dm[i] += (hi * h.transpose() + h * hi.transpose()) * w + h * h.transpose() * dw[i];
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
    phi.clear();
    grad.clear();
    for (&(xj, _), &(w, dw)) in candidates.iter().zip(&kernels) {
        if w == 0.0 {
            phi.push(0.0);
            grad.push(Vec3::zeros());
            continue;
        }
        let h = basis(x - xj);
        let c = b.dot(&h);
        phi.push(c * w);
        grad.push(Vec3::from_fn(|i, _| {
            db[i].dot(&h) * w + b.dot(&basis_derivative(i)) * w + c * dw[i]
        }));
    }
    Ok(())
}

/// A uniform cell grid over a point set for neighbour queries. Cells hold point indices in
/// increasing order, and queries visit cells in a fixed order, so the same query gives the
/// same neighbours in the same order on every run.
#[derive(Clone, Debug)]
pub struct CellGrid {
    origin: Vec3,
    cell: f64,
    dims: [usize; 3],
    /// Cell c holds `points[starts[c]..starts[c + 1]]`.
    starts: Vec<usize>,
    points: Vec<u32>,
}

impl CellGrid {
    /// A grid of cubic cells of edge `cell` over `positions`.
    pub fn new(positions: &[Vec3], cell: f64) -> CellGrid {
        let (lo, hi) = crate::mesh::bounding_box(positions);
        let dims = [0, 1, 2].map(|a| (((hi[a] - lo[a]) / cell).floor() as usize + 1).max(1));
        let index = |x: &Vec3| {
            let c = [0, 1, 2].map(|a| (((x[a] - lo[a]) / cell) as usize).min(dims[a] - 1));
            c[0] + dims[0] * (c[1] + dims[1] * c[2])
        };
        let count = dims[0] * dims[1] * dims[2];
        let mut starts = vec![0usize; count + 1];
        for x in positions {
            starts[index(x) + 1] += 1;
        }
        for c in 0..count {
            starts[c + 1] += starts[c];
        }
        let mut fill = starts.clone();
        let mut points = vec![0u32; positions.len()];
        for (i, x) in positions.iter().enumerate() {
            let c = index(x);
            points[fill[c]] = i as u32;
            fill[c] += 1;
        }
        CellGrid {
            origin: lo,
            cell,
            dims,
            starts,
            points,
        }
    }

    /// Fills `out` with every point closer than `radius` to `x`, in increasing order.
    pub fn within(&self, positions: &[Vec3], x: Vec3, radius: f64, out: &mut Vec<usize>) {
        out.clear();
        let reach = (radius / self.cell).ceil() as isize;
        let centre = [0, 1, 2].map(|a| ((x[a] - self.origin[a]) / self.cell).floor() as isize);
        let range = |a: usize| {
            let lo = (centre[a] - reach).max(0);
            let hi = (centre[a] + reach).min(self.dims[a] as isize - 1);
            lo..=hi
        };
        for k in range(2) {
            for j in range(1) {
                for i in range(0) {
                    let c = i as usize + self.dims[0] * (j as usize + self.dims[1] * k as usize);
                    for &p in &self.points[self.starts[c]..self.starts[c + 1]] {
                        if (positions[p as usize] - x).norm() < radius {
                            out.push(p as usize);
                        }
                    }
                }
            }
        }
        out.sort_unstable();
    }
}

/// One quadrature point on the boundary of an octant: its position and its area-weighted
/// outward normal n dA.
#[derive(Clone, Copy, Debug)]
pub struct FacePoint {
    /// Position X.
    pub position: Vec3,
    /// n dA (m²).
    pub normal_area: Vec3,
}

/// The 6 × 4 Gauss points on the faces of octant `corner` of the hexahedron with nodes `x`.
///
/// In natural coordinates the octant is the box between 0 and the corner's ±1 in each
/// direction. On each face the 2 × 2 Gauss points carry n dA = cof(J) N dA_ξ (Nanson), N the
/// outward natural normal; the point set is symmetric, so a face shared by two octants or two
/// elements gets the same points from both sides and its contributions cancel exactly. Faces
/// come in the order (axis 0: ξ = 0, ξ = ±1), (axis 1: …), (axis 2: …), four points each.
pub fn octant_face_points(x: &[Vec3; 8], corner: usize) -> [FacePoint; 24] {
    let c = crate::mesh::HEX_CORNERS[corner];
    let g = 0.5 / 3f64.sqrt();
    let mut out = [FacePoint {
        position: Vec3::zeros(),
        normal_area: Vec3::zeros(),
    }; 24];
    let mut slot = 0;
    for axis in 0..3 {
        for at in [0.0, c[axis]] {
            // The outward natural normal: towards the corner on its face, away on ξ = 0.
            let sign = if at == 0.0 { -c[axis] } else { c[axis] };
            let (p, q) = ((axis + 1) % 3, (axis + 2) % 3);
            for (s, t) in [(-g, -g), (g, -g), (g, g), (-g, g)] {
                let mut xi = [0.0; 3];
                xi[axis] = at;
                xi[p] = 0.5 * c[p] + s;
                xi[q] = 0.5 * c[q] + t;
                let n = crate::fe::shape(xi);
                let dn = crate::fe::shape_gradients(xi);
                let position = (0..8).map(|b| x[b] * n[b]).sum();
                let cof = crate::fe::cofactor(&crate::fe::jacobian(x, &dn));
                let mut normal = Vec3::zeros();
                normal[axis] = sign;
                // The face is a unit square in ξ-space: four points of weight ¼.
                out[slot] = FacePoint {
                    position,
                    normal_area: cof * normal * 0.25,
                };
                slot += 1;
            }
        }
    }
    out
}

/// RK gradient stencils smoothed over the same nodal domains and octant sub-cells as FE
/// points (SCNI-like strain smoothing, Chen et al., IJNME 50 (2001) 435–466):
///
/// g^k_J = (1/Vₖ) ∮_∂Ωₖ φ_J n dA,   g_IJ = (1/V_I) Σ_{k∈I} Vₖ g^k_J,
///
/// with the octant boundary integrals of [`octant_face_points`]. Because φ reproduces linear
/// fields and the faces integrate X ⊗ n exactly, the stencils reproduce linear fields; because
/// interior faces cancel, Σ_I V_I g_IJ = ∮_∂Ω φ_J n dA (the integration constraint that makes
/// the Galerkin patch test pass). `support[J]` is node J's kernel support a_J. Rows come in the
/// order of [`crate::integration::NodalIntegration`]: points by index; sub-cells grouped by
/// owner, each owner's adjacent (element, corner) pairs in order.
pub fn smoothed_stencils(
    mesh: &crate::mesh::Mesh,
    integration: &crate::integration::NodalIntegration,
    support: &[f64],
) -> Result<(StencilRows, StencilRows), IllConditioned> {
    let reach = support.iter().copied().fold(0.0, f64::max);
    let grid = CellGrid::new(&mesh.nodes, reach);
    let mut near = Vec::new();
    let mut candidates = Vec::new();
    let (mut phi, mut grad) = (Vec::new(), Vec::new());
    let mut point_rows = Vec::with_capacity(mesh.nodes.len());
    let mut subcell_rows = Vec::with_capacity(integration.subcell_volume.len());
    for (i, adjacent) in mesh.node_elements().iter().enumerate() {
        let mut point: std::collections::BTreeMap<usize, Vec3> = Default::default();
        for (slot, &(e, a)) in adjacent.iter().enumerate() {
            let k = integration.subcell_offsets[i] + slot;
            let hex = mesh.hexes[e].map(|n| mesh.nodes[n]);
            let mut cell: std::collections::BTreeMap<usize, Vec3> = Default::default();
            for fp in octant_face_points(&hex, a) {
                grid.within(&mesh.nodes, fp.position, reach, &mut near);
                near.retain(|&j| (mesh.nodes[j] - fp.position).norm() < support[j]);
                candidates.clear();
                candidates.extend(near.iter().map(|&j| (mesh.nodes[j], support[j])));
                shape_functions(fp.position, support[i], &candidates, &mut phi, &mut grad)?;
                for (&j, &f) in near.iter().zip(&phi) {
                    if f != 0.0 {
                        *cell.entry(j).or_insert_with(Vec3::zeros) += fp.normal_area * f;
                    }
                }
            }
            let vk = integration.subcell_volume[k];
            for (&j, g) in &cell {
                *point.entry(j).or_insert_with(Vec3::zeros) += *g;
            }
            subcell_rows.push(cell.into_iter().map(|(j, g)| (j, g / vk)).collect());
        }
        let vi = integration.volume[i];
        point_rows.push(point.into_iter().map(|(j, g)| (j, g / vi)).collect());
    }
    Ok((point_rows, subcell_rows))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Mat3;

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

    /// The four reproducing conditions Σφ = 1, Σφ X = x, Σ∇φ = 0, Σ X ⊗ ∇φ = 1 hold to 1e-10
    /// at interior, edge and corner points of a regular lattice and of one perturbed by 20 %
    /// of h, with supports a = 2h.
    #[test]
    fn reproducing_conditions() {
        let (n, h) = (6, 0.01);
        for jitter in [0.0, 0.2] {
            let nodes = lattice(n, h, jitter);
            let support = 2.0 * h;
            let grid = CellGrid::new(&nodes, support);
            let id = |i: usize, j: usize, k: usize| i + n * (j + n * k);
            let (mid, last) = (n / 2, n - 1);
            let probes = [
                id(mid, mid, mid),    // interior
                id(mid, 0, 0),        // edge
                id(0, 0, 0),          // corner
                id(last, last, last), // opposite corner
            ];
            let mut near = Vec::new();
            let (mut phi, mut grad) = (Vec::new(), Vec::new());
            for &p in &probes {
                let x = nodes[p];
                grid.within(&nodes, x, support, &mut near);
                let candidates: Vec<(Vec3, f64)> =
                    near.iter().map(|&j| (nodes[j], support)).collect();
                shape_functions(x, support, &candidates, &mut phi, &mut grad).unwrap();
                let sum: f64 = phi.iter().sum();
                let first: Vec3 = candidates
                    .iter()
                    .zip(&phi)
                    .map(|((xj, _), f)| xj * *f)
                    .sum();
                let grad_sum: Vec3 = grad.iter().sum();
                let mut identity = Mat3::zeros();
                for ((xj, _), g) in candidates.iter().zip(&grad) {
                    identity += xj * g.transpose();
                }
                assert!(
                    (sum - 1.0).abs() < 1e-10,
                    "jitter {jitter}, probe {p}: Σφ = {sum}"
                );
                assert!(
                    (first - x).norm() < 1e-10 * h,
                    "jitter {jitter}, probe {p}: Σφ X − x = {:e}",
                    (first - x).norm()
                );
                assert!(
                    grad_sum.norm() * h < 1e-10,
                    "jitter {jitter}, probe {p}: Σ∇φ = {grad_sum:?}"
                );
                assert!(
                    (identity - Mat3::identity()).norm() < 1e-10,
                    "jitter {jitter}, probe {p}: Σ X⊗∇φ − 1 = {:e}",
                    (identity - Mat3::identity()).norm()
                );
            }
        }
    }

    /// Gradients match central differences of the shape functions (1e-6 relative).
    #[test]
    fn gradients_match_finite_differences() {
        let h = 0.01;
        let nodes = lattice(5, h, 0.2);
        let support = 2.0 * h;
        let candidates: Vec<(Vec3, f64)> = nodes.iter().map(|&x| (x, support)).collect();
        let x = Vec3::new(2.3, 1.7, 2.1) * h;
        let (mut phi, mut grad) = (Vec::new(), Vec::new());
        shape_functions(x, support, &candidates, &mut phi, &mut grad).unwrap();
        let (mut plus, mut minus, mut unused) = (Vec::new(), Vec::new(), Vec::new());
        let step = 1e-6 * h;
        let scale = grad.iter().map(|g| g.norm()).fold(0.0, f64::max);
        for i in 0..3 {
            let mut e = Vec3::zeros();
            e[i] = step;
            shape_functions(x + e, support, &candidates, &mut plus, &mut unused).unwrap();
            shape_functions(x - e, support, &candidates, &mut minus, &mut unused).unwrap();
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
        let lone = [(Vec3::zeros(), 1.0)];
        let err = shape_functions(Vec3::zeros(), 1.0, &lone, &mut phi, &mut grad).unwrap_err();
        assert_eq!(err.neighbours, 1);
        let line: Vec<(Vec3, f64)> = (0..5)
            .map(|i| (Vec3::new(i as f64 * 0.3, 0.0, 0.0), 1.0))
            .collect();
        let err =
            shape_functions(Vec3::new(0.6, 0.0, 0.0), 1.0, &line, &mut phi, &mut grad).unwrap_err();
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
        let ni = crate::integration::NodalIntegration::fe(&mesh).unwrap();
        let support = vec![2.0 * h; mesh.nodes.len()];
        let (points, subcells) = smoothed_stencils(&mesh, &ni, &support).unwrap();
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
        let boundary_faces: std::collections::HashSet<[usize; 4]> = mesh
            .boundary_faces()
            .into_iter()
            .map(|mut f| {
                f.sort_unstable();
                f
            })
            .collect();
        let grid = CellGrid::new(&mesh.nodes, 2.0 * h);
        let (mut near, mut phi, mut grad) = (Vec::new(), Vec::new(), Vec::new());
        let mut boundary = vec![Vec3::zeros(); n];
        for hex in &mesh.hexes {
            let x = hex.map(|i| mesh.nodes[i]);
            for corner in 0..8 {
                let c = crate::mesh::HEX_CORNERS[corner];
                let points = octant_face_points(&x, corner);
                for axis in 0..3 {
                    // Only the face at the corner's ±1 can lie on an element face; it is on
                    // the body's boundary if that element face is.
                    let face = crate::mesh::HEX_FACES
                        .iter()
                        .find(|f| {
                            f.iter()
                                .all(|&b| crate::mesh::HEX_CORNERS[b][axis] == c[axis])
                        })
                        .unwrap();
                    let mut key = face.map(|b| hex[b]);
                    key.sort_unstable();
                    if !boundary_faces.contains(&key) {
                        continue;
                    }
                    for fp in &points[(2 * axis + 1) * 4..(2 * axis + 2) * 4] {
                        grid.within(&mesh.nodes, fp.position, 2.0 * h, &mut near);
                        let candidates: Vec<(Vec3, f64)> =
                            near.iter().map(|&j| (mesh.nodes[j], 2.0 * h)).collect();
                        shape_functions(fp.position, 2.0 * h, &candidates, &mut phi, &mut grad)
                            .unwrap();
                        for (&j, &f) in near.iter().zip(&phi) {
                            boundary[j] += fp.normal_area * f;
                        }
                    }
                }
            }
        }
        let scale = boundary.iter().map(|b| b.norm()).fold(0.0, f64::max);
        for j in 0..n {
            assert!(
                (interior[j] - boundary[j]).norm() < 1e-10 * scale,
                "node {j}"
            );
        }
    }

    /// The grid finds exactly the points a brute-force search finds, in increasing order.
    #[test]
    fn grid_matches_brute_force() {
        let nodes = lattice(7, 1.0, 0.3);
        let grid = CellGrid::new(&nodes, 1.5);
        let mut near = Vec::new();
        for x in [
            Vec3::new(3.1, 2.9, 3.2),
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(6.2, 0.1, 5.9),
        ] {
            grid.within(&nodes, x, 1.5, &mut near);
            let brute: Vec<usize> = (0..nodes.len())
                .filter(|&j| (nodes[j] - x).norm() < 1.5)
                .collect();
            assert_eq!(near, brute);
        }
    }
}
