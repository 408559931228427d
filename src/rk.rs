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

use std::borrow::Cow;

use crate::nodal_integration::StencilRows;
use crate::symmetry::Symmetry;
use crate::{Mat3, Vec3};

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

/// A uniform grid of box cells over a point set for neighbour queries. Cells hold point
/// indices in increasing order and queries return them sorted, so the same query gives the
/// same neighbours in the same order on every run. (A k-d tree crate would serve too; supports
/// here are all about the same size, for which a uniform grid is the simpler and faster
/// structure, and it is built in one counting pass.)
#[derive(Clone, Debug)]
pub struct CellGrid {
    origin: Vec3,
    cell: Vec3,
    dims: [usize; 3],
    /// Cell c holds `points[starts[c]..starts[c + 1]]`.
    starts: Vec<usize>,
    points: Vec<u32>,
}

impl CellGrid {
    /// A grid of box cells of edges `cell` over `positions`.
    pub fn new(positions: &[Vec3], cell: Vec3) -> CellGrid {
        let (lo, hi) = crate::mesh::bounding_box(positions);
        let dims = [0, 1, 2].map(|a| (((hi[a] - lo[a]) / cell[a]).floor() as usize + 1).max(1));
        let index = |x: &Vec3| {
            let c = [0, 1, 2].map(|a| (((x[a] - lo[a]) / cell[a]) as usize).min(dims[a] - 1));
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

    /// Fills `out` with every point p for which `keep(p)` holds among those within the box
    /// |X_p − x| < `half` (per axis), in increasing order.
    pub fn within(
        &self,
        positions: &[Vec3],
        x: Vec3,
        half: Vec3,
        keep: impl Fn(usize) -> bool,
        out: &mut Vec<usize>,
    ) {
        out.clear();
        let range = |a: usize| {
            let lo = ((x[a] - half[a] - self.origin[a]) / self.cell[a]).floor() as isize;
            let hi = ((x[a] + half[a] - self.origin[a]) / self.cell[a]).floor() as isize;
            lo.max(0)..=hi.min(self.dims[a] as isize - 1)
        };
        for k in range(2) {
            for j in range(1) {
                for i in range(0) {
                    let c = i as usize + self.dims[0] * (j as usize + self.dims[1] * k as usize);
                    for &p in &self.points[self.starts[c]..self.starts[c + 1]] {
                        let d = positions[p as usize] - x;
                        if (0..3).all(|a| d[a].abs() < half[a]) && keep(p as usize) {
                            out.push(p as usize);
                        }
                    }
                }
            }
        }
        out.sort_unstable();
    }
}

/// The kernel neighbours of every point of `positions` whose supports are `support`:
/// a grid with cells as large as the largest support, and the query "every J with
/// φ_aJ(x − X_J) > 0". In a symmetric model the candidates also hold the mirror images of the
/// nodes whose kernels cross a symmetry plane ([`crate::symmetry`]): candidate indices past the
/// node count are such images, and [`Neighbours::source`] names the node and the image.
pub struct Neighbours<'a> {
    positions: Cow<'a, [Vec3]>,
    support: Cow<'a, [Support]>,
    /// The node and the image (planes crossed) of every candidate past the nodes.
    images: Vec<(u32, u8)>,
    /// The number of nodes (the candidates before the images).
    nodes: usize,
    reach: Vec3,
    grid: CellGrid,
}

impl<'a> Neighbours<'a> {
    /// The search structure for nodes at `positions` with supports `support`.
    pub fn new(positions: &'a [Vec3], support: &'a [Support]) -> Neighbours<'a> {
        Neighbours::with_images(positions, support, &Symmetry::default())
    }

