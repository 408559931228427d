//! Trilinear hex8 shape functions and the octant (sub-cell) integrals that nodal integration
//! is built from.
//!
//! Each hexahedron is split into eight octants in its natural coordinates, the octant `a`
//! being the one at corner `a`. For an octant Ωₖ we need its volume and the integral of the
//! shape-function gradients over it,
//!
//! Vₖ = ∫_Ωₖ dV,   Gₖ_b = ∫_Ωₖ ∇N_b dV = ∫ adj(J)ᵀ ∇_ξ N_b dξ,
//!
//! The integrand adj(J)ᵀ ∇_ξ N_b is a polynomial of degree ≤ 2 in each natural coordinate,
//! so 2 × 2 × 2 Gauss points per octant integrate it exactly for any (distorted) hexahedron.
//! Exactness is what makes the Galerkin patch test hold to round-off:
//! Σₖ Gₖ_b = ∫_Ω ∇N_b dV = ∮ N_b n dA.

use crate::mesh::HEX_CORNERS;
use crate::{Mat3, Vec3};

/// Trilinear shape functions N_a(ξ) = ⅛ (1 + ξ_a ξ)(1 + η_a η)(1 + ζ_a ζ).
pub fn shape(xi: [f64; 3]) -> [f64; 8] {
    HEX_CORNERS.map(|c| 0.125 * (1.0 + c[0] * xi[0]) * (1.0 + c[1] * xi[1]) * (1.0 + c[2] * xi[2]))
}

/// Natural-coordinate gradients ∂N_a/∂ξ of the trilinear shape functions.
pub fn shape_gradients(xi: [f64; 3]) -> [Vec3; 8] {
    HEX_CORNERS.map(|c| {
        let (a, b, d) = (1.0 + c[0] * xi[0], 1.0 + c[1] * xi[1], 1.0 + c[2] * xi[2]);
        0.125 * Vec3::new(c[0] * b * d, c[1] * a * d, c[2] * a * b)
    })
}

/// The Jacobian J_ij = ∂X_i/∂ξ_j of the isoparametric map at ξ: Σ_a X_a ⊗ ∂N_a/∂ξ, over plain
/// column arrays ([`crate::mat3::add_outers`]; the time step evaluates it at every element every
/// step).
pub fn jacobian(nodes: &[Vec3; 8], dn: &[Vec3; 8]) -> Mat3 {
    let mut jac = [[[0.0; 3]; 3]];
    for (x, g) in nodes.iter().zip(dn) {
        crate::mat3::add_outers(&mut jac, [x], g);
    }
    crate::mat3::columns(&jac[0])
}

/// Volume and gradient integrals of the eight octants of one element.
#[derive(Clone, Copy, Debug)]
pub struct Octants {
    /// Vₖ, the volume of octant k (at corner k).
    pub volume: [f64; 8],
    /// Gₖ_b = ∫_Ωₖ ∇N_b dV for octant k and element node b.
    pub gradient_integral: [[Vec3; 8]; 8],
}

/// The smallest det J found at a Gauss point of an element, used to report inverted or
/// degenerate elements.
#[derive(Clone, Copy, Debug)]
pub struct BadElement {
    /// The smallest Jacobian determinant met.
    pub min_det: f64,
}

/// Integrates the octants of the element with reference nodes `nodes` (see the module docs).
pub fn octants(nodes: &[Vec3; 8]) -> Result<Octants, BadElement> {
    let offset = 0.5 / 3f64.sqrt();
    let weight = 0.125;
    let mut out = Octants {
        volume: [0.0; 8],
        gradient_integral: [[Vec3::zeros(); 8]; 8],
    };
    let mut min_det = f64::INFINITY;
    for (k, corner) in HEX_CORNERS.iter().enumerate() {
        let centre = corner.map(|c| 0.5 * c);
        for gp in HEX_CORNERS {
            let xi = [
                centre[0] + offset * gp[0],
                centre[1] + offset * gp[1],
                centre[2] + offset * gp[2],
            ];
            let dn = shape_gradients(xi);
            let jac = jacobian(nodes, &dn);
            let det = jac.determinant();
            min_det = min_det.min(det);
            // adj(J)ᵀ = det(J) J⁻ᵀ; computed from cofactors so a det of zero is still finite.
            let cof = cofactor(&jac);
            out.volume[k] += weight * det;
            for b in 0..8 {
                out.gradient_integral[k][b] += weight * (cof * dn[b]);
            }
        }
    }
    if min_det <= 0.0 || !min_det.is_finite() {
        return Err(BadElement { min_det });
    }
    Ok(out)
}

/// The cofactor matrix cof(A) = det(A) A⁻ᵀ.
pub fn cofactor(a: &Mat3) -> Mat3 {
    let c0 = a.column(1).cross(&a.column(2));
    let c1 = a.column(2).cross(&a.column(0));
    let c2 = a.column(0).cross(&a.column(1));
    Mat3::from_columns(&[c0, c1, c2])
}

/// The characteristic length of a hexahedron for the time step: its volume divided by its
/// largest face area (LS-DYNA's default for solids). Returns `(volume, length)`; the volume
/// is the one-point (centroid) estimate 8 det J(0), negative for an inverted element.
pub fn characteristic_length(x: &[Vec3; 8]) -> (f64, f64) {
    let dn = shape_gradients([0.0; 3]);
    let volume = 8.0 * jacobian(x, &dn).determinant();
    // One root for the six faces: sqrt and the halving are monotonic and correctly rounded,
    // so half the root of the largest square is the largest half-root, to the bit.
    let mut max_squared: f64 = 0.0;
    for face in crate::mesh::HEX_FACES {
        let d1 = x[face[2]] - x[face[0]];
        let d2 = x[face[3]] - x[face[1]];
        max_squared = max_squared.max(d1.cross(&d2).norm_squared());
    }
    let max_area = 0.5 * max_squared.sqrt();
    (volume, volume / max_area)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_cube() -> [Vec3; 8] {
        HEX_CORNERS.map(|c| Vec3::new(0.5 * (c[0] + 1.0), 0.5 * (c[1] + 1.0), 0.5 * (c[2] + 1.0)))
    }

    #[test]
    fn shape_functions_partition_unity_and_gradients_sum_to_zero() {
        let xi = [0.3, -0.7, 0.1];
        let n = shape(xi);
        assert!((n.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        let g: Vec3 = shape_gradients(xi).iter().sum();
        assert!(g.norm() < 1e-15);
    }

    #[test]
    fn octants_of_unit_cube() {
        let o = octants(&unit_cube()).unwrap();
        for k in 0..8 {
            assert!((o.volume[k] - 0.125).abs() < 1e-15);
            let total: Vec3 = o.gradient_integral[k].iter().sum();
            assert!(total.norm() < 1e-15);
        }
        let (v, l) = characteristic_length(&unit_cube());
        assert!((v - 1.0).abs() < 1e-14 && (l - 1.0).abs() < 1e-14);
    }

    #[test]
    fn inverted_element_is_reported() {
        let mut x = unit_cube();
        x.swap(0, 6);
        assert!(octants(&x).is_err());
    }
}
