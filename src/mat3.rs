//! 3 × 3 kernels for the step's hot loops, written out over plain column arrays.
//!
//! nalgebra's general products go through its `gemm`, which the compiler keeps out of line in
//! the point update (about a tenth of an FE step's time went to that call), and its sums of
//! outer products build a matrix per term. These are inlined and perform the same operations
//! in the same order as nalgebra's (a product's column j is ((A₀ b₀ⱼ + A₁ b₁ⱼ) + A₂ b₂ⱼ) by
//! columns Aᵢ of A; the inverse is nalgebra's cofactor formula divided entry by entry), so a
//! result is the same to the bit as the expression it replaces.

use crate::{Mat3, Vec3};

/// A B.
#[inline(always)]
pub fn mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let (a, b) = (a.as_slice(), b.as_slice());
    let mut out = [0.0; 9];
    for j in 0..3 {
        for r in 0..3 {
            out[3 * j + r] = a[r] * b[3 * j] + a[3 + r] * b[3 * j + 1] + a[6 + r] * b[3 * j + 2];
        }
    }
    Mat3::from_column_slice(&out)
}

/// A Bᵀ.
#[inline(always)]
pub fn mul_transposed(a: &Mat3, b: &Mat3) -> Mat3 {
    mul(a, &b.transpose())
}

/// f += A g.
#[inline(always)]
pub fn add_mul_vector(f: &mut [f64; 3], a: &Mat3, g: &Vec3) {
    let a = a.as_slice();
    for r in 0..3 {
        f[r] += a[r] * g[0] + a[3 + r] * g[1] + a[6 + r] * g[2];
    }
}

/// The columns of each Aₙ += aₙ ⊗ g, with the products and sums in the order of nalgebra's
/// `A += a * gᵀ`; [`columns`] makes the matrix of them. Several sums over the same weights g
/// go in one loop: the gradients of positions and velocities over a stencil cost about a
/// tenth less than in two.
#[inline(always)]
pub fn add_outers<const N: usize>(columns: &mut [[[f64; 3]; 3]; N], a: [&Vec3; N], g: &Vec3) {
    for c in 0..3 {
        for r in 0..3 {
            for n in 0..N {
                columns[n][c][r] += a[n][r] * g[c];
            }
        }
    }
}

/// The matrix of columns accumulated by [`add_outers`].
#[inline(always)]
pub fn columns(columns: &[[f64; 3]; 3]) -> Mat3 {
    Mat3::from_column_slice(columns.as_flattened())
}

/// The columns of A, for [`add_outers`] to add to.
#[inline(always)]
pub fn to_columns(a: &Mat3) -> [[f64; 3]; 3] {
    let a = a.as_slice();
    [[a[0], a[1], a[2]], [a[3], a[4], a[5]], [a[6], a[7], a[8]]]
}

/// A⁻¹, or none when det A = 0 (as `Matrix3::try_inverse`).
#[inline(always)]
pub fn inverse(a: &Mat3) -> Option<Mat3> {
    let (m11, m12, m13) = (a[(0, 0)], a[(0, 1)], a[(0, 2)]);
    let (m21, m22, m23) = (a[(1, 0)], a[(1, 1)], a[(1, 2)]);
    let (m31, m32, m33) = (a[(2, 0)], a[(2, 1)], a[(2, 2)]);
    let minor_m12_m23 = m22 * m33 - m32 * m23;
    let minor_m11_m23 = m21 * m33 - m31 * m23;
    let minor_m11_m22 = m21 * m32 - m31 * m22;
    let det = m11 * minor_m12_m23 - m12 * minor_m11_m23 + m13 * minor_m11_m22;
    if det == 0.0 {
        return None;
    }
    Some(Mat3::new(
        minor_m12_m23 / det,
        (m13 * m32 - m33 * m12) / det,
        (m12 * m23 - m22 * m13) / det,
        -minor_m11_m23 / det,
        (m11 * m33 - m31 * m13) / det,
        (m13 * m21 - m23 * m11) / det,
        minor_m11_m22 / det,
        (m12 * m31 - m32 * m11) / det,
        (m11 * m22 - m21 * m12) / det,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A matrix with entries of every magnitude and sign, so that any change in the order of
    /// the operations shows in the last bits.
    fn awkward(seed: f64) -> Mat3 {
        Mat3::from_fn(|r, c| {
            let k = (3 * r + c) as f64 + seed;
            (k * 1.618_033_988_749_895).sin() * 10f64.powi((r + 2 * c) as i32 - 3)
        })
    }

    #[test]
    fn kernels_equal_nalgebra_to_the_bit() {
        for seed in 0..50 {
            let (a, b) = (awkward(seed as f64), awkward(0.37 * seed as f64 + 11.0));
            assert_eq!(mul(&a, &b), a * b);
            assert_eq!(mul_transposed(&a, &b), a * b.transpose());
            assert_eq!(inverse(&a), a.try_inverse());
            let g = b.column(1).into_owned();
            let mut f = [1.5, -2.5, 0.125];
            add_mul_vector(&mut f, &a, &g);
            assert_eq!(Vec3::from(f), Vec3::new(1.5, -2.5, 0.125) + a * g);
            let h = a.column(2).into_owned();
            let mut sums = [[[0.0; 3]; 3]; 2];
            add_outers(&mut sums, [&g, &h], &h);
            add_outers(&mut sums, [&h, &g], &g);
            assert_eq!(columns(&sums[0]), g * h.transpose() + h * g.transpose());
            assert_eq!(columns(&sums[1]), h * h.transpose() + g * g.transpose());
            assert_eq!(columns(&to_columns(&a)), a);
        }
        assert_eq!(inverse(&Mat3::zeros()), None);
    }
}