    /// The search structure of nodes and, across the planes of `symmetry`, their images.
    pub fn with_images(
        positions: &'a [Vec3],
        support: &'a [Support],
        symmetry: &Symmetry,
    ) -> Neighbours<'a> {
        let nodes = positions.len();
        let mut images = Vec::new();
        if !symmetry.is_empty() {
            for (j, (x, a)) in positions.iter().zip(support).enumerate() {
                let on = symmetry.planes_of(j);
                images.extend(
                    symmetry
                        .images(*x, a.reach, on)
                        .map(|image| (j as u32, image)),
                );
            }
        }
        let (positions, support): (Cow<'a, [Vec3]>, Cow<'a, [Support]>) = if images.is_empty() {
            (Cow::Borrowed(positions), Cow::Borrowed(support))
        } else {
            let mut all_positions = positions.to_vec();
            let mut all_support = support.to_vec();
            for &(j, image) in &images {
                all_positions.push(symmetry.point(image, positions[j as usize]));
                all_support.push(support[j as usize].mirrored(image));
            }
            (Cow::Owned(all_positions), Cow::Owned(all_support))
        };
        let reach = support.iter().fold(Vec3::zeros(), |r, a| r.sup(&a.reach));
        let grid = CellGrid::new(&positions, reach);
        Neighbours {
            positions,
            support,
            images,
            nodes,
            reach,
            grid,
        }
    }

    /// The node a candidate stands for and the image it is of it (0: the node itself).
    pub fn source(&self, candidate: usize) -> (usize, u8) {
        match candidate.checked_sub(self.nodes) {
            None => (candidate, 0),
            Some(k) => {
                let (j, image) = self.images[k];
                (j as usize, image)
            }
        }
    }

    /// The position and the support of a candidate (a node, or a mirror image of one).
    pub fn candidate(&self, candidate: usize) -> (Vec3, &Support) {
        (self.positions[candidate], &self.support[candidate])
    }

    /// Fills `out` with the nodes J whose support covers `x`, in increasing order.
    pub fn covering(&self, x: Vec3, out: &mut Vec<usize>) {
        self.grid
            .within(&self.positions, x, self.reach, |j| self.covers(j, x), out);
    }

    /// Whether node J's support covers `x`: its bounding box first (three comparisons, and
    /// most candidates lie outside it), then the ellipsoid.
    fn covers(&self, j: usize, x: Vec3) -> bool {
        let y = x - self.positions[j];
        let reach = &self.support[j].reach;
        (0..3).all(|a| y[a].abs() < reach[a]) && self.support[j].z(y) < 1.0
    }

    /// Fills `out` with the nodes J that `keep` accepts whose support may cover a point of
    /// the box of corners `lo`, `hi` (their support's bounding box meets it), in increasing
    /// order: the candidates of every point in the box.
    pub fn near_box(&self, lo: Vec3, hi: Vec3, keep: impl Fn(usize) -> bool, out: &mut Vec<usize>) {
        let (centre, half) = (0.5 * (lo + hi), 0.5 * (hi - lo));
        let (positions, support) = (&self.positions[..], &self.support[..]);
        self.grid.within(
            positions,
            centre,
            half + self.reach,
            |j| {
                let y = centre - positions[j];
                (0..3).all(|a| y[a].abs() < half[a] + support[j].reach[a]) && keep(j)
            },
            out,
        );
    }

    /// The shape function values at `x` (basis scale `scale`) of the nodes among `candidates`
    /// (sorted; from [`Neighbours::near_box`]) whose support covers it: fills `near` with the
    /// nodes and `phi` with their values.
    pub fn values_among(
        &self,
        x: Vec3,
        scale: Vec3,
        candidates: &[usize],
        near: &mut Vec<usize>,
        phi: &mut Vec<f64>,
    ) -> Result<(), IllConditioned> {
        near.clear();
        near.extend(candidates.iter().copied().filter(|&j| self.covers(j, x)));
        let candidate = |k: usize| (self.positions[near[k]], &self.support[near[k]]);
        evaluate(x, scale, near.len(), candidate, phi, None)
    }

    /// The shape functions at `x` (basis scale `scale`) of the nodes covering it that `keep`
    /// accepts: fills `near` with the nodes and `phi`, `grad` with their values and gradients.
    pub fn shape_functions(
        &self,
        x: Vec3,
        scale: Vec3,
        keep: impl Fn(usize) -> bool,
        near: &mut Vec<usize>,
        phi: &mut Vec<f64>,
        grad: &mut Vec<Vec3>,
    ) -> Result<(), IllConditioned> {
        self.evaluate(x, scale, keep, near, phi, Some(grad))
    }

    /// The values of [`Neighbours::shape_functions`] without the gradients.
    pub fn shape_values(
        &self,
        x: Vec3,
        scale: Vec3,
        keep: impl Fn(usize) -> bool,
        near: &mut Vec<usize>,
        phi: &mut Vec<f64>,
    ) -> Result<(), IllConditioned> {
        self.evaluate(x, scale, keep, near, phi, None)
    }

    fn evaluate(
        &self,
        x: Vec3,
        scale: Vec3,
        keep: impl Fn(usize) -> bool,
        near: &mut Vec<usize>,
        phi: &mut Vec<f64>,
        grad: Option<&mut Vec<Vec3>>,
    ) -> Result<(), IllConditioned> {
        self.covering(x, near);
        near.retain(|&j| keep(j));
        let candidate = |k: usize| (self.positions[near[k]], &self.support[near[k]]);
        evaluate(x, scale, near.len(), candidate, phi, grad)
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
    /// The element's trilinear shape functions N_b at the point.
    pub shape: [f64; 8],
}

