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