/// The 6 × 4 Gauss points on the faces of octant `corner` of the hexahedron with nodes `x`.
///
/// In natural coordinates the octant is the box between 0 and the corner's ±1 in each
/// direction. On each face the 2 × 2 Gauss points carry n dA = cof(J) N dA_ξ (Nanson), N the
/// outward natural normal; the point set is symmetric, so a face shared by two octants or two
/// elements gets the same points from both sides and its contributions cancel (to round-off). Faces
/// come in the order (axis 0: ξ = 0, ξ = ±1), (axis 1: …), (axis 2: …), four points each.
pub fn octant_face_points(x: &[Vec3; 8], corner: usize) -> [FacePoint; 24] {
    let c = crate::mesh::HEX_CORNERS[corner];
    let g = 0.5 / 3f64.sqrt();
    let mut out = [FacePoint {
        position: Vec3::zeros(),
        normal_area: Vec3::zeros(),
        shape: [0.0; 8],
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
                    shape: n,
                };
                slot += 1;
            }
        }
    }
    out
}

/// Calls `add(J, image, Φ_J(x))` for the coupled shape functions at face point `fp` of the
/// element with nodes `hex`: Φ_J = (1 − R) N_J + R φ_J (`docs/method.md#coupling`), R(x) =
/// Σ_b N_b(x) R_b the element's interpolation of the nodal coupling field (R ≡ 1 without one);
/// `image` is 0 for a node, else the mirror image of it the kernel is ([`Neighbours::source`]).
/// The RK functions are evaluated only where R(x) > 0, over the kernel neighbours among
/// `candidates` (the octant's, [`octant_candidates`]); `scale` is their basis scaling.
#[allow(clippy::too_many_arguments)]
fn coupled_values(
    neighbours: Option<&Neighbours>,
    scale: Vec3,
    candidates: &[usize],
    hex: &[usize; 8],
    fp: &FacePoint,
    coupling: Option<&[f64]>,
    scratch: &mut (Vec<usize>, Vec<f64>),
    mut add: impl FnMut(usize, u8, f64),
) -> Result<(), IllConditioned> {
    let r = coupling.map_or(1.0, |c| (0..8).map(|b| fp.shape[b] * c[hex[b]]).sum());
    if r < 1.0 {
        for b in 0..8 {
            add(hex[b], 0, (1.0 - r) * fp.shape[b]);
        }
    }
    if r > 0.0 {
        let (near, phi) = scratch;
        let neighbours = neighbours.expect("R > 0 needs RK supports");
        neighbours.values_among(fp.position, scale, candidates, near, phi)?;
        for (&c, &f) in near.iter().zip(phi.iter()) {
            let (j, image) = neighbours.source(c);
            add(j, image, r * f);
        }
    }
    Ok(())
}

/// Fills `out` with the RK candidates whose node `keep` accepts for the face points `points` of
/// an octant (one grid query per octant rather than per point); left empty where no face point
/// has R > 0, or without RK supports.
fn octant_candidates(
    neighbours: Option<&Neighbours>,
    points: &[FacePoint],
    hex: &[usize; 8],
    coupling: Option<&[f64]>,
    keep: impl Fn(usize) -> bool,
    out: &mut Vec<usize>,
) {
    out.clear();
    let Some(neighbours) = neighbours else {
        return;
    };
    if coupling.is_some_and(|c| hex.iter().all(|&n| c[n] == 0.0)) {
        return;
    }
    let (lo, hi) =
        crate::mesh::bounding_box(&points.iter().map(|p| p.position).collect::<Vec<_>>());
    neighbours.near_box(lo, hi, |c| keep(neighbours.source(c).0), out);
}

/// Gradient stencils of the coupled functions Φ_J = (1 − R) N_J + R φ_J (the RK functions
/// φ_J without a coupling field) smoothed over the same nodal domains and octant sub-cells as
/// FE points (SCNI-like strain smoothing, Chen et al., IJNME 50 (2001) 435–466):
///
/// g^k_J = (1/Vₖ) ∮_∂Ωₖ Φ_J n dA,   g_IJ = (1/V_I) Σ_{k∈I} Vₖ g^k_J,
///
/// with the octant boundary integrals of [`octant_face_points`]. Because Φ reproduces linear
/// fields and the faces integrate X ⊗ n exactly, the stencils reproduce linear fields; because
/// interior faces cancel, Σ_I V_I g_IJ = ∮_∂Ω Φ_J n dA (the integration constraint that makes
/// the Galerkin patch test pass). `support[J]` is node J's kernel support a_J; `coupling`
/// the nodal R, interpolated in each element by its shape functions. Rows come in the
/// order of [`crate::nodal_integration::NodalIntegration`]: points by index; sub-cells grouped by
/// owner, each owner's adjacent (element, corner) pairs in order. Without symmetry planes (as
/// here) no entry is on a mirror image.
pub fn smoothed_stencils(
    mesh: &crate::mesh::Mesh,
    integration: &crate::nodal_integration::NodalIntegration,
    support: &[Support],
    coupling: Option<&[f64]>,
) -> Result<(StencilRows, StencilRows), IllConditioned> {
    let all: Vec<usize> = (0..mesh.nodes.len()).collect();
    let adjacent = mesh.node_elements();
    let per_point = smoothed_rows(
        mesh,
        &adjacent,
        integration,
        support,
        &Symmetry::default(),
        coupling,
        None,
        &all,
        None,
    )?;
    let mut point_rows = Vec::with_capacity(mesh.nodes.len());
    let mut subcell_rows = Vec::with_capacity(integration.subcell_volume.len());
    for rows in per_point {
        point_rows.push(rows.point);
        subcell_rows.extend(rows.cells);
    }
    Ok((point_rows, subcell_rows))
}

/// A stencil row on nodes: its `(node, weight)` entries.
pub type Row = Vec<(usize, Vec3)>;

/// A stencil row on mirror images of nodes: its `(node, image, weight)` entries
/// ([`crate::symmetry`]).
pub type ImageRow = Vec<(usize, u8, Vec3)>;

/// Stencil rows on mirror images of nodes, one per row.
pub type ImageRows = Vec<ImageRow>;

/// A point's stencil row and its sub-cell rows, each split into the entries on nodes and those
/// on mirror images of nodes (empty without symmetry planes).
#[derive(Clone, Debug, Default)]
pub struct PointRows {
    /// The point's row on nodes.
    pub point: Row,
    /// The point's row on mirror images.
    pub point_images: ImageRow,
    /// Its sub-cells' rows on nodes.
    pub cells: StencilRows,
    /// Its sub-cells' rows on mirror images.
    pub cell_images: ImageRows,
}

/// A row accumulated by (node, image), split into its node and image entries, each weight
/// divided by `volume`.
fn split_row(row: std::collections::BTreeMap<(usize, u8), Vec3>, volume: f64) -> (Row, ImageRow) {
    let mut direct = Vec::with_capacity(row.len());
    let mut images = Vec::new();
    for ((j, image), g) in row {
        if image == 0 {
            direct.push((j, g / volume));
        } else {
            images.push((j, image, g / volume));
        }
    }
    (direct, images)
}

/// The rows of [`smoothed_stencils`] for the points `points` only. With `links`
/// ([`crate::fracture`]), dead elements leave empty sub-cell rows and RK functions keep only
/// the neighbours linked to the point; `integration` then holds the volumes of the living
/// octants. Without RK supports (`support` empty) every R must be 0. `adjacent` is the mesh's
/// [`crate::mesh::Mesh::node_elements`]. With `symmetry` planes, kernels crossing them bring
/// the mirror images of their nodes ([`Neighbours::with_images`]). With `unchanged`, the
/// octants (point, element) it names keep their rows in `integration.subcells` (a conversion
/// changes only the octants of the elements whose nodes' R changed).
#[allow(clippy::too_many_arguments)]
pub fn smoothed_rows(
    mesh: &crate::mesh::Mesh,
    adjacent: &[Vec<(usize, usize)>],
    integration: &crate::nodal_integration::NodalIntegration,
    support: &[Support],
    symmetry: &Symmetry,
    coupling: Option<&[f64]>,
    links: Option<&crate::fracture::FractureState>,
    points: &[usize],
    unchanged: Option<&(dyn Fn(usize, usize) -> bool + Sync)>,
) -> Result<Vec<PointRows>, IllConditioned> {
    use rayon::prelude::*;
    use std::collections::BTreeMap;
    let neighbours =
        (!support.is_empty()).then(|| Neighbours::with_images(&mesh.nodes, support, symmetry));
    points
        .par_iter()
        .map(|&i| {
            let adjacent = &adjacent[i];
            let mut scratch = (Vec::new(), Vec::new());
            let mut candidates = Vec::new();
            let mut point: BTreeMap<(usize, u8), Vec3> = BTreeMap::new();
            let mut rows = PointRows {
                cells: Vec::with_capacity(adjacent.len()),
                cell_images: Vec::with_capacity(adjacent.len()),
                ..PointRows::default()
            };
            let keep = |j: usize| links.is_none_or(|l| l.linked(i, j));
            let scale = support.get(i).map_or(Vec3::zeros(), |s| s.reach);
            for (slot, &(e, a)) in adjacent.iter().enumerate() {
                let k = integration.subcell_offsets[i] + slot;
                if links.is_some_and(|l| !l.alive[e]) {
                    rows.cells.push(Vec::new());
                    rows.cell_images.push(Vec::new());
                    continue;
                }
                let vk = integration.subcell_volume[k];
                if unchanged.is_some_and(|u| u(i, e)) {
                    let current = &integration.subcells;
                    let row: Vec<(usize, Vec3)> = (current.offsets[k]..current.offsets[k + 1])
                        .map(|n| (current.nodes[n] as usize, current.weights[n]))
                        .collect();
                    for &(j, g) in &row {
                        *point.entry((j, 0)).or_insert_with(Vec3::zeros) += g * vk;
                    }
                    let images = integration
                        .subcell_images
                        .as_ref()
                        .map_or_else(Vec::new, |s| s.row(k));
                    for &(j, image, g) in &images {
                        *point.entry((j, image)).or_insert_with(Vec3::zeros) += g * vk;
                    }
                    rows.cells.push(row);
                    rows.cell_images.push(images);
                    continue;
                }
                let hex = &mesh.hexes[e];
                let mut cell: BTreeMap<(usize, u8), Vec3> = BTreeMap::new();
                let face_points = octant_face_points(&hex.map(|n| mesh.nodes[n]), a);
                octant_candidates(
                    neighbours.as_ref(),
                    &face_points,
                    hex,
                    coupling,
                    keep,
                    &mut candidates,
                );
                for fp in face_points {
                    let found = coupled_values(
                        neighbours.as_ref(),
                        scale,
                        &candidates,
                        hex,
                        &fp,
                        coupling,
                        &mut scratch,
                        |j, image, f| {
                            if f != 0.0 {
                                *cell.entry((j, image)).or_insert_with(Vec3::zeros) +=
                                    fp.normal_area * f;
                            }
                        },
                    );
                    match found {
                        // A failed point left with too few linked neighbours for a linear
                        // basis: empty rows, so that it measures F = 0 and becomes free
                        // debris in the force evaluation (crate::solver).
                        Err(_) if links.is_some_and(|l| l.failed[i]) => {
                            return Ok(PointRows {
                                cells: vec![Vec::new(); adjacent.len()],
                                cell_images: vec![Vec::new(); adjacent.len()],
                                ..PointRows::default()
                            });
                        }
                        other => other?,
                    }
                }
                for (&key, g) in &cell {
                    *point.entry(key).or_insert_with(Vec3::zeros) += *g;
                }
                let (direct, images) = split_row(cell, vk);
                rows.cells.push(direct);
                rows.cell_images.push(images);
            }
            let vi = integration.volume[i];
            if vi != 0.0 {
                (rows.point, rows.point_images) = split_row(point, vi);
            }
            Ok(rows)
        })
        .collect()
}

/// The nodal values of the coupled shape functions, Λ_IJ = Φ_J(X_I) = (1 − R_I) δ_IJ +
/// R_I φ_J(X_I) (R ≡ 1 without a coupling field), one row per node: the map u = Λ d from
/// coefficients d to nodal values u. Entries with Φ = 0 are left out; a node with R = 0 has
/// the identity row.
pub fn nodal_values(
    nodes: &[Vec3],
    support: &[Support],
    coupling: Option<&[f64]>,
) -> Result<Vec<Vec<(usize, f64)>>, IllConditioned> {
    let all: Vec<usize> = (0..nodes.len()).collect();
    let rows = nodal_value_rows(nodes, support, &Symmetry::default(), coupling, None, &all)?;
    Ok(rows.into_iter().map(|r| r.nodes).collect())
}

/// A row of Λ: its entries on nodes and, in a symmetric model, on mirror images of nodes
/// ([`crate::symmetry`]; empty without symmetry planes).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MapRow {
    /// (J, Λ_IJ).
    pub nodes: Vec<(usize, f64)>,
    /// (J, image, Λ_IJ') for the images J' of nodes J.
    pub images: Vec<(usize, u8, f64)>,
}

/// The rows of [`nodal_values`] for the nodes `which` only, with the mirror images of nodes
/// across the planes of `symmetry`. With `links` ([`crate::fracture`]) a node's RK functions
/// keep only its linked neighbours (an image, as its node); a node left with too few of them
/// for a linear basis (eroded, or failed among failed ones) gets the identity row: it moves
/// with its own coefficient.
pub fn nodal_value_rows(
    nodes: &[Vec3],
    support: &[Support],
    symmetry: &Symmetry,
    coupling: Option<&[f64]>,
    links: Option<&crate::fracture::FractureState>,
    which: &[usize],
) -> Result<Vec<MapRow>, IllConditioned> {
    use rayon::prelude::*;
    let neighbours = Neighbours::with_images(nodes, support, symmetry);
    let identity = |i: usize| MapRow {
        nodes: vec![(i, 1.0)],
        images: Vec::new(),
    };
    which
        .par_iter()
        .map(|&i| {
            let x = nodes[i];
            let r = coupling.map_or(1.0, |c| c[i]);
            if r == 0.0 {
                return Ok(identity(i));
            }
            let (mut near, mut phi) = (Vec::new(), Vec::new());
            let keep = |c: usize| links.is_none_or(|l| l.linked(i, neighbours.source(c).0));
            let found = neighbours.shape_values(x, support[i].reach, keep, &mut near, &mut phi);
            match found {
                Err(_) if links.is_some() => return Ok(identity(i)),
                other => other?,
            }
            let mut row = MapRow::default();
            for (&c, &f) in near.iter().zip(&phi) {
                if f == 0.0 {
                    continue;
                }
                match neighbours.source(c) {
                    (j, 0) => row.nodes.push((j, r * f)),
                    (j, image) => row.images.push((j, image, r * f)),
                }
            }
            if r < 1.0 {
                match row.nodes.iter_mut().find(|(j, _)| *j == i) {
                    Some(entry) => entry.1 += 1.0 - r,
                    None => {
                        row.nodes.push((i, 1.0 - r));
                        row.nodes.sort_by_key(|e| e.0);
                    }
                }
            }
            Ok(row)
        })
        .collect()
}

/// ∮_∂Ω Φ_J n dA for every node J (the coupled functions of [`smoothed_stencils`]; the RK
/// ones without a coupling field), with the face points of [`octant_face_points`] on the
/// octant faces that lie on the body's boundary: what the Galerkin patch test compares the
/// internal force with (f_J = P ∮ Φ_J n dA for a uniform first Piola–Kirchhoff stress P).
pub fn boundary_integrals(
    mesh: &crate::mesh::Mesh,
    support: &[Support],
    coupling: Option<&[f64]>,
) -> Result<Vec<Vec3>, IllConditioned> {
    let boundary_faces: std::collections::HashSet<[usize; 4]> = mesh
        .boundary_faces()
        .into_iter()
        .map(|mut f| {
            f.sort_unstable();
            f
        })
        .collect();
    let neighbours = Neighbours::new(&mesh.nodes, support);
    let mut scratch = (Vec::new(), Vec::new());
    let mut candidates = Vec::new();
    let mut boundary = vec![Vec3::zeros(); mesh.nodes.len()];
    for hex in &mesh.hexes {
        let x = hex.map(|i| mesh.nodes[i]);
        for corner in 0..8 {
            let c = crate::mesh::HEX_CORNERS[corner];
            let points = octant_face_points(&x, corner);
            octant_candidates(
                Some(&neighbours),
                &points,
                hex,
                coupling,
                |_| true,
                &mut candidates,
            );
            for axis in 0..3 {
                // Only the octant face at the corner's ±1 can lie on an element face; it is
                // on the body's boundary if that element face is.
                let Some(face) = crate::mesh::HEX_FACES.iter().find(|f| {
                    f.iter()
                        .all(|&b| crate::mesh::HEX_CORNERS[b][axis] == c[axis])
                }) else {
                    continue;
                };
                let mut key = face.map(|b| hex[b]);
                key.sort_unstable();
                if !boundary_faces.contains(&key) {
                    continue;
                }
                for fp in &points[(2 * axis + 1) * 4..(2 * axis + 2) * 4] {
                    coupled_values(
                        Some(&neighbours),
                        support[hex[corner]].reach,
                        &candidates,
                        hex,
                        fp,
                        coupling,
                        &mut scratch,
                        |j, _, f| boundary[j] += fp.normal_area * f,
                    )?;
                }
            }
        }
    }
    Ok(boundary)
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
